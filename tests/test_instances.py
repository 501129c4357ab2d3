"""Ordinal references: instances of a phrase merged by distance and ranked from the start."""

from __future__ import annotations

import numpy as np
import pytest
from clipnav.navigator.mapping.instances import InstanceConfig, Instances, ordinal_of
from clipnav.sim.errors import ConfigError
from clipnav.sim.navmap import NavMap

from tests.grids import corridor


def start_distance(navmap: NavMap) -> np.ndarray:
    """Geodesic metres from x = 0 along the corridor: the column centre's x."""
    x = navmap.cell_to_world(np.argwhere(np.ones(navmap.shape, dtype=bool)))[:, 0]
    return x.reshape(navmap.shape)


@pytest.mark.parametrize(
    ("phrase", "n"),
    [
        ("walk into the second bedroom", 2),
        ("the first bathroom on the left", 1),
        ("enter the 3rd bedroom", 3),
        ("go to the bedroom", None),
        ("the secondary bedroom", None),
    ],
)
def test_ordinal_words(phrase: str, n: int | None) -> None:
    assert ordinal_of(phrase) == n


def test_instances_merge_within_the_radius_and_rank_by_start_distance() -> None:
    navmap = corridor()
    inst = Instances(navmap, start_distance(navmap), InstanceConfig(merge_radius=1.0, reach=0.2))
    far = inst.add(np.array([[8.0, 0.5], [8.4, 0.5]]))  # seen first, centre 8.2
    assert (far, inst.rank(far)) == (0, 1)
    near = inst.add(np.array([[3.0, 0.5]]))
    assert near == 1
    # distances: min over free cells within 0.2 m of the points, cell centres 7.85 and 2.85
    assert inst.distances == pytest.approx([7.85, 2.85])
    assert (inst.rank(near), inst.rank(far)) == (1, 2)
    again = inst.add(np.array([[8.9, 0.5]]))  # 0.7 m from 8.2: the same instance
    assert again == far and len(inst.centres) == 2
    assert inst.centres[far] == pytest.approx([8.55, 0.5])


def test_mask_except_hides_the_other_instances_only() -> None:
    navmap = corridor()
    inst = Instances(navmap, start_distance(navmap), InstanceConfig(merge_radius=1.0))
    a = inst.add(np.array([[2.0, 0.5]]))
    b = inst.add(np.array([[7.0, 0.5]]))
    mask = inst.mask_except(b)
    xy = navmap.cell_to_world(np.argwhere(~mask))
    assert np.abs(xy[:, 0] - 2.0).max() <= 1.0  # hidden: only cells near instance a
    assert mask[5, 70] and not mask[5, 20]
    assert not inst.mask_except(None)[5, 70]
    assert inst.mask_except(a)[5, 20]


def test_bad_inputs_are_refused() -> None:
    navmap = corridor()
    with pytest.raises(ConfigError, match="shape"):
        Instances(navmap, np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="at least one point"):
        Instances(navmap, start_distance(navmap)).add(np.zeros((0, 2)))
    with pytest.raises(ConfigError, match="merge_radius"):
        InstanceConfig(merge_radius=0.0)
