"""Apartment scenes with episodes, one at a time (`clipnav apartment`) or as a fixed
benchmark set (`clipnav benchmark-build`): style A apartments are the "seen" split and
style B the "unseen" split, so RCS between them measures the generalisation gap. A
benchmark can also be made of existing scenes (`clipnav benchmark-build --scenes`)."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from clipnav.sim.apartment import ApartmentConfig, generate_apartment
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.scene import SceneMeta
from clipnav.tools.episodes.apartment import EpisodeGenConfig
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.episodes.scene import EpisodeReport
from clipnav.tools.episodes.scene import make_episodes as make_scene_episodes
from tqdm import tqdm

BENCHMARK_FORMAT = "clipnav-benchmark"
SPLIT_OF_STYLE = {"A": "seen", "B": "unseen"}


class BenchmarkError(ClipNavError):
    """A benchmark directory is missing or malformed."""


def build_scene(
    seed: int, style: str, out: Path, episodes: int = 0, episode_seed: int | None = None
) -> tuple[SceneMeta, list[Episode]]:
    """Generate an apartment into ``out`` and, if ``episodes`` > 0, its ``episodes.json``."""
    meta = generate_apartment(ApartmentConfig(seed=seed, style=style), Path(out))
    if episodes <= 0:
        return meta, []
    eps = make_episodes(
        Path(out), episodes, seed if episode_seed is None else episode_seed, SPLIT_OF_STYLE[style]
    )
    return meta, eps


def make_episodes(scene_dir: Path, count: int, seed: int, split: str) -> list[Episode]:
    """REVERIE-style episodes for a scene directory, written to ``episodes.json``."""
    config = EpisodeGenConfig(count=count, seed=seed, split=split)
    return make_scene_episodes(Path(scene_dir), config)[0]


@dataclass(frozen=True)
class BenchmarkConfig:
    """seen_seeds (style A) and unseen_seeds (style B); episodes per scene."""

    seen_seeds: tuple[int, ...] = tuple(range(10))
    unseen_seeds: tuple[int, ...] = tuple(range(100, 110))
    episodes: int = 10

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ConfigError(f"episodes per scene must be >= 1, got {self.episodes}")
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
        if not (d / "episodes.json").is_file():
            build_scene(seed, style, d, episodes=config.episodes)
        entries.append({"dir": name, "seed": seed, "style": style, "split": SPLIT_OF_STYLE[style]})
    manifest = {
        "format": BENCHMARK_FORMAT,
        "version": 1,
        "episodes_per_scene": config.episodes,
        "scenes": entries,
    }
    (out / "benchmark.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return out / "benchmark.json"


def build_benchmark_from_scenes(
    scenes: Sequence[Path], out: Path, config: EpisodeGenConfig, progress: bool = True
) -> tuple[Path, list[EpisodeReport]]:
    """A benchmark of existing scene directories (imported scans, apartments): each gets
    ``config.count`` episodes of split ``config.split`` written to its ``episodes.json``
    (made anew, so the set follows ``config``); ``benchmark.json`` in ``out`` names them by
    path relative to ``out``. Returns the manifest path and each scene's report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries, reports = [], []
    for scene in tqdm(list(scenes), desc="benchmark", unit="scene", disable=not progress):
        _, report = make_scene_episodes(Path(scene), config)
        reports.append(report)
        rel = os.path.relpath(Path(scene).resolve(), out.resolve())
        entries.append({"dir": rel, "scene": report.scene, "split": config.split})
    manifest = {
        "format": BENCHMARK_FORMAT,
        "version": 1,
        "episodes_per_scene": config.count,
        "episode_seed": config.seed,
        "scenes": entries,
    }
    (out / "benchmark.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return out / "benchmark.json", reports


def load_benchmark(path: Path) -> list[Path]:
    """Scene directories of a benchmark (``path`` is its directory or benchmark.json)."""
    path = Path(path)
    manifest = path / "benchmark.json" if path.is_dir() else path
    if not manifest.is_file():
        raise BenchmarkError(
            f"no benchmark.json at {path}; build one with `clipnav benchmark-build --out DIR`"
        )
    data = json.loads(manifest.read_text())
    if data.get("format") != BENCHMARK_FORMAT:
        raise BenchmarkError(f"{manifest} is not a clipnav benchmark (format {BENCHMARK_FORMAT!r})")
    return [manifest.parent / e["dir"] for e in data["scenes"]]
