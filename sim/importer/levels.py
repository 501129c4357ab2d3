"""Which way is up, and where the floors are: checks on the triangles of a scan.

Up axis. Buildings are mostly floors, ceilings and furniture tops (horizontal) and walls
(vertical, split between the two horizontal axes), so the axis with the most
axis-aligned triangle area is the vertical one: that is how the up axis is detected when
none is given. If another axis holds more than :data:`AXIS_DOMINANCE` times the aligned
area of a given up axis, or no floor is found, the up axis is wrong and the error names
the ``--up`` that fits.

Levels. A floor is a peak of the area-weighted histogram of upward-facing triangle
heights (normal z >= :data:`UP_NORMAL_Z`, bins of :data:`BIN` m, summed over +-0.1 m)
holding >= :data:`MIN_FLOOR_AREA` m2 and >= 10 % of the largest peak. Peaks less than
:data:`MIN_STOREY` above a floor are furniture tops or steps of a split level: the larger
of the two is the floor. Level k holds the triangles whose centroid z lies in
``[floor_k - 0.15, floor_{k+1} - 0.15)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.mesh import UpAxis

BIN = 0.05
"""Height histogram bin, metres."""
UP_NORMAL_Z = 0.9
"""Triangles with unit normal z >= this face up (floors, table tops)."""
ALIGNED = 0.95
"""|normal . axis| >= this counts a triangle as facing along that axis."""
AXIS_DOMINANCE = 1.3
"""Another axis with this many times the aligned area of the up axis means a wrong up."""
MIN_FLOOR_AREA = 2.0
"""Square metres of upward-facing area a floor needs."""
MIN_STOREY = 2.0
"""Metres between two floors (less: furniture tops, steps)."""
LEVEL_MARGIN = 0.15
"""Metres below a floor that still belong to its level (scan noise, thresholds)."""


@dataclass(frozen=True)
class TriangleStats:
    """Per-triangle centroid (T, 3) metres, unit normal (T, 3) and area (T,) m2."""

    centroids: np.ndarray
    normals: np.ndarray
    areas: np.ndarray

    @classmethod
    def of(cls, triangles: np.ndarray) -> TriangleStats:
        """From corners (T, 3, 3): normal = (b - a) x (c - a) / |...|, area = |...| / 2."""
        cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        norm = np.linalg.norm(cross, axis=1)
        normals = cross / np.maximum(norm, 1e-18)[:, None]
        return cls(triangles.mean(axis=1), normals, norm / 2.0)


@dataclass(frozen=True)
class Level:
    """A floor level: floor height, upward area at it (m2) and its z range, metres."""

    index: int
    floor_z: float
    area: float
    z_lo: float
    z_hi: float


_FILE_AXIS = {
    "z": ("x", "y", "z"),  # world x, y, z are the file's x, y, z
    "y": ("x", "z", "y"),  # world x = file x, world y = -file z, world z = file y
}


def aligned_areas(stats: TriangleStats) -> np.ndarray:
    """(3,) area (m2) of the triangles facing along x, y and z (|n . axis| >= ALIGNED)."""
    return np.array(
        [float(stats.areas[np.abs(stats.normals[:, k]) >= ALIGNED].sum()) for k in range(3)]
    )


def detect_up_axis(file_stats: TriangleStats) -> UpAxis:
    """ "z" or "y": the file axis with more aligned area, from stats in the file's own frame
    (habitat's mp3d .glb keeps Matterport's Z up, other glTF files are Y up).

    Raises :class:`ScanImportError` when the x axis holds the most by far."""
    area = aligned_areas(file_stats)
    if area[0] > AXIS_DOMINANCE * max(area[1], area[2]):
        raise ScanImportError(
            f"cannot tell the up axis: {area[0]:.1f} m2 of surfaces face along the file's x axis, "
            f"{area[1]:.1f} along y, {area[2]:.1f} along z; x looks vertical, which neither "
            "--up z nor --up y fits: rotate the mesh so that z or y is up"
        )
    return "y" if area[1] > area[2] else "z"


def check_up_axis(stats: TriangleStats, up: str) -> np.ndarray:
    """Raise :class:`ScanImportError` if the mesh's vertical is not world z.

    Returns the aligned area (3,) m2 along world x, y, z. ``up`` is the ``--up`` used
    (it names the file axes that world x, y, z came from, for the suggested fix).
    """
    aligned = aligned_areas(stats)
    best = int(np.argmax(aligned))
    if aligned[best] > AXIS_DOMINANCE * aligned[2]:
        file_axis = _FILE_AXIS[up][best]
        fix = (
            f"try --up {file_axis}"
            if file_axis in ("y", "z")
            else "the file's x axis looks vertical, which neither --up z nor --up y fits: "
            "rotate the mesh so that z or y is up"
        )
        raise ScanImportError(
            f"wrong up axis? With --up {up} the floor looks vertical: "
            f"{aligned[best]:.1f} m2 of surfaces face along the file's {file_axis} axis, only "
            f"{aligned[2]:.1f} m2 along its {_FILE_AXIS[up][2]} axis; {fix}"
        )
    return aligned


def detect_levels(stats: TriangleStats, up: str) -> tuple[Level, ...]:
    """Floor levels from the bottom up; raises :class:`ScanImportError` when none."""
    up_facing = stats.normals[:, 2] >= UP_NORMAL_Z
    z, area = stats.centroids[up_facing, 2], stats.areas[up_facing]
    peaks: list[tuple[float, float]] = []
    if len(z):
        lo = float(z.min())
        n_bins = int(math.floor((float(z.max()) - lo) / BIN)) + 1
        hist = np.bincount(((z - lo) / BIN).astype(np.int64), weights=area, minlength=n_bins)
        window = np.convolve(hist, np.ones(5), mode="same")  # +-2 bins = +-0.1 m
        padded = np.concatenate([[-1.0], window, [-1.0]])
        is_peak = (window > padded[:-2]) & (window >= padded[2:])  # left end of a plateau
        floor_area = max(MIN_FLOOR_AREA, 0.1 * float(window.max()))
        for b in np.flatnonzero(is_peak & (window >= floor_area)):
            centre = lo + (b + 0.5) * BIN
            near = np.abs(z - centre) <= 2.5 * BIN  # what window[b] summed
            order = np.argsort(z[near])
            cum = np.cumsum(area[near][order])
            median = float(z[near][order][np.searchsorted(cum, cum[-1] / 2.0)])
            peaks.append((median, float(window[b])))
    floors: list[tuple[float, float]] = []
    for height, a in peaks:
        if not floors or height >= floors[-1][0] + MIN_STOREY:
            floors.append((height, a))
        elif a > floors[-1][1]:
            floors[-1] = (height, a)
    if not floors:
        other = "y" if up == "z" else "z"
        raise ScanImportError(
            f"no floor found with --up {up}: no upward-facing horizontal area of "
            f">= {MIN_FLOOR_AREA} m2 (total upward-facing area {float(area.sum()):.1f} m2); "
            f"wrong up axis? try --up {other}"
        )
    levels = []
    for k, (height, a) in enumerate(floors):
        z_lo = -math.inf if k == 0 else height - LEVEL_MARGIN
        z_hi = math.inf if k == len(floors) - 1 else floors[k + 1][0] - LEVEL_MARGIN
        levels.append(Level(k, round(height, 4), round(a, 3), z_lo, z_hi))
    return tuple(levels)


def level_of_height(levels: tuple[Level, ...], z: float) -> int:
    """Index of the level whose z range holds height ``z`` (metres)."""
    for level in levels:
        if level.z_lo <= z < level.z_hi:
            return level.index
    return 0 if z < levels[0].z_lo else levels[-1].index
