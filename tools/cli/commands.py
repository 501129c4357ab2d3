"""Every `clipnav` command: its parser and the function that runs it, side by side.

Imported by :func:`tools.cli.main.main` after the GL backend is chosen (MuJoCo reads
``MUJOCO_GL`` at import), so this module imports what the commands use at its top.
Options that configure a component come from its config dataclass (:mod:`.options`);
options that only a command uses are ``add_argument`` calls here.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from navigator.policies import ClipNav, ClipNavConfig
from navigator.scorers.learned import THRESHOLD_FIELDS, is_run_dir
from navigator.spec import NavigatorFactory, NavigatorSpec
from sim.env import EnvConfig, NavEnv
from sim.errors import ConfigError
from sim.geometry import Pose2D
from sim.importer import ImportConfig, ScanImportWarning, import_scene
from sim.robot import RobotConfig
from sim.scene import load_scene
from tools.cli.console import print_result
from tools.cli.demo import DEFAULT_GROUNDER, DEFAULT_SCENE, run_demo
from tools.cli.grounding import add_grounding_commands
from tools.cli.options import Options
from tools.episodes.apartment import EpisodeGenConfig
from tools.episodes.benchmark_set import (
    BenchmarkConfig,
    build_benchmark,
    build_benchmark_from_scenes,
    build_scene,
)
from tools.episodes.breakdown_report import build_report, format_report, read_instructions
from tools.episodes.datasets import import_episodes
from tools.episodes.episode import load_episodes, select_episodes
from tools.episodes.scene import make_episodes
from tools.evaluation.evaluate import evaluate, jobs_from_benchmark, jobs_from_scenes
from tools.evaluation.preflight import (
    UNNAVIGABLE,
    check_out_dir,
    check_output_file,
    scene_directory,
)
from tools.evaluation.runner import run_episode
from tools.evaluation.tasks import ParallelConfig, episode_seed
from tools.evaluation.worker import open_env
from tools.perf.floors import BenchConfig
from tools.perf.report import bench_command
from tools.results.report import finish_run
from tools.results.summary import compare
from tools.viz.figures import compose, topdown_map, views_strip
from tools.viz.recording import RerunObserver, observer_factory
from tools.viz.replay import replay

NAVIGATOR = Options(
    NavigatorSpec,
    (
        "navigator",
        "scorer",
        "clip_model",
        "clip_pretrained",
        "clip_threads",
        "clip_precision",
        "clipnav.breakdown",
        "clipnav.kgs_threshold",
        "clipnav.ac_threshold",
        "clipnav.max_steps",
        "clipnav.max_words",
        "clipnav.sgs_window",
        "clipnav.sgs_threshold",
        "clipnav.backtrack_nodes",
        "clipnav.max_backtracks",
        "clipnav.backtrack_to_anchor",
        "clipnav.approach",
        "clipnav.approach_distance",
        "clipnav.memory",
        "valuemap.step",
        "valuemap.distance_weight",
        "valuemap.gain_weight",
        "valuemap.max_gain",
        "valuemap.context_weight",
        "valuemap.context_gate",
        "clipnav.follow_hints",
        "random_steps",
    ),
    flags={"clipnav.follow_hints": "--no-follow-hints"},
)
"""`run`, `eval` and `demo`: the navigator group."""
PARALLEL = Options(
    ParallelConfig,
    ("workers", "ray_address"),
    flags={"ray_address": "--ray"},
    metavars={"ray_address": "ADDRESS"},
)
IMAGE_SIZE = Options(RobotConfig, ("width", "height"))
BENCH = Options(
    BenchConfig, ("clip_model", "clip_pretrained"), metavars={"clip_pretrained": "PATH"}
)
IMPORT = Options(
    ImportConfig,
    (
        "mesh",
        "out",
        "up",
        "house",
        "semantic",
        "semantic_txt",
        "max_faces",
        "scale",
        "level",
        "name",
        "max_texture_size",
        "overwrite",
        "check_up",
    ),
    flags={"mesh": "mesh", "max_texture_size": "--max-texture", "check_up": "--no-up-check"},
)
EPISODE_GEN = Options(EpisodeGenConfig, ("count", "seed", "split", "generic_activities"))
"""`episodes make`: the generator's choices."""


