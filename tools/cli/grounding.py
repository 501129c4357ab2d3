"""`clipnav grounding-data`, `grounding-train`, `grounding-eval`, `grounding-calibrate`,
`stop-calibrate`: the learned grounder's commands (:mod:`tools.grounding`), their parsers
beside them.

The commands import torch and open_clip when they run, not at parser build."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from clipnav.tools.cli.options import Options
from clipnav.tools.grounding.config import DEFAULT_APARTMENTS, DataConfig, TrainConfig

DATA = Options(
    DataConfig,
    ("views_per_scene", "size", "seed", "appearance", "variants", "val_scenes", "door_share"),
    flags={"variants": "--no-variants"},
)
TRAIN = Options(
    TrainConfig,
    (
        "model",
        "init",
        "minutes",
        "steps",
        "batch",
        "pose_groups",
        "exclude_true",
        "precision",
        "threads",
        "recolour",
        "repaint",
        "through_doors",
    ),
    flags={"through_doors": "--no-through-doors", "exclude_true": "--exclude-true"},
)
TRAIN_STEPS = TrainConfig().steps
DATA_WORKERS = min(2, os.cpu_count() or 1)


def cmd_grounding_data(a: argparse.Namespace) -> int:
    from clipnav.tools.grounding.data import (
        apartment_sources,
        benchmark_sources,
        build_data,
        scene_sources,
    )

    config = DATA.build(a)
    out = Path(a.out)
    if a.apartments:
        sources = apartment_sources(a.apartments, out, config)
    elif a.benchmark:
        sources = benchmark_sources(Path(a.benchmark))
    else:
        sources = scene_sources([Path(s) for s in a.scene], config, a.split)
    path = build_data(sources, out, config, progress=not a.no_progress, workers=a.workers)
    manifest = json.loads(path.read_text())
    splits = sorted({s["split"] for s in manifest["scenes"]})
    print(f"wrote {path}: {manifest['views']} views of {len(manifest['scenes'])} scenes ({splits})")
    return 0


def train_config(a: argparse.Namespace) -> TrainConfig:
    """The config of parsed grounding-train arguments: the recipe's steps unless
    --minutes is given alone (both given is an error)."""
    steps = a.steps if a.steps is not None else (None if a.minutes else TRAIN_STEPS)
    return TRAIN.build(a, steps=steps)


def cmd_grounding_train(a: argparse.Namespace) -> int:
    from clipnav.tools.grounding.train import train

    config = train_config(a)
    card = train(Path(a.data), Path(a.out), config, progress=not a.no_progress)
    val = card["validation"]
    aucs = ", ".join(f"{k} AUC {v['auc']}" for k, v in val.items()) if val else "no val split"
    print(
        f"wrote {a.out}: {card['steps']} steps, {card['samples_seen']} samples in "
        f"{card['train_seconds']:.0f} s of training ({card['wall_seconds']:.0f} s wall); "
        f"validation: {aucs}"
    )
    print(f"navigate with it: clipnav eval ... --scorer clip --clip-pretrained {a.out}")
    return 0


def cmd_grounding_eval(a: argparse.Namespace) -> int:
    from clipnav.tools.grounding.evaluate import evaluate_run, format_table

    result = evaluate_run(Path(a.model), [Path(d) for d in a.data], Path(a.out), a.precision)
    print(format_table(result))
    print(f"wrote {Path(a.out) / 'grounding.json'} and grounding.md")
    return 0


def cmd_grounding_calibrate(a: argparse.Namespace) -> int:
    from clipnav.navigator.scorers.run_dir import RunDir
    from clipnav.tools.grounding.calibrate import calibrate_run

    before = RunDir(Path(a.model)).read_thresholds().get("stop_threshold")
    result = calibrate_run(Path(a.model), Path(a.data), a.precision)
    print(
        f"wrote {Path(a.model) / 'thresholds.json'} (scored at {result['precision']}): "
        f"kgs_threshold {result['kgs_threshold']} "
        f"(F1 {result['kgs_f1']}), ac_threshold {result['ac_threshold']} "
        f"(F0.5 {result['ac_f05']}), candidate_threshold {result['candidate_threshold']} "
        f"(F2 {result['candidate_f2']}), sgs_threshold {result['sgs_threshold']}; "
        f"{len(result['ac_thresholds'])} objects with their own ac threshold"
    )
    for name, v in result["ac_objects"].items():
        print(
            f"  {name}: {v['threshold']} (F0.5 {v['f05']}, {v['cases'][0]}/{v['cases'][1]} cases)"
        )
    if before is not None:
        print(
            f"dropped the stop_threshold {before} stored before (chosen with the earlier "
            "thresholds): run the never-stop calibration and `clipnav stop-calibrate` again "
            "(docs/NAVIGATION.md)"
        )
    return 0


def cmd_stop_calibrate(a: argparse.Namespace) -> int:
    from clipnav.tools.grounding.stop_calibrate import calibrate_stop

    run = Path(a.model) if a.model else None
    result = calibrate_stop([Path(r) for r in a.results], Path(a.benchmark), run)
    where = f"wrote {run / 'thresholds.json'}: " if run else ""
    print(
        f"{where}stop_threshold {result['threshold']} ({result['successes']} of "
        f"{result['episodes']} episodes succeed; {result['arrivals']} arrivals)"
    )
    return 0


def _add_precision(s: argparse.ArgumentParser) -> None:
    from clipnav.navigator.scorers.precision import PRECISIONS

    s.add_argument(
        "--precision",
        choices=PRECISIONS,
        default="auto",
        help="inference precision the grounder scores at (default auto: what clipnav eval "
        "picks on this machine; the output records the one that ran)",
    )


def add_grounding_commands(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("grounding-data", help="render views with captions for a grounder")
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", action="append", help="scene directory (repeatable)")
    src.add_argument("--benchmark", help="benchmark directory: seen/unseen evaluation data")
    src.add_argument(
        "--apartments", help=f"training apartments to generate, e.g. {DEFAULT_APARTMENTS}"
    )
    s.add_argument("--out", required=True, help="data directory (resumes when it exists)")
    s.add_argument("--split", default=None, help="split of all --scene scenes (default: train/val)")
    s.add_argument(
        "--workers",
        type=int,
        default=DATA_WORKERS,
        help=f"processes rendering scenes side by side (default {DATA_WORKERS}: one per core, "
        "at most 2; the data is the same for any number)",
    )
    DATA.add(s)
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_grounding_data)

    s = sub.add_parser("grounding-train", help="train an open_clip grounder (resumable)")
    s.add_argument("--data", required=True, help="directory from grounding-data")
    s.add_argument("--out", required=True, help="run directory")
    TRAIN.add(s)
    s.set_defaults(steps=None)  # resolved in cmd_grounding_train
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_grounding_train)

    s = sub.add_parser("grounding-eval", help="AUC and four-view top-1 per phrase type")
    s.add_argument("--model", required=True, help="run directory from grounding-train")
    s.add_argument("--data", required=True, action="append", help="data directory (repeatable)")
    s.add_argument("--out", required=True, help="writes grounding.json and grounding.md")
    _add_precision(s)
    s.set_defaults(func=cmd_grounding_eval)

    s = sub.add_parser(
        "grounding-calibrate",
        help="choose a run's navigation thresholds on seen-style scenes it was not trained on",
    )
    s.add_argument("--model", required=True, help="run directory (thresholds.json goes there)")
    s.add_argument("--data", required=True, help="seen-style data outside the training data")
    _add_precision(s)
    s.set_defaults(func=cmd_grounding_calibrate)

    s = sub.add_parser(
        "stop-calibrate",
        help="choose the fused-evidence stop threshold from a never-stop value-map run on "
        "calibration scenes",
    )
    s.add_argument(
        "--results",
        required=True,
        nargs="+",
        help="results of eval --navigator value-map --never-stop on calibration scenes",
    )
    s.add_argument("--benchmark", required=True, help="the calibration scenes' benchmark directory")
    s.add_argument("--model", default=None, help="grounder run directory: stores the threshold")
    s.set_defaults(func=cmd_stop_calibrate)
