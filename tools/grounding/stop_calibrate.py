"""Choose the fused-evidence stop threshold (``stop_threshold``, :mod:`navigator.verify`)
for a grounder on calibration scenes, from one navigation run that verified every
candidate target and never stopped at one; never on the benchmark.

The run: ``clipnav eval --benchmark CALIB --navigator value-map --never-stop --scorer clip
--clip-pretrained RUN ...`` on the calibration scenes (style A seeds 1100-1105, whose
layouts no grounder trains on). Each arrival at a candidate is a decision with
``evidence`` and ``rejected_target``. A run with threshold ``t`` drives the never-stop
run's trajectory up to its first arrival with ``evidence >= t`` and stops there (until
then it rejected every candidate, as the never-stop run did), so every threshold's
successes are counted from the one run: an episode succeeds at ``t`` when its first
arrival with evidence >= ``t`` meets the success condition
(:class:`~tools.evaluation.success.SuccessChecker` at the arrival's pose).

The threshold with the most successes wins, at the middle of its interval between the
evidence values seen (among ties the highest interval: fewer stops at wrong targets).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.tools.episodes.benchmark_set import BenchmarkConfig, benchmark_scenes

BENCHMARK_SCENES = frozenset(
    [f"apartment_A_{s:04d}" for s in BenchmarkConfig().seen_seeds]
    + [f"apartment_B_{s:04d}" for s in BenchmarkConfig().unseen_seeds]
)
"""Scene names of the fixed benchmark: refused as calibration scenes."""


class StopCalibrationError(ClipNavError):
    """A results directory cannot calibrate the stop threshold."""


@dataclass(frozen=True)
class Arrival:
    """One arrival at a candidate: its decision step, fused evidence, and whether
    stopping there would have succeeded."""

    step: int
    evidence: float
    success: bool


def arrivals_of(record: Mapping[str, Any]) -> list[tuple[int, float, tuple[float, float]]]:
    """(step, evidence, (x, y) metres) of every arrival in a record, in order."""
    out = []
    for d in record.get("decisions", []):
        if d.get("rejected_target") and "evidence" in d:
            out.append((int(d["step"]), float(d["evidence"]), (d["pose"][0], d["pose"][1])))
    return out


def successes(episodes: Sequence[Sequence[Arrival]], threshold: float) -> int:
    """Episodes whose first arrival with evidence >= ``threshold`` succeeds."""
    n = 0
    for arrivals in episodes:
        first = next((a for a in arrivals if a.evidence >= threshold), None)
        n += int(first is not None and first.success)
    return n


def choose_threshold(episodes: Sequence[Sequence[Arrival]]) -> dict[str, Any]:
    """The module's rule: {threshold, successes, episodes, arrivals, table}. ``table``:
    (threshold interval's upper end, successes) for each observed evidence value."""
    values = sorted({a.evidence for arrivals in episodes for a in arrivals})
    if not values or not any(a.success for arrivals in episodes for a in arrivals):
        raise StopCalibrationError(
            "no arrival at a candidate met the success condition; run more calibration "
            "episodes (clipnav eval --navigator value-map --never-stop --scorer clip "
            "--clip-pretrained RUN ...)"
        )
    table = [(v, successes(episodes, v)) for v in values]
    best = max(n for _, n in table)
    j = max(i for i, (_, n) in enumerate(table) if n == best)
    low = values[j - 1] if j > 0 else 0.0
    return {
        "threshold": round((low + values[j]) / 2.0, 4),
        "successes": best,
        "episodes": len(episodes),
        "arrivals": sum(len(a) for a in episodes),
        "table": [[round(v, 4), n] for v, n in table],
    }


def _check_run(results: Path) -> None:
    run = json.loads((results / "run.json").read_text()) if (results / "run.json").is_file() else {}
    nav = run.get("config", {}).get("navigator", {})
    if nav.get("navigator") != "value-map" or not nav.get("valuemap", {}).get("never_stop"):
        raise StopCalibrationError(
            f"{results} is not a value-map run with --never-stop; make one with `clipnav eval "
            "--benchmark CALIB --navigator value-map --never-stop --scorer clip --clip-pretrained "
            "RUN --out DIR ...`"
        )


def label_arrivals(results: Path, benchmark: Path) -> list[list[Arrival]]:
    """Every episode's arrivals in ``results`` (a never-stop value-map run), labelled with
    the success condition at their pose in the scenes of ``benchmark``."""
    import mujoco
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene
    from clipnav.tools.episodes.episode import load_episodes
    from clipnav.tools.evaluation.success import SuccessChecker

    _check_run(results)
    scenes = {s.directory.name: s for s in benchmark_scenes(benchmark)}
    records = [
        json.loads(line)
        for line in (results / "episodes.jsonl").read_text().splitlines()
        if line.strip()
    ]
    out: list[list[Arrival]] = []
    checkers: dict[str, tuple[Any, dict[str, Any]]] = {}
    for r in records:
        name = r["scene"]
        if name in BENCHMARK_SCENES:
            raise StopCalibrationError(
                f"{name} is a benchmark scene; calibrate on the calibration scenes "
                "(style A seeds 1100-1105), never on the benchmark"
            )
        if name not in scenes:
            raise StopCalibrationError(f"scene {name} is not in {benchmark}: {sorted(scenes)}")
        if name not in checkers:  # the benchmark's episodes file, which the run ran
            scene = load_scene(scenes[name].directory, RobotConfig())
            data = mujoco.MjData(scene.model)
            mujoco.mj_forward(scene.model, data)
            episodes = {e.id: e for e in load_episodes(scenes[name].episodes)}
            checkers[name] = (SuccessChecker(scene, data), episodes)
        checker, episodes = checkers[name]
        episode = episodes.get(r["episode_id"])
        ran = r.get("episode_fingerprint")
        if episode is None or (ran is not None and ran != episode.fingerprint):
            how = "is not in" if episode is None else "is another episode than the one in"
            raise StopCalibrationError(
                f"{results}: episode {r['episode_id']} of {name} {how} "
                f"{scenes[name].episodes}; calibrate with the benchmark the run ran"
            )
        goal = episode.goal
        out.append(
            [
                Arrival(step, ev, bool(checker.at(np.asarray(xy), goal)))
                for step, ev, xy in arrivals_of(r)
            ]
        )
    return out


def calibrate_stop(
    results: Sequence[Path], benchmark: Path, run: Path | None = None
) -> dict[str, Any]:
    """The stop threshold from never-stop runs ``results`` on the scenes of ``benchmark``;
    with a grounder ``run`` directory, written into its ``thresholds.json``."""
    episodes = [ep for r in results for ep in label_arrivals(Path(r), Path(benchmark))]
    result = choose_threshold(episodes)
    result["rule"] = (
        "tools.grounding.stop_calibrate: most simulated successes of 'stop at the first "
        "arrival with fused evidence >= t' on a never-stop value-map run of calibration scenes"
    )
    if run is not None:
        from clipnav.navigator.scorers.run_dir import RunDir

        rd = RunDir(Path(run))
        stored = rd.read_thresholds()
        stored["stop_threshold"] = result["threshold"]
        stored["stop_calibration"] = {k: v for k, v in result.items() if k != "table"}
        rd.write_thresholds(stored)
    return result
