"""The grounding commands' configs, importable without torch or mujoco (the CLI builds
its parser from them before anything heavy loads)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from clipnav.sim.errors import ClipNavError, ConfigError

DEFAULT_MODEL = "clipnav-grounder-s"
"""The default architecture (:data:`tools.grounding.model.DEFAULT_CONFIG`)."""
DEFAULT_APARTMENTS = "A:1000-1055"
"""The recipe's training apartments (56 layouts; docs/GROUNDER.md)."""
TRAIN_SPLITS: tuple[str, ...] = ("train", "val")
"""Splits of training data: only they get door poses (``DataConfig.door_share``)."""
RECIPE_STEPS = 3118
"""The recipe's training steps (docs/GROUNDER.md gives their time on two CPUs)."""


class TrainError(ClipNavError):
    """Training cannot start or resume."""


@dataclass(frozen=True)
class DataConfig:
    """How grounding data is rendered (`clipnav grounding-data` options)."""

    views_per_scene: int = 400
    """camera images per scene (four per pose)"""
    size: int = 64
    """stored image side, pixels"""
    render_size: int = 224
    """rendered image side, pixels (the navigation resolution)"""
    seed: int = 0
    """seed of the pose sampling"""
    episode_share: float = 0.25
    """fraction of poses near episode starts and goals (scenes with episodes)"""
    door_share: float = 0.4
    """fraction of the poses of training scenes (splits train and val) 0.3-1.5 m from a
    door between two rooms, turned so that one camera (drawn at random) faces the doorway:
    views into the next room; evaluation and calibration data sample uniformly"""
    appearance: Literal["mixed", "random", "style"] = "mixed"
    """colours of generated --apartments: mixed (every other one randomised, the rest the
    style's own; training), randomised, or the style's own (see --no-variants for what
    randomised means)"""
    variants: bool = True
    """--no-variants: randomised --apartments keep the style's furniture and draw tile pairs
    of two independent colours (appearance "random"); by default they also draw every
    furniture-variant flag and mostly near-shade tile pairs (appearance "varied")"""
    val_scenes: int = 2
    """the last K scenes of a training source are held out as the "val" split"""

    def __post_init__(self) -> None:
        if self.views_per_scene < 4:
            raise ConfigError(f"views_per_scene must be >= 4, got {self.views_per_scene}")
        if not 16 <= self.size <= self.render_size:
            raise ConfigError(f"size must be in [16, render_size], got {self.size}")
        if not 0.0 <= self.episode_share <= 1.0:
            raise ConfigError(f"episode_share must be in [0, 1], got {self.episode_share}")
        if not 0.0 <= self.door_share <= 1.0 - self.episode_share:
            raise ConfigError(
                f"door_share must be in [0, 1 - episode_share = {1.0 - self.episode_share}], "
                f"got {self.door_share}"
            )
        if self.appearance not in ("mixed", "random", "style"):
            raise ConfigError(
                f"appearance must be 'mixed', 'random' or 'style', got {self.appearance!r}"
            )
        if self.val_scenes < 0:
            raise ConfigError(f"val_scenes must be >= 0, got {self.val_scenes}")

    @property
    def poses_per_scene(self) -> int:
        return math.ceil(self.views_per_scene / 4)


