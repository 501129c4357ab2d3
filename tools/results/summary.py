"""Summaries of a results directory: per-split means, RCS between splits, and the table
formatting that :mod:`tools.results.comparison` (several runs side by side) shares.

Metric values are fractions in JSON (``summary.json``) and percent in the tables, except
NE and PL (metres) and RCS (already percent). Episodes that raised (status ``"failed"``,
called errors in every table) are left out of every mean and counted in their own column,
never scored as navigation misses. Every summary names the run's navigator, scorer and
grounder (:mod:`tools.results.run_info`).
Below the means, the failure taxonomy (:mod:`tools.results.taxonomy`) says why episodes
did not succeed, per split.

SR comes with its 95 % Wilson score interval (:mod:`tools.results.significance`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from clipnav.sim.errors import ClipNavError
from clipnav.tools.results.durable import write_text_atomic
from clipnav.tools.results.metrics import aggregate, rcs
from clipnav.tools.results.records import EpisodeRecord, as_record
from clipnav.tools.results.run_info import RunInfo
from clipnav.tools.results.significance import wilson_interval
from clipnav.tools.results.taxonomy import RecordLike, Taxonomy, taxonomy_by_split
from clipnav.tools.results.taxonomy import rows as taxonomy_rows

METRICS: tuple[str, ...] = ("sr", "osr", "spl", "ne", "pl", "ndtw", "sdtw")
LABELS: dict[str, str] = {
    "sr": "SR",
    "osr": "OSR",
    "spl": "SPL",
    "ne": "NE",
    "pl": "PL",
    "ndtw": "nDTW",
    "sdtw": "SDTW",
}
METRE_METRICS: frozenset[str] = frozenset({"ne", "pl"})
OVERALL = "all"
RCS_ROW = "RCS (%)"
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"


class SummaryError(ClipNavError):
    """Records cannot be summarised (bad split names, unreadable results directory)."""


@dataclass(frozen=True)
class SplitStats:
    """Means over the ok episodes of one split; rates are fractions, NE and PL metres."""

    count: int
    errors: int
    """episodes that raised (left out of the means)"""
    sr: float | None
    osr: float | None
    spl: float | None
    ne: float | None
    pl: float | None
    ndtw: float | None
    sdtw: float | None
    sr_ci95: tuple[float, float] | None = None
    """95 % Wilson score interval of SR (fractions); None without ok episodes"""

    def value(self, metric: str) -> float | None:
        return getattr(self, metric)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class Summary:
    """Per-split and overall statistics; ``rcs`` compares ``split_names[0]`` to ``[1]``.

    ``rcs`` maps each metric to percent, or is None when either split has no ok episode.
    ``taxonomy`` holds the outcome counts per split and ``"all"``, or None for records
    written before the runner recorded where episodes stopped.
    ``clip_precision`` is the CLIP inference precision of the run (None: no CLIP scorer);
    ``run`` its navigator, scorer and grounder (None: not known).
    """

    splits: dict[str, SplitStats]
    overall: SplitStats
    split_names: tuple[str, str]
    rcs: dict[str, float | None] | None
    taxonomy: dict[str, Taxonomy] | None = None
    clip_precision: str | None = None
    run: RunInfo | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            **(self.run or RunInfo("?", "?")).to_dict(),
            "split_names": list(self.split_names),
            "splits": {name: asdict(s) for name, s in self.splits.items()},
            "overall": asdict(self.overall),
            "rcs": self.rcs,
            "taxonomy": None
            if self.taxonomy is None
            else {name: t.to_dict() for name, t in self.taxonomy.items()},
            "clip_precision": self.clip_precision,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def rows(self) -> list[list[str]]:
        """Header + one row per split, the overall row and the RCS row, as strings."""
        header = ["Split", "N", "Errors", *(metric_header(m) for m in METRICS), SR_CI_LABEL]
        rows = [header]
        for name, stats in [*self.splits.items(), (OVERALL, self.overall)]:
            rows.append(
                [name, str(stats.count), str(stats.errors)]
                + [format_cell(m, stats.value(m)) for m in METRICS]
                + [format_interval(stats.sr_ci95)]
            )
        if self.rcs is not None:
            rcs_values = self.rcs
            rows.append(
                [RCS_ROW, "", ""] + [format_number(rcs_values[m], 1) for m in METRICS] + [""]
            )
        return rows

    def to_markdown(self) -> str:
        note = (
            "SR, OSR, SPL, nDTW, SDTW in %; NE, PL in metres; RCS = |seen - unseen| / "
            f"max(seen, unseen) * 100 between {self.split_names[0]!r} and "
            f"{self.split_names[1]!r}; SR 95% CI: Wilson score interval; Errors: episodes "
            "that raised, excluded from the means."
        )
        out = markdown_table(self.rows()) + "\n" + note + "\n"
        if self.run is not None:
            out = f"{self.run_line()}\n\n{out}"
        if self.taxonomy is not None:
            out += "\n" + markdown_table(taxonomy_rows(self.taxonomy)) + "\n" + TAXONOMY_NOTE + "\n"
        return out

    def run_line(self) -> str:
        """``navigator seq-clip-nav, scorer semantic-oracle, grounder -``."""
        r = self.run or RunInfo("?", "?")
        return f"navigator {r.navigator}, scorer {r.scorer}, grounder {r.grounder or '-'}"

    def format_table(self) -> str:
        out = plain_table(self.rows())
        if self.run is not None:
            out = f"{self.run_line()}\n{out}"
        if self.taxonomy is not None:
            out += "\n" + plain_table(taxonomy_rows(self.taxonomy))
        return out


TAXONOMY_NOTE = (
    "Outcomes in % of all episodes of the split: near, short = stopped within 2x the "
    "success radius with the target visible; passed goal, no stop = met the success "
    "condition on the way but ended elsewhere (budget, a stop elsewhere, no waypoint); "
    "stopped, wrong place = the navigator stopped elsewhere, never having met it; never "
    "near = the budget ran out without ever meeting it; stop distance: stop position to "
    "the target's footprint."
)


SR_CI_LABEL = "SR 95% CI"


def format_interval(ci: tuple[float, float] | None) -> str:
    return "-" if ci is None else f"{ci[0] * 100:.1f}-{ci[1] * 100:.1f}"


def metric_header(metric: str) -> str:
    return f"{LABELS[metric]} (m)" if metric in METRE_METRICS else LABELS[metric]


def format_number(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_cell(metric: str, value: float | None) -> str:
    if metric in METRE_METRICS:
        return format_number(value, 2)
    return format_number(None if value is None else value * 100.0, 1)


def markdown_table(rows: Sequence[Sequence[str]]) -> str:
    header, *body = rows
    align = ["---"] + ["---:"] * (len(header) - 1)
    lines = [header, align, *body]
    return "\n".join("| " + " | ".join(r) + " |" for r in lines) + "\n"


def plain_row(row: Sequence[str], widths: Sequence[int]) -> str:
    """First cell left-aligned, the rest right-aligned, two spaces apart."""
    cells = [row[0].ljust(widths[0])]
    cells += [c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)]
    return "  ".join(cells).rstrip()


def plain_table(rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]

    rule = "  ".join("-" * w for w in widths)
    return (
        "\n".join([plain_row(rows[0], widths), rule, *(plain_row(r, widths) for r in rows[1:])])
        + "\n"
    )


def _stats(records: Sequence[EpisodeRecord]) -> SplitStats:
    ok = [dict(r.metrics) for r in records if r.status == "ok" and r.metrics is not None]
    means = aggregate(ok)
    return SplitStats(
        count=means["count"],
        errors=sum(1 for r in records if r.status == "failed"),
        **{m: means[m] for m in METRICS},
        sr_ci95=wilson_interval(sum(bool(m["success"]) for m in ok), len(ok)),
    )


def clip_precision_of(run_config: Mapping[str, Any]) -> str | None:
    """The CLIP precision a run's config (run.json ``config``) records; None without CLIP."""
    nav = run_config.get("navigator")
    return nav.get("clip_precision") if isinstance(nav, Mapping) else None


