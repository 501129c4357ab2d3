"""Exploration memory's choice: among near-best views, the waypoint that opens the most
unexplored navigable space (CLIP-Nav's ``memory`` option, :mod:`navigator.policies.clip_nav`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from clipnav.navigator.mapping.coverage import ExploredMap
from clipnav.navigator.mapping.waypoints import WaypointChooser
from clipnav.sim.geometry import Pose2D


def most_unexplored(
    chooser: WaypointChooser,
    explored: ExploredMap,
    pose: Pose2D,
    kgs: np.ndarray,
    order: list[int],
    avoid: Sequence[tuple[float, float]],
    *,
    gain_radius: float,
    tie_margin: float,
) -> tuple[int, tuple[float, float] | None]:
    """Among views (in ``order``) within ``tie_margin`` of the best KGS (``kgs``: (4,)
    scores), the candidate waypoint (not near an ``avoid`` node) with the most unexplored
    navigable space within ``gain_radius`` metres; ``(-1, None)`` when none has one."""
    gain = explored.unexplored_gain(gain_radius)
    best: tuple[float, int, tuple[float, float]] | None = None
    top = float(kgs.max())
    for view in order:
        if float(kgs[view]) < top - tie_margin:
            break
        cand = chooser.candidates(pose, view, avoid=avoid)
        if len(cand) == 0:
            continue
        rc = explored.navmap.world_to_cell(cand)
        g = gain[rc[:, 0], rc[:, 1]]
        i = int(np.argmax(g))  # first of the ties: the rule's ranking
        if best is None or g[i] > best[0]:
            best = (float(g[i]), view, (float(cand[i][0]), float(cand[i][1])))
    if best is None:
        return -1, None
    return best[1], best[2]
