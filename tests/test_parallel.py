"""Parallel evaluation (tools/evaluation/backends/) on the test house."""

from __future__ import annotations

import json
import pickle
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from clipnav.navigator.base import NavContext
from clipnav.navigator.policies.clip_nav import ClipNav
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.scorers.clip import ClipConfig, ClipScorer
from clipnav.navigator.spec import NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError, SceneError
from clipnav.sim.geometry import Pose2D
from clipnav.sim.scene import load_scene
from clipnav.sim.types import Observation, Views
from clipnav.tools.episodes.episode import SceneJob, save_episodes
from clipnav.tools.evaluation.backends.queue import (
    TaskQueue,
    WorkerDiedError,
    describe_exit,
    worker_init,
)
from clipnav.tools.evaluation.backends.ray import describe_actor_death, import_ray
from clipnav.tools.evaluation.evaluate import evaluate, jobs_from_scenes
from clipnav.tools.evaluation.tasks import EpisodeTask, ParallelConfig, pending_tasks
from clipnav.tools.results.records import EpisodeRecord

from tests.optional import require_ray
from tests.scenes import house_episodes, write_house
from tests.worker_kill import EXIT_CODE, KillWorkers

RANDOM = NavigatorSpec(navigator="random", random_steps=3)
ORACLE = NavigatorSpec(
    navigator="seq-clip-nav", scorer="semantic", clipnav=ClipNavConfig(max_steps=6)
)
TINY_CFG = {
    "embed_dim": 32,
    "vision_cfg": {"image_size": 64, "layers": 2, "width": 64, "patch_size": 16, "head_width": 32},
    "text_cfg": {"context_length": 77, "vocab_size": 49408, "width": 64, "heads": 2, "layers": 2},
}


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, NavEnv]:
    """The house with four episodes (the two of tests.scenes, each twice under new ids)."""
    d = write_house(tmp_path_factory.mktemp("parallel") / "house")
    env = NavEnv(load_scene(d), EnvConfig())
    eps = house_episodes(d, env.navmap)
    more = [replace(e, id=f"house_00{i + 2}") for i, e in enumerate(eps)]
    save_episodes(d / "episodes.json", "house", [*eps, *more])
    yield d, env
    env.close()


