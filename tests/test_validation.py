"""Bad inputs: each a clear error before any work starts, naming the item, writing nothing."""

from __future__ import annotations

import json
import math
import pickle
import warnings
from dataclasses import replace
from pathlib import Path

import pytest
from clipnav.navigator.instructions.llm import ENV_BASE_URL, ENV_MODEL
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer, ClipWeightsError
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ClipNavError, ConfigError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.importer import ImportConfig, ScanImportWarning, import_scene
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main
from clipnav.tools.episodes.episode import Episode, EpisodeError, load_episodes, save_episodes
from clipnav.tools.evaluation.evaluate import evaluate, jobs_from_scenes
from clipnav.tools.evaluation.preflight import UnnavigableEpisodeError
from clipnav.tools.evaluation.tasks import ParallelConfig
from clipnav.tools.viz import replay as replay_mod

from tests.scan_fixtures import write_room_obj
from tests.scenes import house_episodes, write_house
from tests.tiny_clip import TINY_CLIP_CONFIG

RANDOM = NavigatorSpec(navigator="random", random_steps=2)


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_house(tmp_path_factory.mktemp("validation") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


@pytest.fixture
def copy_of_house(house: Path, tmp_path: Path) -> Path:
    d = tmp_path / "house"
    d.mkdir()
    for f in house.iterdir():
        if f.is_file():
            (d / f.name).write_bytes(f.read_bytes())
    return d


def one_line_error(capsys: pytest.CaptureFixture[str], command: str) -> str:
    """The CLI's stderr: exactly one line, ``clipnav COMMAND: error: ...``, no traceback."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"clipnav {command}: error: "), err
    return err[0]


def with_episode(d: Path, **changes: object) -> list[Episode]:
    """Rewrite ``d``'s episodes with house_001 changed."""
    eps = load_episodes(d / "episodes.json")
    eps = [replace(e, **changes) if e.id == "house_001" else e for e in eps]
    save_episodes(d / "episodes.json", "house", eps)
    return eps


# ------------------------------------------------------------------ episodes
@pytest.mark.parametrize(
    ("start", "where"), [((50.0, 50.0), "outside the map"), ((0.0, 2.0), "in the west wall")]
)
def test_an_episode_starting_off_the_map_is_refused_with_its_id(
    copy_of_house: Path, tmp_path: Path, start: tuple[float, float], where: str
) -> None:
    with_episode(copy_of_house, start=Pose2D(*start, 0.0))
    out = tmp_path / "results"
    with pytest.raises(UnnavigableEpisodeError) as exc:
        evaluate(jobs_from_scenes([copy_of_house]), RANDOM, out, progress=False)
    text = str(exc.value)
    assert "1 episode(s) start or end off the navigable map" in text, where
    assert f"episode 'house_001' of {copy_of_house}: start ({start[0]:.2f}, {start[1]:.2f})" in text
    assert "--unnavigable fail" in text
    assert not out.exists()


def test_with_unnavigable_fail_the_episode_is_a_failed_record_with_the_reason(
    copy_of_house: Path, tmp_path: Path
) -> None:
    with_episode(copy_of_house, start=Pose2D(50.0, 50.0, 0.0))
    store = evaluate(
        jobs_from_scenes([copy_of_house]), RANDOM, tmp_path / "r", progress=False,
        unnavigable="fail",
    )  # fmt: skip
    by_id = {r["episode_id"]: r for r in store.records()}
    assert by_id["house_000"]["status"] == "ok"
    bad = by_id["house_001"]
    assert bad["status"] == "failed" and bad["metrics"] is None
    assert bad["error"].startswith("UnnavigableEpisodeError: episode 'house_001' of ")
    assert "start (50.00, 50.00) not on the navigable map" in bad["error"]
    assert store.counts() == {"ok": 1, "failed": 1}  # never in the means


def test_a_nan_goal_point_is_refused_at_load_naming_the_field(copy_of_house: Path) -> None:
    path = copy_of_house / "episodes.json"
    data = json.loads(path.read_text())
    data["episodes"][1]["goal"]["point"] = [float("nan"), 1.0]
    path.write_text(json.dumps(data))  # json writes NaN
    with pytest.raises(EpisodeError) as exc:
        load_episodes(path)
    assert str(exc.value) == (
        f"{path}: episode 'house_001' (episodes[1]): field goal.point[0]: Input should be a "
        "finite number, got nan"
    )


def test_repeated_episode_ids_are_refused(copy_of_house: Path) -> None:
    path = copy_of_house / "episodes.json"
    data = json.loads(path.read_text())
    data["episodes"][1]["id"] = "house_000"
    path.write_text(json.dumps(data))
    with pytest.raises(EpisodeError, match=r"episodes\[1\] repeats the id 'house_000'"):
        load_episodes(path)


def test_scene_and_episodes_paths_say_what_they_are(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    a_file = house / "episodes.json"
    assert main(["eval", "--scene", str(a_file), "--out", str(out)]) == 2
    assert f"scene {a_file} is a file, not a scene directory" in one_line_error(capsys, "eval")
    missing = tmp_path / "nowhere"
    assert main(["eval", "--scene", str(missing), "--out", str(out)]) == 2
    assert f"scene directory {missing} does not exist" in one_line_error(capsys, "eval")
    args = ["eval", "--scene", str(house), "--episodes-file", str(house), "--out", str(out)]
    assert main(args) == 2
    assert f"episodes file {house} is a directory" in one_line_error(capsys, "eval")
    assert not out.exists()


# ------------------------------------------------------------------ scenes: nothing written
@pytest.mark.parametrize("damage", ["no scene.xml", "truncated scene.json", "missing texture"])
def test_a_bad_scene_stops_eval_before_anything_is_written(
    copy_of_house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str
) -> None:
    good_xml = (copy_of_house / "scene.xml").read_text()
    good_json = (copy_of_house / "scene.json").read_text()
    if damage == "no scene.xml":
        (copy_of_house / "scene.xml").unlink()
        expected = "has scene.json but no scene.xml"
    elif damage == "truncated scene.json":
        (copy_of_house / "scene.json").write_text(good_json[: len(good_json) // 2])
        expected = "scene.json is not valid JSON"
    else:
        texture = '<asset><texture name="t" type="2d" file="assets/gone.png"/></asset>'
        (copy_of_house / "scene.xml").write_text(
            good_xml.replace("<worldbody>", texture + "<worldbody>", 1)
        )
        expected = "does not compile"
    out = tmp_path / "results"
    args = ["eval", "--scene", str(copy_of_house), "--out", str(out), "--navigator", "random"]
    assert main([*args, "--no-progress"]) == 2
    assert expected in one_line_error(capsys, "eval")
    assert not out.exists()  # so the corrected rerun is not "a different run configuration"
    (copy_of_house / "scene.xml").write_text(good_xml)
    (copy_of_house / "scene.json").write_text(good_json)
    assert main([*args, "--no-progress", "--random-steps", "2"]) == 0
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 2


# ------------------------------------------------------------------ CLI values
@pytest.mark.parametrize("pose", ["1,2", "a,b,c", "nan,1,0", "1,2,inf"])
def test_render_bad_pose_is_one_line_exit_2(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], pose: str
) -> None:
    out = tmp_path / "views.png"
    assert main(["render", "--scene", str(house), "--pose", pose, "--out", str(out)]) == 2
    line = one_line_error(capsys, "render")
    assert "pose must be X,Y,YAW: three finite numbers" in line and repr(pose) in line
    assert not out.exists()


def test_pose_parse_errors_are_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"got '1,2' \(2 values\)"):
        Pose2D.parse("1,2")
    assert Pose2D.parse(" 1.5, 2,0.25") == Pose2D(1.5, 2.0, 0.25)
    assert Pose2D.parse("1,2,90deg").yaw == pytest.approx(math.pi / 2)
    assert Pose2D.parse("1,2, -45 DEG").yaw == pytest.approx(-math.pi / 4)
    with pytest.raises(ConfigError, match=r"or degrees with a deg suffix\), e\.g\."):
        Pose2D.parse("1,2,90degrees")


def test_eval_out_naming_a_file_is_one_line_exit_2(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.txt"
    out.write_text("not a directory")
    assert main(["eval", "--scene", str(house), "--out", str(out), "--navigator", "random"]) == 2
    assert f"--out {out} is a file; give a directory" in one_line_error(capsys, "eval")
    assert out.read_text() == "not a directory"


# ------------------------------------------------------------------ checkpoints
def tiny_cfg(tmp_path: Path) -> Path:
    cfg = tmp_path / "clipnav-tiny-validation.json"
    cfg.write_text(json.dumps(TINY_CLIP_CONFIG))
    return cfg


class _Exploit:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (print, ("this must never run",))


@pytest.mark.parametrize("content", ["text", "pickle"])
def test_a_non_checkpoint_is_not_an_open_clip_checkpoint_never_unsafe_advice(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str
) -> None:
    bad = tmp_path / "weights.pt"
    if content == "text":
        bad.write_text("hello, I am not a checkpoint\n")
    else:
        bad.write_bytes(pickle.dumps({"state_dict": _Exploit()}))
    with pytest.raises(ClipWeightsError) as exc:
        ClipScorer.load(ClipConfig(model_name=str(tiny_cfg(tmp_path)), pretrained=str(bad)))
    text = str(exc.value)
    assert text.startswith(f"{bad} is not an open_clip checkpoint")
    assert "weights_only" not in text and "arbitrary code" not in text
    assert exc.value.__cause__ is None and exc.value.__suppress_context__
    assert "must never run" not in capsys.readouterr().out


def test_eval_with_a_bad_checkpoint_writes_nothing(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "weights.pt"
    bad.write_text("not a checkpoint")
    out = tmp_path / "r"
    args = ["eval", "--scene", str(house), "--out", str(out), "--scorer", "clip"]
    args += ["--clip-model", str(tiny_cfg(tmp_path)), "--clip-pretrained", str(bad)]
    assert main([*args, "--no-progress"]) == 2
    assert "is not an open_clip checkpoint" in one_line_error(capsys, "eval")
    assert not out.exists()


def test_worker_runs_read_the_checkpoint_before_writing(house: Path, tmp_path: Path) -> None:
    bad = tmp_path / "weights.pt"
    bad.write_text("not a checkpoint")
    spec = NavigatorSpec(
        scorer="clip", clip_model=str(tiny_cfg(tmp_path)), clip_pretrained=str(bad)
    )
    out = tmp_path / "r"
    with pytest.raises(ClipWeightsError, match=r"is not an open_clip checkpoint"):
        evaluate(jobs_from_scenes([house]), spec, out, parallel=ParallelConfig(workers=2))
    with pytest.raises(ClipWeightsError, match=r"CLIP checkpoint file .* does not exist"):
        evaluate(
            jobs_from_scenes([house]),
            replace(spec, clip_pretrained=str(tmp_path / "gone.pt")),
            out,
            parallel=ParallelConfig(workers=2),
        )
    assert not out.exists()


def test_worker_runs_check_a_run_directory_named_without_a_slash(
    house: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from clipnav.navigator.scorers.learned import LearnedRunError

    monkeypatch.chdir(tmp_path)
    (tmp_path / "grounder").mkdir()  # a run directory, but an empty one
    spec = NavigatorSpec(scorer="clip", clip_pretrained="grounder")
    with pytest.raises(LearnedRunError, match=r"grounder is not a grounder run: it lacks"):
        evaluate(jobs_from_scenes([house]), spec, tmp_path / "r", parallel=ParallelConfig(2))
    assert not (tmp_path / "r").exists()


# ------------------------------------------------------------------ LLM configuration
def test_llm_breakdown_without_a_model_stops_eval_before_the_first_episode(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(ENV_MODEL, raising=False)
    out = tmp_path / "r"
    args = ["eval", "--scene", str(house), "--out", str(out), "--scorer", "semantic"]
    assert main([*args, "--breakdown", "llm", "--no-progress"]) == 2
    assert f"{ENV_MODEL} is not set" in one_line_error(capsys, "eval")
    assert not out.exists()


def test_llm_breakdown_with_an_unreachable_endpoint_stops_eval(
    house: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(ENV_MODEL, "some-model")
    monkeypatch.setenv(ENV_BASE_URL, "http://127.0.0.1:9/v1")  # discard port: refused
    spec = NavigatorSpec(
        navigator="clip-nav", scorer="semantic", clipnav=ClipNavConfig(breakdown="llm")
    )
    out = tmp_path / "r"
    with pytest.raises(ClipNavError, match=r"cannot reach LLM endpoint http://127.0.0.1:9/v1"):
        evaluate(jobs_from_scenes([house]), spec, out, progress=False)
    assert not out.exists()


# ------------------------------------------------------------------ resume and retry
def test_retry_failed_reruns_failed_episodes_and_resume_says_what_it_skips(
    copy_of_house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with_episode(copy_of_house, start=Pose2D(50.0, 50.0, 0.0))
    out = tmp_path / "r"
    args = ["eval", "--scene", str(copy_of_house), "--out", str(out), "--navigator", "random"]
    args += ["--random-steps", "2", "--no-progress"]
    assert main([*args, "--unnavigable", "fail"]) == 0
    assert "resuming" not in capsys.readouterr().err
    assert main([*args, "--unnavigable", "fail"]) == 0
    err = capsys.readouterr().err
    assert (
        f"resuming {out}: 2 of 2 episodes already recorded (1 ok, 1 error); skipping 2, "
        "running 0" in err
    )
    good = load_episodes(copy_of_house / "episodes.json")
    fixed = replace(good[1], start=good[0].start)  # the cause fixed
    save_episodes(copy_of_house / "episodes.json", "house", [good[0], fixed])
    capsys.readouterr()
    assert main(args) == 2  # without --retry-failed the failure of another episode stays
    assert "house/house_001 (its episode changed)" in one_line_error(capsys, "eval")
    assert status_of(out, "house_001") == "failed"
    assert main([*args, "--retry-failed"]) == 0
    err = capsys.readouterr().err
    assert "(1 ok, 1 error; the errors run again); skipping 1, running 1" in err
    assert status_of(out, "house_001") == "ok"
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 3  # the retry appended


def status_of(out: Path, episode_id: str) -> str:
    """The status of the latest record of ``episode_id`` in ``out``."""
    lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    return str([r for r in lines if r["episode_id"] == episode_id][-1]["status"])


# ------------------------------------------------------------------ scans
def test_import_says_when_nan_vertices_drop_faces(tmp_path: Path) -> None:
    obj = write_room_obj(tmp_path / "src")
    lines = obj.read_text().splitlines()
    first_v = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[first_v] = "v nan 0.0 0.0"
    obj.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScanImportWarning)
        import_scene(ImportConfig(mesh=obj, out=tmp_path / "scene", up="z"), progress=False)
    texts = [str(w.message) for w in caught if issubclass(w.category, ScanImportWarning)]
    nan = [t for t in texts if "NaN or infinite" in t]
    assert len(nan) == 1 and nan[0].startswith("room.obj: 1 vertices have NaN or infinite")
    assert "faces that use them were left out" in nan[0]


# ------------------------------------------------------------------ replay
@pytest.fixture(scope="module")
def recording(house: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("rrd") / "run.rrd"
    args = ["run", "--scene", str(house), "--episode", "house_000", "--navigator", "random"]
    assert main([*args, "--random-steps", "2", "--rerun", str(rrd)]) == 0
    return rrd


def test_replay_refuses_a_cut_off_recording_and_names_the_installed_sdk(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    stub = tmp_path / "stub.rrd"
    stub.write_bytes(recording.read_bytes()[:20])
    capsys.readouterr()
    assert main(["replay", "--no-spawn", str(stub)]) == 2
    line = one_line_error(capsys, "replay")
    assert f"{stub} holds no complete recording (20 bytes)" in line
    major_minor = ".".join(replay_mod.rerun_version().split(".")[:2])
    assert replay_mod.install_hint() == f"pip install rerun-sdk=={major_minor}.*"
    assert f"({replay_mod.install_hint()})" in replay_mod.how_to_open(stub)


def test_replay_says_a_truncated_recording_is_incomplete(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capsys.readouterr()
    assert main(["replay", "--no-spawn", str(recording)]) == 0
    assert "incomplete" not in capsys.readouterr().err
    data = recording.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: int(len(data) * 0.8)])
    assert main(["replay", "--no-spawn", str(cut)]) == 0
    err = capsys.readouterr().err
    assert f"clipnav replay: warning: {cut} is incomplete (no footer" in err
