"""A grounder trained here (``clipnav grounding-train``), loaded from its run directory.

    RUN/model.json       open_clip model config
    RUN/model.pt         open_clip-loadable state dict
    RUN/card.json        what it was trained on (data, steps, validation numbers)
    RUN/thresholds.json  navigation thresholds chosen for it on seen-style training
                         scenes (``clipnav grounding-calibrate``); optional

:func:`load_run_scorer` (``--clip-pretrained RUN``, through ``NavigatorFactory``) loads
it as a :class:`~navigator.scorers.clip.ClipScorer` named ``learned:<run>``, so that
results never pass it off as CLIP.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clipnav.navigator.scorers.base import ScorerError

if TYPE_CHECKING:
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer

MODEL_CONFIG = "model.json"
CHECKPOINT = "model.pt"
CARD = "card.json"
THRESHOLDS = "thresholds.json"
THRESHOLD_FIELDS: tuple[str, ...] = (
    "kgs_threshold",
    "ac_threshold",
    "sgs_threshold",
    "stop_threshold",
)
"""The ClipNavConfig fields a run may store, one number each."""
PER_OBJECT = "ac_thresholds"
"""ClipNavConfig's per-object activity thresholds, stored as {object: threshold}; used with
--object-thresholds, and never with an explicit --ac-threshold."""


class LearnedRunError(ScorerError):
    """A directory is not a usable grounder run."""


@dataclass(frozen=True)
class LearnedRun:
    """A run directory's files and what they say. thresholds: ClipNavConfig field ->
    value (empty when the run was never calibrated; ``ac_thresholds`` as sorted
    (object, threshold) pairs); card: card.json's contents."""

    directory: Path
    thresholds: dict[str, Any]
    card: dict[str, Any]

    @property
    def model_config(self) -> Path:
        return self.directory / MODEL_CONFIG

    @property
    def checkpoint(self) -> Path:
        return self.directory / CHECKPOINT

    @property
    def name(self) -> str:
        return f"learned:{self.directory.name}"


def is_run_dir(path: str | Path) -> bool:
    return Path(path).expanduser().is_dir()


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, json.JSONDecodeError) as exc:
        raise LearnedRunError(f"{path} is unreadable: {exc}") from None


def load_run(directory: str | Path) -> LearnedRun:
    """Read a run directory; LearnedRunError names what is missing and how to make it."""
    d = Path(directory).expanduser()
    missing = [f for f in (MODEL_CONFIG, CHECKPOINT) if not (d / f).is_file()]
    if missing:
        raise LearnedRunError(
            f"{d} is not a grounder run: it lacks {', '.join(missing)}. Train one with "
            "`clipnav grounding-train --data DATA --out RUN`"
        )
    thresholds: dict[str, Any] = {}
    if (d / THRESHOLDS).is_file():
        raw = _read_json(d / THRESHOLDS)
        try:
            thresholds = {k: float(raw[k]) for k in THRESHOLD_FIELDS if k in raw}
            if PER_OBJECT in raw:
                table = dict(raw[PER_OBJECT])
                thresholds[PER_OBJECT] = tuple(sorted((str(k), float(v)) for k, v in table.items()))
        except (TypeError, ValueError) as exc:
            raise LearnedRunError(f"{d / THRESHOLDS} has a malformed threshold: {exc}") from None
    card = _read_json(d / CARD) if (d / CARD).is_file() else {}
    return LearnedRun(d, thresholds, card)


def run_clip_config(config: ClipConfig) -> tuple[ClipConfig, LearnedRun]:
    """``config`` with model_name and pretrained pointing at the run's files."""
    if config.pretrained is None:
        raise LearnedRunError("no run directory given")
    run = load_run(config.pretrained)
    return replace(config, model_name=str(run.model_config), pretrained=str(run.checkpoint)), run


def load_run_scorer(config: ClipConfig) -> ClipScorer:
    """The CLIP scorer of a run directory (``config.pretrained``), named ``learned:<run>``."""
    from clipnav.navigator.scorers.clip import ClipScorer, ClipWeightsError

    resolved, run = run_clip_config(config)
    try:
        scorer = ClipScorer.load(resolved)
    except ClipWeightsError as exc:
        cause = str(exc.__cause__ or exc).strip().splitlines()
        detail = next((ln.strip() for ln in cause if "mismatch" in ln or "Missing" in ln), "")
        raise LearnedRunError(
            f"{run.checkpoint} does not fit the architecture in {run.model_config} (a "
            f"checkpoint of another model?): {detail or cause[0][:300]}"
        ) from exc
    scorer.name = run.name
    return scorer


def run_thresholds(pretrained: str | None) -> dict[str, Any]:
    """The stored thresholds when ``pretrained`` is a run directory, else {}."""
    if pretrained is None or not is_run_dir(pretrained):
        return {}
    return load_run(pretrained).thresholds
