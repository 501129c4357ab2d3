"""Furniture for living rooms, dining rooms, offices and halls (bedrooms: bedroom.py).

Each builder returns a :class:`Model` in the object frame (front +y, floor at z = 0);
dimensions are full extents in metres. Style A uses slim cylinder legs and square
shapes, style B block legs, rolled arms, tall headboards and panelled fronts.
"""

from __future__ import annotations

import math

from clipnav.sim.apartment.mjcf import rot_z
from clipnav.sim.apartment.parts import Kit, Model


def sofa(k: Kit, w: float, d: float = 0.9) -> Model:
    colour = k.pick(k.style.fabrics)
    fab = k.p.fabric(colour)
    m = Model("sofa", colors=k.p.words[fab], footprint=(w, d))
    seat_h, arm_w = 0.42, 0.16 if k.style.rolled_arms else 0.14
    legs = 0.08 if k.style.slim_legs else 0.0
    base_top = seat_h - 0.12
    k.span(m, "base", (-w / 2, -d / 2, legs), (w / 2, d / 2, base_top), fab)
    k.span(m, "back", (-w / 2, -d / 2, base_top), (w / 2, -d / 2 + 0.2, 0.85), fab)
    n = 3 if w > 2.0 else 2
    inner = w - 2 * arm_w
    for i in range(n):
        x0 = -inner / 2 + i * inner / n
        k.span(
            m,
            f"seat_{i}",
            (x0 + 0.01, -d / 2 + 0.2, base_top),
            (x0 + inner / n - 0.01, d / 2 - 0.02, seat_h),
            fab,
        )
        k.span(
            m,
            f"cushion_{i}",
            (x0 + 0.03, -d / 2 + 0.2, seat_h),
            (x0 + inner / n - 0.03, -d / 2 + 0.34, 0.78),
            fab,
        )
    for i, sx in enumerate((-1, 1)):
        x = sx * (w / 2 - arm_w / 2)
        if k.style.rolled_arms:
            k.span(
                m, f"arm_{i}", (x - arm_w / 2, -d / 2, base_top), (x + arm_w / 2, d / 2, 0.55), fab
            )
            k.capsule(
                m, f"roll_{i}", (x, 0.0, 0.58), arm_w / 2 + 0.01, d / 2 - arm_w / 2, fab, axis="y"
            )
        else:
            k.span(
                m, f"arm_{i}", (x - arm_w / 2, -d / 2, base_top), (x + arm_w / 2, d / 2, 0.62), fab
            )
    if legs:
        k.legs(m, w, d, legs, k.p.wood(k.style.woods[0]), inset=0.06, radius=0.018)
    accent = k.p.fabric(k.pick(k.style.accents))
    k.box(
        m,
        "pillow",
        (-inner / 2 + 0.25, -d / 2 + 0.42, seat_h + 0.17),
        (0.2, 0.06, 0.17),
        accent,
        collide=False,
    )
    return m


def coffee_table(k: Kit, w: float, d: float, h: float = 0.42) -> Model:
    wood = k.p.wood(k.pick(k.style.woods))
    m = Model("coffee table", colors=k.p.words[wood], footprint=(w, d))
    k.span(m, "top", (-w / 2, -d / 2, h - 0.04), (w / 2, d / 2, h), wood)
    k.legs(m, w, d, h - 0.04, wood, inset=0.06)
    k.span(
        m, "shelf", (-w / 2 + 0.06, -d / 2 + 0.06, 0.1), (w / 2 - 0.06, d / 2 - 0.06, 0.12), wood
    )
    k.span(m, "book", (0.1, -0.1, h), (0.34, 0.06, h + 0.05), k.p.special("books"), collide=False)
    k.cyl(
        m,
        "vase",
        (-w / 4, 0.05, h + 0.11),
        0.05,
        0.11,
        k.p.plain(k.pick(k.style.accents), 0.4),
        collide=False,
    )
    return m


