"""`clipnav run`, `eval`, `summarize`, `replay`, `demo`: the commands that run navigators
on episodes and look at what they did, each parser beside its function."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from clipnav.tools.cli.console import breakdown_of, navigator_line, print_result
from clipnav.tools.cli.demo import DEFAULT_GROUNDER, DEFAULT_SCENE, run_demo
from clipnav.tools.cli.navigator_args import add_navigator_args, explicit_thresholds, navigator_spec
from clipnav.tools.cli.options import Options
from clipnav.tools.evaluation.evaluate import evaluate, jobs_from_benchmark, jobs_from_scenes
from clipnav.tools.evaluation.preflight import (
    UNNAVIGABLE,
    check_on_map,
    check_out_dir,
    check_output_file,
    run_episode_of,
)
from clipnav.tools.evaluation.prepare import prepare_episode
from clipnav.tools.evaluation.tasks import ParallelConfig, episode_seed
from clipnav.tools.results.comparison import compare
from clipnav.tools.results.report import finish_run
from clipnav.tools.viz.recording import RerunObserver, observer_factory
from clipnav.tools.viz.replay import replay

PARALLEL = Options(
    ParallelConfig,
    ("workers", "ray_address"),
    flags={"ray_address": "--ray"},
    metavars={"ray_address": "ADDRESS"},
)


def cmd_run(a: argparse.Namespace) -> int:
    spec = navigator_spec(a)
    episodes_file = Path(a.episodes_file) if a.episodes_file else None
    episode = run_episode_of(Path(a.scene), a.episode, episodes_file)
    if a.rerun:
        check_output_file(Path(a.rerun))
    with prepare_episode(spec, Path(a.scene)) as prepared:
        check_on_map(episode, prepared.env.navmap, Path(a.scene))
        observer = RerunObserver(Path(a.rerun), prepared.scene) if a.rerun else None
        seed = episode_seed(a.seed, episode.scene, episode.id)
        result = prepared.run(episode, seed=seed, observer=observer)
    print(navigator_line(prepared.navigator))
    print_result(result, breakdown_of(prepared.navigator, episode.instruction, spec))
    if a.rerun:
        print(f"wrote {a.rerun}; open it with `clipnav replay {a.rerun}`")
    return 0


def cmd_eval(a: argparse.Namespace) -> int:
    spec = navigator_spec(a)
    if a.benchmark:
        jobs = jobs_from_benchmark(Path(a.benchmark), a.episodes)
    else:
        jobs = jobs_from_scenes([Path(s) for s in a.scene], a.episodes, a.episodes_file)
    check_out_dir(Path(a.out))
    observer_for = observer_factory(Path(a.rerun_dir), jobs) if a.rerun_dir else None
    report: list[str] = []
    evaluate(
        jobs,
        spec,
        Path(a.out),
        seed=a.seed,
        progress=not a.no_progress,
        observer_for=observer_for,
        parallel=PARALLEL.build(a),
        retry_failed=a.retry_failed,
        rerun_changed=a.rerun_changed,
        unnavigable=a.unnavigable,
        log=lambda line: print(line, file=sys.stderr),
        after=lambda store: report.append(finish_run(store, jobs)),
    )
    print(report[0])
    return 0


def cmd_summarize(a: argparse.Namespace) -> int:
    print(compare([Path(d) for d in a.results]))
    return 0


def cmd_replay(a: argparse.Namespace) -> int:
    return replay(Path(a.file), spawn=not a.no_spawn)


def cmd_demo(a: argparse.Namespace) -> int:
    return run_demo(
        Path(a.scene),
        Path(a.out),
        navigator_spec(a),
        a.episode,
        a.seed,
        explicit=explicit_thresholds(a),
        grounder=Path(a.grounder),
    )


def add_run(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("run", help="run one episode and print its decisions and metrics")
    s.add_argument("--scene", required=True)
    s.add_argument("--episode", required=True, help="episode id")
    s.add_argument("--episodes-file", default=None)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--rerun", default=None, help="write a Rerun recording to FILE.rrd")
    add_navigator_args(s)
    s.set_defaults(func=cmd_run)


def add_eval(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("eval", help="evaluate a navigator over episodes (resumable)")
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--scene", action="append", help="scene directory (repeatable)")
    src.add_argument("--benchmark", help="benchmark directory from benchmark-build")
    s.add_argument("--out", required=True, help="results directory")
    s.add_argument("--episodes", default=None, help="N (first N per scene) or ID,ID,...")
    s.add_argument("--episodes-file", default=None)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--rerun-dir", default=None, help="write one Rerun recording per episode")
    s.add_argument("--no-progress", action="store_true")
    s.add_argument(
        "--retry-failed",
        action="store_true",
        help="on resume, run the episodes recorded as errors again",
    )
    s.add_argument(
        "--rerun-changed",
        action="store_true",
        help="on resume, run again episodes whose episode or scene changed since recorded "
        "(default: refuse the run)",
    )
    s.add_argument(
        "--unnavigable",
        choices=UNNAVIGABLE,
        default="refuse",
        help="episodes that start or end off the navigable map: refuse the run (default), "
        "or record them as errors",
    )
    PARALLEL.add(s)
    add_navigator_args(s)
    s.set_defaults(func=cmd_eval)


def add_summarize(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("summarize", help="side-by-side table of several results directories")
    s.add_argument("results", nargs="+")
    s.set_defaults(func=cmd_summarize)


def add_replay(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("replay", help="open a Rerun recording in the viewer (bound to 127.0.0.1)")
    s.add_argument("file", help="FILE.rrd written by `run --rerun`, `eval --rerun-dir` or `demo`")
    s.add_argument("--no-spawn", action="store_true", help="check the file, print how to open it")
    s.set_defaults(func=cmd_replay)


def add_demo(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("demo", help="build the default apartment and run one Seq CLIP-Nav episode")
    s.add_argument("--scene", default=str(DEFAULT_SCENE))
    s.add_argument("--out", default="out/demo")
    s.add_argument("--episode", default=None, help="episode id (default: the first)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument(
        "--grounder",
        default=str(DEFAULT_GROUNDER),
        help="grounder run used when CLIP weights do not load (if it exists)",
    )
    add_navigator_args(s)
    s.set_defaults(func=cmd_demo)
