"""Kitchen and bathroom fixtures: counters, sinks, stoves, fridges, wall cabinets, toilets,
vanities, bathtubs, showers, mirrors and towel racks.

Same frame as :mod:`sim.apartment.furniture`: front +y, floor z = 0, metres. Wall-mounted
things (mirror, wall cabinet, towel rack) have no footprint: their back is at y = -d/2.
"""

from __future__ import annotations

from clipnav.sim.apartment.mjcf import rot_axes
from clipnav.sim.apartment.parts import Kit, Model

COUNTER_H = 0.9
"""Worktop height, metres."""


def counter(k: Kit, w: float, front: str, top: str, d: float = 0.6) -> Model:
    """Base cabinets with a worktop; ``front``/``top`` are material names."""
    m = Model(
        "counter", colors=tuple(dict.fromkeys(k.p.words[top] + k.p.words[front])), footprint=(w, d)
    )
    k.span(m, "plinth", (-w / 2, -d / 2, 0.0), (w / 2, d / 2 - 0.06, 0.1), k.p.plain("charcoal"))
    k.span(m, "carcass", (-w / 2, -d / 2, 0.1), (w / 2, d / 2 - 0.02, COUNTER_H - 0.04), front)
    k.span(m, "worktop", (-w / 2, -d / 2, COUNTER_H - 0.04), (w / 2, d / 2 + 0.02, COUNTER_H), top)
    n = max(1, round(w / 0.6))
    handle = k.p.metal(k.style.fittings)
    for i in range(n):
        x0 = -w / 2 + i * w / n
        k.span(
            m,
            f"door_{i}",
            (x0 + 0.005, d / 2 - 0.02, 0.12),
            (x0 + w / n - 0.005, d / 2, COUNTER_H - 0.06),
            front,
        )
        k.span(
            m,
            f"handle_{i}",
            (x0 + 0.1, d / 2, COUNTER_H - 0.13),
            (x0 + w / n - 0.1, d / 2 + 0.02, COUNTER_H - 0.11),
            handle,
        )
    return m


