"""Apartment scenes with episodes, one at a time (`clipnav apartment`) or as a fixed
benchmark set (`clipnav benchmark-build`): style A apartments are the "seen" split and
style B the "unseen" split, so RCS between them measures the generalisation gap. A
benchmark can also be made of existing scenes (`clipnav benchmark-build --scenes`)."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.output import build_beside, check_new, check_writable, os_error, replace_dir
from clipnav.sim.scene import SceneMeta
from clipnav.sim.schema import (
    Name,
    Strict,
    check_header,
    items_named,
    problem,
    read_json,
    validate,
)
from clipnav.tools.episodes.apartment import EpisodeGenConfig
from clipnav.tools.episodes.episode import Episode, save_episodes
from clipnav.tools.episodes.scene import EpisodeReport, generate_episodes
from clipnav.tools.episodes.scene import make_episodes as make_scene_episodes
from pydantic import Field
from tqdm import tqdm

BENCHMARK_FORMAT = "clipnav-benchmark"
BENCHMARK_VERSION = 1
SPLIT_OF_STYLE = {"A": "seen", "B": "unseen"}
EPISODES_DIR = "episodes"
"""Where `benchmark-build --scenes` writes each scene's episodes, inside the benchmark."""


class BenchmarkError(ClipNavError):
    """A benchmark directory is missing or malformed."""


class BenchmarkEntryModel(Strict):
    """One scene of ``benchmark.json``: its directory (relative to the benchmark, or
    absolute), and, as `benchmark-build` writes them, its seed and style, or its scene name
    and episodes file (relative to the benchmark; default ``DIR/episodes.json``)."""

    dir: Name
    split: Name | None = None
    seed: Annotated[int, Field(ge=0)] | None = None
    style: Literal["A", "B"] | None = None
    scene: Name | None = None
    episodes: Name | None = None


class BenchmarkModel(Strict):
    """``benchmark.json``."""

    format: Literal["clipnav-benchmark"]
    version: int = 1
    episodes_per_scene: Annotated[int, Field(ge=1)] | None = None
    episode_seed: int | None = None
    scenes: list[BenchmarkEntryModel]


@dataclass(frozen=True)
class BenchmarkScene:
    """A benchmark's scene directory and the episodes file it is run with."""

    directory: Path
    episodes: Path


def build_scene(
    seed: int,
    style: str,
    out: Path,
    episodes: int = 0,
    episode_seed: int | None = None,
    *,
    force: bool = False,
) -> tuple[SceneMeta, list[Episode]]:
    """Generate an apartment into ``out`` and, if ``episodes`` > 0, its ``episodes.json``.

    An existing ``out`` is replaced only with ``force``, and then whole: the scene is
    built in a directory beside it and renamed into place (no file of the old scene
    survives, and a build that fails leaves ``out`` as it was)."""
    out = Path(out)
    config = ApartmentConfig(seed=seed, style=style)
    if episodes < 0:
        raise ConfigError(f"--episodes must be >= 0 (0: no episodes), got {episodes}")
    gen = None
    if episodes > 0:
        e_seed = seed if episode_seed is None else episode_seed
        gen = EpisodeGenConfig(count=episodes, seed=e_seed, split=SPLIT_OF_STYLE[style])
    check_new(out, force=force)
    tmp = build_beside(out)
    try:
        meta = generate_apartment(config, tmp)
        eps = make_scene_episodes(tmp, gen, tmp / "episodes.json")[0] if gen else []
        replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return meta, eps


def make_episodes(
    scene_dir: Path, count: int, seed: int, split: str, *, force: bool = False
) -> list[Episode]:
    """REVERIE-style episodes for a scene directory, written to ``episodes.json``
    (replacing one only with ``force``)."""
    config = EpisodeGenConfig(count=count, seed=seed, split=split)
    return make_scene_episodes(Path(scene_dir), config, force=force)[0]


@dataclass(frozen=True)
class BenchmarkConfig:
    """seen_seeds (style A) and unseen_seeds (style B); episodes per scene."""

    seen_seeds: tuple[int, ...] = tuple(range(10))
    unseen_seeds: tuple[int, ...] = tuple(range(100, 110))
    episodes: int = 10

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ConfigError(f"episodes per scene must be >= 1, got {self.episodes}")
        if not self.seen_seeds and not self.unseen_seeds:
            raise ConfigError("a benchmark needs scenes: --seen and --unseen are both 0")
        if set(self.seen_seeds) & set(self.unseen_seeds):
            raise ConfigError("seen and unseen seeds must differ")


