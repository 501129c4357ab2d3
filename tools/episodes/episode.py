"""Episodes: an instruction, a start pose, a goal object and its reference path.

``episodes.json`` (written next to a scene or anywhere) is
``{"format": "clipnav-episodes", "version": 1, "scene": NAME, "episodes": [...]}``; each
episode is :meth:`Episode.to_json`. Positions are metres in the scene frame (Z up), yaw in
radians counter-clockwise from +x.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.geometry import Pose2D

EPISODES_FORMAT = "clipnav-episodes"
EPISODES_VERSION = 1
DEFAULT_SUCCESS_RADIUS = 1.5
"""Metres from the target object's footprint within which STOP can succeed."""


class EpisodeError(ClipNavError):
    """An episodes file is missing, malformed, or an episode id is unknown."""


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
        if not self.instruction.strip():
            raise EpisodeError(f"episode {self.id!r} has an empty instruction")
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

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Episode:
        """The episode of one JSON object; EpisodeError names the episode and the field."""
        if not isinstance(d, dict):
            raise EpisodeError(f"an episode must be a JSON object, got {type(d).__name__}")
        try:
            return cls._from_json(d)
        except EpisodeError as exc:
            text = str(exc)
            if text.startswith("episode "):
                raise
            raise EpisodeError(f"episode {d.get('id', '?')!r}: {text}") from exc
        except KeyError as exc:
            raise EpisodeError(
                f"episode {d.get('id', '?')!r} lacks the field {exc}; see Episode.to_json"
            ) from exc
        except (TypeError, ValueError, IndexError) as exc:
            raise EpisodeError(f"malformed episode {d.get('id', '?')!r}: bad {exc}") from exc

    @classmethod
    def _from_json(cls, d: dict[str, Any]) -> Episode:
        g = d["goal"]
        goal = Goal(
            object_id=g.get("object_id"),
            category=g.get("category"),
            room_id=g.get("room_id"),
            position=_triple(g["position"]),
            size=_triple(g.get("size", [0.0, 0.0, 0.0])),
            yaw=float(g.get("yaw", 0.0)),
            radius=float(g.get("radius", DEFAULT_SUCCESS_RADIUS)),
            point=(float(g["point"][0]), float(g["point"][1])),
        )
        s = d["start"]
        return cls(
            id=str(d["id"]),
            scene=str(d["scene"]),
            split=str(d.get("split", "all")),
            instruction=str(d["instruction"]),
            start=Pose2D(float(s["x"]), float(s["y"]), float(s.get("yaw", 0.0))),
            goal=goal,
            reference_path=tuple((float(p[0]), float(p[1])) for p in d["reference_path"]),
            shortest_path_length=float(d["shortest_path_length"]),
            extra=tuple(sorted((str(k), str(v)) for k, v in d.get("extra", {}).items())),
        )


@dataclass(frozen=True)
class SceneJob:
    """One scene directory and the episodes to run in it."""

    scene_dir: Path
    episodes: tuple[Episode, ...]


def _triple(v: Sequence[Any]) -> tuple[float, float, float]:
    if len(v) != 3:
        raise ValueError(f"expected 3 values, got {list(v)!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def save_episodes(path: Path, scene: str, episodes: Sequence[Episode]) -> None:
    data = {
        "format": EPISODES_FORMAT,
        "version": EPISODES_VERSION,
        "scene": scene,
        "episodes": [e.to_json() for e in episodes],
    }
    Path(path).write_text(json.dumps(data, indent=1) + "\n")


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
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise EpisodeError(f"{path} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != EPISODES_FORMAT:
        raise EpisodeError(f"{path} is not a clipnav episodes file (format {EPISODES_FORMAT!r})")
    items = data.get("episodes", [])
    if not isinstance(items, list):
        raise EpisodeError(f"{path}: 'episodes' must be a list, got {type(items).__name__}")
    episodes = []
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        try:
            e = Episode.from_json(item)
        except EpisodeError as exc:
            raise EpisodeError(f"{path}: episodes[{i}]: {exc}") from exc
        if e.id in seen:
            raise EpisodeError(
                f"{path}: episodes[{i}] repeats the id {e.id!r} of episodes[{seen[e.id]}]; "
                "episode ids must be unique (results are keyed by them)"
            )
        seen[e.id] = i
        episodes.append(e)
    return episodes


def select_episodes(episodes: Sequence[Episode], selector: str | None) -> list[Episode]:
    """``None`` -> all; ``"N"`` -> the first N; ``"ID,ID,..."`` -> those ids, in that order."""
    if selector is None or selector == "":
        return list(episodes)
    if selector.isdigit():
        return list(episodes[: int(selector)])
    return [episode_by_id(episodes, s.strip()) for s in selector.split(",")]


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