@dataclass(frozen=True)
class TrainConfig:
    """How a grounder is trained (`clipnav grounding-train` options). Exactly one of
    ``minutes`` and ``steps`` is set."""

    model: str = DEFAULT_MODEL
    """clipnav-grounder-s, an open_clip model name, or a model-config JSON"""
    init: str | None = None
    """pretrained tag of --model or a checkpoint file to fine-tune (default: from scratch)"""
    minutes: float | None = None
    """train for this many minutes instead of --steps (the LR schedule follows the
    elapsed time, so the result depends on the machine's speed that day)"""
    steps: int | None = RECIPE_STEPS
    """training steps (the LR schedule follows the step) (default: the recipe's 3118,
    unless --minutes is given)"""
    batch: int = 128
    """image-caption pairs per step"""
    pose_groups: float = 0.0
    """share of each batch drawn as all the views of whole poses: the other cameras of a
    pose (same room, light and colours; at a door, the next room) are a view's hardest
    negatives (measured at 0.5: lower validation AUC, docs/GROUNDER.md; off)"""
    exclude_true: bool = False
    """a caption that is true, or may be true, of another view of the batch (that view
    shows its room or object, or a little of it) is no negative for that view; by default
    every other caption is, as open_clip.ClipLoss has it (measured: lower validation AUC
    with it, docs/GROUNDER.md)"""
    precision: Literal["auto", "bf16", "fp32"] = "auto"
    """auto: bf16 where this CPU runs it natively (AMX-BF16 / AVX512-BF16), else fp32
    (emulated bf16 is slower than fp32); bf16: CPU autocast; fp32. The run card records
    what ran and why"""
    lr: float = 1e-3
    """AdamW peak learning rate"""
    weight_decay: float = 0.1
    """AdamW weight decay (not on gains, biases and the logit scale)"""
    warmup: float = 0.05
    """fraction of the run spent warming up linearly"""
    checkpoint_every: int = 50
    """steps between checkpoints (a killed run resumes from the last one)"""
    threads: int | None = None
    """torch CPU threads (default: the smaller of the physical cores and the CPUs this
    process may use; fewer when other work shares the machine)"""
    seed: int = 0
    """seed of batches, augmentation and initialisation"""
    augment: bool = True
    """colour-safe augmentation: brightness, contrast, horizontal flips"""
    recolour: float = 0.0
    """augment: chance that a view whose caption names no colour has its colour channels
    permuted (measured at 0.5: better unseen-style grounding, worse navigation; off)"""
    repaint: float = 0.5
    """augment: chance that a view's walls, ceiling, doors and door and window frames are
    repainted in random colours of the table, keeping their shading and tile pattern
    (needs data with surface masks; 0 turns it off)"""
    through_doors: bool = True
    """room captions also name the rooms a view shows through a door, as the ground truth
    counts them (floor and ceiling covering 0.15 of the view), not only the camera's room;
    --no-through-doors: only the camera's room (the grounders before this option)"""

    def __post_init__(self) -> None:
        if (self.minutes is None) == (self.steps is None):
            raise ConfigError(
                f"give exactly one of minutes and steps, got minutes={self.minutes} "
                f"steps={self.steps}"
            )
        if self.minutes is not None and self.minutes <= 0:
            raise ConfigError(f"minutes must be > 0, got {self.minutes}")
        if self.steps is not None and self.steps < 1:
            raise ConfigError(f"steps must be >= 1, got {self.steps}")
        if self.batch < 2:
            raise ConfigError(f"batch must be >= 2 (contrastive pairs), got {self.batch}")
        if not 0.0 <= self.pose_groups <= 1.0:
            raise ConfigError(f"pose_groups must be a share in [0, 1], got {self.pose_groups}")
        if self.precision not in ("auto", "bf16", "fp32"):
            raise ConfigError(f"precision must be 'auto', 'bf16' or 'fp32', got {self.precision!r}")
        if self.threads is not None and self.threads < 1:
            raise ConfigError(f"threads must be None or >= 1, got {self.threads}")
        if not 0.0 <= self.warmup < 1.0:
            raise ConfigError(f"warmup must be a fraction in [0, 1), got {self.warmup}")
        if not 0.0 <= self.repaint <= 1.0:
            raise ConfigError(f"repaint must be a probability in [0, 1], got {self.repaint}")
        if not 0.0 <= self.recolour <= 1.0:
            raise ConfigError(f"recolour must be a probability in [0, 1], got {self.recolour}")
        if self.lr <= 0 or self.checkpoint_every < 1:
            raise ConfigError("need lr > 0 and checkpoint_every >= 1")
