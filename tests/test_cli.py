"""The `clipnav` command, run in-process on the test house."""

from __future__ import annotations

import json
import time
from pathlib import Path

import open_clip
import pytest
import torch
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main
from PIL import Image

from tests.offline import no_network
from tests.scenes import house_episodes, write_house
from tests.tiny_clip import TINY_CLIP_CONFIG


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_house(tmp_path_factory.mktemp("cli") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


@pytest.fixture(scope="module")
def tiny_clip(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny randomly initialised open_clip model: its config JSON and a checkpoint."""
    d = tmp_path_factory.mktemp("clip")
    cfg = d / "clipnav-tiny-cli.json"
    cfg.write_text(json.dumps(TINY_CLIP_CONFIG))
    open_clip.add_model_config(cfg)
    torch.manual_seed(0)
    model = open_clip.create_model("clipnav-tiny-cli", pretrained=None)
    ckpt = d / "tiny.pt"
    torch.save(model.state_dict(), ckpt)
    return cfg, ckpt


def test_run_with_tiny_clip_end_to_end(
    house: Path, tiny_clip: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    cfg, ckpt = tiny_clip
    rc = main([
        "run", "--scene", str(house), "--episode", "house_000", "--navigator", "seq-clip-nav",
        "--scorer", "clip", "--clip-model", str(cfg), "--clip-pretrained", str(ckpt),
        "--clip-threads", "1", "--max-steps", "3",
    ])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    assert "navigator seq-clip-nav, scorer clip:clipnav-tiny-cli/tiny.pt" in out
    assert "episode house_000: Go to the bedroom and make the bed." in out
    assert "success=" in out and "spl=" in out


def test_run_with_clip_never_falls_back(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main([
        "run", "--scene", str(house), "--episode", "house_000", "--scorer", "clip",
        "--clip-pretrained", str(tmp_path / "missing.pt"),
    ])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2
    assert "clipnav run: error:" in err and "--clip-pretrained PATH" in err


def test_unknown_episode_is_a_clear_error(house: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["run", "--scene", str(house), "--episode", "nope", "--navigator", "random"])
    assert rc == 2 and "unknown episode id 'nope'" in capsys.readouterr().err


def test_render_writes_labelled_views_and_map(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "views.png"
    assert main(["render", "--scene", str(house), "--pose", "1.5,1.0,0.0", "--out", str(out),
                 "--width", "96", "--height", "96"]) == 0  # fmt: skip
    with Image.open(out) as im:
        assert im.width == 908 and im.height > 96  # the map's width; the views centred above
    assert capsys.readouterr().err == ""  # a pose on the map, yaw in radians: no warning


def test_render_at_an_episode_start_and_in_degrees(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "start.png"
    args = ["render", "--scene", str(house), "--out", str(out), "--width", "64", "--height", "64"]
    assert main([*args, "--episode", "house_001"]) == 0
    assert capsys.readouterr().out == (
        f"wrote {out} (908x{Image.open(out).height}): views front, left, back, right at the "
        "start of episode house_001 (1.50, 1.00, yaw 0 deg), and a map\n"
    )
    assert main([*args, "--pose", "1.5,1.0,90deg"]) == 0
    captured = capsys.readouterr()
    assert "(1.50, 1.00, yaw 90 deg)" in captured.out and captured.err == ""


def test_render_warns_of_a_bare_yaw_past_a_turn_and_a_pose_off_the_map(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "off.png"
    args = ["render", "--scene", str(house), "--out", str(out), "--width", "64", "--height", "64"]
    assert main([*args, "--pose=-3,-3,90"]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "clipnav: warning: yaw 90 is in radians (5157 deg); for degrees write 90deg",
        "clipnav: warning: pose (-3.00, -3.00) is not on the navigable map (outside the house, "
        "in a wall or too close to one): the views show what a camera there sees; the nearest "
        "navigable point is (0.22, 0.22), or use --episode ID",
    ]


def test_run_is_checked_like_eval(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def error(*args: str) -> str:
        assert main(["run", "--navigator", "random", *args]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1, lines
        return lines[0]

    ep = str(house / "episodes.json")
    assert error("--scene", str(house), "--episode", "0") == (
        f"clipnav run: error: unknown episode id '0' in {ep} (2 episodes); nearest known "
        "ids: house_000, house_001"
    )
    assert error("--scene", str(tmp_path / "none"), "--episode", "house_000").startswith(
        f"clipnav run: error: scene directory {tmp_path / 'none'} does not exist"
    )
    other = json.loads((house / "episodes.json").read_text())
    other["episodes"][0]["scene"] = "flat"
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert error(
        "--scene",
        str(house),
        "--episodes-file",
        str(tmp_path / "other.json"),
        "--episode",
        "house_000",
    ).startswith(  # fmt: skip
        f"clipnav run: error: episode 'house_000' of {tmp_path / 'other.json'} is of scene "
        f"'flat', not of {house} (scene 'house')"
    )
    off = json.loads((house / "episodes.json").read_text())
    off["episodes"][0]["start"] = {"x": -2.0, "y": 1.0, "yaw": 0.0}
    (tmp_path / "off.json").write_text(json.dumps(off))
    assert error(
        "--scene",
        str(house),
        "--episodes-file",
        str(tmp_path / "off.json"),
        "--episode",
        "house_000",
    ) == (  # fmt: skip
        f"clipnav run: error: episode 'house_000' of {house}: start (-2.00, 1.00) not on the "
        "navigable map (outside it, in a wall or too close to one); fix its start / goal.point "
        "in the episodes file or choose another episode"
    )


@pytest.mark.parametrize("navigator", ["value-map", "random"])
def test_run_names_navigator_and_scorer_and_says_the_outcome(
    house: Path, navigator: str, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["run", "--scene", str(house), "--episode", "house_001", "--navigator", navigator,
            "--scorer", "semantic", "--max-steps", "4", "--random-steps", "2"]  # fmt: skip
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    if navigator == "random":
        assert lines[0] == "navigator random, scorer none (the random walk scores no views)"
        assert lines[2] == "waypoint: x, y in metres"
    else:
        assert lines[0] == (
            "navigator value-map, scorer semantic-oracle (reads the segmentation: an upper "
            "bound on grounding, not CLIP)"
        )
        assert lines[2] == (
            "NC: 'go to the kitchen'  AC: 'clean the sink'  keyphrases: ['go to the kitchen']"
        )
    assert lines[1] == "episode house_001: Go to the kitchen and clean the sink."
    header = next(ln for ln in lines if ln.lstrip().startswith("# action"))
    assert header.split() == ["#", "action", "keyphrase", "front", "left", "back", "right",
                              "view", "->", "waypoint"]  # fmt: skip
    assert lines.count(header) == 1  # the view columns are labelled once
    assert lines[-1].startswith("outcome: ")
    assert "m from the goal point" in lines[-1] and "sink" in lines[-1]


def test_breakdown_of_one_sentence(capsys: pytest.CaptureFixture[str]) -> None:
    text = "Walk out of the bedroom, turn left and stop near the rug."
    assert main(["breakdown", text, "--method", "prepositions"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "method prepositions, max_words 6",
        "NC: 'walk out of the bedroom, turn left and stop near the rug'",
        "AC: none (no separate activity)",
        "keyphrases: ['walk out of the bedroom', 'near the rug']",
        "hints: turn left during keyphrase 2 (from 'turn left'); stop at 'the rug' during "
        "keyphrase 2 (from 'stop')",
        "stops when grounded: 'the rug'",
    ]
    assert main(["breakdown", "  "]) == 2
    assert capsys.readouterr().err.startswith("clipnav breakdown: error: ")


def test_eval_then_summarize(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for nav in ("random", "clip-nav"):
        args = ["eval", "--scene", str(house), "--navigator", nav, "--scorer", "semantic"]
        args += ["--out", str(tmp_path / nav), "--no-progress", "--random-steps", "2"]
        assert main(args) == 0
    capsys.readouterr()
    assert main(["summarize", str(tmp_path / "random"), str(tmp_path / "clip-nav")]) == 0
    table = capsys.readouterr().out
    assert "random, no scorer (random)" in table and "SR" in table
    assert "clip-nav, semantic oracle (clip-nav)" in table


def test_clip_precision_is_recorded_and_mixing_precisions_is_refused(
    house: Path,
    tiny_clip: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    cfg, ckpt = tiny_clip
    out = tmp_path / "r"

    def eval_at(precision: str, episodes: str) -> int:
        return main([
            "eval", "--scene", str(house), "--navigator", "clip-nav", "--scorer", "clip",
            "--clip-model", str(cfg), "--clip-pretrained", str(ckpt), "--clip-threads", "1",
            "--clip-precision", precision, "--max-steps", "2", "--episodes", episodes,
            "--out", str(out), "--no-progress",
        ])  # fmt: skip

    assert eval_at("int8", "1") == 0
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["navigator"]["clip_precision"] == "int8"
    assert json.loads((out / "summary.json").read_text())["clip_precision"] == "int8"
    capsys.readouterr()
    assert eval_at("fp32", "2") == 2  # resuming at another precision would mix them
    err = capsys.readouterr().err
    assert 'navigator.clip_precision: "int8" -> "fp32"' in err
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1
    assert eval_at("int8", "2") == 0  # the same precision resumes
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2


def test_auto_precision_is_recorded_as_what_ran(
    house: Path, tiny_clip: tuple[Path, Path], tmp_path: Path
) -> None:
    from clipnav.navigator.scorers.precision import resolve_precision

    cfg, ckpt = tiny_clip
    assert main([
        "eval", "--scene", str(house), "--navigator", "clip-nav", "--scorer", "clip",
        "--clip-model", str(cfg), "--clip-pretrained", str(ckpt), "--clip-threads", "1",
        "--max-steps", "1", "--episodes", "1", "--out", str(tmp_path / "r"), "--no-progress",
    ]) == 0  # fmt: skip
    run = json.loads((tmp_path / "r" / "run.json").read_text())
    assert run["config"]["navigator"]["clip_precision"] == resolve_precision("auto")
    from clipnav.navigator.scorers import capability

    machine = run["config"]["machine"]  # what was chosen and why; not in the fingerprint
    assert machine["cpu"] == capability.probe_cpu().model
    assert machine["clip_precision"] == resolve_precision("auto")
    assert machine["clip_precision_reason"] == capability.auto_inference_precision().reason
    assert (machine["clip_threads"], machine["clip_threads_reason"]) == (1, "asked for")
    assert "machine" in run["ignored_keys"]


def test_semantic_runs_record_no_clip_precision(house: Path, tmp_path: Path) -> None:
    args = ["eval", "--scene", str(house), "--navigator", "clip-nav", "--scorer", "semantic"]
    assert main([*args, "--episodes", "1", "--out", str(tmp_path / "s"), "--no-progress"]) == 0
    run = json.loads((tmp_path / "s" / "run.json").read_text())
    assert "clip_precision" not in run["config"]["navigator"]
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["clip_precision"] is None


# -- a first run without network or cached weights ----------------------------------------
@pytest.mark.parametrize(
    "command",
    [
        ["run", "--episode", "house_000"],
        ["eval", "--out", "{out}"],
        ["eval", "--out", "{out}", "--workers", "2"],
        ["eval", "--out", "{out}", "--navigator", "value-map"],
    ],
)
def test_offline_clip_commands_fail_at_once_in_one_line(
    house: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    command: list[str],
) -> None:
    """The default scorer (CLIP, ViT-B-32 laion2b_s34b_b79k), no network, an empty cache:
    exit 2 within 5 s, one line on stderr, no traceback, no results directory; and no
    socket is opened (HF_HUB_OFFLINE, as a machine without network is told)."""
    import huggingface_hub.constants

    tried = no_network(monkeypatch)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "results"
    argv = [a.format(out=out) for a in command] + ["--scene", str(house)]
    start = time.perf_counter()
    rc = main(argv)
    elapsed = time.perf_counter() - start
    captured = capsys.readouterr()
    assert rc == 2 and elapsed < 5 and tried == []
    [line] = captured.err.splitlines()
    assert line.startswith(
        f"clipnav {command[0]}: error: CLIP weights ViT-B-32/laion2b_s34b_b79k are not "
        "cached and cannot be downloaded (HF_HUB_OFFLINE is set): looked for hub repo "
        "laion/CLIP-ViT-B-32-laion2B-s34B-b79K"
    )
    for way in ("--scorer semantic", "--clip-pretrained PATH", "clipnav grounding-train"):
        assert way in line
    assert "Traceback" not in captured.err + captured.out
    assert not out.exists()
