"""Captions of a view in the phrasing instructions and keyphrases use.

"the living room", "a bedroom", "the green plant", "a bedroom with a blue bed", "water the
green plant": the room the camera stands in (or, failing that, the room that fills most of
the view), with ``through_doors`` also the other rooms it shows through a door (floor and
ceiling at ``ROOM_OTHER_SHARE`` or more, as the ground truth counts them), and the objects
covering at least ``MIN_OBJECT_SHARE`` of it with their colour words. :func:`captions`
lists every caption a view supports, in a fixed order; :func:`sample_caption` draws one,
so training can re-draw captions every step.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from clipnav.tools.episodes.apartment import ACTIVITIES
from clipnav.tools.grounding.labels import (
    MIN_OBJECT_SHARE,
    ROOM_OTHER_SHARE,
    Thing,
    ViewRecord,
)

ROOM_TEMPLATES: tuple[str, ...] = (
    "the {r}",
    "a {r}",
    "{r}",
    "a photo of the {r}",
    "inside the {r}",
)
OBJECT_TEMPLATES: tuple[str, ...] = ("the {o}", "a {o}")
COMPOSITE_TEMPLATES: tuple[str, ...] = ("a {r} with a {o}", "the {o} in the {r}")
KIND_WEIGHTS: dict[str, float] = {
    "room": 0.35,
    "object": 0.2,
    "colour object": 0.2,
    "composite": 0.15,
    "activity": 0.1,
}
"""How often :func:`sample_caption` draws each kind, when a view has objects."""


@dataclass(frozen=True)
class ViewContent:
    """What a caption may say: the view's room type (None if unknown) and the shown
    objects as (category, colour words), largest share first."""

    room: str | None
    objects: tuple[tuple[str, tuple[str, ...]], ...]
    through: tuple[str, ...] = ()
    """other room types the view shows through a door, largest share first (room
    captions name one of ``room`` and these; composites name ``room``)"""

    @property
    def rooms(self) -> tuple[str, ...]:
        return () if self.room is None else (self.room, *self.through)


def content_of(
    view: ViewRecord,
    things: Mapping[str, Thing],
    min_share: float = MIN_OBJECT_SHARE,
    through_doors: bool = False,
) -> ViewContent:
    """The camera's room type (true of every view from inside it, even of a bare wall),
    else the room covering ``ROOM_OTHER_SHARE`` or more; with ``through_doors``, from
    inside a room, also the other room types covering ``ROOM_OTHER_SHARE`` or more;
    objects at ``min_share`` or more (one entry per category and colour set)."""
    room = None
    through: list[str] = []
    here = things.get(view.camera_room or "")
    rooms = [(s, things[t].name) for t, s in view.shares.items() if things[t].kind == "room"]
    rooms = sorted((r for r in rooms if r[0] >= ROOM_OTHER_SHARE), reverse=True)
    if here is not None and here.kind == "room":
        room = here.name
        if through_doors:
            through = list(dict.fromkeys(name for _, name in rooms if name != room))
    elif rooms:
        room = rooms[0][1]
    objects: dict[tuple[str, tuple[str, ...]], float] = {}
    for tid, share in view.shares.items():
        t = things.get(tid)
        if t is not None and t.kind == "object":
            key = (t.name, t.colors)
            objects[key] = objects.get(key, 0.0) + share
    shown = sorted(((s, k) for k, s in objects.items() if s >= min_share), key=lambda x: -x[0])
    return ViewContent(room, tuple(k for _, k in shown), tuple(through))


def _article(text: str) -> str:
    """Fix "a office" / "a orange sofa" to "an ..." (templates are written with "a")."""
    return re.sub(r"\ba (?=[aeiou])", "an ", text)


def _object_phrases(category: str, colors: tuple[str, ...]) -> list[str]:
    return [category, *(f"{c} {category}" for c in colors)]


def captions(content: ViewContent) -> list[str]:
    """Every caption the content supports, in a fixed order (rooms, objects, composites,
    activities), without duplicates."""
    out: list[str] = []
    r = content.room
    for room in content.rooms:
        out += [t.format(r=room) for t in ROOM_TEMPLATES]
    for category, colors in content.objects:
        for o in _object_phrases(category, colors):
            out += [t.format(o=o) for t in OBJECT_TEMPLATES]
            if r is not None:
                out += [t.format(r=r, o=o) for t in COMPOSITE_TEMPLATES]
            for verb in ACTIVITIES.get(category, ()):
                out.append(verb.format(o=f"the {o}"))
    return list(dict.fromkeys(_article(c) for c in out))


def sample_caption(content: ViewContent, rng: np.random.Generator) -> str | None:
    """One caption drawn by ``KIND_WEIGHTS`` (None: the view supports none)."""
    text = _sample(content, rng)
    return None if text is None else _article(text)


def _sample(content: ViewContent, rng: np.random.Generator) -> str | None:
    kinds = [k for k in KIND_WEIGHTS if _possible(content, k)]
    if not kinds:
        return None
    w = np.array([KIND_WEIGHTS[k] for k in kinds])
    kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
    r = content.room
    if kind == "room":
        return _pick(ROOM_TEMPLATES, rng).format(r=_pick(content.rooms, rng))
    objs = content.objects
    if kind == "activity":
        objs = tuple(o for o in objs if o[0] in ACTIVITIES)
    category, colors = objs[int(rng.integers(len(objs)))]
    coloured = kind == "colour object" or (kind != "object" and colors and rng.random() < 0.5)
    o = f"{_pick(colors, rng)} {category}" if coloured and colors else category
    if kind in ("object", "colour object"):
        return _pick(OBJECT_TEMPLATES, rng).format(o=o)
    if kind == "composite":
        return _pick(COMPOSITE_TEMPLATES, rng).format(r=r, o=o)
    return _pick(ACTIVITIES[category], rng).format(o=f"the {o}")


def _possible(content: ViewContent, kind: str) -> bool:
    if kind == "room":
        return content.room is not None
    if kind == "object":
        return bool(content.objects)
    if kind == "colour object":
        return any(colors for _, colors in content.objects)
    if kind == "composite":
        return content.room is not None and bool(content.objects)
    return any(c in ACTIVITIES for c, _ in content.objects)


def _pick(options: tuple[str, ...], rng: np.random.Generator) -> str:
    return options[int(rng.integers(len(options)))]
