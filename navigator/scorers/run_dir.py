"""A grounder run directory (``clipnav grounding-train``): its files, their formats and
their schemas, in one place for training, calibration and the learned scorer.

    RUN/model.json       open_clip model config
    RUN/model.pt         open_clip-loadable state dict (tensors only)
    RUN/state.pt         training state for resuming: tensors and plain values only, read
                         with ``torch.load(weights_only=True)`` (nothing in it is run)
    RUN/card.json        {"format": "clipnav-grounder", "version": 1, "kind": "learned",
                         data, steps, wall time, validation numbers, ...}
    RUN/thresholds.json  navigation thresholds chosen for it (``grounding-calibrate``);
                         optional: {"kgs_threshold", "ac_threshold", "sgs_threshold",
                         "candidate_threshold", "stop_threshold" (``stop-calibrate``):
                         numbers in [0, 1],
                         "ac_thresholds": {object: number in [0, 1]},
                         "precision": the inference precision calibration scored at, ...}
    RUN/loss.png         the loss curve

A card without ``version`` is version 1; a card of another format, or a version from the
future, is refused by name. Every JSON file is checked strictly when read and before it
is written (:mod:`sim.schema`); a RunDirError names the file and the field.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from clipnav.navigator.scorers.base import ScorerError
from clipnav.sim.schema import (
    Name,
    StrictOpen,
    Unit,
    check_header,
    expect_object,
    read_json,
    validate,
)
from pydantic import Field

RUN_FORMAT = "clipnav-grounder"
RUN_VERSION = 1
THRESHOLD_FIELDS: tuple[str, ...] = (
    "kgs_threshold",
    "ac_threshold",
    "sgs_threshold",
    "candidate_threshold",
    "stop_threshold",
)
"""The ClipNavConfig fields a run may store, one number each."""
STATE_KEYS: tuple[str, ...] = ("settings", "model", "optimizer", "state")
"""What a training state holds (tools.grounding.train)."""
PER_OBJECT = "ac_thresholds"
"""ClipNavConfig's per-object activity thresholds, stored as {object: threshold}."""

Count = Annotated[int, Field(gt=0)]


class RunDirError(ScorerError):
    """A directory is not a usable grounder run, or one of its files is malformed."""


class VisionModel(StrictOpen):
    image_size: Count | list[Count] | None = None
    layers: Count | list[Count] | None = None
    width: Count | None = None
    patch_size: Count | None = None
    head_width: Count | None = None


class TextModel(StrictOpen):
    context_length: Count | None = None
    vocab_size: Count | None = None
    width: Count | None = None
    heads: Count | None = None
    layers: Count | None = None


class ModelConfigModel(StrictOpen):
    """``model.json``: what open_clip needs to build the architecture."""

    embed_dim: Count
    vision_cfg: VisionModel
    text_cfg: TextModel


class CardModel(StrictOpen):
    format: Literal["clipnav-grounder"]
    version: int = 1
    kind: Literal["learned"] = "learned"
    model: Name | None = None
    data: str | None = None
    data_scenes: list[str] = []
    steps: Annotated[int, Field(ge=0)] | None = None


class ThresholdsModel(StrictOpen):
    kgs_threshold: Unit | None = None
    ac_threshold: Unit | None = None
    sgs_threshold: Unit | None = None
    candidate_threshold: Unit | None = None
    stop_threshold: Unit | None = None
    ac_thresholds: dict[Name, Unit] = {}
    precision: Literal["fp32", "bf16", "int8"] | None = None  # what calibration scored at


def check_model_config(data: Any, source: str | Path) -> dict[str, Any]:
    """An open_clip model config (``model.json``) checked; RunDirError names the field."""
    expect_object(data, source, RunDirError, "open_clip model config")
    validate(ModelConfigModel, data, source=source, error=RunDirError)
    return dict(data)


