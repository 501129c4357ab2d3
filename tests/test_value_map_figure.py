"""The README's value-map picture script runs an episode and writes the PNG."""

from __future__ import annotations

from pathlib import Path

import pytest
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.scene import load_scene
from clipnav.tools.viz.value_map_episode import main

from tests.scenes import house_episodes, write_house


def test_the_value_map_picture_is_drawn(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = write_house(tmp_path / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        house_episodes(d, env.navmap)
    out = tmp_path / "vm.png"
    assert main([str(d), "house_001", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main([str(d), "house_999", str(out)])
    assert e.value.code == 2
    assert "no episode 'house_999'" in capsys.readouterr().err
