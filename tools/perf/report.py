"""`clipnav bench`: every row run in one process, the printed table and the JSON."""

from __future__ import annotations

import json
import platform
import tempfile
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from clipnav.tools.perf.floors import (
    BenchConfig,
    bench_clip,
    bench_decision,
    bench_render,
    load_scorer,
    open_bench_env,
)
from clipnav.tools.perf.precision import (
    bench_precision_rows,
    format_precision_rows,
    row_label,
    weights_label,
)
from clipnav.tools.perf.throughput import bench_episodes, bench_episodes_by_precision, bench_memory


def _machine() -> dict[str, Any]:
    import os

    import mujoco
    import torch
    from clipnav.navigator.scorers.capability import physical_cores, probe_cpu, usable_cpus

    cpu = probe_cpu()
    return {
        "cpus": os.cpu_count(),
        "usable_cpus": usable_cpus()[0],
        "physical_cores": physical_cores(),
        "cpu": cpu.model,
        "cpu_flags": list(cpu.flags),
        "bf16": cpu.bf16_note,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
    }


def run_bench(
    cfg: BenchConfig = BenchConfig(),
    scene_dir: Path | None = None,
    log: Callable[[str], None] = lambda s: None,
) -> dict[str, Any]:
    """Every row; ``scene_dir`` (with episodes.json) or a generated style-A apartment."""
    # open_clip first: imported after a Mesa GL context exists it crashes the process
    scorer = load_scorer(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        if scene_dir is None:
            from clipnav.tools.episodes.benchmark_set import build_scene

            log("building an apartment ...")
            scene_dir = Path(tmp) / "apartment"
            build_scene(
                cfg.seed, "A", scene_dir, episodes=max(cfg.episodes, cfg.precision_episodes)
            )
        config = {**asdict(cfg), "workers": cfg.worker_count}  # None: resolved here
        out: dict[str, Any] = {"config": config, "machine": _machine()}
        env = open_bench_env(scene_dir, cfg)
        try:
            log("render ...")
            out["render"] = bench_render(env, cfg)
            log("clip ...")
            out["clip"] = bench_clip(scorer, cfg)
            log("decision ...")
            out["decision"] = bench_decision(env, scorer, cfg)
            log(f"clip precisions {', '.join(cfg.precisions)} ...")
            out["precision"] = bench_precision_rows(env, scorer, cfg)
        finally:
            env.close()
        del scorer
        log("episodes per hour ...")
        out["episodes"] = bench_episodes(scene_dir, cfg)
        log("episodes per hour per precision ...")
        out["episodes_by_precision"] = bench_episodes_by_precision(scene_dir, cfg)
        log(f"memory over {cfg.memory_episodes[1]} episodes ...")
        out["memory"] = bench_memory(scene_dir, cfg)
    return out


def _met(ok: bool) -> str:
    return "yes" if ok else "NO"


def format_report(r: dict[str, Any]) -> str:
    """The printed table: each row, its floor, the ratio and whether the target is met."""
    c, m = r["config"], r["machine"]
    ren, clip, dec = r["render"], r["clip"], r["decision"]
    weights = weights_label(r["precision"]["weights"])
    rows = (
        ("render 4 cameras (ms)", "-", ren["clipnav_ms"], ren["bare_ms"], ren["ratio"],
         "<= 1.2", ren["ratio"] <= ren["target"]),
        ("CLIP score 4 views (ms)", "fp32", clip["score_ms"], clip["encode_ms"], clip["ratio"],
         "<= 1.1", clip["ratio"] <= clip["target"]),
        ("decision: render + act (ms)", "fp32", dec["decision_ms"], dec["floor_ms"],
         1 + dec["overhead"], "< 1.15", dec["overhead"] < dec["target"]),
    )  # fmt: skip
    lines = [
        f"clipnav bench: {c['clip_model']} ({weights}), {c['width']}x{c['height']} x 4 "
        f"cameras, {c['threads']} torch thread(s), medians of {c['repeats']}; "
        f"torch {m['torch']}, mujoco {m['mujoco']}",
        f"CPU: {m['cpu']}; flags {', '.join(m['cpu_flags']) or 'none of note'}; bf16 "
        f"{m['bf16']}; {m['usable_cpus']} usable CPUs of {m['cpus']}, "
        f"{m['physical_cores']} physical cores",
        f"{'row':<30}{'precision':>10}{'clipnav':>10}{'floor':>10}{'ratio':>8}{'target':>9}"
        f"{'met':>5}",
        *(
            f"{a:<30}{p:>10}{b:>10.2f}{f:>10.2f}{q:>8.3f}{t:>9}{_met(ok):>5}"
            for a, p, b, f, q, t, ok in rows
        ),
        f"  preprocess 4 views: {clip['preprocess_ms']:.2f} ms (in the CLIP row, not its floor)",
        f"  same pose re-rendered: bit-identical={ren['revisit_bit_identical']}; driven away "
        f"and back: bit-identical={ren['driven_return_bit_identical']} (off by "
        f"{ren['driven_return_offset_m']:.3f} m, {ren['driven_return_yaw_deg']:.1f} deg)",
        *format_precision_rows(r["precision"]),
        f"Seq CLIP-Nav, {c['episodes']} episodes x max {c['episode_steps']} decisions, CLIP "
        f"precision auto = {r['precision']['auto']}, never an emulated one (wall: model load "
        "and worker start included; steady: workers / s per episode)",
        f"  {'episodes/hour':<16}{'wall':>10}{'steady':>10}",
    ]
    lines += _episode_lines(r)
    return "\n".join(lines)


def _episode_lines(r: dict[str, Any]) -> list[str]:
    """The episodes/hour rows (serial, workers, per precision) and the memory line."""
    c, mem = r["config"], r["memory"]
    emulated = r["precision"].get("emulated", [])
    lines: list[str] = []
    for label, row in r["episodes"].items():
        if label == "speedup":
            speed = f"{row['wall']:>9.2f}x{row['steady']:>9.2f}x"
            lines.append(f"  {'speedup':<16}{speed}   over the faster serial row")
            continue
        lines.append(
            f"  {label:<16}{row['episodes_per_hour']:>10.0f}"
            f"{row['steady_episodes_per_hour']:>10.0f}"
            f"   {row['ok']}/{row['episodes']} ok, {row['wall_s']:.1f} s wall, "
            f"{row['episode_s_mean']:.2f} s per episode"
        )
    lines.append(
        f"  per precision, {c['precision_episodes']} episodes, serial, {c['workers']} threads"
        "    wall    steady   wall vs fp32"
    )
    for p, row in r["episodes_by_precision"].items():
        lines.append(
            f"  {row_label(p, emulated):<31}{row['episodes_per_hour']:>7.0f}"
            f"{row['steady_episodes_per_hour']:>10.0f}"
            f"{row['wall_vs_fp32']:>14.2f}x   {row['ok']}/{row['episodes']} ok, "
            f"{row['wall_s']:.1f} s wall, {row['episode_s_mean']:.2f} s per episode"
        )
    n1, n2 = mem["episodes"]
    lines.append(
        f"memory ({mem['navigator']}): RSS {mem['rss_mb'][0]:.1f} MB after {n1} episodes, "
        f"{mem['rss_mb'][1]:.1f} MB after {n2}: {100 * mem['growth']:+.2f}% "
        f"(target within 10%: {_met(abs(mem['growth']) <= mem['target'])})"
    )
    return lines


def bench_command(
    out: Path | None = None, cfg: BenchConfig = BenchConfig(), scene_dir: Path | None = None
) -> int:
    """`clipnav bench [--out FILE.json]`: run, print the table, write the JSON."""
    import sys

    results = run_bench(cfg, scene_dir, log=lambda s: print(s, file=sys.stderr, flush=True))
    print(format_report(results))
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
        print(f"wrote {out}")
    return 0
