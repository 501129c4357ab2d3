"""Resumable results store: ``run.json`` (what was run) + ``episodes.jsonl`` (what finished).

Layout of a results directory::

    DIR/run.json        {"format": "clipnav-run", "version": 1, "config": {...},
                         "fingerprint": sha256 hex, "ignored_keys": [...], "created": ISO time}
    DIR/episodes.jsonl  one JSON record a line, appended as each episode finishes

``config`` is the run configuration (navigator name and its full config, scorer, seed,
episode source, ...). ``fingerprint`` is the sha256 of its canonical JSON (sorted keys, no
spaces) after removing ``ignored_keys`` (dotted paths such as ``workers`` or
``trace.every``: settings that do not change results). Re-opening a directory with a
config whose fingerprint matches resumes the run; any other config is refused.

Each line of ``episodes.jsonl`` is one :class:`~tools.results.records.EpisodeRecord`
(its module docstring has the keys), checked strictly when the file is read.
An episode's key is ``(scene, episode_id)``. A line is committed
once its newline is on disk: each append is one ``write`` + ``flush`` + ``os.fsync``, so a
killed run loses at most the episode in flight; a last line without its newline (killed
mid-write) is ignored and truncated away on resume, with a logged warning.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import logging
import os
import threading
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from clipnav.sim.schema import Strict, check_header, read_json, validate
from clipnav.tools.results.durable import append_line, write_json_atomic
from clipnav.tools.results.records import (
    STATUSES,
    EpisodeKey,
    EpisodeRecord,
    ResultsError,
    as_record,
)
from pydantic import Field

logger = logging.getLogger(__name__)

RUN_FORMAT = "clipnav-run"
RUN_VERSION = 1
RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"
DEFAULT_IGNORED_KEYS: tuple[str, ...] = ("progress", "workers", "out", "trace", "machine")
"""Config keys (dotted paths) that do not affect results and may change on resume
(``machine``: the CPU and why a precision was chosen; the precision itself is in
``navigator``)."""

__all__ = ["STATUSES", "EpisodeKey", "ResultsError", "ResultsStore", "read_records", "read_run"]


class RunModel(Strict):
    """``run.json``."""

    format: Literal["clipnav-run"]
    version: int = 1
    config: dict[str, Any]
    fingerprint: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    ignored_keys: list[str]
    created: str


def _to_json_value(value: Any) -> Any:
    """``json.dumps`` hook: numpy arrays and scalars, tuples-as-lists, Paths as strings."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable: {value!r}")


def canonical_json(value: Any) -> str:
    """Canonical JSON text: sorted keys, no whitespace, no NaN (raises ValueError)."""
    return json.dumps(
        value,
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=False,
        allow_nan=False,
        default=_to_json_value,
    )


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; lists and scalars are leaves."""
    if isinstance(value, Mapping) and value:
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: value}


def _is_ignored(key: str, ignored: Iterable[str]) -> bool:
    return any(key == ig or key.startswith(ig + ".") for ig in ignored)


def _relevant(config: Mapping[str, Any], ignored: Sequence[str]) -> dict[str, Any]:
    return {k: v for k, v in _flatten(config).items() if not _is_ignored(k, ignored)}


def fingerprint(
    config: Mapping[str, Any], ignored_keys: Sequence[str] = DEFAULT_IGNORED_KEYS
) -> str:
    """sha256 hex of the canonical JSON of ``config`` without ``ignored_keys``."""
    relevant = _relevant(json.loads(canonical_json(config)), ignored_keys)
    return hashlib.sha256(canonical_json(relevant).encode("utf-8")).hexdigest()


def config_diff(
    old: Mapping[str, Any], new: Mapping[str, Any], ignored_keys: Sequence[str]
) -> list[str]:
    """Lines ``key: old -> new`` for every dotted key whose value differs (ignored skipped)."""
    a = _relevant(json.loads(canonical_json(old)), ignored_keys)
    b = _relevant(json.loads(canonical_json(new)), ignored_keys)

    def show(d: Mapping[str, Any], key: str) -> str:
        return json.dumps(d[key]) if key in d else "<absent>"

    return [
        f"{key}: {show(a, key)} -> {show(b, key)}"
        for key in sorted(set(a) | set(b))
        if key not in a or key not in b or a[key] != b[key]
    ]


def episode_key(record: EpisodeRecord | Mapping[str, Any]) -> EpisodeKey:
    if isinstance(record, EpisodeRecord):
        return record.key
    return (str(record["scene"]), str(record["episode_id"]))


def validate_record(record: Mapping[str, Any], source: str = "record") -> EpisodeRecord:
    """The record checked strictly (:meth:`EpisodeRecord.from_json`); ResultsError if not."""
    return EpisodeRecord.from_json(record, source)


def failed_record(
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
) -> dict[str, Any]:
    """A ``status: "failed"`` record's JSON (:meth:`EpisodeRecord.failure`)."""
    return EpisodeRecord.failure(
        scene=scene,
        episode_id=episode_id,
        split=split,
        navigator=navigator,
        seed=seed,
        error=error,
        timings=timings,
        trajectory=trajectory,
        decisions=decisions,
    ).to_json()


