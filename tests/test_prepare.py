"""prepare_episode: the one way a scene is opened for episodes (run, demo, workers)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from clipnav.navigator.policies.clip_nav_config import ClipNavConfig
from clipnav.navigator.policies.random_walk import RandomWalk
from clipnav.navigator.policies.value_map import ValueMapNavigator
from clipnav.navigator.spec import NavigatorFactory, NavigatorName, NavigatorSpec
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.errors import ConfigError
from clipnav.sim.scene import load_scene
from clipnav.tools.episodes.episode import Episode
from clipnav.tools.evaluation.prepare import prepare_episode
from clipnav.tools.evaluation.tasks import EpisodeTask
from clipnav.tools.evaluation.worker import EpisodeWorker

from tests.scenes import house_episodes, write_house


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Episode]]:
    d = write_house(tmp_path_factory.mktemp("prepare") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        episodes = house_episodes(d, env.navmap)
    return d, episodes


def test_the_navigator_of_the_spec_with_the_cameras_it_reads(
    house: tuple[Path, list[Episode]],
) -> None:
    d, episodes = house
    with prepare_episode(NavigatorSpec(navigator="value-map", scorer="semantic"), d) as p:
        assert isinstance(p.navigator, ValueMapNavigator)
        obs, _ = p.env.reset(seed=0, options={"pose": episodes[0].start})
        assert obs.views.depth is not None and obs.views.segmentation is not None
        assert p.checker.scene is p.scene is p.env.scene
    with prepare_episode(NavigatorFactory(NavigatorSpec(navigator="random")), d) as p:
        assert isinstance(p.navigator, RandomWalk)
        obs, _ = p.env.reset(seed=0, options={"pose": episodes[0].start})
        assert obs.views.depth is None and obs.views.segmentation is None


def test_the_worker_records_what_a_prepared_run_records(
    house: tuple[Path, list[Episode]],
) -> None:
    d, episodes = house
    spec = NavigatorSpec(navigator="random", random_steps=3)
    with prepare_episode(spec, d) as p:
        direct = p.run(episodes[1], seed=7).record().to_json()
    worker = EpisodeWorker(NavigatorFactory(spec))
    try:
        via_worker = worker.run(EpisodeTask(d, episodes[1], 7)).to_json()
    finally:
        worker.close()
    direct.pop("timings"), via_worker.pop("timings")
    assert via_worker == direct
    assert direct["navigator"] == "random" and len(direct["decisions"]) >= 1


def test_a_navigator_that_cannot_be_built_closes_the_env_and_raises(
    house: tuple[Path, list[Episode]], monkeypatch: pytest.MonkeyPatch
) -> None:
    d, _ = house
    closed: list[NavEnv] = []
    real_close = NavEnv.close

    def close(env: NavEnv) -> None:
        closed.append(env)
        real_close(env)

    monkeypatch.setattr(NavEnv, "close", close)

    class Broken(NavigatorFactory):
        def for_scene(self, scene):  # type: ignore[no-untyped-def]
            raise ConfigError("no navigator here")

    with pytest.raises(ConfigError, match="no navigator here"):
        prepare_episode(Broken(NavigatorSpec(navigator="random")), d)
    assert len(closed) == 1


@pytest.mark.parametrize("navigator", ["clip-nav", "value-map"])
def test_an_instruction_whose_nc_names_no_landmark_runs(
    house: tuple[Path, list[Episode]], navigator: NavigatorName
) -> None:
    d, episodes = house
    episode = replace(episodes[1], instruction="Go and clean the sink in the kitchen.")
    spec = NavigatorSpec(navigator=navigator, scorer="semantic", clipnav=ClipNavConfig(max_steps=2))
    with prepare_episode(spec, d) as p:
        record = p.run(episode, seed=0).record()
        assert p.navigator.breakdown.keyphrases == ("enter the kitchen", "clean the sink")  # type: ignore[attr-defined]
    assert record.status == "ok" and record.decisions
