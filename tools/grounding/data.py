"""Render grounding data: the four cameras at poses over navigable space, with labels.

Sources: generated training apartments (``A:1000-1055``; mixed appearance by default,
never the benchmark's seeds, never style B), scene directories (apartments or imported
scans with ``.house`` semantics), or a benchmark directory (its seen / unseen scenes, for
evaluation only). Poses are drawn uniformly over the navigable cells, plus a share near
the starts and goals of the scene's episodes when it has ``episodes.json`` and, in
training scenes, a share near the doors between rooms, turned so that one camera looks
through the doorway (what "enter the kitchen" needs: the next room seen from this one);
yaw uniform otherwise. Views are rendered at the navigation resolution with segmentation
and downscaled with the same antialiased bicubic resize the CLIP scorer uses.

Deterministic for a seed: scene ``k`` draws its poses from ``PCG64([seed, k])``, in
whichever worker process renders it. Resumable: a scene whose shard exists is not
rendered again.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from clipnav.sim.errors import ConfigError
from clipnav.tools.grounding.config import TRAIN_SPLITS, DataConfig
from clipnav.tools.grounding.labels import (
    ViewRecord,
    label_shares,
    room_at,
    surface_masks,
    surface_of,
    things_of,
)
from clipnav.tools.grounding.poses import scene_poses
from clipnav.tools.grounding.shards import (
    DataError,
    SceneEntry,
    label_counts,
    read_manifest,
    read_shard,
    write_manifest,
    write_shard,
)
from tqdm import tqdm

BENCHMARK_SEEDS: dict[str, frozenset[int]] = {
    "A": frozenset(range(10)),
    "B": frozenset(range(100, 110)),
}
"""Seeds of the fixed benchmark (``BenchmarkConfig`` in tools/episodes/benchmark_set.py,
which a test compares): never training data."""
TRAIN_STYLES = ("A",)
"""Styles generated apartments may have: B is the unseen style and is never trained on."""
_SPEC = re.compile(r"^([A-Za-z]):(\d+)(?:-(\d+))?$")


def parse_apartments(spec: str) -> list[tuple[str, int]]:
    """``"A:1000-1023"`` -> [("A", 1000), ..., ("A", 1023)]; ``"A:7"`` -> [("A", 7)].

    Refuses style B (the unseen style) and the benchmark's seeds."""
    m = _SPEC.match(spec.strip())
    if m is None:
        raise ConfigError(f"apartments must look like 'A:1000-1023' or 'A:7', got {spec!r}")
    style, lo = m.group(1).upper(), int(m.group(2))
    hi = int(m.group(3)) if m.group(3) else lo
    if hi < lo:
        raise ConfigError(f"apartment seed range {spec!r} is empty")
    if style not in TRAIN_STYLES:
        raise ConfigError(
            f"training apartments must have style {list(TRAIN_STYLES)}, got {style!r}: style B "
            "is the unseen style and is never trained on (evaluate on it with --benchmark)"
        )
    clash = sorted(set(range(lo, hi + 1)) & BENCHMARK_SEEDS.get(style, frozenset()))
    if clash:
        raise ConfigError(
            f"seeds {clash} are the benchmark's style-{style} seeds and must not be trained "
            f"on; use seeds outside {sorted(BENCHMARK_SEEDS[style])}, e.g. A:1000-1023"
        )
    return [(style, s) for s in range(lo, hi + 1)]


@dataclass(frozen=True)
class SceneSource:
    """A scene to render: its directory, split, and, for generated apartments, how to
    make it (style, seed) when the directory does not exist yet."""

    directory: Path
    split: str
    style: str | None = None
    seed: int | None = None
    read_only: bool = False
    appearance: str = "style"
    episodes: Path | None = None
    """The scene's episodes file when not its episodes.json (a benchmark's own)."""


def apartment_sources(spec: str, out: Path, config: DataConfig) -> list[SceneSource]:
    from clipnav.sim.apartment import ApartmentConfig

    plan = parse_apartments(spec)
    n_val = min(config.val_scenes, max(0, len(plan) - 1))
    sources = []
    for i, (style, seed) in enumerate(plan):
        appearance = apartment_appearance(config.appearance, i, config.variants)
        name = ApartmentConfig(seed=seed, style=style, appearance=appearance).name
        sources.append(
            SceneSource(
                out / "scenes" / name,
                "val" if i >= len(plan) - n_val else "train",
                style,
                seed,
                appearance=appearance,
            )
        )
    return sources


def apartment_appearance(appearance: str, index: int, variants: bool) -> str:
    """The appearance of the ``index``-th generated apartment: "mixed" alternates the
    style's own colours (even indices) and random colours (odd ones); with ``variants``
    random apartments are "varied"."""
    if appearance == "mixed":
        appearance = "style" if index % 2 == 0 else "random"
    return "varied" if variants and appearance == "random" else appearance


def scene_sources(
    directories: list[Path], config: DataConfig, split: str | None = None
) -> list[SceneSource]:
    """Scene directories as training data (the last ``val_scenes`` held out as "val"), or
    all of them in ``split`` (e.g. "calibration")."""
    if split is not None:
        return [SceneSource(Path(d), split) for d in directories]
    n_val = min(config.val_scenes, max(0, len(directories) - 1))
    return [
        SceneSource(Path(d), "val" if i >= len(directories) - n_val else "train")
        for i, d in enumerate(directories)
    ]


