"""How well a navigator's room keyphrase advances: precision and recall per split.

For each episode, the *room keyphrase* is the last keyphrase that names the goal room's
type ("enter the living room" for a plant in the living room); episodes whose keyphrases
name no room of that type are left out. Its *advance* is the decision that moved on from
it (``advanced_to`` its index + 1). The advance is **correct** when, at that decision, the
robot stands in the goal room, or a door of the goal room lies within ``DOOR_REACH``
metres, inside the 90 degree field of view of the camera that
grounded the keyphrase (the record's ``chosen_view``, else its best ``kgs`` view; widened
by the angle of half the door's width): the room seen through the door, as the grounder's
ground truth counts it (walls are not checked: a door seen from behind one counts). An episode is an
**opportunity** when the robot stood in the goal room at some decision while the room
keyphrase (or an earlier one) was current, or advanced correctly.

    precision = correct advances / advances,   recall = correct advances / opportunities

Beside it, per split, where the failures were lost: each failed episode's outcome
(:func:`~tools.results.taxonomy.outcome`) split by whether its trajectory ever entered the
goal room (any sampled position inside the room's polygon): failures that never did were
lost finding the room, the others in it. And the successes per goal room type, episodes
whose instruction counts the room ("the second bedroom") apart: which rooms are lost.

Run it: ``python -m clipnav.tools.results.room_advance RESULTS --benchmark DIR``.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.navigator.mapping.instances import ordinal_of
from clipnav.sim.robot import CAMERA_NAMES, CAMERA_YAW_OFFSETS
from clipnav.tools.results.taxonomy import outcome

DOOR_REACH = 3.0
"""Metres from the robot to a door through which an advance may see the goal room."""


def point_in_polygon(xy: Sequence[float], polygon: Sequence[Sequence[float]]) -> bool:
    """Even-odd rule: whether point ``xy`` (metres) lies inside ``polygon`` (its vertices)."""
    x, y = float(xy[0]), float(xy[1])
    inside = False
    n = len(polygon)
    for i in range(n):
        (x1, y1), (x2, y2) = polygon[i], polygon[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def room_at(xy: Sequence[float], rooms: Sequence[Mapping[str, Any]]) -> str | None:
    """The id of the room whose polygon holds ``xy`` (the innermost: a child room)."""
    found = [r for r in rooms if point_in_polygon(xy, r["polygon"])]
    found.sort(key=lambda r: r.get("parent") is None)
    return str(found[0]["id"]) if found else None


def sees_room(pose: Sequence[float], view: int, goal: str, scene: Mapping[str, Any]) -> bool:
    """Whether camera ``view`` at ``pose`` (x, y, yaw) stands in room ``goal`` or looks
    at one of its doors within DOOR_REACH metres (see the module docstring)."""
    if room_at(pose[:2], scene["rooms"]) == goal:
        return True
    heading = pose[2] + CAMERA_YAW_OFFSETS[view]
    for door in scene.get("doors", []):
        if goal not in door["rooms"]:
            continue
        dx, dy = door["position"][0] - pose[0], door["position"][1] - pose[1]
        dist = math.hypot(dx, dy)
        off = (math.atan2(dy, dx) - heading + math.pi) % (2 * math.pi) - math.pi
        half = math.pi / 4 + math.atan2(door.get("width", 0.9) / 2.0, max(dist, 1e-6))
        if dist <= DOOR_REACH and abs(off) <= half:
            return True
    return False


def room_keyphrase(decisions: Sequence[Mapping[str, Any]], room_type: str) -> int | None:
    """Index of the last keyphrase (as the decisions name them) naming ``room_type``."""
    words = re.compile(rf"\b{re.escape(room_type)}s?\b")
    named = {
        int(d["keyphrase_index"]): str(d["keyphrase"])
        for d in decisions
        if "keyphrase_index" in d and "keyphrase" in d
    }
    hits = [i for i, k in named.items() if words.search(k.lower())]
    return max(hits) if hits else None


def advance_view(decision: Mapping[str, Any]) -> int:
    """The camera that grounded a keyphrase at ``decision``."""
    if decision.get("chosen_view") in CAMERA_NAMES:
        return CAMERA_NAMES.index(decision["chosen_view"])
    return int(np.argmax(decision["kgs"]))


@dataclass(frozen=True)
class EpisodeRooms:
    """One episode's room keyphrase: advanced at all, correctly, and an opportunity."""

    advanced: bool
    correct: bool
    opportunity: bool


