"""Breakdown quality report over a REVERIE or R2R-CE file: ``clipnav breakdown-report``.

Reads the instructions (REVERIE: ``[{"instructions": [str, ...]}, ...]``; R2R-CE:
``{"episodes": [{"instruction": {"instruction_text": str}}]}``; or the texts alone, as
``tests/data/instructions_ac26ZMwG7aT.json`` holds them: ``{"reverie": [str, ...],
"r2rce": [str, ...]}``; gzipped or not), breaks each down and measures it
(:mod:`navigator.instructions.quality`): landmark preservation, order, artefacts, how often
an AC is found, keyphrase count and length, hints, and the worst examples.
"""

from __future__ import annotations

import statistics
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from clipnav.navigator.instructions import (
    DEFAULT_MAX_WORDS,
    HINT_KINDS,
    BreakdownMethod,
    InstructionError,
    break_down,
)
from clipnav.navigator.instructions.quality import ARTEFACTS, Assessment, assess
from clipnav.tools.episodes.datasets import DatasetError, read_json

DatasetKind = Literal["reverie", "r2rce"]
DATASET_KINDS: tuple[str, ...] = ("reverie", "r2rce")


def read_instructions(path: Path, kind: DatasetKind) -> list[str]:
    """The instruction texts of a REVERIE or R2R-CE file, in file order."""
    if kind not in DATASET_KINDS:
        raise DatasetError(f"unknown dataset kind {kind!r}; choose one of {list(DATASET_KINDS)}")
    data = read_json(path)
    try:
        if isinstance(data, dict) and isinstance(data.get(kind), list):  # the texts alone
            texts = list(data[kind])
        elif kind == "reverie":
            texts = [t for item in data for t in item["instructions"]]
        else:
            texts = [e["instruction"]["instruction_text"] for e in data["episodes"]]
    except (KeyError, TypeError) as e:
        expected = (
            '[{"instructions": [...]}, ...]'
            if kind == "reverie"
            else '{"episodes": [{"instruction": {"instruction_text": ...}}]}'
        ) + f' or {{"{kind}": ["instruction", ...]}}'
        raise DatasetError(f"{path}: not a {kind} file (expected {expected}): {e!r}") from e
    if not all(isinstance(t, str) for t in texts):
        raise DatasetError(f"{path}: instructions must be strings")
    return texts


@dataclass(frozen=True)
class Report:
    """Every instruction of a file assessed (``failed``: those the breakdown rejects, text
    with no words)."""

    source: str
    method: BreakdownMethod
    max_words: int
    assessments: tuple[Assessment, ...]
    failed: tuple[tuple[str, str], ...]  # (instruction, error message)


def build_report(
    texts: Sequence[str],
    source: str,
    method: BreakdownMethod = "steps",
    max_words: int = DEFAULT_MAX_WORDS,
) -> Report:
    """Break down and assess every text (an instruction the breakdown rejects is kept
    in ``failed`` with its message)."""
    done: list[Assessment] = []
    failed: list[tuple[str, str]] = []
    for text in texts:
        try:
            bd = break_down(text, method=method, max_words=max_words)
        except InstructionError as e:
            failed.append((text, str(e)))
            continue
        done.append(assess(bd, max_words))
    return Report(source, method, max_words, tuple(done), tuple(failed))


def _pct(n: int, total: int) -> str:
    return f"{n}/{total} ({100.0 * n / total:.1f} %)" if total else "0/0"


def _histogram(values: Sequence[int]) -> str:
    counts = Counter(values)
    return "  ".join(f"{k}: {counts[k]}" for k in sorted(counts))


def format_report(report: Report, worst: int = 5) -> str:
    """The report as plain text (the README shows it for the shared sample files).

    Faults are lost landmarks, artefacts and, except for "steps" (which puts containers
    and reference landmarks first on purpose), landmarks out of instruction order."""
    a = report.assessments
    order_counts = report.method != "steps"
    n = len(a) + len(report.failed)
    with_nc_landmarks = [x for x in a if x.landmarks]
    kept = [x for x in with_nc_landmarks if not x.lost]
    n_landmarks = sum(len(x.landmarks) for x in a)
    n_lost = sum(len(x.lost) for x in a)
    ac_kinds = Counter(x.breakdown.activity_kind for x in a)
    sources = Counter(x.breakdown.keyphrase_source for x in a)
    kept_all = _pct(len(kept), len(with_nc_landmarks))
    phrases = [k for x in a for k in x.breakdown.keyphrases]
    kinds = Counter(a_ for x in a for _, a_ in x.artefacts)
    hints = Counter(str(h.kind) for x in a for h in x.breakdown.hints)
    counts = [len(x.breakdown.keyphrases) for x in a]
    lines = [
        f"breakdown report: {report.source}",
        f"method {report.method}, max_words {report.max_words}, {n} instructions",
        "",
        f"landmarks kept (every NC landmark in a keyphrase): {kept_all} of instructions naming one",
        f"landmarks kept, counted one by one: {_pct(n_landmarks - n_lost, n_landmarks)}",
        f"kept landmarks in instruction order: {_pct(sum(x.in_order for x in a), len(a))}"
        + ("" if order_counts else " (steps: containers and references first)"),
        f"AC found: separate {_pct(ac_kinds['separate'], n)}, activity only (AC = NC) "
        f"{_pct(ac_kinds['whole'], n)}, none {_pct(ac_kinds['none'], n)}",
        f"NC names no landmark: keyphrases from the AC {sources['ac']}, from the text "
        f"{sources['text']}; not broken down: {len(report.failed)}",
        "",
        f"keyphrases: {len(phrases)}; per instruction min {min(counts, default=0)}, "
        f"median {statistics.median(counts) if counts else 0:g}, max {max(counts, default=0)}",
        f"  per instruction: {_histogram(counts)}",
        f"  words per keyphrase: {_histogram([len(k.split()) for k in phrases])}",
        "artefacts: " + ", ".join(f"{kind} {kinds[kind]}" for kind in ARTEFACTS),
        "hints: " + ", ".join(f"{kind} {hints[kind]}" for kind in HINT_KINDS),
    ]
    bad = sorted(
        (x for x in a if x.lost or x.artefacts or (order_counts and not x.in_order)),
        key=lambda x: (-len(x.lost), -len(x.artefacts), x.in_order),
    )
    lines += ["", f"worst examples ({min(worst, len(bad))} of {len(bad)} with a fault):"]
    for x in bad[:worst]:
        bd = x.breakdown
        lines.append(f"- {bd.instruction.strip()}")
        lines.append(f"  NC {bd.nc!r}  AC {bd.ac!r}")
        lines.append(f"  keyphrases {list(bd.keyphrases)}")
        faults = [f"lost {list(x.lost)}"] if x.lost else []
        faults += [f"{art} in {k!r}" for k, art in x.artefacts]
        faults += [] if x.in_order or not order_counts else ["landmarks out of instruction order"]
        lines.append("  " + "; ".join(faults))
    for text, message in report.failed[:worst]:
        lines.append(f"- {text.strip()}\n  {message}")
    return "\n".join(lines)
