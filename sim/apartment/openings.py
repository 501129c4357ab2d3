"""Door frames and open leaves, windows (frame, pane, sill) and the closed front door.

Everything is built from :func:`panel`: a box lying along a wall line, which is how walls
are built too. Along-wall intervals ``t`` and height intervals ``z`` are (low, high) pairs
in metres; ``offset`` moves a panel's centre off the wall's centre line (+ = toward +y for
walls along x, toward +x for walls along y).
"""

from __future__ import annotations

from clipnav.sim.apartment.materials import Palette
from clipnav.sim.apartment.mjcf import GROUP_STRUCTURE, Geom, Vec3, rot_axes
from clipnav.sim.apartment.plan import (
    DOOR_HEIGHT,
    JAMB,
    WALL_THICKNESS,
    DoorPlan,
    FloorPlan,
    WindowPlan,
)

HALF = WALL_THICKNESS / 2.0
FRAME = 0.05
"""Metres: width of a window frame member."""
EPS = 1e-6
Span = tuple[float, float]


def panel(
    name: str,
    axis: str,
    line: float,
    offset: float,
    t: Span,
    z: Span,
    depth: float,
    material: str,
    collide: bool = True,
) -> Geom:
    """A box along a wall line; ``depth`` is its half-thickness across the wall.

    The box is turned so its large faces are local z and its length local x: a "2d"
    texture with ``texuniform`` then tiles in metres across those faces.
    """
    along = (1.0, 0.0, 0.0) if axis == "x" else (0.0, 1.0, 0.0)
    rot = rot_axes(along, (0.0, 0.0, 1.0))
    c = (t[0] + t[1]) / 2.0
    zc = (z[0] + z[1]) / 2.0
    pos: Vec3 = (c, line + offset, zc) if axis == "x" else (line + offset, c, zc)
    size = ((t[1] - t[0]) / 2.0, (z[1] - z[0]) / 2.0, depth)
    return Geom(name, "box", size, pos, material, GROUP_STRUCTURE, collide, rot)


def window_geoms(name: str, w: WindowPlan, inward: float, palette: Palette) -> list[Geom]:
    """Frame, mullion, glass pane and inside sill of window ``w`` (``inward`` = +-1)."""
    frame = palette.plain("walnut" if palette.style.wood_trim else "white", 0.2)
    a, b = w.centre - w.width / 2, w.centre + w.width / 2
    d = HALF * 0.8
    ax, ln = w.axis, w.line
    out = [
        panel(f"{name}/stile_0", ax, ln, 0.0, (a - FRAME, a), (w.sill, w.top), d, frame),
        panel(f"{name}/stile_1", ax, ln, 0.0, (b, b + FRAME), (w.sill, w.top), d, frame),
        panel(f"{name}/head", ax, ln, 0.0, (a, b), (w.top - FRAME, w.top), d, frame),
    ]
    if w.width > 1.05:
        c = w.centre
        out.append(
            panel(f"{name}/mullion", ax, ln, 0.0, (c - 0.025, c + 0.025), (w.sill, w.top), d, frame)
        )
    glass = palette.special("glass")
    out.append(
        panel(
            f"{name}/pane",
            ax,
            ln,
            0.0,
            (a, b),
            (w.sill, w.top - FRAME),
            0.004,
            glass,
            False,
        )
    )
    sd = 0.045
    sill_t = (a - FRAME - 0.05, b + FRAME + 0.05)
    out.append(
        panel(
            f"{name}/sill",
            ax,
            ln,
            inward * (HALF + sd - 0.01),
            sill_t,
            (w.sill - 0.03, w.sill),
            sd,
            frame,
        )
    )
    return out