def room_type(scene: Mapping[str, Any], room: str) -> str:
    """The type of the scene.json room with id ``room``."""
    return next(str(r["type"]) for r in scene["rooms"] if str(r["id"]) == room)


def episode_rooms(
    record: Mapping[str, Any], scene: Mapping[str, Any], goal_room: str
) -> EpisodeRooms | None:
    """See the module docstring; None when no keyphrase names the goal room's type."""
    decisions = record.get("decisions", [])
    k = room_keyphrase(decisions, room_type(scene, goal_room))
    if k is None:
        return None
    advanced = correct = opportunity = False
    for d in decisions:
        if int(d.get("keyphrase_index", 0)) <= k and room_at(d["pose"][:2], scene["rooms"]) == (
            goal_room
        ):
            opportunity = True
        if d.get("advanced_to") == k + 1 and int(d.get("keyphrase_index", -1)) == k:
            advanced = True
            correct = sees_room(d["pose"], advance_view(d), goal_room, scene)
    return EpisodeRooms(advanced, correct, opportunity or correct)


@dataclass(frozen=True)
class RoomAdvance:
    """Counts of one split (see the module docstring)."""

    episodes: int
    advances: int
    correct: int
    opportunities: int

    @property
    def precision(self) -> float | None:
        return self.correct / self.advances if self.advances else None

    @property
    def recall(self) -> float | None:
        return self.correct / self.opportunities if self.opportunities else None


def room_advance(
    records: Sequence[Mapping[str, Any]],
    scenes: Mapping[str, Mapping[str, Any]],
    goal_rooms: Mapping[tuple[str, str], str],
) -> dict[str, RoomAdvance]:
    """Split -> counts over ``records``; ``scenes``: scene name -> scene.json,
    ``goal_rooms``: (scene, episode id) -> the goal's room id."""
    rows: dict[str, list[EpisodeRooms]] = {}
    for r, split, room in _finished(records, goal_rooms):
        ep = episode_rooms(r, scenes[r["scene"]], room)
        if ep is not None:
            rows.setdefault(split, []).append(ep)
    return {
        split: RoomAdvance(
            episodes=len(eps),
            advances=sum(e.advanced for e in eps),
            correct=sum(e.correct for e in eps),
            opportunities=sum(e.opportunity for e in eps),
        )
        for split, eps in sorted(rows.items())
    }


def entered_room(record: Mapping[str, Any], scene: Mapping[str, Any], room: str) -> bool:
    """Whether the record's trajectory (else its decision poses) entered ``room``."""
    points = record.get("trajectory") or [d["pose"] for d in record.get("decisions", [])]
    return any(room_at(p[:2], scene["rooms"]) == room for p in points)


@dataclass(frozen=True)
class RoomReach:
    """One split's failed episodes by outcome: ``outside`` never entered the goal room,
    ``inside`` did (see the module docstring)."""

    episodes: int
    outside: dict[str, int]
    inside: dict[str, int]

    @property
    def failures(self) -> int:
        return sum(self.outside.values()) + sum(self.inside.values())


def _finished(
    records: Sequence[Mapping[str, Any]], goal_rooms: Mapping[tuple[str, str], str]
) -> Iterator[tuple[Mapping[str, Any], str, str]]:
    """(record, split, goal room id) of every record that finished (status ok)."""
    for r in records:
        if r.get("status") == "ok":
            yield r, str(r["split"]), goal_rooms[(r["scene"], r["episode_id"])]


