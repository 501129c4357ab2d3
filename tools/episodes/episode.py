"""Episodes: an instruction, a start pose, a goal object and its reference path.

``episodes.json`` (written next to a scene or anywhere) is
``{"format": "clipnav-episodes", "version": 1, "scene": NAME, "episodes": [...]}``; each
episode is :meth:`Episode.to_json`. Positions are metres in the scene frame (Z up), yaw in
radians counter-clockwise from +x.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.sim.geometry import Pose2D
from clipnav.sim.schema import read_json
from clipnav.tools.episodes.schema import (
    DEFAULT_SUCCESS_RADIUS,
    EPISODES_FORMAT,
    EPISODES_VERSION,
    EpisodeError,
    EpisodeModel,
    check_episode_json,
    check_episodes_json,
    check_id,
)

if TYPE_CHECKING:  # sim.scene imports mujoco; worker processes import this module first
    from clipnav.sim.scene import SceneMeta

__all__ = [
    "DEFAULT_SUCCESS_RADIUS",
    "EPISODES_FORMAT",
    "EPISODES_VERSION",
    "Episode",
    "EpisodeError",
    "Goal",
    "SceneJob",
    "check_in_scene",
    "load_episodes",
    "save_episodes",
    "select_episodes",
]


@dataclass(frozen=True)
class Goal:
    """The target: an object box (centre, full size, yaw) and the success radius (metres).

    ``point`` is the navigable point where the reference path ends (nearest success point).
    ``object_id`` is None for goals that are a position only (R2R-CE).
    """

    object_id: str | None
    category: str | None
    room_id: str | None
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    radius: float
    point: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("position", "size", "point"):
            values = getattr(self, name)
            if not all(math.isfinite(v) for v in values):
                raise EpisodeError(f"goal.{name} must be finite numbers, got {list(values)}")
        if not math.isfinite(self.yaw):
            raise EpisodeError(f"goal.yaw must be a finite angle in radians, got {self.yaw}")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise EpisodeError(
                f"goal.radius must be a positive number of metres, got {self.radius}"
            )


@dataclass(frozen=True)
class Episode:
    """One navigation episode. ``reference_path`` is (N, 2) metres, start first."""

    id: str
    scene: str
    split: str
    instruction: str
    start: Pose2D
    goal: Goal
    reference_path: tuple[tuple[float, float], ...]
    shortest_path_length: float
    extra: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        try:
            check_id(self.id)
        except ValueError as exc:
            raise EpisodeError(f"episode {self.id!r}: field id: {exc}") from None
        if not self.instruction.strip():
            raise EpisodeError(f"episode {self.id!r} has an empty instruction")
        if not self.reference_path:
            raise EpisodeError(f"episode {self.id!r}: reference_path needs at least the start")
        if not (math.isfinite(self.shortest_path_length) and self.shortest_path_length >= 0):
            raise EpisodeError(
                f"episode {self.id!r}: shortest_path_length must be a finite length >= 0 "
                f"metres, got {self.shortest_path_length}"
            )
        bad = [i for i, p in enumerate(self.reference_path) if not all(map(math.isfinite, p))]
        if bad:
            raise EpisodeError(
                f"episode {self.id!r}: reference_path point {bad[0]} is not finite "
                f"({list(self.reference_path[bad[0]])})"
            )

    @property
    def reference_array(self) -> np.ndarray:
        """(N, 2) float64 metres."""
        return np.asarray(self.reference_path, dtype=np.float64).reshape(-1, 2)

    def to_json(self) -> dict[str, Any]:
        g = self.goal
        return {
            "id": self.id,
            "scene": self.scene,
            "split": self.split,
            "instruction": self.instruction,
            "start": {"x": self.start.x, "y": self.start.y, "yaw": self.start.yaw},
            "goal": {
                "object_id": g.object_id,
                "category": g.category,
                "room_id": g.room_id,
                "position": list(g.position),
                "size": list(g.size),
                "yaw": g.yaw,
                "radius": g.radius,
                "point": list(g.point),
            },
            "reference_path": [list(p) for p in self.reference_path],
            "shortest_path_length": self.shortest_path_length,
            "extra": dict(self.extra),
        }

    @property
    def fingerprint(self) -> str:
        """sha256 hex of the episode's canonical JSON (sorted keys, no spaces): what a
        results record stores to tell whether a resumed episode is still the same."""
        text = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @classmethod
    def from_json(cls, d: Any, source: str = "episode") -> Episode:
        """The episode of one JSON object, checked strictly (:mod:`tools.episodes.schema`);
        EpisodeError names the episode and the field."""
        return cls.from_model(check_episode_json(d, source))

    @classmethod
    def from_model(cls, m: EpisodeModel) -> Episode:
        g, s = m.goal, m.start
        goal = Goal(
            object_id=g.object_id,
            category=g.category,
            room_id=g.room_id,
            position=(float(g.position[0]), float(g.position[1]), float(g.position[2])),
            size=(float(g.size[0]), float(g.size[1]), float(g.size[2])),
            yaw=float(g.yaw),
            radius=float(g.radius),
            point=(float(g.point[0]), float(g.point[1])),
        )
        return cls(
            id=m.id,
            scene=m.scene,
            split=m.split,
            instruction=m.instruction,
            start=Pose2D(float(s.x), float(s.y), float(s.yaw)),
            goal=goal,
            reference_path=tuple((float(p[0]), float(p[1])) for p in m.reference_path),
            shortest_path_length=float(m.shortest_path_length),
            extra=tuple(sorted(m.extra.items())),
        )


@dataclass(frozen=True)
class SceneJob:
    """One scene directory and the episodes to run in it; ``episodes_file`` where they
    were read, ``scene_fingerprint`` the scene's files' (``sim.scene.scene_fingerprint``,
    "" when not computed)."""

    scene_dir: Path
    episodes: tuple[Episode, ...]
    episodes_file: Path | None = None
    scene_fingerprint: str = ""


def check_in_scene(episodes: Sequence[Episode], meta: SceneMeta, source: str | Path) -> None:
    """EpisodeError unless every episode belongs to the scene ``meta`` describes: its
    ``scene`` is the scene's name, its goal's object and room are the scene's."""
    objects = {o.id for o in meta.objects}
    rooms = {r.id for r in meta.rooms}
    for e in episodes:
        item = f"{source}: episode {e.id!r}"
        if e.scene != meta.name:
            raise EpisodeError(
                f"{item}: field scene: {e.scene!r} is another scene than this one, "
                f"{meta.name!r} (its scene.json name)"
            )
        g = e.goal
        if g.object_id is not None and g.object_id not in objects:
            raise EpisodeError(
                f"{item}: field goal.object_id: names no object of scene {meta.name!r}, "
                f"got {g.object_id!r}"
            )
        if g.room_id is not None and g.room_id not in rooms:
            raise EpisodeError(
                f"{item}: field goal.room_id: names no room of scene {meta.name!r}, "
                f"got {g.room_id!r}; rooms: {sorted(rooms)[:8]}"
            )


