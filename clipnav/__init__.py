"""clipnav: CLIP-Nav (Dorbala et al.) in a continuous MuJoCo world.

The public face: the few names a script needs. Everything else lives in
``clipnav.sim`` (the world), ``clipnav.navigator`` (the agent) and ``clipnav.tools``
(what a person runs). Names load on first use, so ``import clipnav`` imports neither
mujoco nor torch (the offscreen GL backend is chosen when the first renderer is made).

    from clipnav import EnvConfig, NavEnv, load_scene

``clipnav.register_envs()`` registers the Gymnasium environments ``clipnav/Apartment-v0``
and ``clipnav/Scene-v0`` (needs the ``gym`` extra; see :mod:`clipnav.sim.gym_env`).
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("clipnav")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

_PUBLIC = {
    "NavEnv": "clipnav.sim.env",
    "EnvConfig": "clipnav.sim.env",
    "load_scene": "clipnav.sim.scene",
    "Waypoint": "clipnav.sim.types",
    "STOP": "clipnav.sim.types",
    "NavigatorSpec": "clipnav.navigator.spec",
    "make_navigator": "clipnav.navigator.spec",
    "evaluate": "clipnav.tools.evaluation.evaluate",
}

__all__ = [
    "STOP",
    "EnvConfig",
    "NavEnv",
    "NavigatorSpec",
    "Waypoint",
    "__version__",
    "evaluate",
    "load_scene",
    "make_navigator",
    "register_envs",
]

if TYPE_CHECKING:
    from clipnav.navigator.spec import NavigatorSpec, make_navigator
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.scene import load_scene
    from clipnav.sim.types import STOP, Waypoint
    from clipnav.tools.evaluation.evaluate import evaluate


def register_envs() -> tuple[str, ...]:
    """Register clipnav's Gymnasium environments and return their ids; raises
    MissingDependencyError (an ImportError) when gymnasium is not installed."""
    return import_module("clipnav.sim.gym_env").register_envs()  # type: ignore[no-any-return]


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(
            f"module 'clipnav' has no attribute {name!r}; public names: {', '.join(__all__)}"
        )
    return getattr(import_module(_PUBLIC[name]), name)
