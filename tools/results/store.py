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

Each line of ``episodes.jsonl`` is a record::

    {"scene": str, "episode_id": str, "split": str, "navigator": str,
     "status": "ok" | "failed",
     "error": str | None,                 # exception text when failed
     "traceback": str | None,             # optional; formatted traceback when failed
     "metrics": {...} | None,             # tools.metrics.episode_metrics(...) when ok
     "trajectory": [[x, y], ...],         # metres, world frame, start first
     "decisions": [{...}, ...],           # per-step navigator decisions (free form)
     "timings": {"total_s": float, ...},  # seconds
     "seed": int}

Extra keys are kept. An episode's key is ``(scene, episode_id)``. A line is committed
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
import traceback as _traceback
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError

logger = logging.getLogger(__name__)

RUN_FORMAT = "clipnav-run"
RUN_VERSION = 1
RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"
DEFAULT_IGNORED_KEYS: tuple[str, ...] = ("progress", "workers", "out", "trace", "machine")
"""Config keys (dotted paths) that do not affect results and may change on resume
(``machine``: the CPU and why a precision was chosen; the precision itself is in
``navigator``)."""

REQUIRED_KEYS: tuple[str, ...] = (
    "scene",
    "episode_id",
    "split",
    "navigator",
    "status",
    "error",
    "metrics",
    "trajectory",
    "decisions",
    "timings",
    "seed",
)
STATUSES: tuple[str, ...] = ("ok", "failed")

EpisodeKey = tuple[str, str]
"""(scene name, episode id)."""


class ResultsError(ClipNavError):
    """A results directory is malformed, or belongs to a different run configuration."""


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


def episode_key(record: Mapping[str, Any]) -> EpisodeKey:
    return (str(record["scene"]), str(record["episode_id"]))


def validate_record(record: Mapping[str, Any]) -> None:
    """Raise :class:`ResultsError` unless ``record`` follows the schema above."""
    missing = [k for k in REQUIRED_KEYS if k not in record]
    if missing:
        raise ResultsError(f"record lacks keys {missing}; required keys: {list(REQUIRED_KEYS)}")
    for key in ("scene", "episode_id", "split", "navigator"):
        if not isinstance(record[key], str) or not record[key]:
            raise ResultsError(f"record[{key!r}] must be a non-empty string, got {record[key]!r}")
    status = record["status"]
    if status not in STATUSES:
        raise ResultsError(f"record['status'] must be one of {list(STATUSES)}, got {status!r}")
    if status == "ok" and not isinstance(record["metrics"], Mapping):
        raise ResultsError(f"ok record {episode_key(record)} needs a metrics dict")
    if status == "failed" and not isinstance(record["error"], str):
        raise ResultsError(f"failed record {episode_key(record)} needs the error text")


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
    """A ``status: "failed"`` record carrying the exception text and its traceback."""
    return {
        "scene": scene,
        "episode_id": episode_id,
        "split": split,
        "navigator": navigator,
        "status": "failed",
        "error": f"{type(error).__name__}: {error}",
        "traceback": "".join(_traceback.format_exception(type(error), error, error.__traceback__)),
        "metrics": None,
        "trajectory": [list(p) for p in trajectory],
        "decisions": list(decisions),
        "timings": dict(timings or {}),
        "seed": int(seed),
    }


def _read_lines(path: Path) -> tuple[list[dict[str, Any]], int, int]:
    """Parse committed lines; returns (records, bytes committed, bytes of partial tail)."""
    if not path.exists():
        return [], 0, 0
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1  # committed prefix: up to and including the last newline
    records = []
    for lineno, line in enumerate(data[:end].splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ResultsError(
                f"{path}:{lineno} is not valid JSON ({exc}); only the last line may be partial, "
                "so this file was edited or corrupted"
            ) from exc
        if not isinstance(rec, dict):
            raise ResultsError(f"{path}:{lineno} is not a JSON object")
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
    """The parsed ``run.json`` of a results directory."""
    path = Path(directory) / RUN_FILE
    if not path.exists():
        raise ResultsError(f"{path} does not exist; is {directory} a clipnav results directory?")
    try:
        run = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path} is not valid JSON: {exc}") from exc
    if not isinstance(run, dict) or run.get("format") != RUN_FORMAT:
        raise ResultsError(f"{path} is not a {RUN_FORMAT!r} file")
    return run


