"""Pictures for people (tools/viz/figures.py): what the render, demo and value-map maps
show, read back from their matplotlib artists."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from clipnav.navigator.base import NavigatorMaps
from clipnav.sim.env import EnvConfig, NavEnv
from clipnav.sim.geometry import Pose2D
from clipnav.sim.navmap import NavMap
from clipnav.sim.scene import SceneMeta, load_scene
from clipnav.tools.viz.figures import compose, map_figure, topdown_map, value_map_plot, views_strip

from tests.scenes import write_house


@pytest.fixture(scope="module")
def house(tmp_path_factory: pytest.TempPathFactory) -> tuple[NavMap, SceneMeta]:
    d = write_house(tmp_path_factory.mktemp("fig") / "house")
    with NavEnv(load_scene(d), EnvConfig()) as env:
        return env.navmap, env.scene.meta


def _legend(fig: object) -> list[str]:
    ax = fig.axes[0]  # type: ignore[attr-defined]
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _texts(fig: object) -> list[str]:
    ax = fig.axes[0]  # type: ignore[attr-defined]
    return [a.get_text() for a in ax.findobj(match=lambda a: hasattr(a, "get_text"))]


def test_render_map_has_metres_a_scale_bar_and_a_legend_outside(
    house: tuple[NavMap, SceneMeta],
) -> None:
    navmap, meta = house
    fig = map_figure(navmap, meta, pose=Pose2D(1.5, 1.0, np.pi / 2), goal=(5.6, 2.0))
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    assert _legend(fig) == [
        "goal point\n(5.60, 2.00)",
        "robot, arrow: heading\n(1.50, 1.00), yaw 90 deg",
    ]
    texts = _texts(fig)
    assert "2 m" in texts  # 8 m wide: a 2 m scale bar
    assert "kitchen" in texts and "bedroom 1" in texts
    fig.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 > ax.get_window_extent().x1  # hides nothing
    assert fig.get_figwidth() * fig.dpi == pytest.approx(908)  # the views strip's width


def test_demo_map_has_trajectory_start_stop_and_goal(house: tuple[NavMap, SceneMeta]) -> None:
    navmap, meta = house
    trajectory = np.array([[1.5, 1.0], [3.0, 2.0], [5.0, 2.0]])
    fig = map_figure(
        navmap, meta, pose=Pose2D(5.0, 2.0, 0.0), pose_label="stop", trajectory=trajectory,
        start=Pose2D(1.5, 1.0, 0.0), goal=(5.6, 2.0), title="house_000: Go to the bedroom.",
    )  # fmt: skip
    assert _legend(fig) == [
        "trajectory",
        "start\n(1.50, 1.00), yaw 0 deg",
        "goal point\n(5.60, 2.00)",
        "stop, arrow: heading\n(5.00, 2.00), yaw 0 deg",
    ]
    assert fig.axes[0].get_title() == "house_000: Go to the bedroom."
    image = topdown_map(navmap, meta, trajectory=trajectory)
    strip = views_strip(np.zeros((4, 32, 48, 3), dtype=np.uint8))
    both = compose(strip, image)
    assert both.size == (908, strip.height + 4 + image.height)  # the map is not shrunk


def test_value_map_legend_names_every_marker(house: tuple[NavMap, SceneMeta]) -> None:
    navmap, _ = house
    maps = NavigatorMaps(
        value=np.full(navmap.shape, 0.5),
        explored=np.ones(navmap.shape, dtype=bool),
        frontiers=np.array([[2.0, 3.0]]),
        utilities=np.array([0.4]),
    )
    fig = value_map_plot(navmap, maps, np.array([[1.5, 1.0], [2.5, 2.0]]), (5.6, 2.0), "t")
    assert _legend(fig) == ["trajectory", "start", "stop", "goal point", "frontier (its utility)"]
    assert "0.40" in _texts(fig) and "2 m" in _texts(fig)
    fig.canvas.draw()
    colour_bar = fig.axes[1]
    legend = fig.axes[0].get_legend().get_window_extent()
    assert legend.x0 > colour_bar.get_window_extent().x1  # right of the colour bar


def test_a_long_title_is_wrapped_not_cut(house: tuple[NavMap, SceneMeta], tmp_path: Path) -> None:
    navmap, meta = house
    fig = map_figure(navmap, meta, title="word " * 60)
    title = fig.axes[0].get_title()
    assert 1 <= title.count("\n") <= 1 and title.endswith("...")