def save_episodes(path: Path, scene: str, episodes: Sequence[Episode]) -> None:
    """Write an episodes file whole: to a temporary file beside ``path``, then renamed
    over it (a reader never sees half a file)."""
    data = {
        "format": EPISODES_FORMAT,
        "version": EPISODES_VERSION,
        "scene": scene,
        "episodes": [e.to_json() for e in episodes],
    }
    path = Path(path)
    tmp = path.with_name(f".{path.name}.writing")
    try:
        tmp.write_text(json.dumps(data, indent=1) + "\n")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise EpisodeError(f"cannot write {path}: {exc.strerror or exc}") from None


def load_episodes(path: Path) -> list[Episode]:
    """Every episode of an episodes file, each checked whole; EpisodeError names the file,
    the episode (index and id) and the field."""
    path = Path(path)
    if path.is_dir():
        raise EpisodeError(
            f"episodes file {path} is a directory; give the JSON file itself, "
            f"e.g. {path / 'episodes.json'}"
        )
    if not path.is_file():
        raise EpisodeError(
            f"no episodes file at {path}; make one with "
            "`clipnav apartment --seed N --out DIR --episodes K`"
        )
    model = check_episodes_json(read_json(path, EpisodeError, "episodes file"), str(path))
    episodes = []
    seen: dict[str, int] = {}
    for i, item in enumerate(model.episodes):
        if item.id in seen:
            raise EpisodeError(
                f"{path}: episodes[{i}] repeats the id {item.id!r} of episodes[{seen[item.id]}]; "
                "episode ids must be unique (results are keyed by them)"
            )
        seen[item.id] = i
        try:
            episodes.append(Episode.from_model(item))
        except EpisodeError as exc:
            raise EpisodeError(f"{path}: episodes[{i}]: {exc}") from None
    return episodes


def select_episodes(
    episodes: Sequence[Episode], selector: str | None, source: str | Path = "the episodes file"
) -> list[Episode]:
    """``None`` -> all; ``"N"`` -> the first N (N >= 1); ``"ID,ID,..."`` -> those ids, in
    that order, each once. EpisodeError for a selection that names nothing, an empty or
    repeated id, or an id ``source`` does not have."""
    if selector is None:
        return list(episodes)
    text = selector.strip()
    if not text:
        raise EpisodeError("--episodes is empty: give N (the first N) or ID,ID,...")
    if text.isdigit():
        if int(text) < 1:
            raise EpisodeError(
                f"--episodes {selector} selects no episode; give N >= 1, or leave --episodes "
                "out to run them all"
            )
        return list(episodes[: int(text)])
    chosen: list[Episode] = []
    ids = [s.strip() for s in text.split(",")]
    for k, eid in enumerate(ids):
        if not eid:
            raise EpisodeError(f"--episodes {selector!r}: id {k + 1} of {len(ids)} is empty")
        if eid in ids[:k]:
            raise EpisodeError(f"--episodes {selector!r} names {eid!r} twice")
        chosen.append(episode_by_id(episodes, eid, str(source)))
    return chosen


def nearest_ids(eid: str, ids: Sequence[str], n: int = 3) -> list[str]:
    """The ``n`` ids most like ``eid`` (difflib's ratio), most alike first."""
    ratio = {i: difflib.SequenceMatcher(None, eid, i).ratio() for i in ids}
    return sorted(ids, key=lambda i: -ratio[i])[:n]


def episode_by_id(episodes: Sequence[Episode], eid: str, source: str = "") -> Episode:
    """The episode with id ``eid``; EpisodeError names the nearest known ids."""
    for e in episodes:
        if e.id == eid:
            return e
    where = f" in {source}" if source else ""
    if not episodes:
        raise EpisodeError(f"unknown episode id {eid!r}: there are no episodes{where}")
    near = ", ".join(nearest_ids(eid, [e.id for e in episodes]))
    raise EpisodeError(
        f"unknown episode id {eid!r}{where} ({len(episodes)} episodes); nearest known ids: {near}"
    )