def _version() -> str:
    try:
        return version("clipnav")
    except PackageNotFoundError:
        return "unknown"


def add_navigator_args(p: argparse.ArgumentParser) -> None:
    NAVIGATOR.add(p.add_argument_group("navigator"))
    # None = not given: a grounder run's stored thresholds, else ClipNavConfig's defaults
    p.set_defaults(**dict.fromkeys(THRESHOLD_FIELDS))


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
    return spec


# ---------------------------------------------------------------- commands
def cmd_apartment(a: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    meta, eps = build_scene(a.seed, a.style, Path(a.out), episodes=a.episodes)
    area = sum(r.area for r in meta.rooms)
    rooms = ", ".join(r.name for r in meta.rooms)
    print(
        f"wrote {a.out}: {meta.name}, {len(meta.rooms)} rooms ({rooms}), "
        f"{len(meta.objects)} objects, {area:.0f} m2"
    )
    if a.episodes:
        print(f"wrote {Path(a.out) / 'episodes.json'}: {len(eps)} episodes, e.g.")
        for e in eps[:3]:
            print(f"  {e.id}: {e.instruction}  ({e.shortest_path_length:.1f} m)")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


def cmd_render(a: argparse.Namespace) -> int:
    pose = Pose2D.parse(a.pose)
    robot = IMAGE_SIZE.build(a)
    scene = load_scene(scene_directory(Path(a.scene)), robot)
    check_output_file(Path(a.out))
    env = NavEnv(scene, EnvConfig(robot=robot))
    try:
        obs = env.teleport(pose)
        img = compose(views_strip(obs.views.rgb), topdown_map(env.navmap, scene.meta, pose))
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        img.save(a.out)
    finally:
        env.close()
    print(f"wrote {a.out} ({img.width}x{img.height}): views front, left, back, right at {a.pose}")
    return 0


def cmd_run(a: argparse.Namespace) -> int:
    factory = NavigatorFactory(navigator_spec(a))
    path = Path(a.episodes_file) if a.episodes_file else Path(a.scene) / "episodes.json"
    [episode] = select_episodes(load_episodes(path), a.episode)
    scene, env, checker = open_env(Path(a.scene), factory)
    try:
        navigator = factory.for_scene(scene)
        observer = RerunObserver(Path(a.rerun), scene) if a.rerun else None
        result = run_episode(
            env,
            navigator,
            episode,
            checker,
            seed=episode_seed(a.seed, episode.scene, episode.id),
            observer=observer,
        )
    finally:
        env.close()
    scorer = navigator.scorer.name if isinstance(navigator, ClipNav) else None
    print(f"navigator {navigator.name}" + (f", scorer {scorer}" if scorer else ""))
    print_result(result)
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
    store = evaluate(
        jobs,
        spec,
        Path(a.out),
        seed=a.seed,
        progress=not a.no_progress,
        observer_for=observer_for,
        parallel=PARALLEL.build(a),
        retry_failed=a.retry_failed,
        unnavigable=a.unnavigable,
        log=lambda line: print(line, file=sys.stderr),
    )
    print(finish_run(store, jobs))
    return 0


def cmd_bench(a: argparse.Namespace) -> int:
    return bench_command(Path(a.out) if a.out else None, BENCH.build(a))


def cmd_summarize(a: argparse.Namespace) -> int:
    print(compare([Path(d) for d in a.results]))
    return 0


def cmd_benchmark_build(a: argparse.Namespace) -> int:
    if a.scenes:
        gen = EpisodeGenConfig(
            count=a.episodes,
            seed=0 if a.seed is None else a.seed,
            split=a.split or "seen",
            generic_activities=a.generic_activities,
        )
        path, reports = build_benchmark_from_scenes(
            [Path(d) for d in a.scenes], Path(a.out), gen, progress=not a.no_progress
        )
        for report in reports:
            print(report.text())
        total = sum(r.episodes for r in reports)
        print(f"wrote {path}: {len(reports)} scenes ({gen.split}), {total} episodes")
        return 0
    if a.split is not None or a.seed is not None or a.generic_activities:
        raise ConfigError(
            "--split, --seed and --generic-activities apply to --scenes; generated apartments "
            "are split by style (A seen, B unseen) and seeded by scene"
        )
    cfg = BenchmarkConfig(
        seen_seeds=tuple(range(a.seen)),
        unseen_seeds=tuple(range(100, 100 + a.unseen)),
        episodes=a.episodes,
    )
    path = build_benchmark(Path(a.out), cfg, progress=not a.no_progress)
    scenes = f"{a.seen} seen (style A) + {a.unseen} unseen (style B) scenes"
    print(f"wrote {path}: {scenes}, {a.episodes} episodes each")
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


def cmd_import(a: argparse.Namespace) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScanImportWarning)
        summary = import_scene(IMPORT.build(a), progress=not a.no_progress)
    for w in caught:
        print(f"clipnav import: warning: {w.message}", file=sys.stderr)
    print(summary.text())
    return 0


