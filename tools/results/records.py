"""One results record: what one episode produced, as :class:`EpisodeRecord` and as one
line of ``episodes.jsonl``.

The line (:meth:`EpisodeRecord.to_json`)::

    {"version": 2,
     "scene": str, "episode_id": str, "split": str, "navigator": str,
     "status": "ok" | "failed",
     "error": str | None,                  # "Type: text" of the exception when failed
     "traceback": str,                     # failed only: the formatted traceback
     "instruction": str,                   # ok only
     "metrics": {...} | None,              # tools.results.metrics.episode_metrics when ok
     "stop_reason": str,                   # ok only: why the episode ended
     "stop": {"distance_to_target": m, "target_visible": bool, "success_radius": m},
                                           # ok only (tools.results.taxonomy.stop_block)
     "trajectory": [[x, y], ...],          # metres, world frame, start first
     "decisions": [{...}, ...],            # per-step navigator decisions (Decision.to_json)
     "timings": {"total_s": s, ...},       # seconds
     "seed": int,
     "episode_fingerprint": sha256 hex,    # of the episode's canonical JSON
     "scene_fingerprint": sha256 hex}      # of the scene's files (sim.scene.scene_fingerprint)

A line without ``version`` is version 1 (written before records carried fingerprints):
it reads the same, without fingerprints. A version from the future is refused by name.
Other keys are kept as they are (``extra``).
"""

from __future__ import annotations

import traceback as _traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.schema import (
    Finite,
    Name,
    NonNegative,
    Point2,
    Positive,
    Strict,
    StrictOpen,
    check_version,
    expect_object,
    problem,
    validate,
)
from pydantic import Field

if TYPE_CHECKING:
    from clipnav.tools.episodes.episode import Episode

RECORD_VERSION = 2
"""1: no version key, no fingerprints; 2: ``version``, ``episode_fingerprint``,
``scene_fingerprint``."""
Status = Literal["ok", "failed"]
STATUSES: tuple[str, ...] = ("ok", "failed")
EpisodeKey = tuple[str, str]
"""(scene name, episode id)."""
NEW_KEYS: tuple[str, ...] = ("version", "episode_fingerprint", "scene_fingerprint")
"""The keys version 2 added to a record."""
Hex = Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]


class ResultsError(ClipNavError):
    """A results directory is malformed, or belongs to a different run configuration."""


class StopModel(Strict):
    distance_to_target: NonNegative
    target_visible: bool
    success_radius: Positive


class RecordModel(StrictOpen):
    version: int = 1
    scene: Name
    episode_id: Name
    split: Name
    navigator: Name
    status: Status
    error: str | None
    traceback: str | None = None
    instruction: str | None = None
    metrics: dict[str, Finite | bool | None] | None
    stop_reason: str | None = None
    stop: StopModel | None = None
    trajectory: list[Point2]
    decisions: list[dict[str, Any]]
    timings: dict[str, Finite]
    seed: Annotated[int, Field(ge=0)]
    episode_fingerprint: Hex | None = None
    scene_fingerprint: Hex | None = None


