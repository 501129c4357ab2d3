"""Selections that repeat something (group 9) or select nothing (group 11): exit 2 and
one line before anything is run or written; asking for nothing to do is not an error
(a resume with every episode done: tests/test_integrity_resume.py)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.integrity import RANDOM, assert_refused, build_house, copy_house, edit_json

Case = Callable[[Path, Path], tuple[list[str], list[str]]]
"""(house copy, tmp dir) -> (the whole command line, expected fragments)."""


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_selection"))


def eval_args(d: Path, tmp: Path, *extra: str) -> list[str]:
    return ["eval", "--scene", str(d), "--out", str(tmp / "results"), *RANDOM, *extra]


def namesake(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    other = tmp / "other"
    shutil.copytree(d, other)
    args = ["eval", "--scene", str(d), "--scene", str(other), "--out", str(tmp / "results")]
    return [*args, *RANDOM], [f"scenes {d} and {other} are both named 'house'"]


def same_scene_by_another_path(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    alias = tmp / "alias"
    alias.symlink_to(d)
    args = ["eval", "--scene", str(d), "--scene", str(alias), "--out", str(tmp / "results")]
    return [*args, *RANDOM], [f"the scene {d} is given twice (as {alias})"]


REPEATED: dict[str, Case] = {
    "--episodes X,X": lambda d, t: (
        eval_args(d, t, "--episodes", "house_001,house_001"), ["names 'house_001' twice"]),
    "--episodes X, Y, X": lambda d, t: (
        eval_args(d, t, "--episodes", "house_000, house_001, house_000"),
        ["names 'house_000' twice"]),
    "the same --scene twice": lambda d, t: (
        eval_args(d, t, "--scene", str(d)), [f"the scene {d} is given twice"]),
    "the same scene by another path": same_scene_by_another_path,
    "two scenes of one name": namesake,
    "benchmark-build --scenes S S": lambda d, t: (
        ["benchmark-build", "--scenes", str(d), str(d), "--out", str(t / "results"),
         "--no-progress"], [f"--scenes names {d} twice"]),
}  # fmt: skip


def empty_list(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    edit_json(d / "episodes.json", lambda data: data.update(episodes=[]))
    return eval_args(d, tmp), [f"{d / 'episodes.json'} holds no episodes: nothing to run"]


def empty_benchmark(d: Path, tmp: Path) -> tuple[list[str], list[str]]:
    bench = tmp / "bench"
    bench.mkdir()
    (bench / "benchmark.json").write_text(
        json.dumps({"format": "clipnav-benchmark", "version": 1, "scenes": []})
    )
    args = ["eval", "--benchmark", str(bench), "--out", str(tmp / "results"), *RANDOM]
    return args, [f"{bench / 'benchmark.json'} lists no scenes: nothing to run"]


NOTHING: dict[str, Case] = {
    "--episodes 0": lambda d, t: (eval_args(d, t, "--episodes", "0"), ["selects no episode"]),
    "--episodes 00": lambda d, t: (eval_args(d, t, "--episodes", "00"), ["selects no episode"]),
    "--episodes ''": lambda d, t: (eval_args(d, t, "--episodes", " "), ["--episodes is empty"]),
    "an empty episode list": empty_list,
    "a benchmark of no scenes": empty_benchmark,
    "episodes make --count 0": lambda d, t: (
        ["episodes", "make", "--scene", str(d), "--count", "0", "--out", str(t / "results")],
        ["episode count must be >= 1, got 0"]),
    "benchmark-build --episodes 0": lambda d, t: (
        ["benchmark-build", "--out", str(t / "results"), "--episodes", "0", "--no-progress"],
        ["episodes per scene must be >= 1, got 0"]),
    "benchmark-build --scenes S --episodes 0": lambda d, t: (
        ["benchmark-build", "--scenes", str(d), "--out", str(t / "results"), "--episodes", "0",
         "--no-progress"], ["episode count must be >= 1, got 0"]),
    "benchmark-build --seen 0 --unseen 0": lambda d, t: (
        ["benchmark-build", "--out", str(t / "results"), "--seen", "0", "--unseen", "0",
         "--no-progress"], ["--seen and --unseen are both 0"]),
    "apartment --episodes -1": lambda d, t: (
        ["apartment", "--out", str(t / "results"), "--episodes", "-1"],
        ["--episodes must be >= 0"]),
}  # fmt: skip

CASES = [
    pytest.param(case, id=f"{g}: {name}")
    for g, table in {"9 repeated": REPEATED, "11 nothing to do": NOTHING}.items()
    for name, case in table.items()
]


@pytest.mark.parametrize("case", CASES)
def test_a_selection_of_nothing_or_twice_is_one_line_exit_2(
    case: Case, house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_house(house, tmp_path / "in")
    args, expected = case(d, tmp_path)
    assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[tmp_path / "results"])
