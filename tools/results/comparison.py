"""Several results directories side by side: :func:`compare` (`clipnav summarize A B`).

Each run is a column group of the metrics and outcomes of :mod:`tools.results.summary`.
Every run after the first is set against the first: its outcome gap (per outcome and
split, in percentage points, labelled by each run's navigator and scorer, e.g. a learned
grounder against the semantic oracle) and its paired SR test on the episodes both ran
(:mod:`tools.results.significance`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clipnav.tools.results.run_info import run_info
from clipnav.tools.results.significance import paired_lines
from clipnav.tools.results.store import read_records, read_run
from clipnav.tools.results.summary import (
    METRICS,
    OVERALL,
    SR_CI_LABEL,
    Summary,
    SummaryError,
    format_cell,
    format_interval,
    format_number,
    markdown_table,
    metric_header,
    plain_row,
    plain_table,
    summarize,
)
from clipnav.tools.results.taxonomy import LABELS as OUTCOME_LABELS
from clipnav.tools.results.taxonomy import OUTCOMES, gap_rows


def run_label(directory: Path, run: Mapping[str, Any]) -> str:
    """``"<navigator>, <scorer> (<dir name>)"`` from run.json's ``config.navigator``: a
    column group's label names the navigator, the scorer and its grounder."""
    name = run_info(run.get("config", {})).navigator
    return f"{name}, {scorer_label(run)} ({Path(directory).name})"


def scorer_label(run: Mapping[str, Any]) -> str:
    """The scorer run.json's ``config.navigator`` names (:func:`~.run_info.run_info`):
    ``semantic oracle``, ``learned:<run>`` for a grounder run directory,
    ``clip:<model>/<weights>``, ``no scorer`` for the random walk, ``?`` when the config
    does not say."""
    info = run_info(run.get("config", {}))
    if info.scorer in ("none", "semantic-oracle", "?"):
        return {"none": "no scorer", "semantic-oracle": "semantic oracle"}.get(info.scorer, "?")
    if info.scorer == "learned":
        return f"learned:{Path(str(info.grounder)).name}"
    nav = run["config"]["navigator"]
    model, pretrained = str(nav.get("clip_model")), nav.get("clip_pretrained")
    weights = "random" if pretrained is None else Path(pretrained).name
    return f"clip:{Path(model).stem if model.endswith('.json') else model}/{weights}"


@dataclass(frozen=True)
class _Run:
    """One results directory as :func:`compare` shows it."""

    label: str  # run_label
    who: str  # "<navigator> with <scorer>"
    name: str  # the results directory's name
    summary: Summary
    records: list[dict[str, Any]]


def _load(directory: Path, split_names: tuple[str, str]) -> _Run:
    run = read_run(directory)
    records = read_records(directory)
    info = run_info(run.get("config", {}))
    who = f"{info.navigator} with {scorer_label(run)}"
    summary = summarize(records, split_names, run=info)
    return _Run(run_label(directory, run), who, directory.name, summary, records)


_ROW_KEYS: tuple[str, ...] = (
    *("n", "errors", "sr", "sr_ci95", *METRICS[1:]),
    *(f"outcome:{o}" for o in OUTCOMES),
    *("stop_mean", "stop_median"),
)
_ROW_NAMES: dict[str, str] = {
    "n": "N",
    "errors": "Errors",
    "sr_ci95": SR_CI_LABEL,
    **{m: metric_header(m) for m in METRICS},
    **{f"outcome:{o}": OUTCOME_LABELS[o] + " %" for o in OUTCOMES},
    "stop_mean": "Stop dist mean (m)",
    "stop_median": "Stop dist median (m)",
}