def comparable(records: list[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    """Records by episode without what may differ between runs (timings, retry notes)."""
    skip = ("timings", "traceback", "worker_deaths")
    return {
        (r["scene"], r["episode_id"]): {k: v for k, v in r.items() if k not in skip}
        for r in records
    }


# ------------------------------------------------------------------ local workers
def test_parallel_run_records_what_a_serial_run_does(
    house: tuple[Path, NavEnv], tmp_path: Path
) -> None:
    jobs = jobs_from_scenes([house[0]])
    serial = evaluate(jobs, ORACLE, tmp_path / "s", progress=False)
    par = evaluate(jobs, ORACLE, tmp_path / "p", progress=False, parallel=ParallelConfig(workers=2))
    assert len(par.records()) == 4 and all(r["status"] == "ok" for r in par.records())
    assert comparable(par.records()) == comparable(serial.records())
    assert any(r["decisions"][0].get("kgs") for r in par.records())  # the oracle scored views
    run = json.loads((tmp_path / "p" / "run.json").read_text())
    assert run["config"]["workers"] == {"backend": "local", "count": 2, "threads": 1}
    # the worker count is not part of the fingerprint: a serial rerun resumes, runs nothing
    again = evaluate(jobs, ORACLE, tmp_path / "p", progress=False)
    assert len((tmp_path / "p" / "episodes.jsonl").read_text().splitlines()) == 4
    assert comparable(again.records()) == comparable(serial.records())


def test_dead_workers_are_retried_then_recorded_and_the_run_completes(
    house: tuple[Path, NavEnv], tmp_path: Path
) -> None:
    jobs = jobs_from_scenes([house[0]])
    serial = comparable(evaluate(jobs, RANDOM, tmp_path / "s", progress=False).records())
    # house_001's worker dies once (retried on a fresh worker), house_002's on both attempts
    kill = KillWorkers(tmp_path / "attempts", {"house_001": 1, "house_002": 2})
    kill.directory.mkdir()
    store = evaluate(
        jobs,
        RANDOM,
        tmp_path / "p",
        progress=False,
        parallel=ParallelConfig(workers=2),
        observer_for=kill,
    )
    lines = (tmp_path / "p" / "episodes.jsonl").read_text().splitlines()
    by_id = {r["episode_id"]: r for r in map(json.loads, lines)}
    assert sorted(by_id) == ["house_000", "house_001", "house_002", "house_003"]
    assert len(lines) == 4  # one line per episode: a dead worker's attempt writes nothing
    retried = by_id["house_001"]
    assert retried["status"] == "ok" and retried["worker_deaths"] == [f"exit code {EXIT_CODE}"]
    key = ("house", "house_001")
    assert comparable([retried])[key] == serial[key]  # the retry ran the same episode
    failed = by_id["house_002"]
    assert failed["status"] == "failed" and failed["metrics"] is None
    assert failed["error"] == (
        "WorkerDiedError: the worker process died while running this episode, on each of 2 "
        f"attempts (exit code {EXIT_CODE}; exit code {EXIT_CODE}); each retry ran "
        "on a fresh worker"
    )
    assert by_id["house_000"]["status"] == by_id["house_003"]["status"] == "ok"
    assert store.counts() == {"ok": 3, "failed": 1}


def test_a_scene_that_cannot_open_stops_the_run_with_its_own_error(
    house: tuple[Path, NavEnv], tmp_path: Path
) -> None:
    [job] = jobs_from_scenes([house[0]], "1")
    missing = SceneJob(tmp_path / "no_such_scene", job.episodes)
    with pytest.raises(SceneError):
        evaluate(
            [missing], RANDOM, tmp_path / "r", progress=False, parallel=ParallelConfig(workers=2)
        )


# ------------------------------------------------------------------ bookkeeping
DONE = EpisodeRecord(scene="s", episode_id="e", split="seen", navigator="n", status="ok", seed=0)


def test_task_queue_prefers_the_workers_scene_and_retries_first(
    house: tuple[Path, NavEnv],
) -> None:
    [job] = jobs_from_scenes([house[0]])
    a, b, c, d = pending_tasks([job], 0, set())
    other = replace(b, scene_dir=Path("/elsewhere"))
    q = TaskQueue([a, other, c, d], max_attempts=2, navigator="random")
    assert q.take(Path("/elsewhere")) is other and q.pending == 3
    assert q.take(house[0]) is a
    assert q.worker_died(a, "exit code 9") is None  # requeued as attempt 2 ...
    retry = q.take(Path("/elsewhere"))
    assert retry == replace(a, attempt=2)  # ... and handed out before anything else
    assert q.finished(retry, DONE).extra["worker_deaths"] == ["exit code 9"]
    failed = q.worker_died(retry, "killed by signal SIGKILL (exit code -9)")
    assert failed is not None and failed.status == "failed" and failed.episode_id == a.episode.id
    assert "(exit code 9; killed by signal SIGKILL (exit code -9))" in str(failed.error)
    assert [q.take(), q.take(), q.take()] == [c, d, None]


def test_workers_that_die_on_every_episode_stop_the_run(house: tuple[Path, NavEnv]) -> None:
    [job] = jobs_from_scenes([house[0]])
    tasks = pending_tasks([job], 0, set())
    q = TaskQueue(tasks, max_attempts=1, navigator="random")
    for t in tasks[:2]:
        assert q.worker_died(t, "exit code -11") is not None
        q.check_hopeless()  # two episodes failed: could still be the episodes
    assert q.worker_died(tasks[2], "killed by signal SIGSEGV (exit code -11)") is not None
    with pytest.raises(WorkerDiedError, match=r"first 3 episodes and finished none \(last: kill"):
        q.check_hopeless()
    q = TaskQueue(tasks, max_attempts=1, navigator="random")
    q.finished(tasks[3], DONE)  # one episode finished: deaths are per episode
    for t in tasks[:3]:
        q.worker_died(t, "exit code 1")
    q.check_hopeless()


def test_exit_descriptions() -> None:
    assert describe_exit(3) == "exit code 3"
    assert describe_exit(-9) == "killed by signal SIGKILL (exit code -9)"
    assert describe_exit(-11) == "killed by signal SIGSEGV (exit code -11)"
    assert describe_exit(None) == "exit code unknown"
    text = (
        "The actor died unexpectedly before finishing this task.\n\tpid: 4242\n"
        "Worker exit type: SYSTEM_ERROR Worker exit detail: Worker unexpectedly exits. End"
    )
    assert describe_actor_death(RuntimeError(text)) == (
        "Ray actor process died (pid 4242; exit type SYSTEM_ERROR; Worker unexpectedly "
        "exits; Ray does not pass on its exit code)"
    )


def test_parallel_config_is_validated() -> None:
    assert ParallelConfig().backend == "serial" and ParallelConfig(workers=1).backend == "serial"
    assert ParallelConfig(workers=3).backend == "local"
    assert ParallelConfig(ray_address="auto").backend == "ray"
    assert ParallelConfig().threads(RANDOM.requirements.threads) == 1
    assert ParallelConfig().threads(replace(RANDOM, clip_threads=2).requirements.threads) == 2
    assert (
        ParallelConfig(threads_per_worker=3).threads(
            replace(RANDOM, clip_threads=2).requirements.threads
        )
        == 3
    )
    with pytest.raises(ConfigError, match="workers must be"):
        ParallelConfig(workers=0)
    with pytest.raises(ConfigError, match=r"start_method must be one of \('spawn', 'forkserver'\)"):
        ParallelConfig(start_method="fork")
    with pytest.raises(ConfigError, match="threads_per_worker"):
        ParallelConfig(threads_per_worker=0)


def test_an_observer_factory_that_cannot_pickle_is_refused(house: tuple[Path, NavEnv]) -> None:
    with pytest.raises(ConfigError, match="observer_for must pickle"):
        worker_init(RANDOM, ParallelConfig(workers=2), lambda e: None)
    from clipnav.tools.viz.recording import ObserverFactory

    init = worker_init(RANDOM, ParallelConfig(workers=2), ObserverFactory(Path("/tmp/x")))
    assert pickle.loads(pickle.dumps(init)) == init


def test_a_prebuilt_factory_is_serial_only(house: tuple[Path, NavEnv], tmp_path: Path) -> None:
    from clipnav.navigator.spec import NavigatorFactory

    with pytest.raises(ConfigError, match="cannot be shared with local workers"):
        evaluate(
            jobs_from_scenes([house[0]]),
            RANDOM,
            tmp_path / "r",
            factory=NavigatorFactory(RANDOM),
            parallel=ParallelConfig(workers=2),
        )


# ------------------------------------------------------------------ order independence
def test_clip_scores_do_not_depend_on_earlier_episodes(
    house: tuple[Path, NavEnv], tmp_path: Path
) -> None:
    """A miss batch's size changes an embedding's last bits; each episode starts with an
    empty image cache, so what ran before in the process cannot change a decision."""
    cfg = tmp_path / "clipnav-tiny-parallel.json"
    cfg.write_text(json.dumps(TINY_CFG))
    torch.manual_seed(0)
    scorer = ClipScorer.load(ClipConfig(model_name=str(cfg), pretrained=None, threads=1))
    nav = ClipNav(scorer, ClipNavConfig(max_steps=5))
    env = house[1]
    rng = np.random.default_rng(0)
    abcd = rng.integers(0, 256, (4, 64, 64, 3), dtype=np.uint8)
    aefg = np.concatenate([abcd[:1], rng.integers(0, 256, (3, 64, 64, 3), dtype=np.uint8)])
    pose = Pose2D(1.5, 1.0, 0.0)

    def first_decision(history: list[np.ndarray], rgb: np.ndarray) -> dict[str, Any]:
        scorer.clear_caches()
        for earlier in history:  # earlier episodes in this process
            nav.reset("Go to the bedroom and make the bed.", NavContext(env.navmap, rng))
            nav.act(Observation(Views(rgb=earlier), pose))
        nav.reset("Go to the bedroom and make the bed.", NavContext(env.navmap, rng))
        return nav.act(Observation(Views(rgb=rgb), pose))[1].to_json()

    assert first_decision([abcd], aefg) == first_decision([], aefg)
    # within an episode a revisited view still comes from the cache
    nav.reset("Go to the bedroom and make the bed.", NavContext(env.navmap, rng))
    hits = scorer.cache_stats.image_hits
    nav.act(Observation(Views(rgb=aefg), pose))
    nav.act(Observation(Views(rgb=aefg), pose))
    assert scorer.cache_stats.image_hits - hits == 4


# ------------------------------------------------------------------ Ray
def test_ray_missing_names_the_extra(
    house: tuple[Path, NavEnv], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ConfigError, match=r"pip install 'clipnav\[ray\]'"):
        import_ray()
    with pytest.raises(ConfigError, match=r"optional extra of clipnav"):
        evaluate(
            jobs_from_scenes([house[0]]),
            RANDOM,
            tmp_path / "r",
            progress=False,
            parallel=ParallelConfig(ray_address="local"),
        )


def test_ray_run_with_a_dying_actor_equals_serial(
    house: tuple[Path, NavEnv], tmp_path: Path
) -> None:
    require_ray()
    jobs = jobs_from_scenes([house[0]], "3")
    serial = comparable(evaluate(jobs, RANDOM, tmp_path / "s", progress=False).records())
    kill = KillWorkers(tmp_path / "attempts", {"house_001": 1})
    kill.directory.mkdir()
    parallel = ParallelConfig(workers=2, ray_address="local")
    store = evaluate(
        jobs, RANDOM, tmp_path / "ray", progress=False, parallel=parallel, observer_for=kill
    )
    assert comparable(store.records()) == serial
    [retried] = [r for r in store.records() if r["episode_id"] == "house_001"]
    assert retried["status"] == "ok"
    assert retried["worker_deaths"][0].startswith("Ray actor process died (pid ")
    run = json.loads((tmp_path / "ray" / "run.json").read_text())
    assert run["config"]["workers"]["backend"] == "ray"


def test_episode_task_key() -> None:
    from clipnav.tools.episodes.episode import Episode, Goal

    goal = Goal(None, None, None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 1.0, (0.0, 0.0))
    e = Episode("e1", "s", "seen", "go", Pose2D(0, 0, 0), goal, ((0.0, 0.0),), 0.0)
    assert EpisodeTask(Path("."), e, 7).key == ("s", "e1")
