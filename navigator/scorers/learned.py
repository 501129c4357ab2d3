"""A grounder trained here (``clipnav grounding-train``), loaded from its run directory
(:class:`~navigator.scorers.run_dir.RunDir`: model.json, model.pt, card.json and the
optional thresholds.json, each checked when read).

:func:`load_run_scorer` (``--clip-pretrained RUN``, through ``NavigatorFactory``) loads
it as a :class:`~navigator.scorers.clip.ClipScorer` named ``learned:<run>``, so that
results never pass it off as CLIP.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clipnav.navigator.scorers.run_dir import PER_OBJECT, THRESHOLD_FIELDS, RunDir, RunDirError
from clipnav.navigator.scorers.weights import weights_kind

if TYPE_CHECKING:
    from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer

MODEL_CONFIG = RunDir.MODEL_CONFIG
CHECKPOINT = RunDir.CHECKPOINT
CARD = RunDir.CARD
THRESHOLDS = RunDir.THRESHOLDS
LearnedRunError = RunDirError
"""A directory is not a usable grounder run (the run directory's error)."""

__all__ = [
    "CARD",
    "CHECKPOINT",
    "MODEL_CONFIG",
    "PER_OBJECT",
    "THRESHOLDS",
    "THRESHOLD_FIELDS",
    "LearnedRun",
    "LearnedRunError",
    "is_run_dir",
    "load_run",
    "load_run_scorer",
    "run_clip_config",
    "run_thresholds",
]


@dataclass(frozen=True)
class LearnedRun:
    """A run directory's files and what they say. thresholds: ClipNavConfig field ->
    value (empty when the run was never calibrated; ``ac_thresholds`` as sorted
    (object, threshold) pairs); card: card.json's contents."""

    directory: Path
    thresholds: dict[str, Any]
    card: dict[str, Any]

    @property
    def files(self) -> RunDir:
        return RunDir(self.directory)

    @property
    def model_config(self) -> Path:
        return self.files.model_config

    @property
    def checkpoint(self) -> Path:
        return self.files.checkpoint

    @property
    def name(self) -> str:
        return self.files.name


def is_run_dir(path: str | Path) -> bool:
    """Whether ``path`` names a grounder run directory (:func:`~.weights.weights_kind`)."""
    return weights_kind(path) == "run"


def load_run(directory: str | Path) -> LearnedRun:
    """Read a run directory, every file checked; RunDirError names what is missing or
    malformed (the file and the field) and how to make it."""
    run = RunDir(Path(directory).expanduser())
    run.check()
    raw = run.read_thresholds()
    thresholds: dict[str, Any] = {
        k: float(raw[k]) for k in THRESHOLD_FIELDS if raw.get(k) is not None
    }
    if PER_OBJECT in raw:
        thresholds[PER_OBJECT] = tuple(sorted((k, float(v)) for k, v in raw[PER_OBJECT].items()))
    return LearnedRun(run.path, thresholds, run.read_card())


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
