"""The schemas of the public files `clipnav episodes import` reads, checked strictly
(:mod:`sim.schema`): a REVERIE file, a Matterport connectivity graph and an R2R-CE
(VLN-CE) file, as their public releases lay them out (tools/episodes/datasets.py).

These files are others' and carry keys clipnav does not use (``instructions_l``,
``instruction_tokens``, ``instruction_vocab``...): unknown keys are kept, not refused.
The keys clipnav reads are typed without coercion (a heading ``"1.5"`` or ``true`` is
refused), numbers are finite, lists have the lengths the formats give (a pose of 16
numbers, a quaternion of 4 that is not zero), and references are checked: a viewpoint
id is unique in its graph and ``visible`` / ``unobstructed`` have one entry per
viewpoint; the episode ids of a file are unique. Errors are :class:`DatasetError` s
naming the file, the item (``path '2240_374' ([3])``, ``episode 122 (episodes[0])``)
and the field.
"""

from __future__ import annotations

import gzip
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

from clipnav.sim.schema import (
    Finite,
    Name,
    NonNegative,
    Point3,
    Positive,
    RootList,
    StrictOpen,
    expect_object,
    items_named,
    list_items_named,
    problem,
    validate,
)
from clipnav.tools.episodes.schema import EpisodeError, Text
from pydantic import AfterValidator, Field

REVERIE_RADIUS = 3.0
"""Metres: REVERIE success (the target is visible within 3 m); R2R-CE's default radius."""


class DatasetError(EpisodeError):
    """A dataset file is missing, malformed, or does not hold the requested scan."""


def _rotation(q: list[float]) -> list[float]:
    if math.sqrt(sum(c * c for c in q)) < 1e-9:
        raise ValueError("is not a rotation quaternion (x, y, z, w): its norm is 0")
    return q


Pose16 = Annotated[list[Finite], Field(min_length=16, max_length=16)]
"""Row-major 4x4 camera-to-world matrix, metres."""
Quaternion = Annotated[list[Finite], Field(min_length=4, max_length=4), AfterValidator(_rotation)]
"""(x, y, z, w), not zero."""


def _number_or_name(value: Any) -> Any:
    ok_int = type(value) is int and value >= 0
    if not (ok_int or (isinstance(value, str) and value.strip())):
        raise ValueError("must be an int >= 0 or a non-empty string")
    return value


IdValue = Annotated[Any, AfterValidator(_number_or_name)]
"""An id that the public files write as an int (R2R-CE ``episode_id``, REVERIE
``path_id``), or a string; never a float or a boolean."""


class ViewpointModel(StrictOpen):
    image_id: Name
    pose: Pose16
    height: NonNegative
    included: bool = True
    visible: list[bool] | None = None
    unobstructed: list[bool] | None = None


class ConnectivityModel(RootList[ViewpointModel]):
    """``<scan>_connectivity.json``: a list of viewpoints."""


class ReveriePathModel(StrictOpen):
    scan: Name
    path: Annotated[list[Name], Field(min_length=1)]
    heading: Finite
    instructions: Annotated[list[Text], Field(min_length=1)]
    id: Name | None = None
    path_id: IdValue | None = None
    objId: Annotated[int, Field(ge=0)] | None = None  # noqa: N815 (REVERIE's key)
    distance: NonNegative | None = None


class ReverieModel(RootList[ReveriePathModel]):
    """``REVERIE_<split>.json``: a list of paths."""


class R2RGoalModel(StrictOpen):
    position: Point3
    radius: Positive = REVERIE_RADIUS


class R2RInstructionModel(StrictOpen):
    instruction_text: Text


class R2RInfoModel(StrictOpen):
    geodesic_distance: NonNegative | None = None


class R2REpisodeModel(StrictOpen):
    episode_id: IdValue
    trajectory_id: IdValue | None = None
    scene_id: Name
    start_position: Point3
    start_rotation: Quaternion
    goals: Annotated[list[R2RGoalModel], Field(min_length=1)]
    instruction: R2RInstructionModel
    reference_path: Annotated[list[Point3], Field(min_length=1)] | None = None
    info: R2RInfoModel | None = None


class R2RModel(StrictOpen):
    """An R2R-CE ``<split>.json(.gz)``: ``{"episodes": [...], ...}``."""

    episodes: list[R2REpisodeModel]


def read_json(path: Path) -> Any:
    """JSON from ``path`` (gzip when it ends in ``.gz``)."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"no file at {path}")
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt", encoding="utf-8") as fh:
                return json.load(fh)
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path} is not valid JSON: {exc}") from exc


def check_connectivity(data: Any, source: Path) -> ConnectivityModel:
    """A connectivity graph checked whole: its schema, unique viewpoint ids, and
    ``visible`` / ``unobstructed`` of one entry per viewpoint."""
    if not isinstance(data, list):
        raise DatasetError(f"{source}: a connectivity file is a list of viewpoints")
    item_of = list_items_named("viewpoint", data, "image_id")
    model = validate(ConnectivityModel, data, source=source, error=DatasetError, item_of=item_of)
    n = len(model.root)
    seen: dict[str, int] = {}
    for i, vp in enumerate(model.root):
        where = f"viewpoint {vp.image_id!r} ([{i}])"
        if vp.image_id in seen:
            raise DatasetError(
                problem(
                    str(source), where, "image_id", f"is named twice ([{seen[vp.image_id]}] too)"
                )
            )
        seen[vp.image_id] = i
        for field in ("visible", "unobstructed"):
            flags = getattr(vp, field)
            if flags is not None and len(flags) != n:
                raise DatasetError(
                    problem(
                        str(source),
                        where,
                        field,
                        f"has {len(flags)} entries, not one per viewpoint ({n})",
                    )
                )
    return model


def check_reverie(data: Any, source: Path) -> ReverieModel:
    """A REVERIE file checked whole: its schema and unique path ids."""
    if not isinstance(data, list):
        raise DatasetError(f"{source}: a REVERIE file is a list of paths")
    item_of = list_items_named("path", data)
    model = validate(ReverieModel, data, source=source, error=DatasetError, item_of=item_of)
    _unique([p.id for p in model.root], source, "path", lambda i: f"[{i}]")
    return model


def check_r2rce(data: Any, source: Path) -> R2RModel:
    """An R2R-CE file checked whole: its schema and unique episode ids."""
    expect_object(data, source, DatasetError, "R2R-CE file")
    item_of = items_named("episodes", "episode", data, id_field="episode_id")
    model = validate(R2RModel, data, source=source, error=DatasetError, item_of=item_of)
    ids = [e.episode_id for e in model.episodes]
    _unique(ids, source, "episode", lambda i: f"episodes[{i}]", "episode_id")
    return model


def _unique(ids: Sequence[Any], source: Path, kind: str, where: Any, field: str = "id") -> None:
    """DatasetError at the first id (compared as text; None skipped) named twice."""
    seen: dict[str, int] = {}
    for i, ident in enumerate(ids):
        if ident is None:
            continue
        if str(ident) in seen:
            raise DatasetError(
                problem(
                    str(source),
                    f"{kind} {ident!r} ({where(i)})",
                    field,
                    f"is named twice ({where(seen[str(ident)])} too)",
                )
            )
        seen[str(ident)] = i
