"""The breakdown quality report (tools/episodes/breakdown_report.py) on small files made here."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.breakdown_report import build_report, format_report, read_instructions
from clipnav.tools.episodes.datasets import DatasetError

REVERIE = [
    {"path_id": 1, "instructions": ["Go to the bathroom next to the gym and clean the sink"]},
    {"path_id": 2, "instructions": ["Clean off the couch on the porch", "Turn left. Stop."]},
]
R2RCE = {
    "episodes": [
        {"instruction": {"instruction_text": "Exit the bathroom and stop in the kitchen. "}},
    ]
}


def test_read_instructions(tmp_path: Path) -> None:
    (tmp_path / "r.json").write_text(json.dumps(REVERIE))
    with gzip.open(tmp_path / "c.json.gz", "wt") as f:
        json.dump(R2RCE, f)
    assert read_instructions(tmp_path / "r.json", "reverie") == [
        "Go to the bathroom next to the gym and clean the sink",
        "Clean off the couch on the porch",
        "Turn left. Stop.",
    ]
    assert read_instructions(tmp_path / "c.json.gz", "r2rce") == [
        "Exit the bathroom and stop in the kitchen. "
    ]


def test_read_errors_name_the_problem(tmp_path: Path) -> None:
    (tmp_path / "r.json").write_text(json.dumps(REVERIE))
    with pytest.raises(DatasetError, match=r"r\.json: not a r2rce file \(expected \{\"episodes\""):
        read_instructions(tmp_path / "r.json", "r2rce")
    with pytest.raises(DatasetError, match="no file at .*missing.json"):
        read_instructions(tmp_path / "missing.json", "reverie")
    with pytest.raises(
        DatasetError, match=r"unknown dataset kind 'r2r'; choose one of \['reverie'"
    ):
        read_instructions(tmp_path / "r.json", "r2r")  # type: ignore[arg-type]


def test_report_counts_by_hand() -> None:
    texts = [t for item in REVERIE for t in item["instructions"]]  # type: ignore[attr-defined]
    texts.append("Exit the bathroom and stop in the kitchen.")
    report = build_report(texts, "sample", method="prepositions")
    # "Turn left. Stop." names no landmark and has no AC: it navigates on its own text
    assert report.failed == ()
    turn = next(
        x.breakdown for x in report.assessments if x.breakdown.instruction.startswith("Turn")
    )
    assert (turn.keyphrases, turn.keyphrase_source) == (("turn left stop",), "text")
    text = format_report(report)
    lines = text.splitlines()
    assert lines[:2] == [
        "breakdown report: sample",
        "method prepositions, max_words 6, 4 instructions",
    ]
    # NC landmarks: bathroom, gym | couch, porch | bathroom, kitchen: all kept
    assert "landmarks kept, counted one by one: 6/6 (100.0 %)" in lines
    assert (
        "landmarks kept (every NC landmark in a keyphrase): 3/3 (100.0 %) of instructions "
        "naming one" in lines
    )
    assert (
        "AC found: separate 1/4 (25.0 %), activity only (AC = NC) 1/4 (25.0 %), "
        "none 2/4 (50.0 %)" in lines
    )
    assert (
        "NC names no landmark: keyphrases from the AC 0, from the text 1; not broken down: 0"
        in (lines)
    )
    # ("go to the bathroom", "next to the gym"), ("clean off the couch", "on the porch"),
    # ("turn left stop",), ("exit the bathroom", "in the kitchen")
    assert "keyphrases: 7; per instruction min 1, median 2, max 2" in lines
    assert "  words per keyphrase: 3: 4  4: 3" in lines
    assert "hints: turn 1, straight 0, level 0, stop 2" in lines
    assert lines[-1] == "worst examples (0 of 0 with a fault):"


def test_an_nc_without_landmark_is_counted_with_its_source() -> None:
    report = build_report(
        ["Go and clean the washbasin in the bathroom", "Now, then.", "Go and tidy up"], "s"
    )
    assert report.failed == (("Now, then.", "instruction 'Now, then.' has only filler words"),)
    lines = format_report(report).splitlines()
    assert (
        "NC names no landmark: keyphrases from the AC 1, from the text 1; not broken down: 1"
        in (lines)
    )
    assert lines[-2:] == ["- Now, then.", "  instruction 'Now, then.' has only filler words"]


def test_worst_examples_show_lost_landmarks(monkeypatch: pytest.MonkeyPatch) -> None:
    import clipnav.navigator.instructions.quality as quality

    real = quality.find_landmarks
    monkeypatch.setattr(quality, "find_landmarks", lambda nc: [*real(nc), "unicorn"])
    text = format_report(build_report(["Go to the kitchen and clean the sink"], "x"))
    assert "landmarks kept, counted one by one: 1/2 (50.0 %)" in text
    assert "worst examples (1 of 1 with a fault):" in text
    assert "  lost ['unicorn']" in text


def test_command_prints_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "REVERIE_val_seen.json"
    path.write_text(json.dumps(REVERIE))
    args = ["breakdown-report", "--reverie", str(path), "--method", "prepositions"]
    assert main([*args, "--max-words", "4", "--worst", "2"]) == 0
    texts = read_instructions(path, "reverie")
    expected = format_report(build_report(texts, path.name, "prepositions", 4), worst=2)
    assert capsys.readouterr().out == expected + "\n"
    assert main(["breakdown-report", "--r2rce", str(path)]) == 2
    assert "clipnav breakdown-report: error: " in capsys.readouterr().err


def test_steps_order_is_reported_but_no_fault() -> None:
    text = format_report(build_report(["Go to the bathroom next to the gym and clean it"], "x"))
    assert (
        "kept landmarks in instruction order: 0/1 (0.0 %) (steps: containers and references "
        "first)" in text.splitlines()
    )
    assert "worst examples (0 of 0 with a fault):" in text
    by_text = format_report(
        build_report(["Go to the bathroom next to the gym and clean it"], "x", "prepositions")
    )
    assert "kept landmarks in instruction order: 1/1 (100.0 %)" in by_text.splitlines()


def test_the_shipped_texts_file_reads_as_either_kind(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """tests/data holds the texts alone ({"reverie": [...], "r2rce": [...]}): the report
    reads it as it reads the files it came from."""
    data = Path(__file__).parent / "data" / "instructions_ac26ZMwG7aT.json"
    texts = json.loads(data.read_text())
    assert read_instructions(data, "reverie") == texts["reverie"]
    assert len(texts["reverie"]) == 149 and len(read_instructions(data, "r2rce")) == 24
    full = tmp_path / "REVERIE_sample.json"  # the same texts in REVERIE's own layout
    full.write_text(json.dumps([{"instructions": texts["reverie"]}]))
    assert main(["breakdown-report", "--reverie", str(data)]) == 0
    shipped = capsys.readouterr().out.splitlines()
    assert main(["breakdown-report", "--reverie", str(full)]) == 0
    original = capsys.readouterr().out.splitlines()
    assert (
        shipped[1:] == original[1:] and shipped[1] == "method steps, max_words 6, 149 instructions"
    )
    assert "landmarks kept, counted one by one: 243/243 (100.0 %)" in shipped
    (tmp_path / "bad.json").write_text('{"r2rce": ["x"]}')  # texts of the other kind only
    with pytest.raises(DatasetError, match=r'or \{"reverie": \["instruction", \.\.\.\]\}'):
        read_instructions(tmp_path / "bad.json", "reverie")
