"""``generate_apartment``: floor plan -> furniture -> materials -> scene directory.

All randomness comes from one ``np.random.Generator(np.random.PCG64(seed))`` consumed in a
fixed order, and every file is written from values only (no clocks, no hash order), so the
same seed and style give byte-identical files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from clipnav.sim.apartment.appearance import appearance_rng, randomized_style
from clipnav.sim.apartment.layout import Placer
from clipnav.sim.apartment.materials import Palette
from clipnav.sim.apartment.mjcf import GROUP_DECOR, Body, Geom, Light
from clipnav.sim.apartment.parts import Kit, Model
from clipnav.sim.apartment.plan import WALL_HEIGHT, WALL_THICKNESS, FloorPlan
from clipnav.sim.apartment.rooms import (
    REQUIRED,
    LayoutError,
    furnish_bedroom,
    furnish_dining,
    furnish_hallway,
    furnish_living,
    furnish_office,
)
from clipnav.sim.apartment.structure import StructureBuilder
from clipnav.sim.apartment.styles import STYLES
from clipnav.sim.apartment.templates import make_plan
from clipnav.sim.apartment.wet_rooms import furnish_bathroom, furnish_kitchen
from clipnav.sim.errors import ConfigError, SceneError
from clipnav.sim.scene import Door, Room, SceneMeta, SceneObject, write_scene_dir

FURNISH = {
    "living room": furnish_living,
    "bedroom": furnish_bedroom,
    "kitchen": furnish_kitchen,
    "bathroom": furnish_bathroom,
    "dining room": furnish_dining,
    "office": furnish_office,
    "hallway": furnish_hallway,
}
LIGHTS = (
    Light("sun_top", (0.0, 0.0, -1.0), 0.32, 0.08),
    Light("fill_a", (0.55, 0.35, -0.6), 0.22, 0.0),
    Light("fill_b", (-0.45, -0.6, -0.45), 0.16, 0.0),
)
"""Directional lights only. MuJoCo's classic OpenGL renderer (render_gl3.c) uses fixed-function
GL lights: it ignores point lights, lights spot cones per vertex (blotchy on large boxes), and
GL_MAX_LIGHTS is 8 on Mesa llvmpipe (the headlight takes one), although mjMAXLIGHT is 100.
Three directional lights without shadows reach every room alike; lamps and ceiling panels
are emissive materials, not lights."""
MAX_PLAN_TRIES = 25
SUFFIXES = {"style": "", "random": "_rand", "varied": "_var"}
"""Scene-name suffix of each appearance."""
APPEARANCES = tuple(SUFFIXES)


@dataclass(frozen=True)
class ApartmentConfig:
    """seed: any int >= 0 (the only source of randomness). style: "A" or "B".

    appearance: "style" (the style family's palette; the default, and what benchmarks use),
    "random" (the family's furniture shapes with colours, floors and tiles redrawn at
    random, see :mod:`sim.apartment.appearance`; for training data) or "varied" (random,
    and the furniture variants drawn too). A random-appearance apartment is named
    ``apartment_<style>_<seed>_rand`` (varied: ``_var``); its layout differs from the same
    seed's default apartment (the drawn colours change how the generator's stream is
    consumed).
    """

    seed: int = 0
    style: str = "A"
    appearance: str = "style"

    def __post_init__(self) -> None:
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError(f"seed must be an int >= 0, got {self.seed!r}")
        if self.style not in STYLES:
            raise ConfigError(f"unknown style {self.style!r}; valid styles: {sorted(STYLES)}")
        if self.appearance not in APPEARANCES:
            raise ConfigError(
                f"unknown appearance {self.appearance!r}; valid appearances: {list(APPEARANCES)}"
            )

    @property
    def name(self) -> str:
        return f"apartment_{self.style}_{self.seed:04d}{SUFFIXES[self.appearance]}"


@dataclass
class _Furnished:
    plan: FloorPlan
    placers: dict[str, Placer]
    walls: dict[str, str]
    floors: dict[str, str]


def _furnish(plan: FloorPlan, palette: Palette, rng: np.random.Generator) -> _Furnished:
    kit = Kit(palette, rng)
    style = palette.style
    placers: dict[str, Placer] = {}
    walls: dict[str, str] = {}
    floors: dict[str, str] = {}
    for room in plan.rooms:
        paint = style.paints[int(rng.integers(0, len(style.paints)))]
        walls[room.key] = palette.wall(room.type, paint)
        carpet = None
        if room.type == "bedroom" and rng.random() < 0.45:
            carpet = style.carpets[int(rng.integers(0, len(style.carpets)))]
        floors[room.key] = palette.floor(room.type, carpet)
        pl = Placer(room, plan)
        FURNISH[room.type](pl, kit)
        have = {p.model.category for p in pl.placed}
        missing = [c for c in REQUIRED[room.type] if c not in have]
        if missing:
            raise LayoutError(f"{room.type} lacks {missing}")
        placers[room.key] = pl
    return _Furnished(plan, placers, walls, floors)


def _object_meta(oid: str, room: str, model: Model, x: float, y: float, yaw: float) -> SceneObject:
    lo, hi = model.bounds()
    c = (lo + hi) / 2
    cs, sn = math.cos(yaw), math.sin(yaw)
    wx, wy = x + cs * c[0] - sn * c[1], y + sn * c[0] + cs * c[1]
    size = hi - lo
    yaw_w = math.remainder(yaw, 2 * math.pi)
    yaw_w = -math.pi if abs(yaw_w - math.pi) < 1e-9 else yaw_w
    return SceneObject(
        id=oid,
        category=model.category,
        room_id=room,
        position=(round(wx, 4), round(wy, 4), round(float(c[2]), 4)),
        size=(round(float(size[0]), 4), round(float(size[1]), 4), round(float(size[2]), 4)),
        yaw=round(yaw_w, 6),
        colors=tuple(dict.fromkeys(model.colors)),
    )


def _named(model: Model, prefix: str, group: int | None = None) -> tuple[Geom, ...]:
    return tuple(
        Geom(
            f"{prefix}/{g.name}",
            g.type,
            g.size,
            g.pos,
            g.material,
            g.group if group is None else group,
            g.collide if group is None else False,
            g.rot,
        )
        for g in model.parts
    )


def _xml(name: str, palette: Palette, structure: list[Geom], bodies: list[Body]) -> str:
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" texturedir="assets" meshdir="assets"/>',
        '  <option timestep="0.005"/>',
        "  <visual>",
        '    <global offwidth="1280" offheight="960"/>',
        '    <quality shadowsize="2048" offsamples="4" numslices="12" numstacks="4" numquads="1"/>',
        '    <headlight ambient="0.42 0.42 0.42" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05"/>',
        "  </visual>",
        "  <asset>",
        palette.book.xml(),
        "  </asset>",
        "  <worldbody>",
        *(light.xml("    ") for light in LIGHTS),
        *(g.xml("    ") for g in structure),
        *(b.xml("    ") for b in bodies),
        "  </worldbody>",
        '  <include file="robot.xml"/>',
        "</mujoco>",
        "",
    ]
    return "\n".join(lines)


def generate_apartment(config: ApartmentConfig, out: Path) -> SceneMeta:
    """Generate the apartment of ``config`` into directory ``out`` and return its metadata.

    Writes ``scene.xml`` (including ``robot.xml``), ``robot.xml``, ``scene.json`` and PNG
    textures under ``out/assets``; the scene is compiled as a self-check.
    """
    if not isinstance(config, ApartmentConfig):
        raise ConfigError(f"config must be an ApartmentConfig, got {type(config).__name__}")
    out = Path(out)
    rng = np.random.Generator(np.random.PCG64(config.seed))
    style = STYLES[config.style]
    if config.appearance != "style":
        variants = config.appearance == "varied"
        style = randomized_style(style, appearance_rng(config.seed), variants=variants)
    palette = Palette(style, rng)
    furnished = None
    for _ in range(MAX_PLAN_TRIES):
        plan = make_plan(rng)
        try:
            furnished = _furnish(plan, palette, rng)
            break
        except LayoutError:
            continue
    if furnished is None:
        raise SceneError(f"could not furnish a floor plan for {config} in {MAX_PLAN_TRIES} tries")
    plan = furnished.plan
    structure = StructureBuilder(plan, palette, furnished.walls, furnished.floors).build()
    bodies: list[Body] = []
    objects: list[SceneObject] = []
    for room in plan.rooms:
        pl = furnished.placers[room.key]
        for p in pl.placed:
            oid = f"obj_{len(objects)}"
            objects.append(_object_meta(oid, room.key, p.model, p.x, p.y, p.yaw))
            bodies.append(Body(oid, (p.x, p.y, 0.0), p.yaw, _named(p.model, oid)))
        for i, (m, x, y, yaw) in enumerate(pl.decor):
            name = f"{room.key}/decor_{i}"
            bodies.append(Body(name, (x, y, 0.0), yaw, _named(m, name, GROUP_DECOR)))
    fp = plan.footprint
    half = WALL_THICKNESS / 2
    bounds = (
        (round(fp.x0 - half, 4), round(fp.y0 - half, 4)),
        (round(fp.x1 + half, 4), round(fp.y1 + half, 4)),
    )
    rooms = _room_meta(plan)
    doors = tuple(
        Door(
            id=f"door_{i}",
            rooms=(d.a, d.b),
            position=(round(d.xy[0], 4), round(d.xy[1], 4)),
            width=d.width,
        )
        for i, d in enumerate(plan.doors)
        if d.b is not None
    )
    meta = SceneMeta(
        name=config.name,
        source="apartment",
        bounds=bounds,
        rooms=rooms,
        objects=tuple(objects),
        doors=doors,
        style=config.style,
        seed=config.seed,
        extra=_extra(config),
    )
    palette.book.write_images(out / "assets")
    write_scene_dir(out, _xml(config.name, palette, structure, bodies), meta)
    return meta


def _extra(config: ApartmentConfig) -> dict[str, object]:
    extra: dict[str, object] = {"wall_height": WALL_HEIGHT, "generator": "sim.apartment"}
    if config.appearance != "style":  # default scene.json files stay as they were
        extra["appearance"] = config.appearance
    return extra


def _room_meta(plan: FloorPlan) -> tuple[Room, ...]:
    counts: dict[str, int] = {}
    for r in plan.rooms:
        counts[r.type] = counts.get(r.type, 0) + 1
    seen: dict[str, int] = {}
    out = []
    for r in plan.rooms:
        seen[r.type] = seen.get(r.type, 0) + 1
        name = r.type if counts[r.type] == 1 else f"{r.type} {seen[r.type]}"
        poly = tuple((round(x, 4), round(y, 4)) for x, y in r.polygon)
        out.append(
            Room(id=r.key, type=r.type, name=name, polygon=poly, floor_height=0.0, parent=r.parent)
        )
    return tuple(out)
