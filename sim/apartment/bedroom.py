"""Bedroom furniture and lamps: beds, pillows, blankets, nightstands, wardrobes, dressers,
table, floor and pendant lamps.

Same frame as :mod:`sim.apartment.furniture`: front +y, floor z = 0, metres. Lamp shades
are emissive so they read as lit in renders.
"""

from __future__ import annotations

from clipnav.sim.apartment.parts import Kit, Model


def bed(k: Kit, w: float, length: float) -> Model:
    wood = k.p.wood(k.pick(k.style.woods))
    sheet = k.p.fabric("cream" if k.style.classic else "white")
    m = Model("bed", colors=k.p.words[wood], footprint=(w, length))
    y0, y1 = -length / 2, length / 2
    frame_top = 0.32 if k.style.slim_legs else 0.36
    k.span(
        m,
        "frame",
        (-w / 2, y0 + 0.05, 0.12 if k.style.slim_legs else 0.0),
        (w / 2, y1, frame_top),
        wood,
    )
    k.span(
        m,
        "mattress",
        (-w / 2 + 0.03, y0 + 0.08, frame_top),
        (w / 2 - 0.03, y1 - 0.03, frame_top + 0.2),
        sheet,
    )
    head_h = 1.25 if k.style.classic else 0.95
    k.span(m, "headboard", (-w / 2, y0, 0.0), (w / 2, y0 + 0.06, head_h), wood)
    if k.style.slim_legs:
        k.legs(m, w, length - 0.05, 0.12, wood, inset=0.06)
    else:
        for i, sx in enumerate((-1, 1)):
            k.span(
                m,
                f"post_{i}",
                (sx * w / 2 - 0.04, y0, 0.0),
                (sx * w / 2 + 0.04, y0 + 0.08, head_h + 0.08),
                wood,
            )
        k.span(m, "footboard", (-w / 2, y1 - 0.05, 0.0), (w / 2, y1, frame_top + 0.28), wood)
    return m


def pillow(k: Kit, colour: str, w: float = 0.55) -> Model:
    fab = k.p.fabric(colour)
    m = Model("pillow", colors=k.p.words[fab])
    k.ellipsoid(m, "body", (0.0, 0.0, 0.07), (w / 2, 0.19, 0.07), fab, collide=False)
    return m


def blanket(k: Kit, w: float, length: float, colour: str) -> Model:
    fab = k.p.fabric(colour)
    m = Model("blanket", colors=k.p.words[fab])
    k.span(
        m,
        "cover",
        (-w / 2 - 0.02, -length / 2, 0.0),
        (w / 2 + 0.02, length / 2, 0.05),
        fab,
        collide=False,
    )
    k.span(
        m,
        "fold",
        (-w / 2 - 0.02, -length / 2, 0.05),
        (w / 2 + 0.02, -length / 2 + 0.22, 0.09),
        fab,
        collide=False,
    )
    k.span(
        m,
        "drape_0",
        (-w / 2 - 0.03, -length / 2, -0.22),
        (-w / 2 - 0.02, length / 2, 0.05),
        fab,
        collide=False,
    )
    k.span(
        m,
        "drape_1",
        (w / 2 + 0.02, -length / 2, -0.22),
        (w / 2 + 0.03, length / 2, 0.05),
        fab,
        collide=False,
    )
    return m


def nightstand(k: Kit, wood: str, w: float = 0.45, d: float = 0.4, h: float = 0.55) -> Model:
    mat = k.p.wood(wood)
    m = Model("nightstand", colors=k.p.words[mat], footprint=(w, d))
    base = 0.06
    k.span(
        m,
        "plinth",
        (-w / 2 + 0.03, -d / 2 + 0.03, 0.0),
        (w / 2 - 0.03, d / 2 - 0.03, base),
        k.p.plain("charcoal"),
    )
    k.span(m, "body", (-w / 2, -d / 2, base), (w / 2, d / 2, h), mat)
    k.span(
        m,
        "drawer",
        (-w / 2 + 0.03, d / 2, base + 0.22),
        (w / 2 - 0.03, d / 2 + 0.012, h - 0.04),
        mat,
    )
    k.span(
        m,
        "knob",
        (-0.04, d / 2 + 0.012, h - 0.13),
        (0.04, d / 2 + 0.03, h - 0.11),
        k.p.metal(k.style.fittings),
    )
    return m