def backsplash(k: Kit, m: Model, w: float, d: float, top: float = 1.45) -> None:
    """Tiles on the wall behind a counter, as a part of the counter model (visual only)."""
    tiles = k.p.wall("bathroom", "white")
    half = (w / 2, (top - COUNTER_H) / 2, 0.005)
    centre = (0.0, -d / 2 - 0.005, (top + COUNTER_H) / 2)
    k.box(
        m,
        "backsplash",
        centre,
        half,
        tiles,
        collide=False,
        rot=rot_axes((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    )


def kitchen_sink(k: Kit, w: float = 0.7, d: float = 0.6) -> Model:
    steel = k.p.metal("steel")
    m = Model("sink", colors=("silver",))
    k.span(
        m,
        "rim",
        (-w / 2 + 0.04, -d / 2 + 0.08, COUNTER_H),
        (w / 2 - 0.04, d / 2 - 0.06, COUNTER_H + 0.008),
        steel,
    )
    k.span(
        m,
        "basin",
        (-w / 2 + 0.07, -d / 2 + 0.14, COUNTER_H + 0.008),
        (w / 2 - 0.07, d / 2 - 0.09, COUNTER_H + 0.01),
        k.p.plain("charcoal", 0.6, 0.6),
        collide=False,
    )
    k.cyl(m, "tap", (0.0, -d / 2 + 0.05, COUNTER_H + 0.15), 0.018, 0.15, steel)
    k.capsule(m, "spout", (0.0, -d / 2 + 0.14, COUNTER_H + 0.29), 0.014, 0.09, steel, axis="y")
    return m


def stove(k: Kit, w: float = 0.6, d: float = 0.6) -> Model:
    body = (
        k.p.metal(k.style.appliance)
        if k.style.appliance == "steel"
        else k.p.plain(k.style.appliance, 0.4, 0.4)
    )
    black = k.p.plain("black", 0.6, 0.7)
    m = Model("stove", colors=tuple(dict.fromkeys(k.p.words[body] + ("black",))), footprint=(w, d))
    k.span(m, "body", (-w / 2, -d / 2, 0.0), (w / 2, d / 2, COUNTER_H - 0.02), body)
    k.span(m, "cooktop", (-w / 2, -d / 2, COUNTER_H - 0.02), (w / 2, d / 2, COUNTER_H), black)
    for i, (x, y) in enumerate(((-0.14, -0.12), (0.14, -0.12), (-0.14, 0.13), (0.14, 0.13))):
        k.cyl(
            m,
            f"burner_{i}",
            (x, y, COUNTER_H + 0.006),
            0.075 if i % 3 == 0 else 0.06,
            0.006,
            k.p.plain("charcoal", 0.3),
        )
    k.span(
        m,
        "oven_door",
        (-w / 2 + 0.03, d / 2, 0.1),
        (w / 2 - 0.03, d / 2 + 0.015, COUNTER_H - 0.15),
        black,
    )
    k.span(
        m,
        "oven_handle",
        (-w / 2 + 0.08, d / 2 + 0.015, COUNTER_H - 0.2),
        (w / 2 - 0.08, d / 2 + 0.04, COUNTER_H - 0.18),
        k.p.metal("steel"),
    )
    for i in range(4):
        x = -w / 2 + 0.1 + i * (w - 0.2) / 3
        k.span(
            m,
            f"knob_{i}",
            (x - 0.018, d / 2, COUNTER_H - 0.09),
            (x + 0.018, d / 2 + 0.03, COUNTER_H - 0.05),
            body,
        )
    return m


def fridge(k: Kit, w: float = 0.7, d: float = 0.68, h: float = 1.85) -> Model:
    body = (
        k.p.metal(k.style.appliance)
        if k.style.appliance == "steel"
        else k.p.plain(k.style.appliance, 0.4, 0.4)
    )
    m = Model("fridge", colors=k.p.words[body], footprint=(w, d))
    k.span(m, "body", (-w / 2, -d / 2, 0.0), (w / 2, d / 2 - 0.04, h), body)
    split = h * 0.62
    k.span(m, "door_top", (-w / 2, d / 2 - 0.04, split + 0.01), (w / 2, d / 2, h), body)
    k.span(m, "door_bottom", (-w / 2, d / 2 - 0.04, 0.02), (w / 2, d / 2, split - 0.01), body)
    k.span(
        m,
        "gap",
        (-w / 2 + 0.005, d / 2 - 0.04, split - 0.01),
        (w / 2 - 0.005, d / 2 - 0.01, split + 0.01),
        k.p.plain("charcoal"),
    )
    grip = k.p.plain("charcoal", 0.5) if k.style.appliance == "steel" else k.p.metal("brass")
    x = w / 2 - 0.07
    k.span(
        m,
        "handle_top",
        (x - 0.015, d / 2, split + 0.1),
        (x + 0.015, d / 2 + 0.04, split + 0.5),
        grip,
    )
    k.span(
        m,
        "handle_bottom",
        (x - 0.015, d / 2, split - 0.4),
        (x + 0.015, d / 2 + 0.04, split - 0.1),
        grip,
    )
    return m


def wall_cabinet(
    k: Kit, w: float, front: str, d: float = 0.34, z0: float = 1.45, h: float = 0.72
) -> Model:
    m = Model("cabinet", colors=k.p.words[front])
    k.span(m, "body", (-w / 2, -d / 2, z0), (w / 2, d / 2 - 0.02, z0 + h), front)
    n = max(1, round(w / 0.5))
    handle = k.p.metal(k.style.fittings)
    for i in range(n):
        x0 = -w / 2 + i * w / n
        k.span(
            m,
            f"door_{i}",
            (x0 + 0.005, d / 2 - 0.02, z0 + 0.01),
            (x0 + w / n - 0.005, d / 2, z0 + h - 0.01),
            front,
        )
        hx = x0 + (w / n - 0.05 if i % 2 == 0 else 0.05)
        k.span(
            m,
            f"handle_{i}",
            (hx - 0.01, d / 2, z0 + 0.04),
            (hx + 0.01, d / 2 + 0.02, z0 + 0.18),
            handle,
        )
    return m


def toilet(k: Kit) -> Model:
    white = k.p.plain("white", 0.6, 0.7)
    m = Model("toilet", colors=("white",), footprint=(0.4, 0.68))
    k.span(m, "tank", (-0.19, -0.34, 0.4), (0.19, -0.16, 0.8), white)
    k.span(m, "pedestal", (-0.11, -0.2, 0.0), (0.11, 0.12, 0.32), white)
    k.ellipsoid(m, "bowl", (0.0, 0.02, 0.33), (0.18, 0.25, 0.1), white)
    k.span(m, "seat", (-0.18, -0.2, 0.41), (0.18, 0.3, 0.44), white)
    k.span(m, "flush", (-0.03, -0.27, 0.8), (0.03, -0.22, 0.815), k.p.metal("steel"))
    return m


def vanity(k: Kit, w: float = 0.65, d: float = 0.46) -> Model:
    """A bathroom sink (category "sink") on a small cabinet."""
    cab = k.p.wood(k.pick(k.style.woods)) if k.rng.random() < 0.5 else k.p.plain("white")
    white = k.p.plain("white", 0.6, 0.7)
    steel = k.p.metal(k.style.fittings)
    m = Model("sink", colors=tuple(dict.fromkeys(("white",) + k.p.words[cab])), footprint=(w, d))
    k.span(m, "cabinet", (-w / 2, -d / 2, 0.15), (w / 2, d / 2, 0.8), cab)
    k.span(m, "basin", (-w / 2 + 0.02, -d / 2 + 0.02, 0.8), (w / 2 - 0.02, d / 2, 0.88), white)
    k.span(
        m,
        "bowl",
        (-w / 2 + 0.08, -d / 2 + 0.1, 0.88),
        (w / 2 - 0.08, d / 2 - 0.05, 0.882),
        k.p.special("water"),
        collide=False,
    )
    k.cyl(m, "tap", (0.0, -d / 2 + 0.06, 0.95), 0.015, 0.07, steel)
    k.capsule(m, "spout", (0.0, -d / 2 + 0.12, 1.02), 0.012, 0.05, steel, axis="y")
    return m


def bathtub(k: Kit, length: float, d: float = 0.75) -> Model:
    """A built-in tub along a wall: ``length`` across the object's x, rim 0.55 m high."""
    white = k.p.plain("white", 0.6, 0.7)
    m = Model("bathtub", colors=("white",), footprint=(length, d))
    h, t = 0.55, 0.07
    k.span(m, "bottom", (-length / 2, -d / 2, 0.0), (length / 2, d / 2, 0.12), white)
    k.span(m, "front", (-length / 2, d / 2 - t, 0.0), (length / 2, d / 2, h), white)
    k.span(m, "back", (-length / 2, -d / 2, 0.0), (length / 2, -d / 2 + t, h), white)
    k.span(m, "end_0", (-length / 2, -d / 2 + t, 0.0), (-length / 2 + t, d / 2 - t, h), white)
    k.span(m, "end_1", (length / 2 - t, -d / 2 + t, 0.0), (length / 2, d / 2 - t, h), white)
    k.span(
        m,
        "water",
        (-length / 2 + t, -d / 2 + t, 0.12),
        (length / 2 - t, d / 2 - t, 0.35),
        k.p.special("water"),
        collide=False,
    )
    steel = k.p.metal(k.style.fittings)
    k.capsule(m, "tap", (length / 2 - 0.2, -d / 2 + 0.1, h + 0.1), 0.015, 0.06, steel, axis="y")
    return m


def shower(k: Kit, w: float = 0.9) -> Model:
    """A square shower cubicle: tray, glass on the two open sides, head and riser."""
    white = k.p.plain("white", 0.6, 0.7)
    glass = k.p.special("shower_glass")
    steel = k.p.metal("steel")
    m = Model("shower", colors=("white", "silver"), footprint=(w, w))
    k.span(m, "tray", (-w / 2, -w / 2, 0.0), (w / 2, w / 2, 0.06), white)
    k.span(m, "glass_front", (-w / 2, w / 2 - 0.012, 0.06), (w / 2, w / 2, 1.95), glass)
    k.span(m, "glass_side", (w / 2 - 0.012, -w / 2, 0.06), (w / 2, w / 2 - 0.012, 1.95), glass)
    k.span(m, "post", (w / 2 - 0.03, w / 2 - 0.03, 0.06), (w / 2, w / 2, 1.97), steel)
    k.span(m, "rail", (-w / 2, w / 2 - 0.02, 1.95), (w / 2, w / 2, 1.97), steel)
    k.cyl(m, "riser", (-w / 2 + 0.15, -w / 2 + 0.03, 1.35), 0.012, 0.6, steel)
    k.cyl(m, "head", (-w / 2 + 0.15, -w / 2 + 0.14, 1.93), 0.09, 0.01, steel)
    k.span(
        m, "arm", (-w / 2 + 0.14, -w / 2 + 0.02, 1.94), (-w / 2 + 0.16, -w / 2 + 0.14, 1.96), steel
    )
    return m


def mirror(k: Kit, w: float, h: float, z0: float) -> Model:
    frame = k.p.metal("brass") if k.style.brass else k.p.plain("white", 0.3)
    m = Model("mirror", colors=k.p.words[frame] if k.style.brass else ("silver",))
    d = 0.03
    k.span(m, "frame", (-w / 2, -d / 2, z0), (w / 2, d / 2 - 0.005, z0 + h), frame)
    k.span(
        m,
        "glass",
        (-w / 2 + 0.03, d / 2 - 0.005, z0 + 0.03),
        (w / 2 - 0.03, d / 2, z0 + h - 0.03),
        k.p.special("mirror"),
    )
    return m


def towel_rack(k: Kit, towel_colour: str, w: float = 0.6) -> Model:
    steel = k.p.metal(k.style.fittings)
    towel = k.p.fabric(towel_colour)
    m = Model("towel rack", colors=tuple(dict.fromkeys(k.p.words[steel] + k.p.words[towel])))
    d, z = 0.1, 1.25
    for i, sx in enumerate((-1, 1)):
        k.span(
            m,
            f"bracket_{i}",
            (sx * w / 2 - 0.015, -d / 2, z - 0.02),
            (sx * w / 2 + 0.015, d / 2 - 0.03, z + 0.02),
            steel,
        )
    k.cyl(m, "bar", (0.0, d / 2 - 0.04, z), 0.012, w / 2, steel, axis="x")
    k.span(
        m,
        "towel_front",
        (-w / 2 + 0.08, d / 2 - 0.03, z - 0.5),
        (w / 2 - 0.08, d / 2 - 0.015, z + 0.01),
        towel,
        collide=False,
    )
    k.span(
        m,
        "towel_back",
        (-w / 2 + 0.08, d / 2 - 0.065, z - 0.35),
        (w / 2 - 0.08, d / 2 - 0.05, z + 0.01),
        towel,
        collide=False,
    )
    return m
