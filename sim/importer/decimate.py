"""Decimate scan surfaces to a triangle budget and keep their textures.

trimesh's ``simplify_quadric_decimation`` needs the ``fast-simplification`` package and
drops UVs, so this module implements vertex clustering with quadric-error representatives
(Lindstrom, "Out-of-core simplification of large polygonal models", SIGGRAPH 2000) in
numpy:

1. one uniform grid of cell size ``h`` over *all* surfaces (so neighbouring surfaces
   collapse to the same points and no cracks open between them);
2. each cell's point minimises the summed squared distances to the planes of the
   triangles touching it, ``sum_f area_f (n_f . x - d_f)^2``, i.e. solves
   ``(A + lambda I) x = b + lambda m`` with ``A = sum area n n^T``, ``b = sum area n d``,
   ``m`` the mean of the cell's vertices and ``lambda = 1e-3 trace(A) / 3``: flat walls stay
   flat and corners stay sharp; a point that lands outside its cell falls back to ``m``;
3. within a surface, vertices are clustered by (UV chart, cell): a chart is a connected
   component of the surface's triangles (trimesh splits vertices at UV seams), and a
   cluster's UV is the mean UV of its vertices, so texture coordinates stay continuous
   inside a chart and seams stay seams;
4. triangles whose corners fall in fewer than three cells disappear; duplicates go.

``h`` is found by bisection (in log space) as the smallest cell whose result fits the
budget.
"""

from __future__ import annotations

import math

import numpy as np
from clipnav.sim.importer.mesh import Surface
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from tqdm import tqdm

BISECTION_STEPS = 14


