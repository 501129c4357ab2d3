"""Build navigators from one frozen spec, the same for `clipnav run`, `eval` and `demo`.

A :class:`NavigatorSpec` answers what a run needs to know before any navigator exists
(does it load CLIP; :attr:`NavigatorSpec.requirements`: must the cameras render depth or
segmentation, how many torch threads, as the navigator's policy class answers from its
config) and is the results-file fingerprint (:meth:`NavigatorSpec.to_json`). Its fields are the
command-line options of the navigator (``tools/cli/options.py`` reads their docs).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, get_args

from clipnav.navigator.base import Navigator, Requirements
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.presets import PRESETS, Preset, apply_preset
from clipnav.navigator.policies.random_walk import RandomWalk, RandomWalkConfig
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.policies.value_map_config import VALUE_MAP_AC_THRESHOLD, ValueMapConfig
from clipnav.navigator.scorers import SCORERS, ScorerName
from clipnav.navigator.scorers.base import GroundingScorer
from clipnav.navigator.scorers.capability import PrecisionChoice
from clipnav.navigator.scorers.clip_weights import DEFAULT_MODEL, DEFAULT_PRETRAINED
from clipnav.navigator.scorers.precision import Precision, precision_choice
from clipnav.sim.errors import ConfigError
from clipnav.sim.scene import Scene

if TYPE_CHECKING:  # open_clip (torch) loads on first use only
    from clipnav.navigator.scorers.clip import ClipScorer

NavigatorName = Literal["random", "clip-nav", "seq-clip-nav", "value-map"]
NAVIGATORS: tuple[str, ...] = get_args(NavigatorName)


@dataclass(frozen=True)
class NavigatorSpec:
    """Which navigator and scorer, with every setting that changes results.

    ``clipnav.sequence`` is not read: the navigator name says whether it is Seq CLIP-Nav
    (:attr:`policy_config` is the config the policy gets).
    """

    navigator: NavigatorName = "seq-clip-nav"
    """random: random walk baseline; clip-nav: CLIP-Nav; seq-clip-nav: CLIP-Nav with
    backtracking on a falling Sequence Grounding Score; value-map: VLFM-style value map
    over frontiers"""
    scorer: ScorerName = "clip"
    """clip: open_clip model; semantic: segmentation oracle (upper bound, not CLIP)"""
    clip_model: str = DEFAULT_MODEL
    """open_clip model name"""
    clip_pretrained: str | None = DEFAULT_PRETRAINED
    """open_clip pretrained tag, a local checkpoint file, or a grounder run directory
    (`clipnav grounding-train`: its model, weights and calibrated thresholds)"""
    clip_threads: int | None = None
    """torch CPU threads for CLIP (default: the smaller of the physical cores and the CPUs
    this process may use; 1 per worker with --workers / --ray)"""
    clip_precision: Precision = "auto"
    """CLIP inference precision; auto: bf16 where the CPU (AMX / AVX-512-BF16) or GPU runs
    it natively, else fp32. The precision that ran is recorded with the results"""
    object_thresholds: bool = False
    """with a grounder run (--clip-pretrained RUN): an activity naming an object the run
    has a threshold for (RUN/thresholds.json ac_thresholds) stops at it, any other at the
    run's ac_threshold; not with --ac-threshold, nor for the value map unless --confirm frame"""
    semantic_reference_share: float = 0.05
    """Pixel share that counts as full grounding for the semantic oracle."""
    preset: Preset = "paper"
    """clip-nav, seq-clip-nav: paper (the paper's rules) or continuous (approach, memory,
    confirm-landmark, rank-ordinals, Seq: backtrack-to-anchor; activity threshold 0.1
    unless given: what measured best, docs/NAVIGATION.md)"""
    clipnav: ClipNavConfig = field(default_factory=ClipNavConfig)
    valuemap: ValueMapConfig = field(default_factory=ValueMapConfig)
    random_steps: int = 8
    """random walk budget"""

    def __post_init__(self) -> None:
        if self.navigator not in NAVIGATORS:
            raise ConfigError(f"unknown navigator {self.navigator!r}; choose from {NAVIGATORS}")
        if self.scorer not in SCORERS:
            raise ConfigError(f"unknown scorer {self.scorer!r}; choose from {SCORERS}")
        if self.preset not in PRESETS:
            raise ConfigError(f"unknown preset {self.preset!r}; choose from {PRESETS}")
        if self.preset != "paper" and self.navigator not in ("clip-nav", "seq-clip-nav"):
            raise ConfigError(
                f"--preset {self.preset} is for clip-nav and seq-clip-nav, not "
                f"{self.navigator!r} (the value map's defaults are its best settings)"
            )

    @property
    def uses_clip(self) -> bool:
        """Whether the navigator scores views with a CLIP model."""
        return self.navigator != "random" and self.scorer == "clip"

    @property
    def random_config(self) -> RandomWalkConfig:
        """The random walk's config: ``random_steps`` and the waypoint rule."""
        return RandomWalkConfig(steps=self.random_steps, waypoints=self.clipnav.waypoints)

    @property
    def requirements(self) -> Requirements:
        """What the navigator needs rendered (depth, segmentation) and its torch threads
        (``clip_threads``, else 1), as its policy class answers from its config."""
        if self.navigator == "random":
            return RandomWalk.requirements(self.random_config, self.clip_threads)
        policy = ValueMapNavigator if self.navigator == "value-map" else ClipNav
        return policy.requirements(self.policy_config, self.scorer, self.clip_threads)

    def precision_choice(self) -> PrecisionChoice | None:
        """The CLIP precision this spec runs at on this machine and why (None: no CLIP)."""
        return precision_choice(self.clip_precision) if self.uses_clip else None

    def resolved(self) -> NavigatorSpec:
        """This spec with ``clip_precision`` ``auto`` decided for this machine's CPU, so
        that every worker runs (and the results record) one precision."""
        choice = self.precision_choice()
        if choice is None or self.clip_precision != "auto":
            return self
        return replace(self, clip_precision=choice.precision)  # type: ignore[arg-type]

    def calibration_note(self) -> str | None:
        """One line when this spec scores with a grounder run whose thresholds were
        calibrated (``grounding-calibrate``) at another inference precision than it runs at
        on this machine; None with no run, an uncalibrated one, a thresholds file that does
        not say (written before it did), or the same precision."""
        from clipnav.navigator.scorers.learned import is_run_dir
        from clipnav.navigator.scorers.run_dir import RunDir

        run = self.clip_pretrained
        if not self.uses_clip or run is None or not is_run_dir(run):
            return None
        calibrated = RunDir(Path(run)).read_thresholds().get("precision")
        scoring = self.resolved().clip_precision
        if calibrated is None or calibrated == scoring:
            return None
        return (
            f"{run}: its thresholds were calibrated scoring at {calibrated}, this run scores "
            f"at {scoring}; to calibrate at {scoring}: clipnav grounding-calibrate --model "
            f"{run} --data DATA --precision {scoring}, then the stop threshold again "
            "(docs/NAVIGATION.md)"
        )

    @property
    def policy_config(self) -> ClipNavConfig:
        """``clipnav`` with ``sequence`` set from the navigator name, the preset's options
        on, and the navigator's own activity threshold where none is given."""
        config = replace(self.clipnav, sequence=self.navigator == "seq-clip-nav")
        if self.navigator == "value-map":
            return config.with_ac_default(VALUE_MAP_AC_THRESHOLD)
        return apply_preset(config, self.preset)

    def with_learned_run(self, run: str | Path, explicit: Collection[str] = ()) -> NavigatorSpec:
        """This spec scoring with the grounder trained in run directory ``run``: its model
        config and checkpoint, and the thresholds stored with it (``RUN/thresholds.json``)
        for every ClipNavConfig field not in ``explicit`` (those the user set); its
        per-object activity thresholds only with ``object_thresholds`` (ConfigError when
        the run has none, with an explicit ``ac_threshold``, or for the value map with fused
        confirmation and a candidate threshold, where they would change nothing)."""
        from clipnav.navigator.scorers.learned import PER_OBJECT, load_run

        learned = load_run(run)
        if self.object_thresholds:
            if "ac_threshold" in explicit:
                raise ConfigError(
                    "--object-thresholds and --ac-threshold exclude each other: the flag "
                    "sets one activity threshold for every object"
                )
            if not learned.thresholds.get(PER_OBJECT):
                raise ConfigError(
                    f"--object-thresholds: {learned.directory} stores no per-object "
                    "activity thresholds; calibrate it again with `clipnav "
                    "grounding-calibrate --model RUN --data DATA`"
                )
        skip = set(explicit) if self.object_thresholds else {*explicit, PER_OBJECT}
        stored: dict[str, Any] = {k: v for k, v in learned.thresholds.items() if k not in skip}
        clipnav = replace(self.clipnav, **stored)
        if (
            self.object_thresholds
            and self.navigator == "value-map"
            and self.valuemap.confirm == "fused"
            and clipnav.candidate_threshold is not None
        ):
            raise ConfigError(
                "--object-thresholds changes nothing for the value map with --confirm fused: "
                f"it takes targets at the candidate threshold ({clipnav.candidate_threshold}, "
                "--candidate-threshold or the run's) and stops on the fused evidence; use "
                "--confirm frame, or leave the flag out"
            )
        return replace(
            self,
            scorer="clip",
            clip_model=str(learned.model_config),
            clip_pretrained=str(learned.directory),
            clipnav=clipnav,
        )

    def to_json(self) -> dict[str, Any]:
        """The settings that matter for this navigator (the results-file fingerprint)."""
        d = asdict(self)
        d["clipnav"] = self.policy_config.flat(stop=self.navigator == "value-map")
        if self.navigator == "random":
            return {
                "navigator": "random",
                "random_steps": self.random_steps,
                "waypoints": d["clipnav"]["waypoints"],
            }
        if self.navigator != "value-map":
            d.pop("valuemap")
        # options added later are left out at their defaults, so that results made
        # before them still resume
        if not d["clipnav"]["ac_thresholds"]:
            d["clipnav"].pop("ac_thresholds")
        if not self.object_thresholds or self.scorer == "semantic":
            d.pop("object_thresholds")
        if self.scorer == "semantic":
            for k in ("clip_model", "clip_pretrained", "clip_threads", "clip_precision"):
                d.pop(k)
        else:
            d.pop("semantic_reference_share")
            d.pop("clip_threads")  # speed only
            d["clip_precision"] = self.resolved().clip_precision  # changes scores: recorded
        d.pop("random_steps")
        if self.preset == "paper":
            d.pop("preset")  # its options are in d["clipnav"]
        return d


