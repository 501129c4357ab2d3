"""Captions of a view in the phrasing instructions and keyphrases use.

"the living room", "a bedroom", "the green plant", "a bedroom with a blue bed", "water the
green plant": the room the camera stands in (or, failing that, the room that fills most of
the view), with ``through_doors`` also the other rooms it shows through a door (floor and
ceiling at ``ROOM_OTHER_SHARE`` or more, as the ground truth counts them), and the objects
covering at least ``MIN_OBJECT_SHARE`` of it with their colour words. A composite ("a
kitchen with a counter") names the room the object stands in, and only where the view
shows that room: a kitchen counter seen from the dining room is "the counter in the
kitchen", never "the counter in the dining room". :func:`captions` lists every caption a
view supports, in a fixed order; :func:`sample_caption` draws one, so training can re-draw
captions every step, and :func:`sample_caption_keys` also says what the caption claims
(its keys), so that training can tell which other views of a batch it is true of
(:func:`plausible_keys`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from clipnav.tools.episodes.apartment import ACTIVITIES
from clipnav.tools.grounding.labels import (
    ABSENT_SHARE,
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
    captions name one of ``room`` and these)"""
    homes: tuple[tuple[str, ...], ...] | None = None
    """per entry of ``objects``, the room types a composite may pair it with: the types of
    the rooms its instances stand in, where the view shows them (``rooms``); None: every
    object pairs with ``room`` (things that do not know their room)"""

    @property
    def rooms(self) -> tuple[str, ...]:
        return () if self.room is None else (self.room, *self.through)

    def homes_of(self, k: int) -> tuple[str, ...]:
        """The room types a composite may pair ``objects[k]`` with."""
        if self.homes is None:
            return () if self.room is None else (self.room,)
        return self.homes[k]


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
    homes: dict[tuple[str, tuple[str, ...]], set[str | None]] = {}
    for tid, share in view.shares.items():
        t = things.get(tid)
        if t is not None and t.kind == "object":
            key = (t.name, t.colors)
            objects[key] = objects.get(key, 0.0) + share
            home = things.get(t.room or "")
            homes.setdefault(key, set()).add(None if home is None else home.name)
    shown = sorted(((s, k) for k, s in objects.items() if s >= min_share), key=lambda x: -x[0])
    keys = tuple(k for _, k in shown)
    content = ViewContent(room, keys, tuple(through))
    if any(None in homes[k] for k in keys):  # things without their room: pair with ``room``
        return content
    paired = tuple(tuple(r for r in content.rooms if r in homes[k]) for k in keys)
    return ViewContent(room, keys, tuple(through), paired)


def plausible_keys(view: ViewRecord, things: Mapping[str, Thing]) -> frozenset[str]:
    """The caption keys (:func:`sample_caption_keys`) that are not surely false of a view,
    as :func:`labels.shows` counts false: ``room:<type>`` for the camera's room and every
    room whose floor and ceiling cover ``ABSENT_SHARE`` or more, ``object:<category>`` and
    ``object:<category>:<colour>`` for objects (summed per key) at ``ABSENT_SHARE`` or
    more."""
    sums: dict[str, float] = {}
    here = things.get(view.camera_room or "")
    keys = {f"room:{here.name}"} if here is not None and here.kind == "room" else set()
    for tid, share in view.shares.items():
        t = things.get(tid)
        if t is None:
            continue
        if t.kind == "room":
            names = [f"room:{t.name}"]
        else:
            names = [f"object:{t.name}", *(f"object:{t.name}:{c}" for c in t.colors)]
        for n in names:
            sums[n] = sums.get(n, 0.0) + share
    keys.update(n for n, s in sums.items() if s >= ABSENT_SHARE)
    return frozenset(keys)


def _article(text: str) -> str:
    """Fix "a office" / "a orange sofa" to "an ..." (templates are written with "a")."""
    return re.sub(r"\ba (?=[aeiou])", "an ", text)


def _object_phrases(category: str, colors: tuple[str, ...]) -> list[str]:
    return [category, *(f"{c} {category}" for c in colors)]


def captions(content: ViewContent) -> list[str]:
    """Every caption the content supports, in a fixed order (rooms, objects, composites,
    activities), without duplicates."""
    out: list[str] = []
    for room in content.rooms:
        out += [t.format(r=room) for t in ROOM_TEMPLATES]
    for k, (category, colors) in enumerate(content.objects):
        for o in _object_phrases(category, colors):
            out += [t.format(o=o) for t in OBJECT_TEMPLATES]
            for r in content.homes_of(k):
                out += [t.format(r=r, o=o) for t in COMPOSITE_TEMPLATES]
            for verb in ACTIVITIES.get(category, ()):
                out.append(verb.format(o=f"the {o}"))
    return list(dict.fromkeys(_article(c) for c in out))


def sample_caption(content: ViewContent, rng: np.random.Generator) -> str | None:
    """One caption drawn by ``KIND_WEIGHTS`` (None: the view supports none)."""
    drawn = sample_caption_keys(content, rng)
    return None if drawn is None else drawn[0]


def sample_caption_keys(
    content: ViewContent, rng: np.random.Generator
) -> tuple[str, tuple[str, ...]] | None:
    """(caption, keys) drawn as :func:`sample_caption` draws it; keys: what the caption
    claims, ``room:<type>`` and / or ``object:<category>[:<colour>]`` (a composite claims
    both). None: the view supports no caption."""
    drawn = _sample(content, rng)
    return None if drawn is None else (_article(drawn[0]), drawn[1])


def _sample(content: ViewContent, rng: np.random.Generator) -> tuple[str, tuple[str, ...]] | None:
    kinds = [k for k in KIND_WEIGHTS if _possible(content, k)]
    if not kinds:
        return None
    w = np.array([KIND_WEIGHTS[k] for k in kinds])
    kind = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
    if kind == "room":
        room = _pick(content.rooms, rng)
        return _pick(ROOM_TEMPLATES, rng).format(r=room), (f"room:{room}",)
    ks = list(range(len(content.objects)))
    if kind == "activity":
        ks = [k for k in ks if content.objects[k][0] in ACTIVITIES]
    elif kind == "composite":
        ks = [k for k in ks if content.homes_of(k)]
    k = ks[int(rng.integers(len(ks)))]
    category, colors = content.objects[k]
    coloured = kind == "colour object" or (kind != "object" and colors and rng.random() < 0.5)
    colour = _pick(colors, rng) if coloured and colors else None
    o = category if colour is None else f"{colour} {category}"
    claim = f"object:{category}" if colour is None else f"object:{category}:{colour}"
    if kind in ("object", "colour object"):
        return _pick(OBJECT_TEMPLATES, rng).format(o=o), (claim,)
    if kind == "composite":
        r = _pick(content.homes_of(k), rng)
        return _pick(COMPOSITE_TEMPLATES, rng).format(r=r, o=o), (f"room:{r}", claim)
    return _pick(ACTIVITIES[category], rng).format(o=f"the {o}"), (claim,)


def _possible(content: ViewContent, kind: str) -> bool:
    if kind == "room":
        return content.room is not None
    if kind == "object":
        return bool(content.objects)
    if kind == "colour object":
        return any(colors for _, colors in content.objects)
    if kind == "composite":
        return any(content.homes_of(k) for k in range(len(content.objects)))
    return any(c in ACTIVITIES for c, _ in content.objects)


def _pick(options: tuple[str, ...], rng: np.random.Generator) -> str:
    return options[int(rng.integers(len(options)))]