def _read_lines(path: Path) -> tuple[list[dict[str, Any]], int, int]:
    """Parse committed lines; returns (records, bytes committed, bytes of partial tail)."""
    if not path.exists():
        return [], 0, 0
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ResultsError(f"cannot read {path}: {exc.strerror or exc}") from None
    end = data.rfind(b"\n") + 1  # committed prefix: up to and including the last newline
    records = []
    for lineno, line in enumerate(data[:end].splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except ValueError as exc:  # JSONDecodeError, or bytes that are not UTF-8
            raise ResultsError(
                f"{path}:{lineno} is not valid JSON ({exc}); only the last line may be partial, "
                "so this file was edited or corrupted"
            ) from None
        validate_record(rec, f"{path}:{lineno}")
        records.append(rec)
    return records, end, len(data) - end


def _latest_per_key(records: Iterable[dict[str, Any]]) -> dict[EpisodeKey, dict[str, Any]]:
    """The last record of each episode key wins (a retried failure replaces the failure)."""
    latest: dict[EpisodeKey, dict[str, Any]] = {}
    for rec in records:
        key = episode_key(rec)
        latest.pop(key, None)  # re-insert so order follows the latest line
        latest[key] = rec
    return latest


def read_run(directory: Path) -> dict[str, Any]:
    """The parsed ``run.json`` of a results directory, checked (:class:`RunModel`)."""
    path = Path(directory) / RUN_FILE
    if not path.exists():
        raise ResultsError(f"{path} does not exist; is {directory} a clipnav results directory?")
    run = read_json(path, ResultsError, "run.json")
    what = f"{RUN_FORMAT!r} file"
    check_header(run, RUN_FORMAT, RUN_VERSION, source=path, error=ResultsError, what=what)
    validate(RunModel, run, source=path, error=ResultsError)
    return dict(run)


def read_records(directory: Path) -> list[dict[str, Any]]:
    """Read-only: the latest record per episode, each checked; a partial last line is
    skipped, not cut."""
    path = Path(directory) / EPISODES_FILE
    records, _, partial = _read_lines(path)
    if partial:
        logger.warning("%s: ignoring a partial last line (%d bytes)", path, partial)
    return list(_latest_per_key(records).values())


def read_episode_records(directory: Path) -> list[EpisodeRecord]:
    """:func:`read_records` as :class:`EpisodeRecord` s."""
    return [EpisodeRecord.from_json(r) for r in read_records(directory)]


class ResultsStore:
    """Append-only, resumable record of one evaluation run in ``directory``.

    Opening a new directory writes ``run.json``; opening one whose config matches resumes
    it; a different config raises :class:`ResultsError`. ``done_ids()`` is what the runner
    skips: ok episodes, plus failed ones unless ``retry_failed``; ``rerun`` keys (changed
    episodes) are neither done nor refused a second ok record. Appends are thread-safe.
    """

    def __init__(
        self,
        directory: Path,
        run_config: Mapping[str, Any],
        *,
        retry_failed: bool = False,
        ignored_keys: Sequence[str] = DEFAULT_IGNORED_KEYS,
        rerun: Iterable[EpisodeKey] = (),
    ) -> None:
        self.directory = Path(directory)
        self.retry_failed = retry_failed
        self.ignored_keys = tuple(ignored_keys)
        self.rerun: set[EpisodeKey] = set(rerun)
        try:
            self.config: dict[str, Any] = json.loads(canonical_json(run_config))
        except (TypeError, ValueError) as exc:
            raise ResultsError(f"run config must be JSON serialisable without NaN: {exc}") from exc
        self.fingerprint = fingerprint(self.config, self.ignored_keys)
        self._lock = threading.Lock()
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultsError(f"cannot make {self.directory}: {exc.strerror or exc}") from None
        self._open_run()
        self._latest = _latest_per_key(self._load_episodes())

    @property
    def run_path(self) -> Path:
        return self.directory / RUN_FILE

    @property
    def episodes_path(self) -> Path:
        return self.directory / EPISODES_FILE

    def _open_run(self) -> None:
        if not self.run_path.exists():
            if self.episodes_path.exists() and self.episodes_path.stat().st_size > 0:
                raise ResultsError(
                    f"{self.episodes_path} exists but {self.run_path} does not, so it is "
                    "unknown which run produced it; pick another --out directory"
                )
            write_json_atomic(
                self.run_path,
                {
                    "format": RUN_FORMAT,
                    "version": RUN_VERSION,
                    "config": self.config,
                    "fingerprint": self.fingerprint,
                    "ignored_keys": list(self.ignored_keys),
                    "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                },
                _to_json_value,
            )
            return
        check_same_config(self.directory, self.config, self.ignored_keys)

    def _load_episodes(self) -> list[dict[str, Any]]:
        records, committed, partial = _read_lines(self.episodes_path)
        if partial:
            logger.warning(
                "%s: dropping a partial last line (%d bytes) left by an interrupted run; "
                "that episode will be run again",
                self.episodes_path,
                partial,
            )
            with open(self.episodes_path, "r+b") as f:
                f.truncate(committed)
                f.flush()
                os.fsync(f.fileno())
        return records

    def append(self, record: EpisodeRecord | Mapping[str, Any]) -> None:
        """Validate and durably append one finished episode (write + flush + fsync)."""
        raw = record.to_json() if isinstance(record, EpisodeRecord) else dict(record)
        try:
            value = json.loads(canonical_json(raw))  # numpy values as JSON; no NaN
        except (TypeError, ValueError) as exc:
            raise ResultsError(
                f"record {episode_key(raw)} is not JSON without NaN: {exc}"
            ) from None
        validate_record(value)
        key = episode_key(value)
        line = canonical_json(value) + "\n"
        with self._lock:
            previous = self._latest.get(key)
            if previous is not None and previous["status"] == "ok" and key not in self.rerun:
                raise ResultsError(
                    f"episode {key} already has an ok record in {self.episodes_path}; "
                    "the runner should skip done_ids()"
                )
            append_line(self.episodes_path, line)
            self.rerun.discard(key)
            self._latest.pop(key, None)
            self._latest[key] = json.loads(line)

    def records(self) -> list[dict[str, Any]]:
        """All records, the latest per episode key, in the order they were written."""
        return list(self._latest.values())

    def episode_records(self) -> list[EpisodeRecord]:
        """:meth:`records` as :class:`EpisodeRecord` s."""
        return [as_record(r) for r in self._latest.values()]

    def ok_records(self) -> list[dict[str, Any]]:
        return [r for r in self._latest.values() if r["status"] == "ok"]

    def done_ids(self) -> set[EpisodeKey]:
        """Episode keys the runner should skip: ok ones, and failed ones unless retrying;
        never a key to rerun."""
        return {
            k
            for k, r in self._latest.items()
            if k not in self.rerun
            and (r["status"] == "ok" or (r["status"] == "failed" and not self.retry_failed))
        }

    def counts(self) -> dict[str, int]:
        """``{"ok": n, "failed": m}`` over the latest record per episode."""
        ok = len(self.ok_records())
        return {"ok": ok, "failed": len(self._latest) - ok}


def check_same_config(
    directory: Path, config: Mapping[str, Any], ignored_keys: Sequence[str] = DEFAULT_IGNORED_KEYS
) -> None:
    """ResultsError unless ``directory``'s run.json holds ``config`` (ignored keys aside)."""
    old = read_run(directory).get("config", {})
    if fingerprint(old, ignored_keys) != fingerprint(config, ignored_keys):
        diff = "; ".join(config_diff(old, config, ignored_keys))
        raise ResultsError(
            f"{directory} holds results of a different run configuration "
            f"(ignored keys: {list(ignored_keys)}); differing keys (stored -> new): {diff}. "
            "Pick another --out directory, or rerun with the stored configuration to resume."
        )