class NavigatorFactory:
    """Makes a navigator per scene; the CLIP model is loaded once and shared."""

    def __init__(self, spec: NavigatorSpec) -> None:
        self.spec = spec
        self._clip: ClipScorer | None = None

    def clip_scorer(self) -> ClipScorer:
        """The CLIP scorer, loaded once on first use (ClipWeightsError says how to fix)."""
        if self._clip is None:
            from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
            from clipnav.navigator.scorers.learned import is_run_dir, load_run_scorer

            config = ClipConfig(
                model_name=self.spec.clip_model,
                pretrained=self.spec.clip_pretrained,
                threads=self.spec.clip_threads,
                precision=self.spec.clip_precision,
            )
            if config.pretrained is not None and is_run_dir(config.pretrained):
                self._clip = load_run_scorer(config)  # a grounder trained here
            else:
                self._clip = ClipScorer.load(config)
        return self._clip

    def scorer_for(self, scene: Scene) -> GroundingScorer:
        """The spec's grounding scorer for ``scene``."""
        if self.spec.scorer == "semantic":
            from clipnav.navigator.scorers.semantic import SemanticScorer

            return SemanticScorer.from_scene(
                scene, reference_share=self.spec.semantic_reference_share
            )
        return self.clip_scorer()

    def clip_nav(self, scene: Scene) -> ClipNav:
        """The CLIP-Nav policy of the spec; ConfigError for the random walk."""
        if self.spec.navigator == "random":
            raise ConfigError("the random walk has no scorer; choose clip-nav or seq-clip-nav")
        return ClipNav(self.scorer_for(scene), self.spec.policy_config)

    def for_scene(self, scene: Scene) -> Navigator:
        spec = self.spec
        if spec.navigator == "random":
            return RandomWalk(spec.random_config)
        if spec.navigator == "value-map":
            return ValueMapNavigator(self.scorer_for(scene), spec.policy_config, spec.valuemap)
        return self.clip_nav(scene)


def make_navigator(spec: NavigatorSpec, scene: Scene) -> Navigator:
    """The navigator ``spec`` describes, for ``scene`` (loads CLIP when the spec needs it)."""
    return NavigatorFactory(spec).for_scene(scene)