def summarize(
    records: Sequence[RecordLike],
    split_names: tuple[str, str] = ("seen", "unseen"),
    *,
    clip_precision: str | None = None,
    run: RunInfo | None = None,
) -> Summary:
    """Per-split and overall means of result records, RCS between the two named splits.

    Splits are ordered ``split_names`` first, then any other split in sorted order. RCS is
    computed per metric when both named splits have at least one ok episode.
    """
    if len(split_names) != 2 or split_names[0] == split_names[1]:
        raise SummaryError(f"split_names must be two different names, got {split_names!r}")
    typed = [as_record(r) for r in records]
    by_split: dict[str, list[EpisodeRecord]] = {}
    for r in typed:
        by_split.setdefault(r.split, []).append(r)
    order = [s for s in split_names if s in by_split] + sorted(
        s for s in by_split if s not in split_names
    )
    splits = {name: _stats(by_split[name]) for name in order}
    rcs_values: dict[str, float | None] | None = None
    a, b = (splits.get(s) for s in split_names)
    if a is not None and b is not None and a.count > 0 and b.count > 0:
        rcs_values = {}
        for m in METRICS:
            va, vb = a.value(m), b.value(m)
            rcs_values[m] = None if va is None or vb is None else rcs(va, vb)
    return Summary(
        splits=splits,
        overall=_stats(typed),
        split_names=(split_names[0], split_names[1]),
        rcs=rcs_values,
        taxonomy=taxonomy_by_split(typed),
        clip_precision=clip_precision,
        run=run,
    )


def write_summary(results_dir: Path, summary: Summary) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.md`` into ``results_dir``; returns both paths."""
    directory = Path(results_dir)
    json_path, md_path = directory / SUMMARY_JSON, directory / SUMMARY_MD
    write_text_atomic(json_path, summary.to_json())
    write_text_atomic(md_path, summary.to_markdown())
    return json_path, md_path
