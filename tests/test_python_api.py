"""The README's Python API example runs in a fresh interpreter without MUJOCO_GL."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.scenes import write_house

ROOT = Path(__file__).resolve().parent.parent


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None, "README has no Python API example"
    return match.group(1)


def _bare_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["PYTHONPATH"] = str(ROOT)
    return env


def test_readme_example_is_ten_lines_and_runs_without_mujoco_gl(tmp_path: Path) -> None:
    code = _readme_example()
    assert len([ln for ln in code.splitlines() if ln.strip()]) <= 12
    scene = write_house(tmp_path / "house")
    script = code.replace('"scenes/apartment_A_0000"', repr(str(scene)))
    assert script != code
    run = subprocess.run(
        [sys.executable, "-c", script], env=_bare_env(), capture_output=True, text=True,
        timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert re.match(r"reached Pose2D\(", lines[0]), lines[0]  # the path's first corner
    assert lines[1:] == [f"{n} (224, 224, 3)" for n in ("front", "left", "back", "right")]


@pytest.mark.parametrize(
    ("platform", "expect"),
    [
        ("osmesa", "osmesa"),  # EGL ruled out by the platform PyOpenGL was told to use
        ("glx", "RenderError: mujoco was imported without MUJOCO_GL and PyOpenGL is set to "
         "platform 'glx' (PYOPENGL_PLATFORM, or loaded already), so no offscreen context can "
         "be made: set MUJOCO_GL=egl (or osmesa) in the environment before Python starts, or "
         "call clipnav.sim.gl.configure() before anything imports mujoco"),
    ],
)  # fmt: skip
def test_backend_is_chosen_after_mujoco_was_imported(platform: str, expect: str) -> None:
    script = (
        "import os, mujoco\n"
        "from clipnav.sim import gl\n"
        "from clipnav.sim.errors import RenderError\n"
        "try:\n"
        "    print(gl.ensure_offscreen(), os.environ['MUJOCO_GL'])\n"
        "except RenderError as exc:\n"
        "    print('RenderError:', exc)\n"
    )
    env = {**_bare_env(), "PYOPENGL_PLATFORM": platform}
    run = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr[-2000:]
    out = run.stdout.strip()
    assert out.startswith(expect) and (platform != "osmesa" or out == "osmesa osmesa")


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_torchvision_imports_after_the_cameras_rendered(tmp_path: Path, backend: str) -> None:
    """Mesa's llvmpipe loads libLLVM; triton (with CUDA builds of torch, imported through
    torchvision's ``torch._dynamo``) crashed the process when its extension loaded after
    that. The camera rig loads it first."""
    import importlib.util

    if importlib.util.find_spec("triton") is None:
        pytest.skip("triton is not installed (a CPU build of torch): nothing to load first")
    scene = write_house(tmp_path / "house")
    script = (
        "from clipnav import EnvConfig, NavEnv, load_scene\n"
        f"env = NavEnv(load_scene({str(scene)!r}), EnvConfig())\n"
        "obs, _ = env.reset(seed=0)\n"
        "import torchvision.ops\n"
        "print('imported after', obs.views.rgb.shape)\n"
        "env.close()\n"
    )
    env = {**_bare_env(), "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
    run = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert run.stdout.strip() == "imported after (4, 224, 224, 3)"
