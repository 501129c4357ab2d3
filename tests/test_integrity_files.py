"""Bad files and settings: each refused in preflight with exit 2 and one line naming the
file, the item and the field, with no input changed and no output made. One table per
group of defects: tracebacks instead of a line (5), checked too late (6), accepted
silently (7), types coerced (8), an empty episode id (10), a vague message (12)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from clipnav.tools.cli.main import main

from tests.integrity import RANDOM, assert_refused, build_house, copy_house, edit_json
from tests.tiny_clip import TINY_CLIP_CONFIG

Case = Callable[[Path, Path, pytest.MonkeyPatch], tuple[list[str], list[str]]]
"""(house copy, tmp dir, monkeypatch) -> (extra eval arguments, expected fragments)."""


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_house(tmp_path_factory.mktemp("integrity_files"))


def episodes_of(d: Path) -> Path:
    return d / "episodes.json"


def set_episode(key_path: str, value: Any, index: int = 1) -> Callable[[Any], None]:
    """A change of episodes[index] at a dotted path ("goal.point")."""

    def change(data: Any) -> None:
        target = data["episodes"][index]
        *parents, last = key_path.split(".")
        for k in parents:
            target = target[k]
        target[last] = value

    return change


def episode_case(key_path: str, value: Any, fragments: list[str], index: int = 1) -> Case:
    def case(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
        edit_json(episodes_of(d), set_episode(key_path, value, index))
        return [], [str(episodes_of(d)), *fragments]

    return case


def scene_case(change: Callable[[Any], Any], fragments: list[str]) -> Case:
    def case(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
        edit_json(d / "scene.json", change)
        return [], [str(d / "scene.json"), *fragments]

    return case


def learned_run(tmp: Path, thresholds: Any = None, model: Any = None) -> Path:
    """A grounder run directory with the tiny architecture (or ``model``), a checkpoint
    file and, when given, ``thresholds`` as its thresholds.json."""
    run = tmp / "run"
    run.mkdir()
    (run / "model.json").write_text(json.dumps(TINY_CLIP_CONFIG if model is None else model))
    (run / "model.pt").write_bytes(b"never read: the run is refused first")
    if thresholds is not None:
        (run / "thresholds.json").write_text(json.dumps(thresholds))
    return run


def run_case(file: str, fragments: list[str], **run: Any) -> Case:
    def case(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
        r = learned_run(tmp, **run)
        args = ["--navigator", "clip-nav", "--scorer", "clip", "--clip-pretrained", str(r)]
        return args, [str(r / file), *fragments]

    return case


# ------------------------------------------------------------ 5: tracebacks -> one line
def corrupt_navmap(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    (d / "navmap.npz").write_bytes(b"PK\x03\x04 cut short")
    return [], [str(d / "navmap.npz"), "is not a navmap cache", "delete it"]


def scene_json_a_list(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    (d / "scene.json").write_text("[1, 2, 3]")
    return [], [str(d / "scene.json"), "holds a JSON list, not an object"]


def rerun_dir_a_file(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    (tmp / "recordings").write_text("a file")
    return ["--rerun-dir", str(tmp / "recordings")], [f"--rerun-dir {tmp / 'recordings'} is a file"]


def read_only_parent(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    real = os.access
    mp.setattr(os, "access", lambda p, mode, **kw: Path(p) != tmp and real(p, mode, **kw))
    return [], [f"--out {tmp / 'results'}: cannot create it in {tmp}"]


def unknown_gl(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    mp.setenv("MUJOCO_GL", "vulkan")
    return [], ["MUJOCO_GL='vulkan' is not a rendering backend", "egl or osmesa"]


def name_too_long(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    return ["--out", str(tmp / ("r" * 300))], ["is 300 bytes, longer than the file system allows"]


def dangling_out(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    (tmp / "results").symlink_to(tmp / "gone")
    return [], [f"--out {tmp / 'results'} is a symbolic link to {tmp / 'gone'}"]


TRACEBACKS: dict[str, Case] = {
    "goal null": episode_case("goal", None, ["episode 'house_001' (episodes[1])", "field goal"]),
    "corrupt navmap.npz": corrupt_navmap,
    "scene.json a list": scene_json_a_list,
    "model.json invalid": run_case(
        "model.json",
        ["field embed_dim", "valid integer, got 'wide'"],
        model={**TINY_CLIP_CONFIG, "embed_dim": "wide"},
    ),  # fmt: skip
    "thresholds.json a list": run_case("thresholds.json", ["JSON list"], thresholds=[0.5]),
    "--rerun-dir a file": rerun_dir_a_file,
    "--out a dangling symlink": dangling_out,
    "read-only parent of --out": read_only_parent,
    "--out name too long": name_too_long,
    "unknown MUJOCO_GL": unknown_gl,
}

# ------------------------------------------------------------ 6: checked too late
TOO_LATE: dict[str, Case] = {
    "goal object not in scene": episode_case(
        "goal.object_id",
        "obj_99",
        [
            "episode 'house_001'",
            "field goal.object_id",
            "names no object of scene 'house', got 'obj_99'",
        ],
    ),  # fmt: skip
    "empty reference_path": episode_case(
        "reference_path",
        [],
        ["episode 'house_001' (episodes[1])", "field reference_path", "at least 1 item"],
    ),  # fmt: skip
    "id too long for a file name": episode_case(
        "id", "h" * 121, ["(episodes[1])", "field id", "at most 120 bytes"]
    ),  # fmt: skip
    "id with a comma": episode_case("id", "a,b", ["episode 'a,b'", "must not contain ','"]),
}


# ------------------------------------------------------------ 7: accepted silently
def future_episodes(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    edit_json(episodes_of(d), lambda data: data.update(version=9))
    return [], [str(episodes_of(d)), "format version 9 is newer than this clipnav reads"]


def set_object(index: int, key: str, value: Any) -> Callable[[Any], None]:
    return lambda data: data["objects"][index].update({key: value})


SILENT: dict[str, Case] = {
    "NaN object size": scene_case(
        set_object(1, "size", [1.8, float("nan"), 0.5]),
        ["object 'obj_2' (objects[1])", "field size[1]", "finite number, got nan"],
    ),  # fmt: skip
    "infinite object position": scene_case(
        set_object(2, "position", [7.7, float("inf"), 0.6]),
        ["object 'obj_3' (objects[2])", "field position[1]", "finite number"],
    ),  # fmt: skip
    "degenerate room polygon": scene_case(
        lambda data: data["rooms"][1].update(polygon=[[4, 0], [6, 0], [8, 0]]),
        ["room 'room_2' (rooms[1])", "field polygon", "encloses no area"],
    ),  # fmt: skip
    "object room_id naming no room": scene_case(
        set_object(0, "room_id", "room_9"),
        ["object 'obj_1' (objects[0])", "field room_id", "names no room", "'room_9'"],
    ),  # fmt: skip
    "goal room_id naming no room": episode_case(
        "goal.room_id", "attic", ["episode 'house_001'", "field goal.room_id", "'attic'"]
    ),  # fmt: skip
    "episodes version from the future": future_episodes,
    "scene.json version from the future": scene_case(
        lambda data: data.update(version=2), ["format version 2 is newer"]
    ),  # fmt: skip
    "episode of another scene": episode_case(
        "scene",
        "elsewhere",
        [
            "episode 'house_001'",
            "field scene",
            "'elsewhere' is another scene than this one, 'house'",
        ],
    ),  # fmt: skip
}

# ------------------------------------------------------------ 8: types coerced
COERCED: dict[str, Case] = {
    "yaw true": episode_case("start.yaw", True, ["field start.yaw", "valid number, got True"]),
    "x a string": episode_case("start.x", "7.0", ["field start.x", "valid number, got '7.0'"]),
    "instruction a number": episode_case(
        "instruction", 42, ["field instruction", "valid string, got 42"]
    ),  # fmt: skip
    "radius a string": episode_case("goal.radius", "1.5", ["field goal.radius", "got '1.5'"]),
    "door width true": scene_case(
        lambda data: data["doors"][0].update(width=True),
        ["door 'door_0' (doors[0])", "field width", "got True"],
    ),  # fmt: skip
    "object yaw a string": scene_case(
        set_object(0, "yaw", "0"), ["object 'obj_1' (objects[0])", "field yaw", "got '0'"]
    ),  # fmt: skip
}

# ------------------------------------------------------------ 10: empty episode ids
EMPTY_IDS: dict[str, Case] = {
    "empty id": episode_case("id", "", ["episode '' (episodes[0])", "must not be empty"], 0),
    "blank id": episode_case("id", "  ", ["(episodes[1])", "field id", "must not be empty"]),
    "id with a trailing space": episode_case("id", "house_001 ", ["must not start or end"]),
    "empty id in --episodes": lambda d, tmp, mp: (
        ["--episodes", "house_000,"],
        ["--episodes 'house_000,': id 2 of 2 is empty"],
    ),  # fmt: skip
}


# ------------------------------------------------------------ 12: vague messages
def glfw_without_display(d: Path, tmp: Path, mp: pytest.MonkeyPatch) -> tuple[list[str], list[str]]:
    mp.setenv("MUJOCO_GL", "glfw")
    mp.delenv("DISPLAY", raising=False)
    mp.delenv("WAYLAND_DISPLAY", raising=False)
    return [], ["MUJOCO_GL=glfw renders through a window system, but no display is set"]


VAGUE: dict[str, Case] = {
    "threshold out of range": run_case(
        "thresholds.json",
        ["field kgs_threshold", "less than or equal to 1, got 1.7"],
        thresholds={"kgs_threshold": 1.7, "ac_threshold": 0.5},
    ),  # fmt: skip
    "per-object threshold out of range": run_case(
        "thresholds.json",
        ["field ac_thresholds.bed", "greater than or equal to 0, got -0.2"],
        thresholds={"ac_thresholds": {"bed": -0.2}},
    ),  # fmt: skip
    "glfw without a display": glfw_without_display,
}

GROUPS = {
    "5 traceback": TRACEBACKS,
    "6 too late": TOO_LATE,
    "7 silent": SILENT,
    "8 coerced": COERCED,
    "10 empty id": EMPTY_IDS,
    "12 vague": VAGUE,
}
CASES = [
    pytest.param(case, id=f"{g}: {name}") for g, t in GROUPS.items() for name, case in t.items()
]


@pytest.mark.parametrize("case", CASES)
def test_a_bad_input_is_one_line_exit_2_and_nothing_is_written(
    case: Case,
    house: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    d = copy_house(house, tmp_path / "in")
    extra, expected = case(d, tmp_path, monkeypatch)
    out = tmp_path / "results"
    args = ["eval", "--scene", str(d), "--out", str(out), *RANDOM, *extra]
    line = assert_refused(capsys, args, expected, inputs=[tmp_path], outputs=[out])
    assert line.startswith("clipnav eval: error: ")


def test_the_house_itself_passes(house: Path, tmp_path: Path) -> None:
    """The table's inputs differ from a good one only by their defect."""
    d = copy_house(house, tmp_path)
    assert main(["eval", "--scene", str(d), "--out", str(tmp_path / "r"), *RANDOM]) == 0