def tv_stand(k: Kit, w: float, d: float = 0.42, h: float = 0.5) -> Model:
    wood = k.p.wood(k.pick(k.style.woods)) if k.rng.random() < 0.6 else k.p.plain("white")
    m = Model("tv stand", colors=k.p.words[wood], footprint=(w, d))
    legs = 0.1 if k.style.slim_legs else 0.04
    k.span(m, "body", (-w / 2, -d / 2, legs), (w / 2, d / 2, h), wood)
    n = 3 if w > 1.3 else 2
    front = k.p.wood(k.style.woods[1]) if k.style.classic else k.p.plain("charcoal")
    for i in range(n):
        x0 = -w / 2 + 0.03 + i * (w - 0.06) / n
        k.span(
            m,
            f"door_{i}",
            (x0 + 0.01, d / 2, legs + 0.04),
            (x0 + (w - 0.06) / n - 0.01, d / 2 + 0.01, h - 0.04),
            front,
        )
    k.legs(m, w, d, legs, wood, inset=0.04, radius=0.015)
    return m


def tv(k: Kit, w: float, stand_h: float) -> Model:
    """A television standing on a stand whose top is at ``stand_h``."""
    black = k.p.plain("black", 0.5, 0.6)
    m = Model("tv", colors=("black",))
    h = w * 0.58
    z0 = stand_h + 0.08
    k.span(m, "foot", (-0.2, -0.12, stand_h), (0.2, 0.08, stand_h + 0.015), black)
    k.span(m, "neck", (-0.03, -0.04, stand_h), (0.03, 0.0, z0 + 0.1), black)
    k.span(m, "body", (-w / 2, -0.03, z0), (w / 2, 0.02, z0 + h), black)
    k.span(
        m,
        "screen",
        (-w / 2 + 0.02, 0.02, z0 + 0.02),
        (w / 2 - 0.02, 0.025, z0 + h - 0.02),
        k.p.special("screen"),
    )
    return m


def rug(k: Kit, w: float, d: float) -> Model:
    """A thin visual-only rug (< 2 cm), no collision."""
    c1, c2 = k.pick(k.style.carpets), k.pick(k.style.accents)
    outer, inner = k.p.rug(c1), k.p.rug(c2)
    m = Model("rug", colors=tuple(dict.fromkeys(k.p.words[outer] + k.p.words[inner])))
    k.span(m, "border", (-w / 2, -d / 2, 0.0), (w / 2, d / 2, 0.008), outer, collide=False)
    k.span(
        m,
        "field",
        (-w / 2 + 0.12, -d / 2 + 0.12, 0.008),
        (w / 2 - 0.12, d / 2 - 0.12, 0.012),
        inner,
        collide=False,
    )
    return m


def plant(k: Kit, h: float = 1.1) -> Model:
    pot = k.p.plain(
        k.pick(
            ("terracotta", "white", "charcoal")
            if not k.style.classic
            else ("terracotta", "brass", "cream")
        ),
        0.3,
    )
    m = Model("plant", colors=("green", *k.p.words[pot]), footprint=(0.42, 0.42))
    k.cyl(m, "pot", (0.0, 0.0, 0.17), 0.17, 0.17, pot)
    k.box(m, "soil", (0.0, 0.0, 0.335), (0.11, 0.11, 0.01), k.p.special("soil"), collide=False)
    k.cyl(m, "stem", (0.0, 0.0, 0.34 + (h - 0.34) * 0.3), 0.02, (h - 0.34) * 0.3, k.p.wood("brown"))
    leaves = k.p.special("leaves")
    k.ellipsoid(m, "crown", (0.0, 0.0, h - 0.28), (0.24, 0.24, 0.3), leaves)
    k.ellipsoid(m, "crown_1", (0.1, -0.06, h - 0.5), (0.18, 0.18, 0.2), leaves)
    return m