@dataclass(frozen=True)
class EpisodeRecord:
    """What one episode produced (see the module docstring); build one with :meth:`ok`
    or :meth:`failed`, read one with :meth:`from_json`."""

    scene: str
    episode_id: str
    split: str
    navigator: str
    status: Status
    seed: int
    error: str | None = None
    traceback: str | None = None
    instruction: str | None = None
    metrics: Mapping[str, Any] | None = None
    """metric name -> value (floats; ``success`` 1.0 or 0.0)"""
    stop_reason: str | None = None
    stop: Mapping[str, Any] | None = None
    trajectory: Sequence[Sequence[float]] = ()
    decisions: Sequence[Mapping[str, Any]] = ()
    timings: Mapping[str, float] = field(default_factory=dict)
    episode_fingerprint: str | None = None
    scene_fingerprint: str | None = None
    version: int = RECORD_VERSION
    extra: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def ok(
        cls,
        episode: Episode,
        *,
        navigator: str,
        seed: int,
        metrics: Mapping[str, float],
        stop_reason: str,
        stop: Mapping[str, Any],
        trajectory: Sequence[Sequence[float]] | np.ndarray,
        decisions: Sequence[Mapping[str, Any]],
        timings: Mapping[str, float],
    ) -> EpisodeRecord:
        """The record of an episode that ran to its end; ``trajectory`` (K, 2) metres is
        rounded to 0.1 mm, the episode's fingerprint stored."""
        return cls(
            scene=episode.scene,
            episode_id=episode.id,
            split=episode.split,
            navigator=navigator,
            status="ok",
            seed=int(seed),
            instruction=episode.instruction,
            metrics={k: float(v) for k, v in metrics.items()},
            stop_reason=stop_reason,
            stop=dict(stop),
            trajectory=[[round(float(x), 4), round(float(y), 4)] for x, y in trajectory],
            decisions=list(decisions),
            timings=dict(timings),
            episode_fingerprint=episode.fingerprint,
        )

    @classmethod
    def failed(
        cls,
        episode: Episode,
        *,
        navigator: str,
        seed: int,
        error: BaseException,
        timings: Mapping[str, float] | None = None,
    ) -> EpisodeRecord:
        """The record of an episode that raised: the exception's text and traceback."""
        return cls.failure(
            scene=episode.scene,
            episode_id=episode.id,
            split=episode.split,
            navigator=navigator,
            seed=seed,
            error=error,
            timings=timings,
            episode_fingerprint=episode.fingerprint,
        )

    @classmethod
    def failure(
        cls,
        *,
        scene: str,
        episode_id: str,
        split: str,
        navigator: str,
        seed: int,
        error: BaseException,
        timings: Mapping[str, float] | None = None,
        trajectory: Sequence[Sequence[float]] = (),
        decisions: Sequence[Mapping[str, Any]] = (),
        episode_fingerprint: str | None = None,
    ) -> EpisodeRecord:
        """:meth:`failed` for an episode known by its scene, id and split only."""
        return cls(
            scene=scene,
            episode_id=episode_id,
            split=split,
            navigator=navigator,
            status="failed",
            seed=int(seed),
            error=f"{type(error).__name__}: {error}",
            traceback="".join(_traceback.format_exception(type(error), error, error.__traceback__)),
            trajectory=[list(p) for p in trajectory],
            decisions=list(decisions),
            timings=dict(timings or {}),
            episode_fingerprint=episode_fingerprint,
        )

    @property
    def key(self) -> EpisodeKey:
        return (self.scene, self.episode_id)

    def with_scene_fingerprint(self, fingerprint: str) -> EpisodeRecord:
        return replace(self, scene_fingerprint=fingerprint)

    def to_json(self) -> dict[str, Any]:
        """The line's JSON object: the keys of the module docstring, a key whose value is
        None left out where the record's kind has no such key (traceback of an ok
        record, instruction / stop of a failed one)."""
        out: dict[str, Any] = {"version": self.version} if self.version > 1 else {}
        out.update(scene=self.scene, episode_id=self.episode_id, split=self.split)
        out.update(navigator=self.navigator, status=self.status, error=self.error)
        for key in ("traceback", "instruction"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out["metrics"] = None if self.metrics is None else dict(self.metrics)
        for key in ("stop_reason", "stop"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out.update(trajectory=[list(p) for p in self.trajectory], decisions=list(self.decisions))
        out.update(timings=dict(self.timings), seed=self.seed)
        for key in ("episode_fingerprint", "scene_fingerprint"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        out.update({k: v for k, v in self.extra.items() if k not in out})
        return out

    @classmethod
    def from_json(cls, data: Any, source: str = "record") -> EpisodeRecord:
        """A record read back, checked strictly; ResultsError names ``source`` (the file
        and line), the episode and the field."""
        expect_object(data, source, ResultsError, "results record")
        version = check_version(data, RECORD_VERSION, source=source, error=ResultsError)
        ident = data.get("episode_id")
        item = f"episode {ident!r}" if isinstance(ident, str) else ""
        m = validate(
            RecordModel, data, source=source, error=ResultsError, item_of=lambda loc: (item, loc)
        )
        if m.status == "ok" and m.metrics is None:
            raise ResultsError(problem(source, item, "metrics", "an ok record needs metrics"))
        if m.status == "failed" and m.error is None:
            raise ResultsError(problem(source, item, "error", "a failed record needs its error"))
        known = {f.name for f in fields(cls)} - {"extra"}
        return cls(
            scene=m.scene,
            episode_id=m.episode_id,
            split=m.split,
            navigator=m.navigator,
            status=m.status,
            seed=m.seed,
            error=m.error,
            traceback=m.traceback,
            instruction=m.instruction,
            metrics=m.metrics,
            stop_reason=m.stop_reason,
            stop=None if m.stop is None else dict(data["stop"]),
            trajectory=data["trajectory"],
            decisions=data["decisions"],
            timings=dict(m.timings),
            episode_fingerprint=m.episode_fingerprint,
            scene_fingerprint=m.scene_fingerprint,
            version=version,
            extra={k: v for k, v in data.items() if k not in known},
        )


def as_record(record: EpisodeRecord | Mapping[str, Any]) -> EpisodeRecord:
    """``record`` itself, or the EpisodeRecord of a record's JSON object."""
    return record if isinstance(record, EpisodeRecord) else EpisodeRecord.from_json(record)