def room_reach(
    records: Sequence[Mapping[str, Any]],
    scenes: Mapping[str, Mapping[str, Any]],
    goal_rooms: Mapping[tuple[str, str], str],
) -> dict[str, RoomReach]:
    """Split -> the failures of ``records`` (status ok) by outcome and by whether they
    entered the goal room (arguments as :func:`room_advance`'s)."""
    episodes: Counter[str] = Counter()
    outside: dict[str, Counter[str]] = {}
    inside: dict[str, Counter[str]] = {}
    for r, split, room in _finished(records, goal_rooms):
        episodes[split] += 1
        kind = outcome(r)
        if kind == "success":
            continue
        into = inside if entered_room(r, scenes[r["scene"]], room) else outside
        into.setdefault(split, Counter())[kind] += 1
    return {
        split: RoomReach(
            n,
            dict(sorted(outside.get(split, Counter()).items())),
            dict(sorted(inside.get(split, Counter()).items())),
        )
        for split, n in sorted(episodes.items())
    }


def room_types(
    records: Sequence[Mapping[str, Any]],
    scenes: Mapping[str, Mapping[str, Any]],
    goal_rooms: Mapping[tuple[str, str], str],
) -> dict[str, dict[str, tuple[int, int]]]:
    """Split -> goal room type -> (successes, episodes) over ``records`` (status ok); the
    type reads "<type>, ordinal" for an instruction with an ordinal word ("the second
    bedroom"). Arguments as :func:`room_advance`'s."""
    won: dict[str, Counter[str]] = {}
    ran: dict[str, Counter[str]] = {}
    for r, split, room in _finished(records, goal_rooms):
        kind = room_type(scenes[r["scene"]], room)
        if ordinal_of(str(r.get("instruction", ""))) is not None:
            kind += ", ordinal"
        ran.setdefault(split, Counter())[kind] += 1
        won.setdefault(split, Counter())[kind] += outcome(r) == "success"
    return {
        split: {k: (won[split][k], n) for k, n in sorted(counts.items())}
        for split, counts in sorted(ran.items())
    }


def _counts(counts: Mapping[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items()) or "none"


def main(argv: list[str] | None = None) -> int:
    from clipnav.tools.episodes.benchmark_set import benchmark_scenes

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", nargs="+", help="results directories (episodes.jsonl)")
    p.add_argument("--benchmark", required=True, help="the benchmark they ran")
    a = p.parse_args(argv)
    scenes, goals = {}, {}
    for s in benchmark_scenes(Path(a.benchmark)):  # each scene's episodes as the benchmark names
        d = s.directory
        scenes[d.name] = json.loads((d / "scene.json").read_text())
        for e in json.loads(s.episodes.read_text())["episodes"]:
            goals[(d.name, e["id"])] = e["goal"]["room_id"]
    for res in a.results:
        lines = (Path(res) / "episodes.jsonl").read_text().splitlines()
        records = [json.loads(x) for x in lines if x.strip()]
        for split, c in room_advance(records, scenes, goals).items():
            prec = "-" if c.precision is None else f"{100 * c.precision:.1f}"
            rec = "-" if c.recall is None else f"{100 * c.recall:.1f}"
            print(
                f"{res} {split}: episodes {c.episodes}, advances {c.advances}, correct "
                f"{c.correct}, opportunities {c.opportunities}: precision {prec} %, "
                f"recall {rec} %"
            )
        for split, reach in room_reach(records, scenes, goals).items():
            n_out = sum(reach.outside.values())
            print(
                f"{res} {split}: failures {reach.failures} of {reach.episodes}; never in the "
                f"goal room {n_out} ({_counts(reach.outside)}); in it {reach.failures - n_out} "
                f"({_counts(reach.inside)})"
            )
        for split, kinds in room_types(records, scenes, goals).items():
            cells = ", ".join(f"{k} {won}/{n}" for k, (won, n) in kinds.items())
            print(f"{res} {split}: successes by goal room type: {cells}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