def wardrobe(k: Kit, w: float, d: float = 0.6, h: float = 2.05) -> Model:
    mat = (
        k.p.wood(k.pick(k.style.woods))
        if k.rng.random() < 0.6
        else k.p.plain(k.pick(("cream", "beige") if k.style.classic else ("white", "lightgrey")))
    )
    m = Model("wardrobe", colors=k.p.words[mat], footprint=(w, d))
    k.span(m, "body", (-w / 2, -d / 2, 0.0), (w / 2, d / 2 - 0.02, h), mat)
    n = 3 if w > 1.35 else 2
    handle = k.p.metal(k.style.fittings)
    for i in range(n):
        x0 = -w / 2 + i * w / n
        k.span(
            m,
            f"door_{i}",
            (x0 + 0.006, d / 2 - 0.02, 0.08),
            (x0 + w / n - 0.006, d / 2, h - 0.03),
            mat,
        )
        hx = x0 + w / n - 0.06 if i % 2 == 0 else x0 + 0.06
        k.span(m, f"handle_{i}", (hx - 0.012, d / 2, 0.95), (hx + 0.012, d / 2 + 0.03, 1.3), handle)
        if k.style.panelled:
            k.span(
                m,
                f"panel_{i}",
                (x0 + 0.08, d / 2, 0.3),
                (x0 + w / n - 0.08, d / 2 + 0.012, h - 0.3),
                mat,
            )
    if k.style.panelled:
        k.span(m, "crown", (-w / 2 - 0.03, -d / 2, h), (w / 2 + 0.03, d / 2 + 0.03, h + 0.06), mat)
    return m


def dresser(k: Kit, wood: str, w: float = 1.0, d: float = 0.48, h: float = 0.8) -> Model:
    mat = k.p.wood(wood)
    m = Model("dresser", colors=k.p.words[mat], footprint=(w, d))
    k.span(m, "body", (-w / 2, -d / 2, 0.06), (w / 2, d / 2 - 0.015, h), mat)
    handle = k.p.metal(k.style.fittings)
    for i in range(3):
        z0 = 0.1 + i * (h - 0.14) / 3
        k.span(
            m,
            f"drawer_{i}",
            (-w / 2 + 0.03, d / 2 - 0.015, z0 + 0.01),
            (w / 2 - 0.03, d / 2, z0 + (h - 0.14) / 3 - 0.01),
            mat,
        )
        k.span(m, f"pull_{i}", (-0.08, d / 2, z0 + 0.1), (0.08, d / 2 + 0.02, z0 + 0.12), handle)
    k.span(
        m, "plinth", (-w / 2 + 0.03, -d / 2 + 0.03, 0.0), (w / 2 - 0.03, d / 2 - 0.05, 0.06), mat
    )
    return m


def table_lamp(k: Kit, base_z: float, tall: float = 0.45) -> Model:
    shade_colour = (
        k.pick(("white", "cream", "beige")) if k.style.classic else k.pick(("white", "lightgrey"))
    )
    shade = k.p.glow(shade_colour, 0.55)
    body = k.p.plain(k.pick(k.style.accents), 0.4)
    m = Model("lamp", colors=k.p.words[shade])
    k.box(m, "base", (0.0, 0.0, base_z + 0.02), (0.07, 0.07, 0.02), body)
    k.cyl(m, "stem", (0.0, 0.0, base_z + tall * 0.35), 0.015, tall * 0.33, body)
    k.cyl(m, "shade", (0.0, 0.0, base_z + tall - 0.1), 0.14, 0.1, shade, collide=False)
    return m


def floor_lamp(k: Kit) -> Model:
    shade = k.p.glow(k.pick(("white", "cream")), 0.6)
    metal = k.p.metal("brass" if k.style.brass else "black")
    m = Model("lamp", colors=k.p.words[shade], footprint=(0.36, 0.36))
    k.box(m, "base", (0.0, 0.0, 0.015), (0.15, 0.15, 0.015), metal)
    k.cyl(m, "pole", (0.0, 0.0, 0.8), 0.015, 0.78, metal)
    k.cyl(m, "shade", (0.0, 0.0, 1.5), 0.18, 0.13, shade, collide=False)
    return m


def pendant_lamp(k: Kit, ceiling: float) -> Model:
    shade = k.p.glow(k.pick(k.style.accents), 0.5)
    m = Model("lamp", colors=k.p.words[shade])
    k.cyl(m, "cord", (0.0, 0.0, ceiling - 0.4), 0.006, 0.4, k.p.plain("black"), collide=False)
    if not k.style.classic:
        k.cyl(m, "shade", (0.0, 0.0, ceiling - 0.9), 0.22, 0.11, shade, collide=False)
    else:
        k.ellipsoid(m, "shade", (0.0, 0.0, ceiling - 0.9), (0.26, 0.26, 0.14), shade, collide=False)
    return m