def benchmark_sources(benchmark: Path) -> list[SceneSource]:
    """The benchmark's scenes with splits "seen" / "unseen" (evaluation only; read-only),
    read through the schema of ``benchmark.json``."""
    from clipnav.tools.episodes.benchmark_set import benchmark_entries

    sources = []
    root = Path(benchmark) if Path(benchmark).is_dir() else Path(benchmark).parent
    for i, (directory, entry) in enumerate(benchmark_entries(Path(benchmark))):
        if entry.split is None:
            raise DataError(
                f"{Path(benchmark) / 'benchmark.json'}: scene {entry.dir!r} (scenes[{i}]): "
                "field split is required for grounding data (seen or unseen), but missing"
            )
        episodes = root / entry.episodes if entry.episodes else None
        sources.append(SceneSource(directory, entry.split, read_only=True, episodes=episodes))
    return sources


def _downscale(rgb: np.ndarray, size: int) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, size, size, 3) uint8, antialiased bicubic (as the scorer)."""
    if rgb.shape[1] == size and rgb.shape[2] == size:
        return rgb
    x = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div_(255.0)
    x = F.interpolate(x, size=(size, size), mode="bicubic", align_corners=False, antialias=True)
    x = x.clamp_(0.0, 1.0).mul_(255.0).round_().to(torch.uint8)
    return x.permute(0, 2, 3, 1).contiguous().numpy()


def shard_name(source: SceneSource) -> str:
    """Shard path of a source, relative to the data directory."""
    return f"shards/{source.directory.name}.npz"


def _scene_env(source: SceneSource, config: DataConfig) -> Any:
    """A NavEnv of the source's scene rendering segmentation at ``render_size``; a
    benchmark's scene is never written to (its navmap cache read, or built in memory)."""
    from clipnav.sim.env import EnvConfig, NavEnv
    from clipnav.sim.navmap import NAVMAP_FILE, NavMap, NavMapConfig, NavMapError
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene

    robot = RobotConfig(width=config.render_size, height=config.render_size, segmentation=True)
    scene = load_scene(source.directory, robot)
    navmap = None
    if source.read_only:
        try:
            navmap = NavMap.load(
                source.directory / NAVMAP_FILE, model=scene.model, config=NavMapConfig()
            )
        except NavMapError:
            navmap = NavMap.from_model(scene.model, NavMapConfig())
    return NavEnv(scene, EnvConfig(robot=robot, navmap_cache=not source.read_only), navmap=navmap)


def render_scene(
    source: SceneSource, index: int, config: DataConfig
) -> tuple[SceneEntry, np.ndarray, list[ViewRecord], np.ndarray]:
    """Render one scene's views: (entry, images (N, S, S, 3) uint8, records, surfaces
    (N, S, S) uint8)."""
    from clipnav.sim.geometry import Pose2D
    from clipnav.sim.robot import CAMERA_NAMES

    env = _scene_env(source, config)
    scene = env.scene
    try:
        meta = scene.meta
        geom_label = {}
        things = things_of(meta)
        for g in range(scene.model.ngeom):
            prefix = scene.label_of_geom(g)
            if prefix in things:
                geom_label[g] = prefix
        geom_surface = np.array(
            [surface_of(scene.model.geom(g).name) for g in range(scene.model.ngeom)], np.uint8
        )
        doors = config.door_share if source.split in TRAIN_SPLITS else 0.0
        free = env.navmap.free_points()
        poses = scene_poses(source.directory, meta, free, config, index, doors, source.episodes)
        env.reset(seed=config.seed)
        images, records, surfaces = [], [], []
        for x, y, yaw in poses:
            obs = env.teleport(Pose2D(float(x), float(y), float(yaw)))
            seg = obs.views.segmentation
            if seg is None:
                raise DataError("the renderer returned no segmentation")
            images.append(_downscale(obs.views.rgb, config.size))
            surfaces.append(surface_masks(seg, geom_surface, config.size))
            room = room_at(meta, np.array([x, y]))
            pose = (round(float(x), 4), round(float(y), 4), round(float(yaw), 5))
            for cam, shares in zip(CAMERA_NAMES, label_shares(seg, geom_label), strict=True):
                records.append(ViewRecord(meta.name, cam, pose, room, shares))
    finally:
        env.close()
    entry = SceneEntry(
        meta.name, source.split, shard_name(source), len(records), meta.style or "", things
    )
    return entry, np.concatenate(images), records, np.concatenate(surfaces)


def _ensure_scene(source: SceneSource, config: DataConfig) -> None:
    if source.seed is None or (source.directory / "scene.json").is_file():
        return
    from clipnav.sim.apartment import ApartmentConfig, generate_apartment

    generate_apartment(
        ApartmentConfig(seed=source.seed, style=source.style or "A", appearance=source.appearance),
        source.directory,
    )


