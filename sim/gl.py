"""Choose MuJoCo's offscreen OpenGL backend: EGL, else OSMesa, else a clear error.

MuJoCo reads ``MUJOCO_GL`` when ``mujoco`` is first imported and, when it is unset, picks
GLFW, which needs a display. :func:`configure` (before that import; the ``clipnav``
command and the test suite call it first thing) sets ``MUJOCO_GL``.
:func:`ensure_offscreen` runs when a renderer is about to be made (``CameraRig``): in a
plain script that imported ``sim.env`` without ``MUJOCO_GL``, it swaps MuJoCo's GLFW
context class for the EGL (else OSMesa) one, so the Python API needs no set-up.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import importlib
import os
import sys
import time

from clipnav.sim.errors import RenderError

DEBIAN_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6"
INSTALL_HINT = (
    "Offscreen rendering needs EGL or OSMesa. On Debian/Ubuntu: "
    f"sudo apt-get install -y {DEBIAN_PACKAGES}"
)


def _egl_works() -> bool:
    """EGL's library loads (a device is only opened when a renderer is made)."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


def _osmesa_works() -> bool:
    name = ctypes.util.find_library("OSMesa") or "libOSMesa.so.8"
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


WINDOWED: tuple[str, ...] = ("glfw", "glx", "enable", "enabled", "on", "true", "1")
"""``MUJOCO_GL`` values that render through a window system (they need a display)."""
OFFSCREEN: tuple[str, ...] = ("egl", "osmesa")
DISABLED: tuple[str, ...] = ("disable", "disabled", "off", "false", "0")
"""``MUJOCO_GL`` values MuJoCo accepts on Linux: these three tuples."""


class GLSettingError(RenderError):
    """``MUJOCO_GL`` holds a value MuJoCo does not know (its import would fail)."""


def check_setting() -> None:
    """GLSettingError when ``MUJOCO_GL`` is set to a value MuJoCo refuses at import."""
    value = os.environ.get("MUJOCO_GL", "").lower().strip()
    if value and value not in WINDOWED + OFFSCREEN + DISABLED:
        raise GLSettingError(
            f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a rendering backend; set "
            "MUJOCO_GL=egl or osmesa (offscreen), glfw (with a display), or unset it"
        )


def check_backend() -> str:
    """RenderError (one line, before anything is written) unless ``MUJOCO_GL`` names a
    backend that can render here: known, not disabled, a display for a windowed one,
    the library for EGL or OSMesa. Opens no GL context. Returns the value ("" unset)."""
    check_setting()
    value = os.environ.get("MUJOCO_GL", "").lower().strip()
    if value in DISABLED:
        raise RenderError(
            f"MUJOCO_GL={value} turns rendering off, but clipnav renders the robot's cameras: "
            "set MUJOCO_GL=egl (or osmesa)"
        )
    if value in WINDOWED and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RenderError(
            f"MUJOCO_GL={value} renders through a window system, but no display is set "
            "(DISPLAY is empty): set MUJOCO_GL=egl (or osmesa) to render offscreen"
        )
    works = {"egl": _egl_works, "osmesa": _osmesa_works}.get(value)
    if works is not None and not works():
        raise RenderError(f"MUJOCO_GL={value}: its library does not load. {INSTALL_HINT}")
    return value


def configure() -> str:
    """Set ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM``) if unset; return the backend name.

    Raises :class:`GLSettingError` for a value MuJoCo does not know, and
    :class:`RenderError` naming the Debian packages when no backend works.
    """
    check_setting()
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        if chosen.strip().lower() == "osmesa":  # mujoco's import will load Mesa's LLVM
            load_llvm_users_first()
        return chosen
    if "mujoco" in sys.modules:
        raise RenderError(
            "mujoco was imported before clipnav.sim.gl.configure(); set MUJOCO_GL=egl (or osmesa) "
            "in the environment, or call clipnav.sim.gl.configure() before importing mujoco"
        )
    if _egl_works():
        chosen = "egl"
    elif _osmesa_works():
        chosen = "osmesa"
    else:
        raise RenderError(INSTALL_HINT)
    os.environ["MUJOCO_GL"] = chosen
    os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    if chosen == "osmesa":
        load_llvm_users_first()
    return chosen


FIX_HINT = (
    "set MUJOCO_GL=egl (or osmesa) in the environment before Python starts, or call "
    "clipnav.sim.gl.configure() before anything imports mujoco"
)


