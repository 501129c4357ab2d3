"""``python -m tools.grounding {data,train,eval,calibrate} ...``: the grounding steps
as commands (the same functions `clipnav grounding-*` runs)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim import gl


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m tools.grounding", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("data", help="render grounding data")
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", action="append", help="scene directory (repeatable)")
    src.add_argument("--benchmark", help="benchmark directory (evaluation data)")
    src.add_argument("--apartments", help="generated training apartments, e.g. A:1000-1031")
    d.add_argument("--out", required=True)
    d.add_argument("--views-per-scene", type=int, default=None)
    d.add_argument("--size", type=int, default=None)
    d.add_argument("--seed", type=int, default=None)
    d.add_argument("--appearance", choices=("random", "style"), default=None)
    d.add_argument("--split", default=None, help="split of --scene scenes (default train/val)")
    d.add_argument("--no-progress", action="store_true")
    t = sub.add_parser("train", help="train an open_clip grounder")
    t.add_argument("--data", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--model", default=None, help="open_clip name or model-config JSON")
    t.add_argument("--init", default=None, help="pretrained tag or checkpoint to fine-tune")
    t.add_argument("--minutes", type=float, default=None)
    t.add_argument("--steps", type=int, default=None)
    t.add_argument("--batch", type=int, default=None)
    t.add_argument("--precision", choices=("fp32", "bf16"), default=None)
    t.add_argument("--threads", type=int, default=None)
    t.add_argument("--no-progress", action="store_true")
    e = sub.add_parser("eval", help="grounding evaluation")
    e.add_argument("--model", required=True, help="run directory")
    e.add_argument("--data", required=True, action="append")
    e.add_argument("--out", required=True)
    c = sub.add_parser("calibrate", help="choose navigation thresholds on training scenes")
    c.add_argument("--model", required=True, help="run directory")
    c.add_argument("--data", required=True, help="data of seen-style training scenes")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    gl.configure()
    from dataclasses import replace

    if args.command == "data":
        from tools.grounding.data import (
            DataConfig,
            apartment_sources,
            benchmark_sources,
            build_data,
            scene_sources,
        )

        cfg = DataConfig()
        for field in ("views_per_scene", "size", "seed", "appearance"):
            if getattr(args, field) is not None:
                cfg = replace(cfg, **{field: getattr(args, field)})
        out = Path(args.out)
        if args.apartments:
            sources = apartment_sources(args.apartments, out, cfg)
        elif args.benchmark:
            sources = benchmark_sources(Path(args.benchmark))
        else:
            sources = scene_sources([Path(s) for s in args.scene], cfg, args.split)
        print(build_data(sources, out, cfg, progress=not args.no_progress))
    elif args.command == "train":
        from tools.grounding.train import TrainConfig, train

        tcfg = TrainConfig(minutes=None, steps=1) if args.steps is not None else TrainConfig()
        for field in ("model", "init", "minutes", "steps", "batch", "precision", "threads"):
            if getattr(args, field) is not None:
                tcfg = replace(tcfg, **{field: getattr(args, field)})
        card = train(Path(args.data), Path(args.out), tcfg, progress=not args.no_progress)
        print(json.dumps(card, indent=1))
    elif args.command == "eval":
        from tools.grounding.evaluate import evaluate_run, format_table

        result = evaluate_run(Path(args.model), [Path(d) for d in args.data], Path(args.out))
        print(format_table(result))
    else:
        from tools.grounding.calibrate import calibrate_run

        print(json.dumps(calibrate_run(Path(args.model), Path(args.data)), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
