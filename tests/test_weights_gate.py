"""The CLIP weights check of the command line, run before torch, open_clip or mujoco loads."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from clipnav.navigator.spec import NavigatorSpec
from clipnav.tools.cli.bench import BENCH
from clipnav.tools.cli.commands import build_parser
from clipnav.tools.cli.grounding import train_config
from clipnav.tools.cli.navigator_args import navigator_spec
from clipnav.tools.cli.weights_gate import (
    GATED,
    NAVIGATOR_DEFAULT,
    SCORER_DEFAULT,
    command_of,
    weights_of,
)
from clipnav.tools.grounding.config import TrainConfig
from clipnav.tools.perf.floors import BenchConfig

TAG = "laion2b_s34b_b79k"
REPO = "laion/CLIP-ViT-B-32-laion2B-s34B-b79K"


def test_the_defaults_are_those_of_the_configs() -> None:
    spec, bench, train = NavigatorSpec(), BenchConfig(), TrainConfig()
    assert (spec.navigator, spec.scorer) == (NAVIGATOR_DEFAULT, SCORER_DEFAULT)
    assert (GATED["run"].model_default, GATED["run"].weights_default) == (
        spec.clip_model,
        spec.clip_pretrained,
    )
    assert GATED["eval"] == GATED["run"]
    assert (GATED["bench"].model_default, GATED["bench"].weights_default) == (
        bench.clip_model,
        bench.clip_pretrained,
    )
    assert (GATED["grounding-train"].model_default, GATED["grounding-train"].weights_default) == (
        train.model,
        train.init,
    )


def full_parser_weights(argv: list[str]) -> tuple[str, str | None] | None:
    """What the command's own parser makes of ``argv``: the CLIP it loads (None: none)."""
    a = build_parser().parse_args(argv)
    if a.command in ("run", "eval"):
        spec = navigator_spec(a)
        return (spec.clip_model, spec.clip_pretrained) if spec.uses_clip else None
    if a.command == "bench":
        bench = BENCH.build(a)
        return bench.clip_model, bench.clip_pretrained
    train = train_config(a)
    return train.model, train.init


RUN = ["run", "--scene", "S", "--episode", "e0"]
EVAL = ["eval", "--scene", "S", "--out", "R"]


@pytest.mark.parametrize(
    "argv",
    [
        RUN,
        [*RUN, "--navigator", "clip-nav"],
        [*RUN, "--navigator", "random"],
        [*RUN, "--scorer", "semantic"],
        [*RUN, "--scorer=semantic", "--navigator", "value-map"],
        [*RUN, "--clip-model", "ViT-B-16", "--clip-pretrained", "openai"],
        [*RUN, "--clip-pretrained=model.pt", "--seed", "3"],
        EVAL,
        [*EVAL, "--workers", "2", "--navigator", "value-map", "--episodes", "1"],
        [*EVAL, "--scene", "T", "--scorer", "clip", "--clip-model", "hf-hub:org/repo"],
        ["bench"],
        ["bench", "--clip-pretrained", TAG, "--out", "b.json"],
        ["grounding-train", "--data", "D", "--out", "O"],
        ["grounding-train", "--data", "D", "--out", "O", "--model", "ViT-B-32", "--init", TAG],
    ],
)
def test_the_gate_reads_the_command_line_as_its_parser(argv: list[str]) -> None:
    assert weights_of(argv) == full_parser_weights(argv)


@pytest.mark.parametrize(
    "argv",
    [
        [*RUN, "--clip-pre", "openai"],  # an abbreviation: the full parser may expand it
        [*RUN, "--scor=semantic"],
        [*RUN, "-h"],
        [*RUN, "--help"],
        [*RUN, "--", "x"],
        [*RUN, "--clip-pretrained"],  # no value: the full parser says so
        ["--version", "run"],
        ["demo"],  # falls back to a grounder or the oracle: not gated
        ["apartment", "--seed", "0", "--out", "A"],
        [],
    ],
)
def test_the_gate_leaves_what_it_cannot_read_to_the_command(argv: list[str]) -> None:
    assert weights_of(argv) is None


def test_command_of() -> None:
    assert command_of(["eval", "--scene", "S"]) == "eval"
    assert command_of(["--version"]) is None
    assert command_of([]) is None


