"""Ordinal references ("the second bedroom"): places where a phrase was grounded, merged
into instances and ranked by how far they are from the start.

Instructions count rooms by their distance from where the robot starts: the second
bedroom is the bedroom second nearest to the start (REVERIE-style annotations, and how
``clipnav``'s episodes are written). A grounder scores "the second bedroom" like "the
bedroom", so a navigator that counts has to do it: every grounding of the phrase gives the
3-D points that grounded it; points whose centre lies within ``merge_radius`` of a known
instance belong to it, others start a new one. An instance's distance from the start is
the least geodesic distance (from the start pose, metres) of the navigable cells within
``reach`` of its points; the phrase with ordinal ``n`` is grounded only at the instance
ranked ``n`` among those seen, once at least ``n`` are known.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from clipnav.navigator.instructions.vocabulary import ORDINAL_WORDS
from clipnav.sim.errors import ConfigError
from scipy import ndimage

if TYPE_CHECKING:  # sim.navmap imports mujoco, which must wait for sim.gl.configure()
    from clipnav.sim.navmap import NavMap


def ordinal_of(phrase: str) -> int | None:
    """The first ordinal word of ``phrase`` as a number ("the second bedroom" -> 2)."""
    for word in re.findall(r"[a-z0-9]+", phrase.lower()):
        if word in ORDINAL_WORDS:
            return ORDINAL_WORDS[word]
    return None


@dataclass(frozen=True)
class InstanceConfig:
    """merge_radius: metres between point centres of one instance. reach: metres from an
    instance's points to the navigable cells its distance is read from."""

    merge_radius: float = 2.5
    reach: float = 0.75

    def __post_init__(self) -> None:
        if self.merge_radius <= 0 or self.reach <= 0:
            raise ConfigError(
                f"need merge_radius > 0 and reach > 0 m, got {self.merge_radius}, {self.reach}"
            )


class Instances:
    """The instances of one phrase seen in an episode (see the module docstring)."""

    def __init__(
        self, navmap: NavMap, start_distance: np.ndarray, config: InstanceConfig = InstanceConfig()
    ) -> None:
        if start_distance.shape != navmap.shape:
            raise ConfigError(
                f"start_distance must have the navmap's shape {navmap.shape}, "
                f"got {start_distance.shape}"
            )
        self.navmap = navmap
        self.config = config
        size = 2 * max(1, int(round(config.reach / navmap.resolution))) + 1
        d = np.where(navmap.navigable & np.isfinite(start_distance), start_distance, np.inf)
        self._near_distance = ndimage.minimum_filter(d, size=size, mode="constant", cval=np.inf)
        h, w = navmap.shape
        self._cell_xy = navmap.cell_to_world(np.argwhere(np.ones((h, w), dtype=bool)))
        self.centres: list[np.ndarray] = []
        self.distances: list[float] = []
        self._counts: list[int] = []

    def add(self, points: np.ndarray) -> int:
        """Index of the instance that ``points`` (N, 2) metres belong to (new or merged)."""
        if len(points) == 0:
            raise ConfigError("an instance needs at least one point")
        centre = points.mean(axis=0)
        distance = self._distance(points)
        for i, c in enumerate(self.centres):
            if np.linalg.norm(centre - c) <= self.config.merge_radius:
                n = self._counts[i]
                self.centres[i] = (c * n + centre) / (n + 1)
                self.distances[i] = min(self.distances[i], distance)
                self._counts[i] = n + 1
                return i
        self.centres.append(centre)
        self.distances.append(distance)
        self._counts.append(1)
        return len(self.centres) - 1

    def by_rank(self) -> list[int]:
        """Instance indices nearest the start first (ties: seen first)."""
        return sorted(range(len(self.centres)), key=lambda i: (self.distances[i], i))

    def rank(self, index: int) -> int:
        """1-based rank of instance ``index`` by distance from the start."""
        return self.by_rank().index(index) + 1

    def mask_except(self, keep: int | None) -> np.ndarray:
        """(H, W) False within ``merge_radius`` of every instance but ``keep``, else True."""
        out = np.ones(len(self._cell_xy), dtype=bool)
        for i, c in enumerate(self.centres):
            if i != keep:
                out &= np.linalg.norm(self._cell_xy - c, axis=1) > self.config.merge_radius
        return out.reshape(self.navmap.shape)

    def _distance(self, points: np.ndarray) -> float:
        rc = self.navmap.world_to_cell(points)
        h, w = self.navmap.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        if not ok.any():
            return float("inf")
        return float(self._near_distance[rc[ok, 0], rc[ok, 1]].min())


class Ordinals:
    """The ordinal keyphrases of one episode (index -> n) and the instances seen of each;
    ``enabled`` False: none (every grounding counts)."""

    def __init__(self, keyphrases: Sequence[str], enabled: bool = True) -> None:
        self.of: dict[int, int] = {
            k: n for k, p in enumerate(keyphrases) if enabled and (n := ordinal_of(p)) is not None
        }
        self.instances: dict[int, Instances] = {}  # keyphrase index -> its instances
        self.chosen: dict[int, int] = {}  # keyphrase index -> the instance it counted at

    def mask(self, k: int) -> np.ndarray | float:
        """Where keyphrase ``k``'s values count: away from the instances of the wrong rank
        (1.0 everywhere without an ordinal or before any instance is seen)."""
        instances = self.instances.get(k)
        if instances is None:
            return 1.0
        if k in self.chosen:
            return instances.mask_except(self.chosen[k])
        n = self.of[k]
        order = instances.by_rank()
        return instances.mask_except(order[n - 1] if len(order) >= n else None)

    def counts(
        self,
        k: int,
        points: np.ndarray,
        navmap: NavMap,
        start_distance: np.ndarray,
        data: dict[str, Any],
    ) -> bool:
        """Whether keyphrase ``k`` grounded at ``points`` (N, 2) counts: always without an
        ordinal; with ordinal n, only at the instance ranked n once n instances are known.
        Records the instance, its rank and the count in ``data``."""
        n = self.of.get(k)
        if n is None:
            return True
        if len(points) == 0:
            return False
        if k not in self.instances:  # built once: it filters the whole distance map
            self.instances[k] = Instances(navmap, start_distance)
        instances = self.instances[k]
        i = instances.add(points)
        rank = instances.rank(i)
        data.update(instance=i, instance_rank=rank, instances=len(instances.centres))
        if len(instances.centres) >= n and rank == n:
            self.chosen[k] = i
            return True
        return False