def shelf_unit(k: Kit, category: str, w: float, d: float, h: float, books: float = 1.0) -> Model:
    """Bookshelf ("bookshelf") or open shelf ("shelf"); ``books`` = fraction of filled rows."""
    wood = k.p.wood(k.pick(k.style.woods)) if k.rng.random() < 0.7 else k.p.plain("white")
    m = Model(category, colors=k.p.words[wood], footprint=(w, d))
    t = 0.025
    k.span(m, "side_0", (-w / 2, -d / 2, 0.0), (-w / 2 + t, d / 2, h), wood)
    k.span(m, "side_1", (w / 2 - t, -d / 2, 0.0), (w / 2, d / 2, h), wood)
    k.span(m, "back", (-w / 2 + t, -d / 2, 0.0), (w / 2 - t, -d / 2 + 0.012, h), wood)
    rows = max(3, int(h / 0.36))
    for i in range(rows + 1):
        z = 0.05 + i * (h - 0.05 - t) / rows
        k.span(
            m,
            f"board_{i}",
            (-w / 2 + t, -d / 2, z - (0.05 if i == 0 else 0)),
            (w / 2 - t, d / 2, z + t),
            wood,
        )
        if i < rows and k.rng.random() < books:
            fill = k.u(0.55, 0.95) * (w - 2 * t)
            x0 = -w / 2 + t + (0.0 if k.rng.random() < 0.5 else (w - 2 * t - fill))
            top = z + t + min(0.27, (h - 0.05) / rows - 0.05)
            k.span(
                m,
                f"books_{i}",
                (x0, -d / 2 + 0.03, z + t),
                (x0 + fill, d / 2 - 0.04, top),
                k.p.special("books"),
                collide=False,
            )
    return m


def dining_table(k: Kit, w: float, d: float, wood: str, category: str = "dining table") -> Model:
    mat = k.p.wood(wood)
    m = Model(category, colors=k.p.words[mat], footprint=(w, d))
    h = 0.75
    k.span(m, "top", (-w / 2, -d / 2, h - 0.04), (w / 2, d / 2, h), mat)
    k.span(
        m,
        "apron",
        (-w / 2 + 0.06, -d / 2 + 0.06, h - 0.12),
        (w / 2 - 0.06, d / 2 - 0.06, h - 0.04),
        mat,
    )
    k.legs(m, w, d, h - 0.04, mat, inset=0.07, radius=0.025)
    return m


def chair(k: Kit, wood: str, seat_colour: str | None) -> Model:
    mat = k.p.wood(wood)
    seat = k.p.fabric(seat_colour) if seat_colour else mat
    m = Model(
        "chair",
        colors=tuple(dict.fromkeys(k.p.words[mat] + k.p.words[seat])),
        footprint=(0.46, 0.48),
    )
    w, d, sh = 0.44, 0.46, 0.46
    leg = 0.018 if k.style.slim_legs else 0.024
    for i, (x, y) in enumerate(
        (
            (-w / 2 + 0.03, -d / 2 + 0.03),
            (w / 2 - 0.03, -d / 2 + 0.03),
            (-w / 2 + 0.03, d / 2 - 0.03),
            (w / 2 - 0.03, d / 2 - 0.03),
        )
    ):
        top = 0.92 if y < 0 else sh
        k.span(m, f"leg_{i}", (x - leg, y - leg, 0.0), (x + leg, y + leg, top), mat)
    k.span(m, "seat", (-w / 2, -d / 2, sh - 0.04), (w / 2, d / 2, sh + 0.02), seat)
    k.span(m, "back", (-w / 2 + 0.02, -d / 2 + 0.01, 0.66), (w / 2 - 0.02, -d / 2 + 0.04, 0.9), mat)
    return m


