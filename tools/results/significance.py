"""How far a success rate can be trusted: its 95 % Wilson score interval (one run of N
episodes pins SR down only to that), and two runs compared on the episodes both ran with
the exact McNemar test (a two-sided binomial test of the discordant episodes)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from clipnav.tools.results.store import EpisodeKey, episode_key
from scipy.stats import binomtest


def wilson_interval(successes: int, n: int) -> tuple[float, float] | None:
    """95 % Wilson score interval of a success rate (fractions); None when ``n`` is 0."""
    if n == 0:
        return None
    ci = binomtest(successes, n).proportion_ci(confidence_level=0.95, method="wilson")
    return (float(ci.low), float(ci.high))


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value from the discordant counts (episodes only run A
    succeeded on, only run B); 1.0 when there are none."""
    n = only_a + only_b
    return 1.0 if n == 0 else float(binomtest(only_b, n, 0.5).pvalue)


def paired_lines(
    label_a: str,
    records_a: Sequence[Mapping[str, Any]],
    label_b: str,
    records_b: Sequence[Mapping[str, Any]],
    split_names: tuple[str, str] = ("seen", "unseen"),
    overall: str = "all",
) -> str:
    """One line per split and overall: run B against run A on the episodes both ran ok
    (by scene and episode id): SR difference, the discordant counts and the exact
    McNemar p-value. Empty when they share no episode."""

    def ok(records: Sequence[Mapping[str, Any]]) -> dict[EpisodeKey, Mapping[str, Any]]:
        return {episode_key(r): r for r in records if r["status"] == "ok"}

    a, b = ok(records_a), ok(records_b)
    shared = [k for k in a if k in b]
    if not shared:
        return ""
    lines = []
    splits = [*split_names, *sorted({str(a[k]["split"]) for k in shared} - set(split_names))]
    for split in [*splits, overall]:
        keys = [k for k in shared if split == overall or a[k]["split"] == split]
        if not keys:
            continue
        sa = [bool(a[k]["metrics"]["success"]) for k in keys]
        sb = [bool(b[k]["metrics"]["success"]) for k in keys]
        only_a = sum(x and not y for x, y in zip(sa, sb, strict=True))
        only_b = sum(y and not x for x, y in zip(sa, sb, strict=True))
        diff = (sum(sb) - sum(sa)) / len(keys) * 100.0
        lines.append(
            f"{label_b} vs {label_a}, {split}: SR {diff:+.1f} points on {len(keys)} shared "
            f"episodes ({only_b} won, {only_a} lost), exact McNemar p = "
            f"{mcnemar_p(only_a, only_b):.3f}\n"
        )
    return "".join(lines)