def read_records(directory: Path) -> list[dict[str, Any]]:
    """Read-only: the latest record per episode; a partial last line is skipped, not cut."""
    path = Path(directory) / EPISODES_FILE
    records, _, partial = _read_lines(path)
    if partial:
        logger.warning("%s: ignoring a partial last line (%d bytes)", path, partial)
    return list(_latest_per_key(records).values())


def _write_json_atomic(path: Path, value: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(json.dumps(value, indent=2, sort_keys=True, default=_to_json_value) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class ResultsStore:
    """Append-only, resumable record of one evaluation run in ``directory``.

    Opening a new directory writes ``run.json``; opening one whose config matches resumes
    it; a different config raises :class:`ResultsError`. ``done_ids()`` is what the runner
    skips: ok episodes, plus failed ones unless ``retry_failed``. Appends are thread-safe.
    """

    def __init__(
        self,
        directory: Path,
        run_config: Mapping[str, Any],
        *,
        retry_failed: bool = False,
        ignored_keys: Sequence[str] = DEFAULT_IGNORED_KEYS,
    ) -> None:
        self.directory = Path(directory)
        self.retry_failed = retry_failed
        self.ignored_keys = tuple(ignored_keys)
        try:
            self.config: dict[str, Any] = json.loads(canonical_json(run_config))
        except (TypeError, ValueError) as exc:
            raise ResultsError(f"run config must be JSON serialisable without NaN: {exc}") from exc
        self.fingerprint = fingerprint(self.config, self.ignored_keys)
        self._lock = threading.Lock()
        self.directory.mkdir(parents=True, exist_ok=True)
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
            _write_json_atomic(
                self.run_path,
                {
                    "format": RUN_FORMAT,
                    "version": RUN_VERSION,
                    "config": self.config,
                    "fingerprint": self.fingerprint,
                    "ignored_keys": list(self.ignored_keys),
                    "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                },
            )
            return
        old = read_run(self.directory).get("config", {})
        if fingerprint(old, self.ignored_keys) != self.fingerprint:
            diff = "\n  ".join(config_diff(old, self.config, self.ignored_keys))
            raise ResultsError(
                f"{self.directory} holds results of a different run configuration "
                f"(ignored keys: {list(self.ignored_keys)}); differing keys (stored -> new):\n"
                f"  {diff}\n"
                "Pick another --out directory, or rerun with the stored configuration to resume."
            )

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
        for rec in records:
            validate_record(rec)
        return records

    def append(self, record: Mapping[str, Any]) -> None:
        """Validate and durably append one finished episode (write + flush + fsync)."""
        validate_record(record)
        key = episode_key(record)
        line = canonical_json(dict(record)) + "\n"
        with self._lock:
            previous = self._latest.get(key)
            if previous is not None and previous["status"] == "ok":
                raise ResultsError(
                    f"episode {key} already has an ok record in {self.episodes_path}; "
                    "the runner should skip done_ids()"
                )
            with open(self.episodes_path, "a", encoding="utf-8") as f:
                f.write(line)
                f.flush()
                os.fsync(f.fileno())
            self._latest.pop(key, None)
            self._latest[key] = json.loads(line)

    def records(self) -> list[dict[str, Any]]:
        """All records, the latest per episode key, in the order they were written."""
        return list(self._latest.values())

    def ok_records(self) -> list[dict[str, Any]]:
        return [r for r in self._latest.values() if r["status"] == "ok"]

    def done_ids(self) -> set[EpisodeKey]:
        """Episode keys the runner should skip: ok ones, and failed ones unless retrying."""
        return {
            k
            for k, r in self._latest.items()
            if r["status"] == "ok" or (r["status"] == "failed" and not self.retry_failed)
        }

    def counts(self) -> dict[str, int]:
        """``{"ok": n, "failed": m}`` over the latest record per episode."""
        ok = len(self.ok_records())
        return {"ok": ok, "failed": len(self._latest) - ok}