def leaf_side(plan: FloorPlan, d: DoorPlan) -> float:
    """+1 if the door's leaf room lies on the + side of its wall line, else -1."""
    room = plan.room(d.leaf_room or d.a)
    for r in room.rects:
        low, t0, t1 = (r.y0, r.x0, r.x1) if d.axis == "x" else (r.x0, r.y0, r.y1)
        if abs(low - d.line) < EPS and t0 < d.centre < t1:
            return 1.0
    return -1.0


def door_geoms(name: str, d: DoorPlan, plan: FloorPlan, palette: Palette) -> list[Geom]:
    """Jambs and head around the opening; with a leaf room, the leaf stands open 90 degrees
    into it at the hinge jamb, outside the clear width."""
    style = palette.style
    trim = palette.wood(style.woods[0]) if style.wood_trim else palette.plain("white", 0.2)
    a, b = d.centre - d.width / 2, d.centre + d.width / 2
    depth = HALF + 0.012
    top = DOOR_HEIGHT + JAMB
    ax, ln = d.axis, d.line
    out = [
        panel(f"{name}/jamb_0", ax, ln, 0.0, (a - JAMB, a), (0.0, top), depth, trim),
        panel(f"{name}/jamb_1", ax, ln, 0.0, (b, b + JAMB), (0.0, top), depth, trim),
        panel(f"{name}/head", ax, ln, 0.0, (a - JAMB, b + JAMB), (DOOR_HEIGHT, top), depth, trim),
    ]
    if d.leaf_room is None or d.hinge is None:
        return out
    side = leaf_side(plan, d)
    hinge_t = d.hinge[0] if ax == "x" else d.hinge[1]
    toward = 1.0 if hinge_t > d.centre else -1.0
    t0, t1 = sorted((hinge_t, hinge_t + toward * 0.04))
    # The open leaf is a panel along the other axis at along-coordinate [t0, t1].
    other = "y" if ax == "x" else "x"
    n0, n1 = ln + side * (HALF + 0.005), ln + side * (HALF + 0.005 + d.width)
    leaf = palette.wood(style.woods[0]) if style.wood_trim else palette.plain("offwhite", 0.2)
    centre = (t0 + t1) / 2
    out.append(
        panel(
            f"{name}/leaf",
            other,
            centre,
            0.0,
            (min(n0, n1), max(n0, n1)),
            (0.005, DOOR_HEIGHT - 0.01),
            0.02,
            leaf,
        )
    )  # type: ignore[arg-type]
    far = n1 - side * 0.07
    handle = palette.metal(style.fittings)
    out.append(
        panel(
            f"{name}/handle",
            other,
            centre,
            -toward * 0.035,
            (far - 0.05, far + 0.05),
            (0.98, 1.02),
            0.015,
            handle,
        )
    )
    return out


def front_door_geoms(wall: str, d: DoorPlan, inward: float, palette: Palette) -> list[Geom]:
    """A closed front door on the inside face of an outer wall (no opening: not a Door)."""
    a, b = d.centre - d.width / 2, d.centre + d.width / 2
    face = inward * (HALF + 0.01)
    wood = palette.wood(palette.style.woods[-1])
    frame = palette.plain("white", 0.2)
    ax, ln = d.axis, d.line
    top = DOOR_HEIGHT + 0.06
    handle = palette.metal(palette.style.fittings)
    return [
        panel(f"{wall}/front_frame_0", ax, ln, face, (a - 0.06, a), (0.0, top), 0.012, frame),
        panel(f"{wall}/front_frame_1", ax, ln, face, (b, b + 0.06), (0.0, top), 0.012, frame),
        panel(f"{wall}/front_frame_2", ax, ln, face, (a, b), (DOOR_HEIGHT, top), 0.012, frame),
        panel(f"{wall}/front_door", ax, ln, face, (a, b), (0.0, DOOR_HEIGHT), 0.02, wood),
        panel(
            f"{wall}/front_handle",
            ax,
            ln,
            inward * (HALF + 0.05),
            (b - 0.14, b - 0.04),
            (1.0, 1.04),
            0.02,
            handle,
        ),
    ]