def _render_into(job: tuple[SceneSource, int, DataConfig, Path]) -> SceneEntry:
    """Make (if needed) and render one scene, write its shard; returns its entry."""
    source, k, config, out = job
    _ensure_scene(source, config)
    entry, images, records, surfaces = render_scene(source, k, config)
    write_shard(out / entry.shard, images, records, surfaces)
    return entry


def _start_worker() -> None:
    """A render worker: one torch thread (the downscale) and, on Mesa's software
    renderer, one render thread, so that N workers use N cores."""
    torch.set_num_threads(1)
    os.environ.setdefault("LP_NUM_THREADS", "1")


def _rendered(
    jobs: list[tuple[SceneSource, int, DataConfig, Path]], workers: int
) -> Iterator[SceneEntry]:
    """The entries of ``jobs`` in order, rendered by ``workers`` processes (1: here)."""
    if workers <= 1 or len(jobs) <= 1:
        before = torch.get_num_threads()
        torch.set_num_threads(1)  # the downscale: 2 threads cost a third more CPU here
        try:
            yield from map(_render_into, jobs)
        finally:
            torch.set_num_threads(before)
        return
    yield from _rendered_by_pool(jobs, min(workers, len(jobs)))


MAX_WORKER_DEATHS = 3
"""Render worker processes that may die (a crash in native code, the OOM killer) in one
``build_data`` before it gives up; each death restarts the pool on the scenes not yet
done."""


def _rendered_by_pool(
    jobs: list[Any], workers: int, render: Callable[[Any], Any] = _render_into
) -> Iterator[Any]:
    """``render(job)`` of each of ``jobs`` in order, from a pool of ``workers`` spawned
    processes (``render`` must be importable by them). A worker that dies takes no scene
    with it: the pool is started again on the scenes not yet done, at most
    :data:`MAX_WORKER_DEATHS` times, each said in one line on stderr
    (``multiprocessing.Pool`` would wait forever for the dead worker's scene)."""
    ctx = multiprocessing.get_context("spawn")  # a fresh GL context per worker
    done: dict[int, Any] = {}
    next_k, deaths = 0, 0
    while next_k < len(jobs):
        todo = [k for k in range(next_k, len(jobs)) if k not in done]
        pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_start_worker)
        futures: dict[Future[Any], int] = {}
        try:
            futures = {pool.submit(render, jobs[k]): k for k in todo}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                while next_k in done:
                    yield done.pop(next_k)
                    next_k += 1
        except BrokenProcessPool:
            for future, k in futures.items():  # scenes finished before the death are kept
                finished = future.done() and not future.cancelled()
                if k >= next_k and finished and future.exception() is None:
                    done[k] = future.result()
            deaths += 1
            if deaths > MAX_WORKER_DEATHS:
                raise DataError(
                    f"render worker processes died {deaths} times; the scenes written are "
                    "kept: run the command again to resume"
                ) from None
            left = len(jobs) - next_k - len(done)
            print(
                f"grounding data: a render worker process died; restarting the pool on "
                f"the {left} scenes not yet done",
                file=sys.stderr,
            )
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def build_data(
    sources: list[SceneSource],
    out: Path,
    config: DataConfig,
    progress: bool = True,
    workers: int = 1,
) -> Path:
    """Render every source into ``out`` (resuming), write the manifest; returns its path.

    workers: processes rendering scenes side by side (the data is the same for any
    number). A directory that already holds data made with another config is refused.
    Rendering imports mujoco: call ``sim.gl.configure()`` before anything imports it (the
    CLI does)."""
    if not sources:
        raise ConfigError("no scenes to render: give scenes, a benchmark or apartments")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = asdict(config)
    entries: dict[str, SceneEntry] = {}
    if (out / "manifest.json").is_file():
        old = read_manifest(out)
        if old["config"] != cfg:
            keys = sorted(k for k in {*old["config"], *cfg} if old["config"].get(k) != cfg.get(k))
            was = ", ".join(f"{k}={old['config'].get(k)!r}" for k in keys)
            now = ", ".join(f"{k}={cfg.get(k)!r}" for k in keys)
            raise DataError(f"{out} holds data made with {was}, not {now}; use another --out")
        entries = {s["name"]: SceneEntry.from_json(s) for s in old["scenes"]}
    done = {e.shard for e in entries.values()}
    jobs = [
        (source, k, config, out)
        for k, source in enumerate(sources)
        if not (shard_name(source) in done and (out / shard_name(source)).is_file())
    ]
    bar = tqdm(total=len(sources), desc="grounding data", unit="scene", disable=not progress)
    bar.update(len(sources) - len(jobs))
    t0, views = time.perf_counter(), 0
    for entry in _rendered(jobs, workers):
        entries[entry.name] = entry
        views += entry.views
        write_manifest(out, config.size, cfg, list(entries.values()), {})
        bar.update(1)
        bar.set_postfix(views=views, views_per_s=f"{views / (time.perf_counter() - t0):.0f}")
    bar.close()
    ordered = list(entries.values())
    counts = label_counts((e, read_shard(out / e.shard).records) for e in ordered)
    write_manifest(out, config.size, cfg, ordered, counts)
    return out / "manifest.json"