def cmd_episodes_make(a: argparse.Namespace) -> int:
    out = Path(a.out) if a.out else Path(a.scene) / "episodes.json"
    episodes, report = make_episodes(Path(a.scene), EPISODE_GEN.build(a), out)
    print(f"wrote {out}: {len(episodes)} episodes")
    print(report.text())
    for e in episodes[:3]:
        print(f"  {e.id}: {e.instruction[:72]}  ({e.shortest_path_length:.1f} m)")
    given = "" if a.out is None else f" --episodes-file {out}"
    print(f"run them with: clipnav eval --scene {a.scene}{given} --out RESULTS")
    return 0


def cmd_episodes_import(a: argparse.Namespace) -> int:
    episodes = import_episodes(
        scan=a.scan,
        out=Path(a.out),
        reverie=Path(a.reverie) if a.reverie else None,
        r2rce=Path(a.r2rce) if a.r2rce else None,
        connectivity=Path(a.connectivity) if a.connectivity else None,
        house=Path(a.house) if a.house else None,
        split=a.split,
        scene=a.scene_name,
    )
    kind = "REVERIE" if a.reverie else "R2R-CE"
    targets = sum(e.goal.object_id is not None for e in episodes)
    print(
        f"wrote {a.out}: {len(episodes)} {kind} episodes of scan {a.scan} "
        f"({targets} with a target object, {len(episodes) - targets} with a goal point)"
    )
    for e in episodes[:3]:
        print(f"  {e.id}: {e.instruction[:72]}  ({e.shortest_path_length:.1f} m)")
    print(f"run them with: clipnav eval --scene DIR --episodes-file {a.out} --out RESULTS")
    return 0


BREAKDOWN = Options(ClipNavConfig, ("breakdown", "max_words"), flags={"breakdown": "--method"})
"""`breakdown-report`: the keyphrase method and word limit, as CLIP-Nav uses them."""


def cmd_breakdown_report(a: argparse.Namespace) -> int:
    cfg = BREAKDOWN.build(a)
    path = Path(a.reverie or a.r2rce)
    texts = read_instructions(path, "reverie" if a.reverie else "r2rce")
    report = build_report(texts, path.name, method=cfg.breakdown, max_words=cfg.max_words)
    print(format_report(report, worst=a.worst))
    return 0


