"""The navigator flags of `run`, `eval` and `demo`, and the `NavigatorSpec` they make.

The group comes from :class:`NavigatorSpec` and its nested configs (:mod:`.options`);
the threshold flags default to None so that a grounder run's stored thresholds apply
unless a flag is given.
"""

from __future__ import annotations

import argparse
import sys

from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.learned import THRESHOLD_FIELDS, is_run_dir
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.errors import ConfigError
from clipnav.tools.cli.options import Options

NAVIGATOR = Options(
    NavigatorSpec,
    (
        "navigator",
        "preset",
        "scorer",
        "clip_model",
        "clip_pretrained",
        "clip_threads",
        "clip_precision",
        "object_thresholds",
        "clipnav.breakdown",
        "clipnav.kgs_threshold",
        "clipnav.ac_threshold",
        "clipnav.max_steps",
        "clipnav.max_words",
        "clipnav.sgs_window",
        "clipnav.sgs_threshold",
        "clipnav.backtrack_nodes",
        "clipnav.max_backtracks",
        "clipnav.continuous.backtrack_to_anchor",
        "clipnav.continuous.approach",
        "clipnav.continuous.approach_distance",
        "clipnav.continuous.memory",
        "clipnav.continuous.confirm_landmark",
        "clipnav.continuous.rank_ordinals",
        "clipnav.continuous.verify",
        "clipnav.candidate_threshold",
        "clipnav.stop_threshold",
        "valuemap.step",
        "valuemap.distance_weight",
        "valuemap.gain_weight",
        "valuemap.max_gain",
        "valuemap.context_weight",
        "valuemap.context_gate",
        "valuemap.context_radius",
        "valuemap.overshoot",
        "valuemap.retarget_radius",
        "valuemap.confirm_ratio",
        "valuemap.count_ordinals",
        "valuemap.confirm",
        "valuemap.never_stop",
        "valuemap.rooms.fuse_rooms",
        "valuemap.rooms.room_decisions",
        "clipnav.follow_hints",
        "random_steps",
    ),
    flags={
        "clipnav.follow_hints": "--no-follow-hints",
        "valuemap.count_ordinals": "--no-count-ordinals",
    },
)
"""`run`, `eval` and `demo`: the navigator group."""


def add_navigator_args(p: argparse.ArgumentParser) -> None:
    NAVIGATOR.add(p.add_argument_group("navigator"))
    # None = not given: a grounder run's stored thresholds, else ClipNavConfig's defaults
    p.set_defaults(**dict.fromkeys(THRESHOLD_FIELDS))
    defaults = ClipNavConfig()
    for action in p._actions:
        if action.dest in THRESHOLD_FIELDS:
            default = getattr(defaults, action.dest)
            given = "" if default is None else f"default: {default}, or "
            action.help = (
                f"{action.help} ({given}the stored threshold of a grounder run given with "
                "--clip-pretrained RUN)"
            )


def explicit_thresholds(a: argparse.Namespace) -> set[str]:
    """The threshold flags given on the command line."""
    return {name for name in THRESHOLD_FIELDS if getattr(a, name) is not None}


def navigator_spec(a: argparse.Namespace) -> NavigatorSpec:
    """The spec of the navigator flags. With ``--clip-pretrained RUN`` (a grounder run
    directory) its model, weights and stored thresholds, unless flags override them."""
    defaults = ClipNavConfig()
    given = explicit_thresholds(a)
    overrides = {
        f"clipnav.{name}": getattr(a, name) if name in given else getattr(defaults, name)
        for name in THRESHOLD_FIELDS
    }
    spec = NAVIGATOR.build(a, **overrides)
    if spec.uses_clip and spec.clip_pretrained is not None and is_run_dir(spec.clip_pretrained):
        spec = spec.with_learned_run(spec.clip_pretrained, given)
        note = spec.calibration_note()
        if note is not None:
            print(f"clipnav: {note}", file=sys.stderr)
    elif spec.object_thresholds:
        raise ConfigError(
            "--object-thresholds needs a grounder run directory: --clip-pretrained RUN "
            "(from `clipnav grounding-train` and `grounding-calibrate`)"
        )
    return spec