def _cells(vertices: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell index (N,) int64 of every vertex and the cells' integer corners (C, 3)."""
    ijk = np.floor((vertices - vertices.min(axis=0)) / h).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    keys = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    uniq, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    del uniq
    return inverse.reshape(-1), ijk[first]


def _kept(faces: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """(T,) bool: the face's three corners fall in three different cells."""
    c = cell[faces]
    return (c[:, 0] != c[:, 1]) & (c[:, 1] != c[:, 2]) & (c[:, 0] != c[:, 2])


def choose_cell(vertices: np.ndarray, faces: np.ndarray, max_faces: int, progress: bool) -> float:
    """Smallest cell size h (metres) for which clustering keeps <= ``max_faces`` faces.

    Starts from ``h0 = sqrt(2 * area / max_faces)`` (a surface of area A crossing cells of
    side h keeps about 2 A / h^2 triangles) and bisects ``[h0 / 8, 8 h0]`` in log space.
    """
    tri = vertices[faces]
    area = (
        float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
        / 2
    )
    h0 = math.sqrt(2.0 * max(area, 1e-9) / max_faces)
    lo, hi = math.log(h0 / 8.0), math.log(h0 * 8.0)
    while int(_kept(faces, _cells(vertices, math.exp(hi))[0]).sum()) > max_faces:
        lo, hi = hi, hi + math.log(8.0)
    best = math.exp(hi)
    for _ in tqdm(range(BISECTION_STEPS), desc="decimate: cell size", disable=not progress):
        mid = (lo + hi) / 2.0
        n = int(_kept(faces, _cells(vertices, math.exp(mid))[0]).sum())
        if n <= max_faces:
            hi, best = mid, math.exp(mid)
        else:
            lo = mid
    return best


def _representatives(
    vertices: np.ndarray, faces: np.ndarray, cell: np.ndarray, corner: np.ndarray, h: float
) -> np.ndarray:
    """(C, 3) quadric-error point of every cell (module docstring, step 2), metres."""
    n_cells = len(corner)
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    area = norm / 2.0
    n = cross / np.maximum(norm, 1e-18)[:, None]
    d = np.einsum("ij,ij->i", n, tri[:, 0])
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
    a_comp = np.zeros((6, n_cells))
    b_comp = np.zeros((3, n_cells))
    for k in range(3):
        c = cell[faces[:, k]]
        for j, (p, q) in enumerate(pairs):
            a_comp[j] += np.bincount(c, weights=area * n[:, p] * n[:, q], minlength=n_cells)
        for p in range(3):
            b_comp[p] += np.bincount(c, weights=area * n[:, p] * d, minlength=n_cells)
    count = np.bincount(cell, minlength=n_cells).astype(np.float64)
    mean = (
        np.stack(
            [np.bincount(cell, weights=vertices[:, k], minlength=n_cells) for k in range(3)], axis=1
        )
        / np.maximum(count, 1.0)[:, None]
    )
    a = np.zeros((n_cells, 3, 3))
    for j, (p, q) in enumerate(pairs):
        a[:, p, q] = a[:, q, p] = a_comp[j]
    lam = 1e-3 * (a_comp[0] + a_comp[1] + a_comp[2]) / 3.0 + 1e-12
    a += lam[:, None, None] * np.eye(3)
    x = np.linalg.solve(a, (b_comp.T + lam[:, None] * mean)[..., None])[..., 0]
    lo = vertices.min(axis=0) + corner * h
    outside = np.any((x < lo - 0.5 * h) | (x > lo + 1.5 * h), axis=1)
    x[outside] = mean[outside]
    return x


def _charts(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """(N,) int64 connected-component label of every vertex through the faces' edges."""
    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vertices, n_vertices))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def decimate(
    surfaces: list[Surface], max_faces: int, *, progress: bool = False
) -> tuple[list[Surface], float]:
    """Surfaces with <= ``max_faces`` triangles in total and the cell size used (metres;
    0.0 when nothing had to go). Surfaces that lose every triangle are dropped."""
    total = sum(len(s.faces) for s in surfaces)
    if total <= max_faces:
        return surfaces, 0.0
    offsets = np.cumsum([0] + [len(s.vertices) for s in surfaces])
    verts = np.concatenate([s.vertices for s in surfaces])
    faces = np.concatenate([s.faces + o for s, o in zip(surfaces, offsets[:-1], strict=True)])
    h = choose_cell(verts, faces, max_faces, progress)
    cell, corner = _cells(verts, h)
    points = _representatives(verts, faces, cell, corner, h)
    out: list[Surface] = []
    for s, off in tqdm(
        list(zip(surfaces, offsets[:-1], strict=True)),
        desc="decimate: surfaces",
        disable=not progress,
    ):
        local_cell = cell[off : off + len(s.vertices)]
        keep = _kept(s.faces, local_cell)
        if not keep.any():
            continue
        if s.uv is not None:
            chart = _charts(len(s.vertices), s.faces)
            key = chart * (int(local_cell.max()) + 1) + local_cell
        else:
            key = local_cell
        used = np.unique(s.faces[keep].reshape(-1))
        ids, inverse = np.unique(key[used], return_inverse=True)
        remap = np.full(len(s.vertices), -1, dtype=np.int64)
        remap[used] = inverse.reshape(-1)
        new_faces = remap[s.faces[keep]]
        _, first = np.unique(np.sort(new_faces, axis=1), axis=0, return_index=True)
        new_faces = new_faces[np.sort(first)]
        rep_cell = np.zeros(len(ids), dtype=np.int64)
        rep_cell[remap[used]] = local_cell[used]
        uv = None
        if s.uv is not None:
            counts = np.bincount(remap[used], minlength=len(ids)).astype(np.float64)
            uv = (
                np.stack(
                    [
                        np.bincount(remap[used], weights=s.uv[used, k], minlength=len(ids))
                        for k in (0, 1)
                    ],
                    axis=1,
                )
                / counts[:, None]
            )
        out.append(
            Surface(
                material=s.material,
                vertices=points[rep_cell],
                faces=new_faces,
                uv=uv,
                owner=s.owner,
            )
        )
    return out, h
