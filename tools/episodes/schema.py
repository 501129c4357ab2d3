"""The schema of an episodes file, checked strictly (:mod:`sim.schema`).

An episode id must be usable as a results key, in ``--episodes ID,ID`` and in a file
name (recordings are ``<scene>__<id>.rrd``, other characters than ``[A-Za-z0-9._-]`` made
``_``): non-empty, no surrounding spaces, no ``,`` (it separates ids in ``--episodes``) or
control characters, at most :data:`MAX_ID_BYTES` bytes of UTF-8.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from clipnav.sim.errors import ClipNavError
from clipnav.sim.schema import (
    Finite,
    Name,
    NonNegative,
    Point2,
    Point3,
    Positive,
    Size3,
    Strict,
    check_header,
    items_named,
    validate,
)
from pydantic import AfterValidator, Field

EPISODES_FORMAT = "clipnav-episodes"
EPISODES_VERSION = 1
DEFAULT_SUCCESS_RADIUS = 1.5
"""Metres from the target object's footprint within which STOP can succeed."""
MAX_ID_BYTES = 120
"""An episode id's longest UTF-8 encoding: ``<scene>__<id>.rrd`` must fit a file name
(255 bytes) with a scene name as long."""
FORBIDDEN_IN_IDS = ","


class EpisodeError(ClipNavError):
    """An episodes file is missing, malformed, or an episode id is unknown."""


def check_id(value: str) -> str:
    """``value`` if it can be an episode id (see the module docstring), else ValueError."""
    if not value.strip():
        raise ValueError("an episode id must not be empty")
    if value != value.strip():
        raise ValueError(f"an episode id must not start or end with a space: {value!r}")
    bad = sorted({c for c in value if c in FORBIDDEN_IN_IDS or not c.isprintable()})
    if bad:
        raise ValueError(f"an episode id must not contain {', '.join(map(repr, bad))}")
    size = len(value.encode("utf-8"))
    if size > MAX_ID_BYTES:
        raise ValueError(
            f"an episode id is at most {MAX_ID_BYTES} bytes (it names files), got {size}"
        )
    return value


def _not_blank(value: str) -> str:
    if not value.strip():
        raise ValueError("must not be empty")
    return value


EpisodeId = Annotated[str, AfterValidator(check_id)]
Text = Annotated[str, AfterValidator(_not_blank)]


class StartModel(Strict):
    x: Finite
    y: Finite
    yaw: Finite = 0.0


class GoalModel(Strict):
    object_id: Name | None = None
    category: Name | None = None
    room_id: Name | None = None
    position: Point3
    size: Size3 = [0.0, 0.0, 0.0]
    yaw: Finite = 0.0
    radius: Positive = DEFAULT_SUCCESS_RADIUS
    point: Point2


class EpisodeModel(Strict):
    id: EpisodeId
    scene: Name
    split: Name = "all"
    instruction: Text
    start: StartModel
    goal: GoalModel
    reference_path: Annotated[list[Point2], Field(min_length=1)]
    shortest_path_length: NonNegative
    extra: dict[str, str] = {}


class EpisodesFileModel(Strict):
    format: Literal["clipnav-episodes"]
    version: int = 1
    scene: Name | None = None
    episodes: list[EpisodeModel]


def check_episodes_json(data: Any, source: str) -> EpisodesFileModel:
    """``data`` (the parsed episodes file ``source``) checked whole; ``EpisodeError``
    names the file, the episode and the field."""
    check_header(
        data,
        EPISODES_FORMAT,
        EPISODES_VERSION,
        source=source,
        error=EpisodeError,
        what="clipnav episodes file",
    )
    item_of = items_named("episodes", "episode", data)
    return validate(EpisodesFileModel, data, source=source, error=EpisodeError, item_of=item_of)


def check_episode_json(data: Any, source: str = "episode") -> EpisodeModel:
    """One episode object checked alone (``Episode.from_json``)."""
    ident = data.get("id") if isinstance(data, dict) else None
    item = f"episode {ident!r}" if isinstance(ident, str) else ""
    return validate(
        EpisodeModel, data, source=source, error=EpisodeError, item_of=lambda loc: (item, loc)
    )
