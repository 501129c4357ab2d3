"""`clipnav demo` runs the navigator it is given, on the test house."""

from __future__ import annotations

from pathlib import Path

import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.cli.main import main

from tests.scenes import house_episodes, write_house


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = write_house(tmp_path_factory.mktemp("demo") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    return d


def test_demo_runs_the_value_map_it_is_given(
    house: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["demo", "--scene", str(house), "--out", str(tmp_path), "--episode", "house_001"]
    assert main([*argv, "--navigator", "value-map", "--scorer", "semantic"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == (
        "navigator value-map, scorer semantic-oracle (reads the segmentation: an upper bound "
        "on grounding, not CLIP)"
    )
    assert "NC: 'go to the kitchen'  AC: 'clean the sink'" in out
    assert (tmp_path / "house_001.rrd").is_file() and (tmp_path / "house_001.png").is_file()
