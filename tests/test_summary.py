"""Summaries, tables, run comparison and plots, on four hand-made episodes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from clipnav.tools.results.plots import (
    plot_metrics_per_split,
    plot_trajectories,
    trajectories_figure,
)
from clipnav.tools.results.store import failed_record
from clipnav.tools.results.summary import SummaryError, summarize, write_summary
from PIL import Image


def rec(eid: str, split: str, s: bool, o: bool, spl: float, ne: float, pl: float,
        nd: float, navigator: str = "clip-nav") -> dict[str, Any]:  # fmt: skip
    metrics = {"success": s, "oracle_success": o, "spl": spl, "ne": ne, "pl": pl,
               "ndtw": nd, "sdtw": nd if s else 0.0}  # fmt: skip
    return {
        "scene": f"apt_{split}", "episode_id": eid, "split": split, "navigator": navigator,
        "status": "ok", "error": None, "metrics": metrics,
        "trajectory": [[0.0, 0.0], [pl, 0.0]], "decisions": [], "timings": {"total_s": 1.0},
        "seed": 0,
    }  # fmt: skip


def failed(eid: str, split: str) -> dict[str, Any]:
    return failed_record(scene=f"apt_{split}", episode_id=eid, split=split,
                         navigator="clip-nav", seed=0, error=RuntimeError("boom"))  # fmt: skip


RECORDS = [
    rec("a", "seen", True, True, 0.8, 0.5, 5.0, 0.9),
    rec("b", "seen", False, True, 0.0, 3.0, 7.0, 0.5),
    rec("c", "unseen", False, False, 0.0, 4.0, 6.0, 0.4),
    rec("d", "unseen", True, True, 0.6, 1.0, 4.0, 0.7),
    failed("e", "unseen"),
]
# seen:    SR 1/2, OSR 2/2, SPL 0.8/2 = .4, NE 3.5/2 = 1.75, PL 12/2 = 6, nDTW 1.4/2 = .7,
#          SDTW (0.9 + 0)/2 = .45
# unseen:  SR 1/2, OSR 1/2, SPL .3, NE 2.5, PL 5, nDTW .55, SDTW .35, 1 failed (excluded)
# all:     SR 2/4, OSR 3/4, SPL 1.4/4 = .35, NE 8.5/4 = 2.125, PL 22/4 = 5.5,
#          nDTW 2.5/4 = .625, SDTW 1.6/4 = .4
# RCS:     SR 0, OSR .5/1 = 50, SPL .1/.4 = 25, NE .75/2.5 = 30, PL 1/6 = 16.67,
#          nDTW .15/.7 = 21.43, SDTW .1/.45 = 22.22  (all * 100)


def test_summarize_per_split_and_rcs() -> None:
    s = summarize(RECORDS)
    assert list(s.splits) == ["seen", "unseen"]
    seen, unseen = s.splits["seen"], s.splits["unseen"]
    assert (seen.count, seen.errors, unseen.count, unseen.errors) == (2, 0, 2, 1)
    expect_seen = {"sr": .5, "osr": 1.0, "spl": .4, "ne": 1.75, "pl": 6.0, "ndtw": .7,
                   "sdtw": .45}  # fmt: skip
    expect_unseen = {"sr": .5, "osr": .5, "spl": .3, "ne": 2.5, "pl": 5.0, "ndtw": .55,
                     "sdtw": .35}  # fmt: skip
    for m, v in expect_seen.items():
        assert seen.value(m) == pytest.approx(v), m
    for m, v in expect_unseen.items():
        assert unseen.value(m) == pytest.approx(v), m
    assert (s.overall.count, s.overall.errors) == (4, 1)
    assert s.overall.osr == pytest.approx(0.75) and s.overall.ne == pytest.approx(2.125)
    assert s.overall.sdtw == pytest.approx(0.4)
    assert s.rcs == pytest.approx({"sr": 0.0, "osr": 50.0, "spl": 25.0, "ne": 30.0,
                                   "pl": 100 / 6, "ndtw": 15 / 0.7, "sdtw": 10 / 0.45})  # fmt: skip


def test_rcs_absent_without_both_splits() -> None:
    s = summarize(RECORDS[:2])
    assert s.rcs is None and list(s.splits) == ["seen"]
    other = summarize(RECORDS, split_names=("unseen", "val"))
    assert list(other.splits) == ["unseen", "seen"] and other.rcs is None
    with pytest.raises(SummaryError, match="two different names"):
        summarize(RECORDS, split_names=("seen", "seen"))


def test_markdown_table() -> None:
    md = summarize(RECORDS).to_markdown().splitlines()
    head = "| Split | N | Errors | SR | OSR | SPL | NE (m) | PL (m) | nDTW | SDTW | SR 95% CI |"
    assert md[0] == head
    assert md[1] == "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    # Wilson, z = 1.96: 1 of 2 -> 0.5 +- 0.4055, 2 of 4 -> 0.5 +- 0.3500
    assert md[2] == "| seen | 2 | 0 | 50.0 | 100.0 | 40.0 | 1.75 | 6.00 | 70.0 | 45.0 | 9.5-90.5 |"
    assert md[3] == "| unseen | 2 | 1 | 50.0 | 50.0 | 30.0 | 2.50 | 5.00 | 55.0 | 35.0 | 9.5-90.5 |"
    assert md[4] == "| all | 4 | 1 | 50.0 | 75.0 | 35.0 | 2.12 | 5.50 | 62.5 | 40.0 | 15.0-85.0 |"
    assert md[5] == "| RCS (%) |  |  | 0.0 | 50.0 | 25.0 | 30.0 | 16.7 | 21.4 | 22.2 |  |"
    assert "Errors: episodes that raised, excluded from the means" in md[7]


def test_format_table_is_aligned() -> None:
    text = summarize(RECORDS).format_table()
    rows = text.splitlines()
    assert rows[0].split() == ["Split", "N", "Errors", "SR", "OSR", "SPL", "NE", "(m)", "PL",
                               "(m)", "nDTW", "SDTW", "SR", "95%", "CI"]  # fmt: skip
    assert set(rows[1]) == {"-", " "}
    # right-aligned numbers: every row ends at the same column, the SR column too
    assert len({len(r) for r in rows[:5]}) == 1 and len(rows[5]) < len(rows[4])  # blank CI
    col = rows[0].index("SR") + len("SR")
    assert rows[2][col - 4 : col] == "50.0" and rows[5][col - 3 : col] == "0.0"
    assert "|" not in text


def test_to_json_and_write_summary(tmp_path: Path) -> None:
    s = summarize(RECORDS)
    json_path, md_path = write_summary(tmp_path, s)
    data = json.loads(json_path.read_text())
    assert data == json.loads(s.to_json())
    assert data["splits"]["seen"]["spl"] == pytest.approx(0.4)
    assert data["rcs"]["osr"] == pytest.approx(50.0)
    assert data["splits"]["seen"]["sr_ci95"] == pytest.approx([0.0945312, 0.9054688])
    assert md_path.read_text() == s.to_markdown()


# --- plots ----------------------------------------------------------------------------


def _has_colour(path: Path, hex_colour: str, tolerance: int = 30) -> int:
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    target = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(rgb - target).max(axis=-1) <= tolerance).sum())


def test_plot_metrics_per_split(tmp_path: Path) -> None:
    out = plot_metrics_per_split(summarize(RECORDS), tmp_path / "bars.png")
    with Image.open(out) as img:
        assert img.format == "PNG" and img.size == (800, 450)
        assert np.asarray(img.convert("L")).std() > 5.0  # not a blank canvas


def _map() -> tuple[np.ndarray, list[dict[str, Any]]]:
    occ = np.zeros((80, 120), dtype=bool)  # 6 m x 4 m at 5 cm, origin (-1, -1)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[:50, 60] = True  # an interior wall at x = 2 m with a gap at the top
    episodes = [
        {"trajectory": [[0, 0], [1.5, 1.8], [3.0, 2.2], [4.0, 1.0]], "start": [0, 0],
         "goal": [4.2, 0.8], "reference_path": [[0, 0], [1.5, 2.3], [3, 2.3], [4.2, 0.8]],
         "success": True},
        {"trajectory": [[0.5, -0.5], [0.8, 0.5], [0.7, 1.5]], "start": [0.5, -0.5],
         "goal": [4.0, -0.5], "reference_path": None, "success": False},
    ]  # fmt: skip
    return occ, episodes


def test_plot_trajectories(tmp_path: Path) -> None:
    occ, episodes = _map()
    rooms = [("living room", [[-1, -1], [2, -1], [2, 3], [-1, 3]]),
             ("bedroom", [[2, -1], [5, -1], [5, 3], [2, 3]])]  # fmt: skip
    out = plot_trajectories(occ, (-1.0, -1.0), 0.05, episodes, tmp_path / "map.png",
                            "apt_0 seen", rooms=rooms)  # fmt: skip
    with Image.open(out) as img:
        assert img.format == "PNG" and img.size == (1000, 800)
    # each episode in its own colour: blue, then orange
    assert _has_colour(out, "#1f77b4", 10) > 50 and _has_colour(out, "#ff7f0e", 10) > 20
    without = plot_trajectories(occ, (-1.0, -1.0), 0.05, episodes[1:], tmp_path / "m2.png")
    assert _has_colour(without, "#ff7f0e", tolerance=10) < 5


def test_trajectory_map_legend_names_every_episode_and_marker() -> None:
    occ, episodes = _map()
    named = [{**episodes[0], "id": "e_000"}, episodes[1]]
    fig = trajectories_figure(
        occ, (-1.0, -1.0), 0.05, named, rooms=[("bedroom", [[2, -1], [5, -1], [5, 3]])]
    )
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [
        "e_000 (success)", "episode 1 (failure)", "start", "stop (success)",
        "stop (failure)", "goal point", "reference path",
    ]  # fmt: skip
    # outside the axes, so it hides no room name: it starts right of the map
    fig.canvas.draw()
    assert legend.get_window_extent().x0 > ax.get_window_extent().x1
    # a 6 m wide map gets a 1 m scale bar; axes in metres
    texts = [t.get_text() for t in ax.findobj(match=lambda a: hasattr(a, "get_text"))]
    assert "1 m" in texts and ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    # trajectories are told apart: one colour each, solid on success, dashed otherwise
    drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
    assert [ln.get_linestyle() for ln in drawn[-2:]] == ["-", "--"]
    assert drawn[-2].get_color() != drawn[-1].get_color()


def test_plot_trajectories_rejects_bad_input(tmp_path: Path) -> None:
    occ, episodes = _map()
    with pytest.raises(ValueError, match=r"occupancy must be a non-empty \(H, W\)"):
        plot_trajectories(occ[0], (0, 0), 0.05, episodes, tmp_path / "x.png")
    bad = [{**episodes[0], "trajectory": [1.0, 2.0]}]
    with pytest.raises(ValueError, match=r"episodes\[0\].trajectory"):
        plot_trajectories(occ, (0, 0), 0.05, bad, tmp_path / "x.png")


def test_importing_plots_touches_no_backend() -> None:
    code = (
        "import sys, tools.results.plots, tools.results.summary; "
        "print('matplotlib.pyplot' in sys.modules, 'matplotlib.figure' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
