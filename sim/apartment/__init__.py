"""Procedural apartments: floor plans, furniture and textures written as a scene directory.

    from clipnav.sim.apartment import ApartmentConfig, generate_apartment
    meta = generate_apartment(ApartmentConfig(seed=7, style="B"), Path("scenes/apt_b7"))

Names load lazily so that ``python -m sim.apartment`` can choose the GL backend before
anything imports mujoco.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from clipnav.sim.apartment.generate import ApartmentConfig, generate_apartment

__all__ = ["ApartmentConfig", "generate_apartment"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from clipnav.sim.apartment import generate

        return getattr(generate, name)
    raise AttributeError(f"module 'clipnav.sim.apartment' has no attribute {name!r}")
