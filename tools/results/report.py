"""The end of an evaluation: summary table, summary.json/.md, and plots."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from clipnav.sim.env import stored_navmap
from clipnav.sim.scene import load_meta
from clipnav.tools.episodes.episode import SceneJob
from clipnav.tools.results.plots import plot_metrics_per_split, plot_trajectories
from clipnav.tools.results.run_info import run_info
from clipnav.tools.results.store import ResultsStore
from clipnav.tools.results.summary import clip_precision_of, summarize, write_summary


def finish_run(store: ResultsStore, jobs: Sequence[SceneJob]) -> str:
    """Write summary files and plots for ``store``; return the printable report."""
    records = store.records()
    summary = summarize(
        records, clip_precision=clip_precision_of(store.config), run=run_info(store.config)
    )
    json_path, md_path = write_summary(store.directory, summary)
    bars = plot_metrics_per_split(summary, store.directory / "metrics_per_split.png")
    maps = plot_scene_maps(store, jobs)
    counts = store.counts()
    lines = [
        summary.format_table(),
        "",
        f"episodes: {counts['ok']} ok, {counts['failed']} errors (errors: episodes that "
        "raised; their tracebacks are in episodes.jsonl)",
        f"wrote {json_path}, {md_path}",
        f"plots: {bars}, {len(maps)} trajectory maps in {store.directory / 'maps'}",
    ]
    return "\n".join(lines)


def plot_scene_maps(store: ResultsStore, jobs: Sequence[SceneJob]) -> list[Path]:
    """One top-down map per scene with its episodes' trajectories, starts and goals."""
    by_id = {(e.scene, e.id): e for j in jobs for e in j.episodes}
    records = store.ok_records()
    out = []
    for job in jobs:
        keys = {(e.scene, e.id) for e in job.episodes}
        recs = [r for r in records if (r["scene"], r["episode_id"]) in keys]
        if not recs:
            continue
        meta = load_meta(job.scene_dir)
        navmap = stored_navmap(job.scene_dir)  # written when the env first ran
        eps = []
        for r in recs:
            e = by_id[(r["scene"], r["episode_id"])]
            eps.append(
                {
                    "id": e.id,
                    "trajectory": r["trajectory"],
                    "start": [e.start.x, e.start.y],
                    "goal": list(e.goal.point),
                    "reference_path": e.reference_array,
                    "success": bool(r["metrics"]["success"]),
                }
            )
        path = store.directory / "maps" / f"{meta.name}.png"
        plot_trajectories(
            ~navmap.navigable,
            (float(navmap.origin[0]), float(navmap.origin[1])),
            navmap.resolution,
            eps,
            path,
            title=meta.name,
            rooms=[(room.name, room.polygon_array) for room in meta.rooms],
        )
        out.append(path)
    return out