LLVM_FIRST: tuple[str, ...] = ("triton",)
"""Modules that carry their own LLVM and must load before Mesa's: triton (installed with
CUDA builds of torch; ``torch._dynamo`` imports it, and torchvision and open_clip import
that) crashes the process (SIGSEGV, or a corrupted heap) when its extension loads after
Mesa's software renderer (llvmpipe) has loaded ``libLLVM``; in the other order both work."""


@functools.cache
def load_llvm_users_first() -> None:
    """Import each of :data:`LLVM_FIRST` that is installed and not imported yet, before
    the first GL context (a failing import is left for whoever needs the module). Once
    per process: every camera rig calls it."""
    import importlib.util

    for name in LLVM_FIRST:
        if name in sys.modules:
            continue
        try:
            if importlib.util.find_spec(name) is not None:
                importlib.import_module(name)
        except Exception:  # not clipnav's module: its own import reports it
            continue


def ensure_offscreen() -> str:
    """Make sure MuJoCo renders offscreen; return the backend name.

    ``MUJOCO_GL`` set: nothing to do. ``mujoco`` not imported yet: :func:`configure`.
    Otherwise (imported with ``MUJOCO_GL`` unset, so with GLFW): replace the context class
    of MuJoCo's renderer by ``mujoco.egl`` 's (else ``mujoco.osmesa`` 's) and set
    ``MUJOCO_GL`` for child processes. Raises :class:`RenderError` saying what to set when
    that cannot work (PyOpenGL already loaded for another platform, no backend). First
    :func:`load_llvm_users_first`.
    """
    load_llvm_users_first()
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    if "mujoco" not in sys.modules:
        return configure()
    try:
        gl_context = importlib.import_module("mujoco.rendering.classic.gl_context")
    except ImportError as exc:
        raise RenderError(f"mujoco was imported without MUJOCO_GL: {FIX_HINT}") from exc
    platform = os.environ.get("PYOPENGL_PLATFORM")
    for name, works in (("egl", _egl_works), ("osmesa", _osmesa_works)):
        if not works() or (platform not in (None, name) or _opengl_loaded_for_other(name)):
            continue
        try:
            module = importlib.import_module(f"mujoco.{name}")
        except (ImportError, RuntimeError):
            continue
        gl_context.GLContext = module.GLContext  # type: ignore[attr-defined]
        os.environ["MUJOCO_GL"] = name
        return name
    if not (_egl_works() or _osmesa_works()):
        raise RenderError(INSTALL_HINT)
    raise RenderError(
        "mujoco was imported without MUJOCO_GL and PyOpenGL is set to platform "
        f"{platform or 'GLX'!r} (PYOPENGL_PLATFORM, or loaded already), so no offscreen "
        f"context can be made: {FIX_HINT}"
    )


def _opengl_loaded_for_other(name: str) -> bool:
    """PyOpenGL was imported already (its platform is fixed) and not for ``name``."""
    return "OpenGL" in sys.modules and os.environ.get("PYOPENGL_PLATFORM") != name


BACKENDS: tuple[str, ...] = ("egl", "osmesa")
_RENDER_PROBE = """
import os, mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
r = mujoco.Renderer(m, 8, 8)
r.update_scene(d)
r.render()
try:
    from OpenGL import GL
    name = GL.glGetString(GL.GL_RENDERER).decode()
except Exception:
    name = "renderer name unknown"
print("RENDERED " + name, flush=True)
os._exit(0)
"""


def try_backends(names: tuple[str, ...] = BACKENDS, timeout: float = 8.0) -> dict[str, str | None]:
    """Make an 8x8 MuJoCo renderer with each backend in its own Python subprocess (all at
    once) and draw a frame: backend -> the GL renderer's name ("llvmpipe ...", a GPU's)
    when it rendered, None when not. A probe still running ``timeout`` seconds after the
    start counts as not rendering."""
    import subprocess

    procs = {}
    for name in names:
        env = {**os.environ, "MUJOCO_GL": name, "PYOPENGL_PLATFORM": name}
        procs[name] = subprocess.Popen(
            [sys.executable, "-c", _RENDER_PROBE],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
    out: dict[str, str | None] = {}
    deadline = time.monotonic() + timeout
    for name, proc in procs.items():
        try:
            stdout, _ = proc.communicate(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            out[name] = None
            continue
        line = next((s for s in stdout.splitlines() if s.startswith("RENDERED ")), None)
        out[name] = line.removeprefix("RENDERED ") if proc.returncode == 0 and line else None
    return out
