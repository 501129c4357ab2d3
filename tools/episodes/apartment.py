"""REVERIE-style episodes for procedural apartments, generated from the real layout.

An instruction is a coarse navigation part naming the target's room, then an activity at
the target object: "Go to the bathroom inside the second bedroom and replace the towel on
the towel rack". Every reference is computed from the scene, so it is true:

- room references: the type alone when it is unique; otherwise an ordinal by geodesic
  distance from the start ("the second bedroom" = the second nearest bedroom), the side
  relative to the start pose ("on the left" when the room's centre lies left of the start
  heading and every other room of that type lies right), adjacency through a door ("the
  kitchen next to the dining room" when no other kitchen touches a dining room), and
  containment ("the bathroom inside the first bedroom" for an en-suite);
- object references: the category with true colour words, or the nearest other object
  of the same room as a landmark ("the lamp beside the sofa"); targets whose category
  repeats in the room are used only when colour or landmark tells them apart.

Goals lie mostly 4-12 m of geodesic path from the start, as in REVERIE.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from clipnav.navigator.instructions.vocabulary import ORDINAL_WORDS
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D, distance_to_box, polyline_length, wrap_angle
from clipnav.sim.navmap import NavMap
from clipnav.sim.scene import Room, SceneMeta, SceneObject
from clipnav.tools.episodes.activities import ACTIVITIES, GENERIC_ACTIVITIES
from clipnav.tools.episodes.episode import DEFAULT_SUCCESS_RADIUS, Episode, Goal

NAV_VERBS: tuple[str, ...] = ("Go to", "Walk into", "Head to", "Go into", "Enter")
ORDINALS: tuple[str, ...] = tuple(w for w in ORDINAL_WORDS if w.isalpha())
"""first .. fifth: the ordinal words the navigator reads (navigator.instructions.vocabulary)."""
JOINERS: tuple[str, ...] = (" and ", " and ", ", then ", " and then ")
LANDMARK_RADIUS = 2.0
"""Metres: the farthest another object may be to serve as a landmark."""


@dataclass(frozen=True)
class EpisodeGenConfig:
    """count: episodes per scene. min/max_path: preferred geodesic start-goal range, metres.
    generic_activities: objects whose category has no ACTIVITIES entry are targets too,
    with GENERIC_ACTIVITIES ("find the vase"); off, they are skipped (as in apartments)."""

    count: int = 10
    """episodes to make"""
    seed: int = 0
    """seed of every random choice"""
    min_path: float = 4.0
    max_path: float = 12.0
    success_radius: float = DEFAULT_SUCCESS_RADIUS
    split: str = "seen"
    """split name written into each episode"""
    generic_activities: bool = False
    """also target categories without an activity template ("find the vase")"""

    def __post_init__(self) -> None:
        if self.count < 1:
            raise ConfigError(
                f"episode count must be >= 1, got {self.count}: there would be nothing to make"
            )
        if not 0 < self.min_path < self.max_path:
            raise ConfigError(f"need 0 < min_path < max_path, got {self.min_path}, {self.max_path}")
        if self.success_radius <= 0:
            raise ConfigError(f"success_radius must be positive, got {self.success_radius}")


def door_neighbours(meta: SceneMeta) -> dict[str, set[str]]:
    """Room id -> ids of rooms that share a door with it."""
    out: dict[str, set[str]] = {r.id: set() for r in meta.rooms}
    for d in meta.doors:
        a, b = d.rooms
        if a is not None and b is not None and a in out and b in out:
            out[a].add(b)
            out[b].add(a)
    return out


class RoomReferrer:
    """Builds true referring expressions for rooms, seen from one start pose."""

    def __init__(
        self,
        meta: SceneMeta,
        start: Pose2D,
        start_field: np.ndarray,
        room_cells: dict[str, tuple[np.ndarray, np.ndarray]],
    ) -> None:
        """``start_field``: geodesic metres from the start to every cell (H, W);
        ``room_cells``: room id -> (rows, cols) of its navigable cells."""
        self.meta = meta
        self.start = start
        self.neighbours = door_neighbours(meta)
        self._dist: dict[str, float] = {}
        for room in meta.rooms:
            rows, cols = room_cells.get(room.id, (np.zeros(0, int), np.zeros(0, int)))
            self._dist[room.id] = float(start_field[rows, cols].min()) if len(rows) else math.inf

    def same_type(self, room: Room) -> list[Room]:
        return [r for r in self.meta.rooms if r.type == room.type]

    def ordinal(self, room: Room) -> str | None:
        peers = [r for r in self.same_type(room) if math.isfinite(self._dist[r.id])]
        if len(peers) < 2 or room not in peers or len(peers) > len(ORDINALS):
            return None
        peers.sort(key=lambda r: (self._dist[r.id], r.id))
        dists = [self._dist[r.id] for r in peers]
        i = peers.index(room)
        # Only call it "second" when the order is clear (not a near tie).
        if (i > 0 and dists[i] - dists[i - 1] < 0.5) or (
            i + 1 < len(dists) and dists[i + 1] - dists[i] < 0.5
        ):
            return None
        return ORDINALS[i]

    def side(self, room: Room) -> str | None:
        """'left' or 'right' when it tells this room apart from the others of its type."""
        sides = {r.id: self._side_of(r) for r in self.same_type(room)}
        mine = sides[room.id]
        if mine is None or len(sides) < 2:
            return None
        if all(s is not None and s != mine for rid, s in sides.items() if rid != room.id):
            return mine
        return None

    def _side_of(self, room: Room) -> str | None:
        d = room.centroid - self.start.xy
        bearing = wrap_angle(math.atan2(d[1], d[0]) - self.start.yaw)
        if math.radians(20) < bearing < math.radians(160):
            return "left"
        if -math.radians(160) < bearing < -math.radians(20):
            return "right"
        return None

    def adjacency(self, room: Room) -> str | None:
        """A room type U such that this room is the only one of its type next to a U."""
        types = self.meta
        by_id = {r.id: r for r in types.rooms}
        for nid in sorted(self.neighbours[room.id]):
            u = by_id[nid].type
            if u == room.type or u == "hallway":
                continue
            if sum(r.type == u for r in types.rooms) != 1:
                continue
            others = [r for r in self.same_type(room) if r.id != room.id]
            if all(u not in {by_id[n].type for n in self.neighbours[o.id]} for o in others):
                return u
        return None

    def refer(self, room: Room, rng: np.random.Generator) -> str | None:
        """A referring expression for ``room`` ("the second bedroom on the left"), or None."""
        if room.parent is not None:
            parent = self.meta.room(room.parent)
            inner = self.refer(parent, rng)
            if inner is None:
                return None
            enclosed = [r for r in self.same_type(room) if r.parent == parent.id]
            if len(enclosed) != 1:
                return None
            return f"the {room.type} inside {inner}"
        peers = self.same_type(room)
        if len(peers) == 1:
            return f"the {room.type}"
        options: list[str] = []
        ordinal, side, adj = self.ordinal(room), self.side(room), self.adjacency(room)
        if ordinal:
            options.append(f"the {ordinal} {room.type}")
        if side:
            options.append(f"the {room.type} on the {side}")
        if ordinal and side:
            options.append(f"the {ordinal} {room.type} on the {side}")
        if adj:
            options.append(f"the {room.type} next to the {adj}")
        if not options:
            return None
        return options[int(rng.integers(len(options)))]


def refer_object(obj: SceneObject, meta: SceneMeta, rng: np.random.Generator) -> str | None:
    """ "the blue blanket", "the lamp beside the sofa", or None if it cannot be told apart."""
    same_room = [o for o in meta.objects if o.room_id == obj.room_id and o.id != obj.id]
    twins = [o for o in same_room if o.category == obj.category]
    options: list[str] = []
    colour = obj.colors[0] if obj.colors else None
    if colour and all(colour not in t.colors for t in twins):
        options.append(f"the {colour} {obj.category}")
    landmark = _landmark(obj, same_room)
    if landmark is not None:
        near_twin = any(
            _landmark(t, [o for o in same_room if o.id != t.id] + [obj]) is landmark for t in twins
        )
        if not near_twin:
            options.append(f"the {obj.category} beside the {landmark.category}")
    if not twins:
        options.append(f"the {obj.category}")
    if not options:
        return None
    return options[int(rng.integers(len(options)))]


def _landmark(obj: SceneObject, others: Sequence[SceneObject]) -> SceneObject | None:
    best, best_d = None, LANDMARK_RADIUS
    for o in others:
        if o.category == obj.category:
            continue
        d = distance_to_box(
            np.asarray(o.position[:2]), np.asarray(obj.position), np.asarray(obj.size), obj.yaw
        )
        if d < best_d:
            best, best_d = o, d
    if best is None:
        return None
    # A landmark must be unique in its category within the room to be a useful reference.
    if sum(o.category == best.category for o in others) > 1:
        return None
    return best


def room_cells(meta: SceneMeta, navmap: NavMap) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Room id -> (rows, cols) of the navigable cells inside it (innermost room wins)."""
    from matplotlib.path import Path as MplPath

    free = navmap.free_points()  # (M, 2) metres
    cells = navmap.world_to_cell(free).reshape(-1, 2)
    owner = np.full(len(free), -1)
    order = sorted(range(len(meta.rooms)), key=lambda i: -meta.rooms[i].area)
    for i in order:  # largest first, so en-suites overwrite their parent
        inside = MplPath(meta.rooms[i].polygon_array).contains_points(free)
        owner[inside] = i
    out = {}
    for i, room in enumerate(meta.rooms):
        sel = owner == i
        out[room.id] = (cells[sel, 0], cells[sel, 1])
    return out