@dataclass(frozen=True)
class RunDir:
    """The files of a grounder run directory (see the module docstring)."""

    path: Path

    MODEL_CONFIG = "model.json"
    CHECKPOINT = "model.pt"
    STATE = "state.pt"
    CARD = "card.json"
    THRESHOLDS = "thresholds.json"
    LOSS = "loss.png"

    @property
    def model_config(self) -> Path:
        return self.path / self.MODEL_CONFIG

    @property
    def checkpoint(self) -> Path:
        return self.path / self.CHECKPOINT

    @property
    def state(self) -> Path:
        return self.path / self.STATE

    @property
    def card(self) -> Path:
        return self.path / self.CARD

    @property
    def thresholds(self) -> Path:
        return self.path / self.THRESHOLDS

    @property
    def loss_plot(self) -> Path:
        return self.path / self.LOSS

    @property
    def name(self) -> str:
        """How results name its scorer: ``learned:<run>``."""
        return f"learned:{self.path.name}"

    def check(self) -> None:
        """RunDirError unless the model's files are there and its JSON files are sound."""
        missing = [f.name for f in (self.model_config, self.checkpoint) if not f.is_file()]
        if missing:
            raise RunDirError(
                f"{self.path} is not a grounder run: it lacks {', '.join(missing)}. Train one "
                "with `clipnav grounding-train --data DATA --out RUN`"
            )
        self.read_model_config()
        self.read_card()
        self.read_thresholds()

    def read_model_config(self) -> dict[str, Any]:
        data = read_json(self.model_config, RunDirError, "model config")
        return check_model_config(data, self.model_config)

    def read_card(self) -> dict[str, Any]:
        """card.json's contents, checked; {} when the run has none."""
        if not self.card.is_file():
            return {}
        return _check_card(read_json(self.card, RunDirError, "card"), self.card)

    def read_thresholds(self) -> dict[str, Any]:
        """thresholds.json's contents, checked; {} when the run was never calibrated."""
        if not self.thresholds.is_file():
            return {}
        data = read_json(self.thresholds, RunDirError, "thresholds file")
        expect_object(data, self.thresholds, RunDirError, "thresholds file")
        validate(ThresholdsModel, data, source=self.thresholds, error=RunDirError)
        return dict(data)

    def read_state(self) -> dict[str, Any]:
        """The training state (``state.pt``), read so that nothing in the file runs
        (``torch.load(weights_only=True)``: tensors and plain values); RunDirError for a
        file that holds anything else, or lacks what ``grounding-train`` writes."""
        import torch  # only training reads it

        try:
            saved = torch.load(self.state, map_location="cpu", weights_only=True)
        except Exception:  # noqa: BLE001 - unreadable in any way; torch's advice is unsafe
            saved = None
        if not isinstance(saved, dict) or any(k not in saved for k in STATE_KEYS):
            raise RunDirError(
                f"{self.state} is not a training state written by clipnav grounding-train: it "
                "could not be read as tensors and plain values (it was refused without "
                "running anything in it); use another --out, or delete it to start again"
            )
        return saved

    def write_model_config(self, config: dict[str, Any]) -> None:
        _write(self.model_config, check_model_config(config, self.model_config))

    def write_card(self, card: dict[str, Any]) -> None:
        """Write card.json (format and version set), checked first."""
        full = {"format": RUN_FORMAT, "version": RUN_VERSION, **card}
        _write(self.card, _check_card(json.loads(json.dumps(full)), self.card))

    def write_thresholds(self, thresholds: dict[str, Any]) -> None:
        data = json.loads(json.dumps(thresholds))
        validate(ThresholdsModel, data, source=self.thresholds, error=RunDirError)
        _write(self.thresholds, data)


def _check_card(data: Any, source: Path) -> dict[str, Any]:
    check_header(
        data,
        RUN_FORMAT,
        RUN_VERSION,
        source=source,
        error=RunDirError,
        what="grounder run card",
        called="a clipnav grounder card",
    )
    validate(CardModel, data, source=source, error=RunDirError)
    return dict(data)


def _write(path: Path, value: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.writing")
    try:
        tmp.write_text(json.dumps(value, indent=1) + "\n")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise RunDirError(f"cannot write {path}: {exc.strerror or exc}") from None
