"""What every map draws alike (tools/results/floor_map.py): layout, scale bar, centroids."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.tools.results.floor_map import (
    MARGINS,
    add_scale_bar,
    map_axes,
    polygon_centroid,
    scale_length,
)


@pytest.mark.parametrize(
    ("width", "length"), [(8.0, 2.0), (9.5, 2.0), (6.0, 1.0), (25.0, 5.0), (45.0, 10.0), (1.0, 0.2)]
)
def test_scale_bar_is_a_round_length_at_most_a_quarter_of_the_map(
    width: float, length: float
) -> None:
    assert scale_length(width) == pytest.approx(length)


def test_map_axes_leave_the_legend_column_and_keep_the_aspect() -> None:
    # 8 x 4 m map, 10 in wide, 2.5 in of legend: axes 10 - 0.75 - 0.1 - 2.5 = 6.65 in wide
    fig, ax = map_axes((0.0, 8.0, 0.0, 4.0), 10.0, legend=2.5)
    axes_w = 10.0 - MARGINS["left"] - MARGINS["right"] - 2.5
    assert fig.get_figwidth() == pytest.approx(10.0)
    assert fig.get_figheight() == pytest.approx(axes_w / 2 + MARGINS["bottom"] + MARGINS["top"])
    pos = ax.get_position()
    assert pos.width * 10.0 == pytest.approx(axes_w)
    assert (1.0 - pos.x1) * 10.0 == pytest.approx(2.5 + MARGINS["right"])
    # a fixed height that the map would overflow: the map shrinks to fit, aspect kept
    fig, ax = map_axes((0.0, 4.0, 0.0, 8.0), 10.0, legend=2.5, height=6.0)
    pos = ax.get_position()
    h_in = 6.0 - MARGINS["bottom"] - MARGINS["top"]
    assert pos.height * 6.0 == pytest.approx(h_in) and pos.width * 10.0 == pytest.approx(h_in / 2)


def test_scale_bar_label() -> None:
    _, ax = map_axes((0.0, 8.0, 0.0, 4.0), 8.0, legend=2.0)
    bar = add_scale_bar(ax, 8.0)
    assert bar.txt_label.get_text() == "2 m"


def test_polygon_centroid_is_the_area_centroid() -> None:
    # an L of a 2 x 2 square and a 2 x 1 bar: centroid of areas 4 at (1, 1) and 2 at (3, .5)
    poly = np.array([[0, 0], [4, 0], [4, 1], [2, 1], [2, 2], [0, 2]], dtype=float)
    np.testing.assert_allclose(polygon_centroid(poly), [(4 * 1 + 2 * 3) / 6, (4 * 1 + 2 * 0.5) / 6])
    line = np.array([[0, 0], [1, 0], [2, 0]], dtype=float)  # no area: the vertex mean
    np.testing.assert_allclose(polygon_centroid(line), [1.0, 0.0])