def desk(k: Kit, w: float, d: float) -> Model:
    mat = k.p.wood(k.pick(k.style.woods)) if k.rng.random() < 0.7 else k.p.plain("white")
    m = Model("desk", colors=k.p.words[mat], footprint=(w, d))
    h = 0.75
    k.span(m, "top", (-w / 2, -d / 2, h - 0.035), (w / 2, d / 2, h), mat)
    k.span(
        m,
        "drawers",
        (w / 2 - 0.42, -d / 2 + 0.02, 0.0),
        (w / 2 - 0.02, d / 2 - 0.04, h - 0.035),
        mat,
    )
    k.span(
        m,
        "panel",
        (-w / 2 + 0.02, -d / 2 + 0.02, 0.0),
        (-w / 2 + 0.05, d / 2 - 0.04, h - 0.035),
        mat,
    )
    black = k.p.plain("black", 0.4, 0.5)
    k.span(
        m,
        "monitor",
        (-0.28, -d / 2 + 0.12, h + 0.12),
        (0.28, -d / 2 + 0.15, h + 0.45),
        black,
        collide=False,
    )
    k.span(
        m,
        "display",
        (-0.26, -d / 2 + 0.15, h + 0.14),
        (0.26, -d / 2 + 0.152, h + 0.43),
        k.p.special("screen"),
        collide=False,
    )
    k.span(
        m,
        "monitor_stand",
        (-0.03, -d / 2 + 0.08, h),
        (0.03, -d / 2 + 0.12, h + 0.13),
        black,
        collide=False,
    )
    k.span(
        m,
        "keyboard",
        (-0.22, -0.02, h),
        (0.22, 0.12, h + 0.02),
        k.p.plain("charcoal"),
        collide=False,
    )
    return m


def office_chair(k: Kit) -> Model:
    fab = k.p.fabric(k.pick(("charcoal", "black", "navy", "grey")))
    metal = k.p.plain("charcoal", 0.4)
    m = Model("office chair", colors=k.p.words[fab], footprint=(0.56, 0.56))
    for i in range(2):
        k.box(
            m,
            f"star_{i}",
            (0.0, 0.0, 0.04),
            (0.27, 0.025, 0.025),
            metal,
            rot=rot_z(math.pi / 4 + i * math.pi / 2),
        )
    k.cyl(m, "lift", (0.0, 0.0, 0.27), 0.025, 0.2, metal)
    k.span(m, "seat", (-0.24, -0.23, 0.45), (0.24, 0.23, 0.53), fab)
    k.span(m, "back", (-0.22, -0.27, 0.58), (0.22, -0.22, 1.0), fab)
    k.span(m, "spine", (-0.03, -0.26, 0.46), (0.03, -0.22, 0.6), metal)
    return m


def console(k: Kit, w: float, d: float = 0.35) -> Model:
    """A low hall cabinet (category "cabinet")."""
    mat = k.p.wood(k.pick(k.style.woods)) if k.rng.random() < 0.6 else k.p.plain("white")
    m = Model("cabinet", colors=k.p.words[mat], footprint=(w, d))
    k.span(m, "body", (-w / 2, -d / 2, 0.08), (w / 2, d / 2, 0.85), mat)
    k.span(
        m, "plinth", (-w / 2 + 0.03, -d / 2 + 0.02, 0.0), (w / 2 - 0.03, d / 2 - 0.03, 0.08), mat
    )
    handle = k.p.metal(k.style.fittings)
    for i, x in enumerate((-w / 4, w / 4)):
        k.span(
            m,
            f"door_{i}",
            (x - w / 4 + 0.01, d / 2, 0.12),
            (x + w / 4 - 0.01, d / 2 + 0.012, 0.81),
            mat,
        )
        k.span(
            m,
            f"knob_{i}",
            (x - 0.015 + (w / 4 - 0.06) * (1 if i == 0 else -1), d / 2 + 0.012, 0.6),
            (x + 0.015 + (w / 4 - 0.06) * (1 if i == 0 else -1), d / 2 + 0.03, 0.7),
            handle,
        )
    return m