def _column(summary: Summary, split: str, key: str) -> str:
    """The cell of row ``key`` in ``summary``'s ``split`` column (or its RCS column)."""
    if split == "RCS":
        if key not in METRICS:
            return ""
        return "-" if summary.rcs is None else format_number(summary.rcs[key], 1)
    stats = summary.overall if split == OVERALL else summary.splits.get(split)
    if stats is None:
        return "-"
    if key in ("n", "errors"):
        return str(stats.count if key == "n" else stats.errors)
    if key == "sr_ci95":
        return format_interval(stats.sr_ci95)
    if key.startswith(("outcome:", "stop_")):
        t = None if summary.taxonomy is None else summary.taxonomy.get(split)
        if t is None:
            return "-"
        if key.startswith("outcome:"):
            return format_cell("sr", t.fraction(key.removeprefix("outcome:")))
        return format_number(
            t.stop_distance_mean if key == "stop_mean" else t.stop_distance_median, 2
        )
    return format_cell(key, stats.value(key))


def _gap(first: _Run, other: _Run, markdown: bool) -> str:
    """The outcome gap table of ``other`` against ``first`` (empty without taxonomies)."""
    a, b = first.summary.taxonomy, other.summary.taxonomy
    if a is None or b is None:
        return ""
    title = (
        f"\nOutcome gap: {other.who} ({other.name}) minus {first.who} ({first.name}), "
        "percentage points of each run's episodes\n"
    )
    table = gap_rows(a, b)
    return title + (markdown_table(table) if markdown else plain_table(table))


def compare(
    dirs: Sequence[Path],
    split_names: tuple[str, str] = ("seen", "unseen"),
    *,
    markdown: bool = False,
) -> str:
    """Side-by-side table of several results directories: rows are metrics, and each run
    has a column group ``split_names[0] | split_names[1] | all | RCS``. Below it, for each
    run after the first, its outcome gap against the first (per outcome and split, labelled
    by each run's navigator and scorer) and its paired SR test on the shared episodes."""
    if not dirs:
        raise SummaryError("compare() needs at least one results directory")
    runs = [_load(Path(d), split_names) for d in dirs]
    sub = [split_names[0], split_names[1], OVERALL, "RCS"]
    body = [
        [_ROW_NAMES[k]] + [_column(r.summary, split, k) for r in runs for split in sub]
        for k in _ROW_KEYS
    ]
    first = runs[0]
    gaps = "".join(_gap(first, r, markdown) for r in runs[1:])
    paired = "".join(
        paired_lines(first.label, first.records, r.label, r.records, split_names, OVERALL)
        for r in runs[1:]
    )
    if markdown:
        header = ["Metric"] + [f"{r.label}: {split}" for r in runs for split in sub]
        return markdown_table([header, *body]) + gaps + ("\n" + paired if paired else "")
    gap_break = "\n" if gaps and paired else ""
    return _plain_grouped([r.label for r in runs], sub, body) + gaps + gap_break + paired


def _plain_grouped(labels: Sequence[str], sub: Sequence[str], body: list[list[str]]) -> str:
    """Plain table with a spanning group header over each run's ``len(sub)`` columns."""
    second = ["Metric", *(s for _ in labels for s in sub)]
    rows = [second, *body]
    widths = [max(len(r[i]) for r in rows) for i in range(len(second))]
    k = len(sub)
    for g, label in enumerate(labels):  # widen a group's columns evenly to fit its label
        cols = range(1 + g * k, 1 + (g + 1) * k)
        extra = len(label) - (sum(widths[c] for c in cols) + 2 * (k - 1))
        for n, c in enumerate(cols):
            widths[c] += max(0, extra) // k + (n < max(0, extra) % k)
    group_cells = [" " * widths[0]]
    for g, label in enumerate(labels):
        span = sum(widths[1 + g * k : 1 + (g + 1) * k]) + 2 * (k - 1)
        group_cells.append(label.center(span))
    rule = "  ".join("-" * w for w in widths)

    lines = [
        "  ".join(group_cells).rstrip(),
        plain_row(second, widths),
        rule,
        *(plain_row(r, widths) for r in body),
    ]
    return "\n".join(lines) + "\n"
