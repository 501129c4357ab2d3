"""Several runs side by side: the table, the outcome gap and the paired test."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from clipnav.tools.results.comparison import compare, scorer_label
from clipnav.tools.results.store import ResultsStore
from clipnav.tools.results.taxonomy import stop_block

from tests.test_summary import RECORDS, rec


def _write_run(
    directory: Path,
    navigator: str,
    records: list[dict[str, Any]],
    nav_config: dict[str, Any] | None = None,
) -> None:
    nav = {"name": navigator, **(nav_config or {"config": {}})}
    store = ResultsStore(directory, {"navigator": nav, "seed": 0})
    for r in records:
        store.append(r)


def test_compare_two_runs(tmp_path: Path) -> None:
    _write_run(tmp_path / "clip", "clip-nav", RECORDS, {"scorer": "semantic"})
    rand = [rec("a", "seen", False, True, 0.0, 5.0, 9.0, 0.2, "random"),
            rec("c", "unseen", True, True, 0.5, 1.0, 4.0, 0.6, "random")]  # fmt: skip
    _write_run(tmp_path / "rand", "random", rand)
    text = compare([tmp_path / "clip", tmp_path / "rand"])
    lines = text.splitlines()
    # each column group names navigator and scorer (and grounder), then the directory
    assert "clip-nav, semantic oracle (clip)" in lines[0]
    assert "random, no scorer (rand)" in lines[0]
    assert lines[0].index("clip-nav") < lines[0].index("random")
    assert lines[1].split() == ["Metric"] + ["seen", "unseen", "all", "RCS"] * 2
    table = [line for line in lines[3:] if not line.startswith(("SR 95% CI", "random"))]
    by_name = {line.split()[0]: line.split()[1:] for line in table}
    # clip-nav: SR 50 / 50 / 50, RCS 0; random: SR 0 / 100 / 50, RCS |0 - 1| / 1 = 100
    assert by_name["SR"] == ["50.0", "50.0", "50.0", "0.0", "0.0", "100.0", "50.0", "100.0"]
    ci = next(line.split()[3:] for line in lines if line.startswith("SR 95% CI"))
    # 0 of 1: 0-79.3; 1 of 1: 20.7-100; 1 of 2: 9.5-90.5
    assert ci == ["9.5-90.5", "9.5-90.5", "15.0-85.0", "0.0-79.3", "20.7-100.0", "9.5-90.5"]
    # random against clip-nav on the shared episodes a (seen) and c (unseen)
    assert lines[-3:] == [
        "random, no scorer (rand) vs clip-nav, semantic oracle (clip), seen: SR -100.0 points "
        "on 1 shared episodes (0 won, 1 lost), exact McNemar p = 1.000",
        "random, no scorer (rand) vs clip-nav, semantic oracle (clip), unseen: SR +100.0 "
        "points on 1 shared episodes (1 won, 0 lost), exact McNemar p = 1.000",
        "random, no scorer (rand) vs clip-nav, semantic oracle (clip), all: SR +0.0 points on "
        "2 shared episodes (1 won, 1 lost), exact McNemar p = 1.000",
    ]
    assert by_name["N"] == ["2", "2", "4", "1", "1", "2"]  # RCS cells are blank here
    assert by_name["Errors"] == ["0", "1", "1", "0", "0", "0"]
    assert by_name["NE"][1:] == ["1.75", "2.50", "2.12", "30.0", "5.00", "1.00", "3.00", "80.0"]
    md = compare([tmp_path / "clip", tmp_path / "rand"], markdown=True).splitlines()
    assert md[0].startswith(
        "| Metric | clip-nav, semantic oracle (clip): seen | clip-nav, semantic oracle (clip): "
        "unseen |"
    )


def test_compare_needs_a_results_directory(tmp_path: Path) -> None:
    with pytest.raises(Exception, match="run.json does not exist"):
        compare([tmp_path])


def test_scorer_label_from_run_config() -> None:
    def run(**nav: Any) -> dict[str, Any]:
        return {"config": {"navigator": nav}}

    assert scorer_label(run(navigator="random")) == "no scorer"
    assert scorer_label(run(navigator="value-map", scorer="semantic")) == "semantic oracle"
    learned = run(scorer="clip", clip_model="/r/gtiny/model.json", clip_pretrained="/r/gtiny")
    assert scorer_label(learned) == "learned:gtiny"
    clip = run(scorer="clip", clip_model="ViT-B-32", clip_pretrained="laion2b_s34b_b79k")
    assert scorer_label(clip) == "clip:ViT-B-32/laion2b_s34b_b79k"
    assert scorer_label(run(scorer="clip", clip_model="/m/tiny.json", clip_pretrained=None)) == (
        "clip:tiny/random"
    )
    assert scorer_label({"config": {}}) == "?"


def _outcome(eid: str, split: str, success: bool, oracle: bool, reason: str, d: float):  # type: ignore[no-untyped-def]
    r = rec(eid, split, success, oracle, 0.5 if success else 0.0, d, 5.0, 0.5)
    r["stop_reason"] = reason
    r["stop"] = stop_block(d, d < 3.0, 1.5)
    return r


def test_outcome_gap_of_learned_against_oracle(tmp_path: Path) -> None:
    oracle = [
        _outcome("a", "seen", True, True, "activity_grounded", 1.0),
        _outcome("b", "seen", True, True, "activity_grounded", 1.0),
        _outcome("c", "unseen", True, True, "activity_grounded", 1.0),
        _outcome("d", "unseen", False, False, "max_decisions", 8.0),
    ]
    learned = [
        _outcome("a", "seen", True, True, "activity_grounded", 1.0),
        _outcome("b", "seen", False, True, "budget", 8.0),  # passed goal, no stop
        _outcome("c", "unseen", False, False, "activity_grounded", 8.0),  # wrong place
        _outcome("d", "unseen", False, False, "max_decisions", 8.0),  # never near
    ]
    semantic = {"navigator": "value-map", "scorer": "semantic"}
    run_dir = {"navigator": "value-map", "scorer": "clip", "clip_pretrained": "/x/g1"}
    run_dir["clip_model"] = "/x/g1/model.json"
    _write_run(tmp_path / "oracle", "value-map", oracle, semantic)
    _write_run(tmp_path / "learned", "value-map", learned, run_dir)
    text = compare([tmp_path / "oracle", tmp_path / "learned"])
    lines = text.splitlines()
    title = next(i for i, line in enumerate(lines) if line.startswith("Outcome gap"))
    assert lines[title] == (
        "Outcome gap: value-map with learned:g1 (learned) minus value-map with semantic "
        "oracle (oracle), percentage points of each run's episodes"
    )
    assert lines[title + 1].split() == ["Outcome", "seen", "unseen", "all"]
    gap = {line.rsplit(None, 3)[0]: line.split()[-3:] for line in lines[title + 3 : title + 10]}
    # seen: success 2/2 -> 1/2, passed goal 0 -> 1/2; unseen: success 1/2 -> 0, wrong place
    # 0 -> 1/2, never near 1/2 -> 1/2; all: success 3/4 -> 1/4
    assert gap["Success"] == ["-50.0", "-50.0", "-50.0"]
    assert gap["Passed goal, no stop"] == ["+50.0", "+0.0", "+25.0"]
    assert gap["Stopped, wrong place"] == ["+0.0", "+50.0", "+25.0"]
    assert gap["Never near"] == ["+0.0", "+0.0", "+0.0"]
    md = compare([tmp_path / "oracle", tmp_path / "learned"], markdown=True)
    assert "| Passed goal, no stop | +50.0 | +0.0 | +25.0 |" in md
    # the gap of the first against itself is not shown; one run, no gap
    assert "Outcome gap" not in compare([tmp_path / "oracle"])