# -- the real command, in a process of its own, on a machine without network -----------------
GUARD = """
import atexit, json, os, socket, sys

_tried = []

def _refuse(*args, **kwargs):
    _tried.append(list(args[1] if isinstance(args[0], socket.socket) else args[0]))
    raise OSError(101, "network unreachable (test guard)")

def _lookup(host, port, *args, **kwargs):
    _tried.append([host, port])
    raise socket.gaierror(-2, "Name or service not known (test guard)")

socket.create_connection = _refuse
socket.socket.connect = _refuse
socket.socket.connect_ex = _refuse
socket.getaddrinfo = _lookup

@atexit.register
def _report():
    heavy = sorted(m for m in ("torch", "open_clip", "mujoco", "scipy") if m in sys.modules)
    with open(os.environ["CLIPNAV_GUARD_LOG"], "w") as f:
        json.dump({"tried": _tried, "heavy": heavy}, f)
"""


def clipnav_command() -> list[str]:
    """The installed `clipnav` script beside this Python, else ``python -m``."""
    script = Path(sys.executable).parent / "clipnav"
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-m", "clipnav.tools.cli.main"]


def run_offline(args: list[str], tmp: Path, hub_offline: bool) -> tuple[int, str, dict]:
    """Run `clipnav ARGS` with an empty home and caches, every socket refused: (exit
    status, stderr, what the guard saw: connections tried and heavy modules loaded)."""
    guard = tmp / "guard"
    guard.mkdir(exist_ok=True)
    (guard / "sitecustomize.py").write_text(textwrap.dedent(GUARD))
    home = tmp / "home"
    shutil.rmtree(home, ignore_errors=True)
    home.mkdir()
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("HF_", "HUGGINGFACE_", "CLIPNAV_"))
        and k.lower() not in ("http_proxy", "https_proxy", "all_proxy", "no_proxy")
    }
    env.update(
        HOME=str(home),
        HF_HOME=str(home / "hf"),
        XDG_CACHE_HOME=str(home / "cache"),
        PYTHONPATH=os.pathsep.join(filter(None, [str(guard), env.get("PYTHONPATH")])),
        CLIPNAV_GUARD_LOG=str(tmp / "guard.json"),
    )
    if hub_offline:
        env["HF_HUB_OFFLINE"] = "1"
    done = subprocess.run(
        clipnav_command() + args, env=env, capture_output=True, text=True, timeout=120
    )
    seen = json.loads((tmp / "guard.json").read_text())
    return done.returncode, done.stderr + done.stdout, seen


@pytest.mark.parametrize(
    ("command", "hub_offline"),
    [
        (["run", "--scene", "{scene}", "--episode", "house_000", "--navigator", "clip-nav"], True),
        (["run", "--scene", "{scene}", "--episode", "house_000", "--navigator", "clip-nav"], False),
        (["eval", "--scene", "{scene}", "--out", "{out}"], False),
        (["bench", "--clip-pretrained", TAG, "--out", "{out}/bench.json"], True),
        (["grounding-train", "--data", "{scene}", "--out", "{out}", "--model", "ViT-B-32",
          "--init", TAG], True),
    ],
)  # fmt: skip
def test_a_first_run_without_network_fails_in_one_line_before_torch_loads(
    tmp_path: Path, command: list[str], hub_offline: bool
) -> None:
    """The default CLIP scorer (or a tag), an empty cache, no network: exit 2, one line
    naming what was looked for, where, and the three ways on; no traceback, no results
    directory; torch, open_clip and mujoco never imported; a connection tried only to
    ask the hub (none with HF_HUB_OFFLINE set). The speed: docs/SPEED.md."""
    scene, out = tmp_path / "scene", tmp_path / "results"
    scene.mkdir()
    args = [a.format(scene=scene, out=out) for a in command]
    rc, output, seen = run_offline(args, tmp_path, hub_offline)
    assert rc == 2, output
    [line] = output.splitlines()
    why = (
        "HF_HUB_OFFLINE is set"
        if hub_offline
        else "no connection to huggingface.co:443: network unreachable (test guard)"
    )
    assert line.startswith(
        f"clipnav {command[0]}: error: CLIP weights ViT-B-32/{TAG} are not cached and cannot "
        f"be downloaded ({why}): looked for hub repo {REPO} (open_clip_model.safetensors or "
        f"open_clip_pytorch_model.bin) in {tmp_path / 'home' / 'hf' / 'hub'}. Ways on: "
        "--scorer semantic"
    )
    assert "--clip-pretrained PATH" in line and "clipnav grounding-train" in line
    assert "Traceback" not in output
    assert not out.exists()
    assert seen["heavy"] == []
    assert seen["tried"] == ([] if hub_offline else [["huggingface.co", 443]])
