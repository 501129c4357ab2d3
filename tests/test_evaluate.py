"""`clipnav eval` machinery on the test house: resume, failures, refusal, summary, plots."""

from __future__ import annotations

import json
from pathlib import Path

import clipnav.tools.evaluation.prepare as prepare_mod
import pytest
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.evaluation.evaluate import evaluate, jobs_from_scenes
from clipnav.tools.evaluation.runner import run_episode as real_run_episode
from clipnav.tools.results.report import finish_run
from clipnav.tools.results.store import ResultsError, fingerprint
from PIL import Image

from tests.scenes import house_episodes, write_house


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_house(tmp_path_factory.mktemp("eval") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


RANDOM = NavigatorSpec(navigator="random", random_steps=3)


def test_random_walk_run_writes_records_summary_and_plots(house: Path, tmp_path: Path) -> None:
    jobs = jobs_from_scenes([house])
    store = evaluate(jobs, RANDOM, tmp_path / "r", progress=False)
    recs = store.records()
    assert [r["episode_id"] for r in recs] == ["house_000", "house_001"]
    assert all(r["status"] == "ok" and len(r["decisions"]) == 4 for r in recs)
    assert all(r["decisions"][-1]["stop_reason"] == "budget" for r in recs)
    lines = (tmp_path / "r" / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[0])["trajectory"][0] == [1.5, 1.0]
    report = finish_run(store, jobs)
    assert "SR" in report and (tmp_path / "r" / "summary.md").is_file()
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["overall"]["count"] == 2
    for png in ("metrics_per_split.png", "maps/house.png"):
        with Image.open(tmp_path / "r" / png) as im:
            assert im.width >= 400 and im.height >= 300


def test_results_made_under_other_metric_conventions_do_not_resume(
    house: Path, tmp_path: Path
) -> None:
    jobs = jobs_from_scenes([house], "house_000")
    evaluate(jobs, RANDOM, tmp_path / "r", progress=False)
    run = json.loads((tmp_path / "r" / "run.json").read_text())
    assert run["config"]["metrics"] == {
        "success": "distance < radius",
        "ndtw_threshold_m": 3.0,
        "ndtw_points": "steps of 0.25 m",
    }
    del run["config"]["metrics"]  # as written before the conventions were recorded
    run["fingerprint"] = fingerprint(run["config"])
    (tmp_path / "r" / "run.json").write_text(json.dumps(run))
    with pytest.raises(ResultsError, match="metrics"):
        evaluate(jobs, RANDOM, tmp_path / "r", progress=False)


def test_same_seed_same_results(house: Path, tmp_path: Path) -> None:
    jobs = jobs_from_scenes([house])
    a = evaluate(jobs, RANDOM, tmp_path / "a", progress=False).records()
    b = evaluate(jobs, RANDOM, tmp_path / "b", progress=False).records()
    c = evaluate(jobs, RANDOM, tmp_path / "c", seed=1, progress=False).records()
    assert [r["trajectory"] for r in a] == [r["trajectory"] for r in b]
    assert [r["trajectory"] for r in a] != [r["trajectory"] for r in c]


def test_resume_after_kill_skips_finished_and_loses_none(
    house: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[str] = []

    def killed_on_second(env, navigator, episode, checker, **kw):  # type: ignore[no-untyped-def]
        calls.append(episode.id)
        if len(calls) == 2:
            raise KeyboardInterrupt  # the process is killed mid-episode
        return real_run_episode(env, navigator, episode, checker, **kw)

    monkeypatch.setattr(prepare_mod, "run_episode", killed_on_second)
    jobs = jobs_from_scenes([house])
    with pytest.raises(KeyboardInterrupt):
        evaluate(jobs, RANDOM, tmp_path / "r", progress=False)
    first = (tmp_path / "r" / "episodes.jsonl").read_text().splitlines()
    assert [json.loads(x)["episode_id"] for x in first] == ["house_000"]
    monkeypatch.setattr(prepare_mod, "run_episode", real_run_episode)
    calls.clear()
    store = evaluate(jobs, RANDOM, tmp_path / "r", progress=False)
    assert sorted(r["episode_id"] for r in store.records()) == ["house_000", "house_001"]
    assert (tmp_path / "r" / "episodes.jsonl").read_text().splitlines()[0] == first[0]


def test_failing_episode_is_recorded_and_run_goes_on(
    house: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def fail_first(env, navigator, episode, checker, **kw):  # type: ignore[no-untyped-def]
        if episode.id == "house_000":
            raise RuntimeError("simulated controller crash")
        return real_run_episode(env, navigator, episode, checker, **kw)

    monkeypatch.setattr(prepare_mod, "run_episode", fail_first)
    store = evaluate(jobs_from_scenes([house]), RANDOM, tmp_path / "r", progress=False)
    by_id = {r["episode_id"]: r for r in store.records()}
    assert by_id["house_000"]["status"] == "failed"
    assert by_id["house_000"]["error"] == "RuntimeError: simulated controller crash"
    assert by_id["house_001"]["status"] == "ok"


def test_different_config_in_same_directory_is_refused(house: Path, tmp_path: Path) -> None:
    jobs = jobs_from_scenes([house], "1")
    evaluate(jobs, RANDOM, tmp_path / "r", progress=False)
    with pytest.raises(ResultsError, match="random_steps"):
        evaluate(
            jobs, NavigatorSpec(navigator="random", random_steps=5), tmp_path / "r", progress=False
        )


def test_seq_clip_nav_with_oracle_succeeds_on_the_house(house: Path, tmp_path: Path) -> None:
    spec = NavigatorSpec(navigator="seq-clip-nav", scorer="semantic")
    store = evaluate(jobs_from_scenes([house]), spec, tmp_path / "r", progress=False)
    recs = store.records()
    assert all(r["status"] == "ok" for r in recs), [r.get("error") for r in recs]
    assert all(r["metrics"]["success"] == 1.0 for r in recs)
    run = json.loads((tmp_path / "r" / "run.json").read_text())
    assert run["config"]["navigator"]["scorer"] == "semantic"