# ---------------------------------------------------------------- the parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="clipnav",
        description="CLIP-Nav in a MuJoCo continuous simulator: build apartments or import "
        "scans, run navigators, evaluate, record and replay.",
    )
    p.add_argument("--version", action="version", version=f"clipnav {_version()}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("apartment", help="build a procedural apartment scene directory")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", required=True)
    s.add_argument("--style", choices=("A", "B"), default="A")
    s.add_argument("--episodes", type=int, default=0, help="also write K REVERIE-style episodes")
    s.set_defaults(func=cmd_apartment)

    s = sub.add_parser("render", help="render the four camera views and a map at a pose")
    s.add_argument("--scene", required=True)
    s.add_argument("--pose", required=True, help="X,Y,YAW (metres, metres, radians)")
    s.add_argument("--out", required=True)
    IMAGE_SIZE.add(s)
    s.set_defaults(func=cmd_render)

    s = sub.add_parser("run", help="run one episode and print its decisions and metrics")
    s.add_argument("--scene", required=True)
    s.add_argument("--episode", required=True, help="episode id")
    s.add_argument("--episodes-file", default=None)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--rerun", default=None, help="write a Rerun recording to FILE.rrd")
    add_navigator_args(s)
    s.set_defaults(func=cmd_run)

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
        "--retry-failed", action="store_true", help="on resume, run failed episodes again"
    )
    s.add_argument(
        "--unnavigable",
        choices=UNNAVIGABLE,
        default="refuse",
        help="episodes that start or end off the navigable map: refuse the run (default), "
        "or record them as failed",
    )
    PARALLEL.add(s)
    add_navigator_args(s)
    s.set_defaults(func=cmd_eval)

    s = sub.add_parser("bench", help="time rendering, CLIP and decisions against their floors")
    s.add_argument("--out", default=None, help="also write the results to FILE.json")
    BENCH.add(s)
    s.set_defaults(func=cmd_bench)

    s = sub.add_parser("summarize", help="side-by-side table of several results directories")
    s.add_argument("results", nargs="+")
    s.set_defaults(func=cmd_summarize)

    s = sub.add_parser(
        "benchmark-build",
        help="build the fixed seen/unseen apartment benchmark, or one from existing scenes",
    )
    s.add_argument("--out", required=True)
    s.add_argument(
        "--scenes",
        nargs="+",
        default=None,
        metavar="DIR",
        help="existing scene directories (imported scans, apartments) instead of apartments",
    )
    s.add_argument("--split", default=None, help="with --scenes: split name (default seen)")
    s.add_argument("--seed", type=int, default=None, help="with --scenes: episode seed (0)")
    s.add_argument(
        "--generic-activities",
        action="store_true",
        help="with --scenes: also target categories without an activity template",
    )
    s.add_argument("--seen", type=int, default=10, help="style A scenes")
    s.add_argument("--unseen", type=int, default=10, help="style B scenes")
    s.add_argument("--episodes", type=int, default=10, help="episodes per scene")
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_benchmark_build)

    s = sub.add_parser("replay", help="open a Rerun recording in the viewer (bound to 127.0.0.1)")
    s.add_argument("file", help="FILE.rrd written by `run --rerun`, `eval --rerun-dir` or `demo`")
    s.add_argument("--no-spawn", action="store_true", help="check the file, print how to open it")
    s.set_defaults(func=cmd_replay)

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

    s = sub.add_parser(
        "import",
        help="convert a scan mesh (Matterport OBJ, habitat/HM3D GLB, OBJ/GLB/PLY/DAE) to a scene",
    )
    IMPORT.add(s)
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_import)

    s = sub.add_parser(
        "episodes", help="episode files: make them for any scene, or import REVERIE / R2R-CE"
    )
    esub = s.add_subparsers(dest="episodes_command", required=True)
    e = esub.add_parser(
        "make", help="REVERIE-style, true-by-construction episodes for a scene with rooms, objects"
    )
    e.add_argument("--scene", required=True, help="scene directory")
    EPISODE_GEN.add(e)
    e.add_argument("--out", default=None, help="episodes file (default: SCENE/episodes.json)")
    e.set_defaults(func=cmd_episodes_make)
    e = esub.add_parser("import", help="REVERIE or R2R-CE -> clipnav episodes (no mesh needed)")
    src = e.add_mutually_exclusive_group(required=True)
    src.add_argument("--reverie", help="REVERIE_<split>.json")
    src.add_argument("--r2rce", help="R2R-CE <split>.json or .json.gz")
    e.add_argument("--connectivity", help="folder with <scan>_connectivity.json (REVERIE)")
    e.add_argument("--house", help="the scan's .house: REVERIE targets, R2R-CE goal rooms")
    e.add_argument("--scan", required=True, help="Matterport scan id, e.g. ac26ZMwG7aT")
    e.add_argument("--out", required=True, help="episodes file to write, FILE.json")
    e.add_argument("--split", default=None, help="split name (default: from the file name)")
    e.add_argument("--scene-name", default=None, help="scene name (default: the scan id)")
    e.set_defaults(func=cmd_episodes_import)

    s = sub.add_parser(
        "breakdown-report",
        help="how well the instruction breakdown keeps the landmarks of a REVERIE / R2R-CE file",
    )
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--reverie", help="REVERIE_<split>.json")
    src.add_argument("--r2rce", help="R2R-CE <split>.json or .json.gz")
    BREAKDOWN.add(s)
    s.add_argument("--worst", type=int, default=5, help="how many worst examples to show")
    s.set_defaults(func=cmd_breakdown_report)

    add_grounding_commands(sub)
    return p
