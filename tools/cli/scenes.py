"""`clipnav apartment`, `render`, `import`, `benchmark-build`: the commands that make or
look at scene directories, each parser beside its function."""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.geometry import Pose2D, wrap_angle
from clipnav.sim.importer import ImportConfig, ScanImportWarning, import_scene
from clipnav.sim.navmap import NavMap
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.options import Options
from clipnav.tools.episodes.apartment import EpisodeGenConfig
from clipnav.tools.episodes.benchmark_set import (
    BenchmarkConfig,
    build_benchmark,
    build_benchmark_from_scenes,
    build_scene,
)
from clipnav.tools.evaluation.preflight import (
    check_output_file,
    run_episode_of,
    scene_directory,
)
from clipnav.tools.viz.figures import compose, topdown_map, views_strip

IMAGE_SIZE = Options(RobotConfig, ("width", "height"))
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


def cmd_apartment(a: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    meta, eps = build_scene(a.seed, a.style, Path(a.out), episodes=a.episodes, force=a.force)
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
    scene_dir = scene_directory(Path(a.scene))
    episode = run_episode_of(scene_dir, a.episode) if a.episode else None
    pose = episode.start if episode is not None else Pose2D.parse(a.pose)
    if episode is None:
        yaw_warning(a.pose, pose)
    robot = IMAGE_SIZE.build(a)
    scene = load_scene(scene_dir, robot)
    check_output_file(Path(a.out))
    env = NavEnv(scene, EnvConfig(robot=robot))
    try:
        off_map_warning(env.navmap, pose)
        obs = env.teleport(pose)
        goal = episode.goal.point if episode is not None else None
        title = f"{episode.id}: {episode.instruction}" if episode is not None else scene.meta.name
        top = topdown_map(env.navmap, scene.meta, pose=pose, goal=goal, title=title)
        img = compose(views_strip(obs.views.rgb), top)
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        img.save(a.out)
    finally:
        env.close()
    at = f"the start of episode {episode.id}" if episode is not None else "the pose"
    print(
        f"wrote {a.out} ({img.width}x{img.height}): views front, left, back, right at {at} "
        f"({pose.x:.2f}, {pose.y:.2f}, yaw {math.degrees(wrap_angle(pose.yaw)):.0f} deg), and a map"
    )
    return 0


def warn(message: str) -> None:
    print(f"clipnav: warning: {message}", file=sys.stderr)


def yaw_warning(text: str, pose: Pose2D) -> None:
    """A warning when a bare yaw (radians) is larger than a full turn: meant as degrees?"""
    yaw_text = text.split(",")[-1].strip().lower()
    if not yaw_text.endswith("deg") and abs(pose.yaw) > 2.0 * math.pi:
        warn(
            f"yaw {yaw_text} is in radians ({math.degrees(pose.yaw):.0f} deg); for degrees "
            f"write {yaw_text}deg"
        )


def off_map_warning(navmap: NavMap, pose: Pose2D) -> None:
    """A warning when ``pose`` is not on the navigable map (outside the house, in a wall)."""
    if navmap.is_free(pose.xy):
        return
    nx, ny = navmap.nearest_free(pose.xy)
    warn(
        f"pose ({pose.x:.2f}, {pose.y:.2f}) is not on the navigable map (outside the house, "
        "in a wall or too close to one): the views show what a camera there sees; the "
        f"nearest navigable point is ({nx:.2f}, {ny:.2f}), or use --episode ID"
    )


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
    if min(a.seen_from, a.unseen_from) < 0:
        raise ConfigError(
            f"--seen-from and --unseen-from must be >= 0, got {a.seen_from}, {a.unseen_from}"
        )
    cfg = BenchmarkConfig(
        seen_seeds=tuple(range(a.seen_from, a.seen_from + a.seen)),
        unseen_seeds=tuple(range(a.unseen_from, a.unseen_from + a.unseen)),
        episodes=a.episodes,
    )
    path = build_benchmark(Path(a.out), cfg, progress=not a.no_progress)
    scenes = (
        f"{a.seen} seen (style A{_seed_span(cfg.seen_seeds)}) + {a.unseen} unseen "
        f"(style B{_seed_span(cfg.unseen_seeds)}) scenes"
    )
    print(f"wrote {path}: {scenes}, {a.episodes} episodes each")
    return 0


def _seed_span(seeds: tuple[int, ...]) -> str:
    """The text ', seeds 0-9' naming consecutive seeds (empty for none)."""
    if not seeds:
        return ""
    return f", seed {seeds[0]}" if len(seeds) == 1 else f", seeds {seeds[0]}-{seeds[-1]}"


def cmd_import(a: argparse.Namespace) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScanImportWarning)
        summary = import_scene(IMPORT.build(a), progress=not a.no_progress)
    for w in caught:
        print(f"clipnav import: warning: {w.message}", file=sys.stderr)
    print(summary.text())
    return 0


def add_apartment(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("apartment", help="build a procedural apartment scene directory")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", required=True)
    s.add_argument("--style", choices=("A", "B"), default="A")
    s.add_argument("--episodes", type=int, default=0, help="also write K REVERIE-style episodes")
    s.add_argument(
        "--force", action="store_true", help="replace an existing --out whole (default: refuse)"
    )
    s.set_defaults(func=cmd_apartment)


def add_render(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser("render", help="render the four camera views and a map at a pose")
    s.add_argument("--scene", required=True)
    at = s.add_mutually_exclusive_group(required=True)
    at.add_argument(
        "--pose", help="X,Y,YAW: metres, metres, radians (or degrees: 90deg), e.g. 2,3,90deg"
    )
    at.add_argument("--episode", help="render at this episode's start (SCENE/episodes.json)")
    s.add_argument("--out", required=True)
    IMAGE_SIZE.add(s)
    s.set_defaults(func=cmd_render)


def add_benchmark_build(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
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
    s.add_argument(
        "--seen-from",
        type=int,
        default=0,
        help="first style A seed (the benchmark's: 0; e.g. 2000 for a development set)",
    )
    s.add_argument(
        "--unseen-from",
        type=int,
        default=100,
        help="first style B seed (the benchmark's: 100; e.g. 2100 for a development set)",
    )
    s.add_argument("--episodes", type=int, default=10, help="episodes per scene")
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_benchmark_build)


def add_import(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    s = sub.add_parser(
        "import",
        help="convert a scan mesh (Matterport OBJ, habitat/HM3D GLB, OBJ/GLB/PLY/DAE) to a scene",
    )
    IMPORT.add(s)
    s.add_argument("--force", dest="overwrite", action="store_true", help="the same as --overwrite")
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(func=cmd_import)