class ApartmentEpisodeGenerator:
    """Generates episodes for one scene with rooms and objects (an apartment or an
    imported scan: :mod:`tools.episodes.scene`); all randomness from ``config.seed``."""

    def __init__(
        self,
        meta: SceneMeta,
        navmap: NavMap,
        visible: Callable[[SceneObject, np.ndarray], bool],
        config: EpisodeGenConfig,
    ) -> None:
        self.meta = meta
        self.navmap = navmap
        self.visible = visible
        self.config = config
        self.rooms = room_cells(meta, navmap)
        pts = navmap.free_points()
        keep = _thin(pts, 0.25)
        self.candidates = pts[keep]  # (K, 2) start / goal candidates, 0.25 m apart
        self.cand_cells = navmap.world_to_cell(self.candidates).reshape(-1, 2)
        # room id of each candidate ("" outside every room), looked up once per scene
        owner = np.full(navmap.navigable.shape, "", dtype=object)
        for room_id, (rows, cols) in self.rooms.items():
            owner[rows, cols] = room_id
        self.cand_room = owner[self.cand_cells[:, 0], self.cand_cells[:, 1]]
        self.outcomes: dict[str, str] = {}

    def activities(self, obj: SceneObject) -> tuple[str, ...]:
        """The object's activity templates; () when it has none (not a target)."""
        if obj.category in ACTIVITIES:
            return ACTIVITIES[obj.category]
        return GENERIC_ACTIVITIES if self.config.generic_activities else ()

    def targets(self) -> list[SceneObject]:
        return [o for o in self.meta.objects if self.activities(o) and o.room_id]

    def goal_region(self, obj: SceneObject) -> np.ndarray:
        """(G, 2) candidate points within the success radius that see the object."""
        r = self.config.success_radius
        pos, size = np.asarray(obj.position), np.asarray(obj.size)
        near = [p for p in self.candidates if distance_to_box(p, pos, size, obj.yaw) <= r]
        return np.array([p for p in near if self.visible(obj, p)]).reshape(-1, 2)

    def generate(self) -> list[Episode]:
        """Episodes; ``self.outcomes`` then maps each target id to "episode" (it got one)
        or why it got none (a :data:`tools.episodes.scene.SKIP_REASONS` key)."""
        cfg = self.config
        rng = np.random.default_rng(cfg.seed)
        targets = self.targets()
        episodes: list[Episode] = []
        attempts = 0
        regions: dict[str, np.ndarray] = {}
        # Visit targets in a seeded random order, each once per round, so a scene's
        # episodes spread over its objects instead of repeating one.
        order = [targets[i] for i in rng.permutation(len(targets))] if targets else []
        self.outcomes = {o.id: "not_tried" for o in targets}
        while len(episodes) < cfg.count and order and attempts < cfg.count * 20:
            obj = order[attempts % len(order)]
            attempts += 1
            if obj.id not in regions:
                regions[obj.id] = self.goal_region(obj)
            region = regions[obj.id]
            if len(region) == 0:
                self.outcomes[obj.id] = "not_visible"
                continue
            episode = self._episode_for(obj, region, rng, index=len(episodes))
            if isinstance(episode, Episode):
                episodes.append(episode)
                self.outcomes[obj.id] = "episode"
            elif self.outcomes[obj.id] != "episode":
                self.outcomes[obj.id] = episode
        return episodes

    def _episode_for(
        self, obj: SceneObject, region: np.ndarray, rng: np.random.Generator, index: int
    ) -> Episode | str:
        """An episode for ``obj``, or why there is none (a SKIP_REASONS key)."""
        nm = self.navmap
        target_room = self.meta.room(obj.room_id) if obj.room_id else None
        start = self._start_for(obj, region, target_room, rng)
        if isinstance(start, str):
            return start
        start_field = nm.distance_field(start.xy)
        region_cells = nm.world_to_cell(region).reshape(-1, 2)
        rd = start_field[region_cells[:, 0], region_cells[:, 1]]
        if not np.isfinite(rd).any():
            return "no_start"
        goal_point = region[int(np.argmin(rd))]
        referrer = RoomReferrer(self.meta, start, start_field, self.rooms)
        room_ref = referrer.refer(target_room, rng) if target_room else None
        obj_ref = refer_object(obj, self.meta, rng)
        if obj_ref is None:
            return "ambiguous"
        if room_ref is None:
            return "room_unnamed"
        path = nm.shortest_path(start.xy, goal_point)
        goal = Goal(
            object_id=obj.id,
            category=obj.category,
            room_id=obj.room_id,
            position=obj.position,
            size=obj.size,
            yaw=obj.yaw,
            radius=self.config.success_radius,
            point=(float(goal_point[0]), float(goal_point[1])),
        )
        return Episode(
            id=f"{self.meta.name}_{index:03d}",
            scene=self.meta.name,
            split=self.config.split,
            instruction=self._instruction(obj, obj_ref, room_ref, rng),
            start=start,
            goal=goal,
            reference_path=tuple((float(x), float(y)) for x, y in path),
            shortest_path_length=polyline_length(path),
            extra=(("object_reference", obj_ref), ("room_reference", room_ref)),
        )

    def _start_for(
        self, obj: SceneObject, region: np.ndarray, target: Room | None, rng: np.random.Generator
    ) -> Pose2D | str:
        """A start pose outside the target room, ``min_path`` to ``max_path`` metres of
        path from the region's cell nearest the object (else at least 2 m), or "no_start"."""
        cfg = self.config
        anchor = region[
            int(np.argmin([np.linalg.norm(p - np.asarray(obj.position[:2])) for p in region]))
        ]
        goal_field = self.navmap.distance_field(anchor)
        d = goal_field[self.cand_cells[:, 0], self.cand_cells[:, 1]]
        outside = np.ones(len(d), dtype=bool)
        if target is not None:
            outside = self.cand_room != target.id
        ok = np.isfinite(d) & (d >= cfg.min_path) & (d <= cfg.max_path) & outside
        if not ok.any():
            ok = np.isfinite(d) & (d >= 2.0) & outside
        if not ok.any():
            return "no_start"
        choice = np.flatnonzero(ok)[int(rng.integers(int(ok.sum())))]
        sx, sy = self.candidates[choice]
        return Pose2D(float(sx), float(sy), float(rng.uniform(-math.pi, math.pi)))

    def _instruction(
        self, obj: SceneObject, obj_ref: str, room_ref: str, rng: np.random.Generator
    ) -> str:
        """ "<nav verb> <room reference><joiner><activity on the object reference>." """
        verbs = self.activities(obj)
        activity = verbs[int(rng.integers(len(verbs)))].format(o=obj_ref)
        nav = NAV_VERBS[int(rng.integers(len(NAV_VERBS)))]
        if nav == "Walk into" and room_ref.startswith("the hallway"):
            nav = "Walk down"
        joiner = JOINERS[int(rng.integers(len(JOINERS)))]
        return f"{nav} {room_ref}{joiner}{activity}."


def _thin(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of points kept on a ``spacing``-metre lattice (first point per lattice cell)."""
    keys = np.floor(points / spacing).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)