def build_benchmark(
    out: Path, config: BenchmarkConfig = BenchmarkConfig(), progress: bool = True
) -> Path:
    """Build every scene (skipping ones already built) and write ``benchmark.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    plan = [(s, "A") for s in config.seen_seeds] + [(s, "B") for s in config.unseen_seeds]
    for seed, style in tqdm(plan, desc="benchmark", unit="scene", disable=not progress):
        name = f"apartment_{style}_{seed:04d}"
        d = out / name
        if not (d / "episodes.json").is_file():  # not built yet, or a build cut short
            build_scene(seed, style, d, episodes=config.episodes, force=True)
        entries.append({"dir": name, "seed": seed, "style": style, "split": SPLIT_OF_STYLE[style]})
    manifest = {
        "format": BENCHMARK_FORMAT,
        "version": 1,
        "episodes_per_scene": config.episodes,
        "scenes": entries,
    }
    _write_manifest(out / "benchmark.json", manifest)
    return out / "benchmark.json"


def build_benchmark_from_scenes(
    scenes: Sequence[Path], out: Path, config: EpisodeGenConfig, progress: bool = True
) -> tuple[Path, list[EpisodeReport]]:
    """A benchmark of existing scene directories (imported scans, apartments), which are
    only read: each gets ``config.count`` episodes of split ``config.split``, written to
    ``out/episodes/<scene>.json``; ``benchmark.json`` in ``out`` names each scene by path
    relative to ``out`` and its episodes file. Every scene's episodes are made before the
    first file is written. Returns the manifest path and each scene's report."""
    out = Path(out)
    dirs = _distinct_scene_dirs(scenes, out)
    check_writable(out)
    made = []
    for d in tqdm(dirs, desc="benchmark", unit="scene", disable=not progress):
        made.append(generate_episodes(d, config))
    names = [report.scene for _, report in made]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise BenchmarkError(
            f"scenes {twice} are named alike in their scene.json; episodes are keyed by scene "
            "name, so a benchmark needs scenes of distinct names"
        )
    entries = []
    try:
        (out / EPISODES_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise os_error(out / EPISODES_DIR, exc) from None
    for d, (episodes, report) in zip(dirs, made, strict=True):
        rel_episodes = f"{EPISODES_DIR}/{report.scene}.json"
        save_episodes(out / rel_episodes, report.scene, episodes)
        rel = os.path.relpath(d.resolve(), out.resolve())
        entries.append(
            {"dir": rel, "scene": report.scene, "split": config.split, "episodes": rel_episodes}
        )
    manifest = {
        "format": BENCHMARK_FORMAT,
        "version": 1,
        "episodes_per_scene": config.count,
        "episode_seed": config.seed,
        "scenes": entries,
    }
    _write_manifest(out / "benchmark.json", manifest)
    return out / "benchmark.json", [report for _, report in made]


def _distinct_scene_dirs(scenes: Sequence[Path], out: Path) -> list[Path]:
    """The scene directories, each once, none of them ``out`` or holding it."""
    dirs = [Path(s) for s in scenes]
    seen: dict[Path, Path] = {}
    for d in dirs:
        if not d.is_dir():
            what = "is a file" if d.exists() else "does not exist"
            raise BenchmarkError(f"--scenes {d} {what}; give scene directories")
        key = d.resolve()
        if key in seen:
            raise BenchmarkError(f"--scenes names {seen[key]} twice (as {d}); give each scene once")
        seen[key] = d
        target = out.resolve()
        if target == key or key in target.parents:
            raise BenchmarkError(
                f"--out {out} is inside the scene {d}; scenes are only read, so write the "
                "benchmark elsewhere"
            )
    return dirs


def _write_manifest(path: Path, manifest: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.writing")
    try:
        tmp.write_text(json.dumps(manifest, indent=1) + "\n")
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise os_error(path, exc) from None


def benchmark_entries(path: Path) -> list[tuple[Path, BenchmarkEntryModel]]:
    """Each scene directory of a benchmark with its checked entry (``path`` is the
    benchmark's directory or its benchmark.json)."""
    path = Path(path)
    manifest = path / "benchmark.json" if path.is_dir() else path
    if not manifest.is_file():
        raise BenchmarkError(
            f"no benchmark.json at {path}; build one with `clipnav benchmark-build --out DIR`"
        )
    model = check_benchmark_json(read_json(manifest, BenchmarkError, "benchmark.json"), manifest)
    return [(manifest.parent / e.dir, e) for e in model.scenes]


def benchmark_scenes(path: Path) -> list[BenchmarkScene]:
    """Scene directories of a benchmark and their episodes files (``path`` is its
    directory or benchmark.json)."""
    path = Path(path)
    root = path if path.is_dir() else path.parent
    return [
        BenchmarkScene(d, root / e.episodes if e.episodes else d / "episodes.json")
        for d, e in benchmark_entries(path)
    ]


def check_benchmark_json(data: Any, source: Path) -> BenchmarkModel:
    """``data`` (the parsed ``benchmark.json`` ``source``) checked whole: its schema, at
    least one scene, each directory, scene name and episodes file named once."""
    check_header(
        data,
        BENCHMARK_FORMAT,
        BENCHMARK_VERSION,
        source=source,
        error=BenchmarkError,
        what="clipnav benchmark",
    )
    item_of = items_named("scenes", "scene", data, id_field="dir")
    model = validate(BenchmarkModel, data, source=source, error=BenchmarkError, item_of=item_of)
    if not model.scenes:
        raise BenchmarkError(f"{source} lists no scenes: nothing to run")
    for field in ("dir", "scene", "episodes"):
        seen: dict[str, int] = {}
        for i, e in enumerate(model.scenes):
            value = getattr(e, field)
            if value is None:
                continue
            if value in seen:
                where = f"scene {e.dir!r} (scenes[{i}])"
                raise BenchmarkError(
                    problem(
                        str(source),
                        where,
                        field,
                        f"{value!r} is named twice (scenes[{seen[value]}] too)",
                    )
                )
            seen[value] = i
    return model


def load_benchmark(path: Path) -> list[Path]:
    """Scene directories of a benchmark (``path`` is its directory or benchmark.json)."""
    return [s.directory for s in benchmark_scenes(path)]
