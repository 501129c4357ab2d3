"""Import time and render speed for a generated ~1M-triangle textured scan.

    .venv/bin/python benchmarks/bench_import.py [--faces 1000000] [--steps 60] [--full]

Generates a 12 x 10 m, 2.7 m high two-room "scan" (floor, walls, a partition with a door,
ceiling and 24 pieces of furniture, every surface finely subdivided and jittered by
+-3 mm like a scan, 5 JPEG textures of 2048 px plus flat materials) as one multi-material
OBJ, imports it with the default 150k-face budget, and renders the result with the
robot's four cameras (224 px, fast quality). ``--full`` also imports it undecimated
and renders that, for the comparison. Prints a table; the machines are noisy: compare
rows of one run, not runs.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from clipnav.sim import gl

Part = tuple[np.ndarray, np.ndarray, np.ndarray]


def _grid(p0: np.ndarray, u: np.ndarray, v: np.ndarray, step: float) -> Part:
    """Triangulated grid from p0 over u and v with cells of about ``step`` metres."""
    nu = max(1, round(float(np.linalg.norm(u)) / step))
    nv = max(1, round(float(np.linalg.norm(v)) / step))
    i, j = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
    pts = p0 + (i / nu)[..., None] * u + (j / nv)[..., None] * v
    uv = np.stack([i / nu * np.linalg.norm(u) / 2, j / nv * np.linalg.norm(v) / 2], -1)
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b, c, e = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, e], -1).reshape(-1, 3)]
    )
    return pts.reshape(-1, 3), faces, uv.reshape(-1, 2)


def _box(lo: np.ndarray, hi: np.ndarray, step: float) -> list[Part]:
    """The five visible faces (no bottom) of a box, outward."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    dx, dy, dz = np.array([x1 - x0, 0, 0]), np.array([0, y1 - y0, 0]), np.array([0, 0, z1 - z0])
    return [
        _grid(np.array([x0, y0, z1]), dx, dy, step),
        _grid(np.array([x0, y0, z0]), dx, dz, step),
        _grid(np.array([x1, y1, z0]), -dx, dz, step),
        _grid(np.array([x0, y1, z0]), -dy, dz, step),
        _grid(np.array([x1, y0, z0]), dy, dz, step),
    ]


def scan_parts(step: float, rng: np.random.Generator) -> dict[str, list[Part]]:
    """material -> surfaces of the synthetic scan (walls face into the rooms)."""
    w, d, h = 12.0, 10.0, 2.7
    up = np.array([0, 0, h])
    walls = [
        _grid(np.array([w, 0, 0.0]), np.array([-w, 0, 0]), up, step),
        _grid(np.array([w, d, 0.0]), np.array([0, -d, 0]), up, step),
        _grid(np.array([0, d, 0.0]), np.array([w, 0, 0]), up, step),
        _grid(np.array([0, 0, 0.0]), np.array([0, d, 0]), up, step),
        # partition at x = 6 with a 1.2 m door at y in [4.4, 5.6], both faces
        _grid(np.array([6.0, 4.4, 0]), np.array([0, -4.4, 0]), up, step),
        _grid(np.array([6.0, 0, 0]), np.array([0, 4.4, 0]), up, step),
        _grid(np.array([6.0, d, 0]), np.array([0, -4.4, 0]), up, step),
        _grid(np.array([6.0, 5.6, 0]), np.array([0, 4.4, 0]), up, step),
    ]
    furniture: dict[str, list[Part]] = {"wood": [], "fabric": [], "white": []}
    kinds = list(furniture)
    for k in range(24):
        size = rng.uniform([0.4, 0.4, 0.4], [1.8, 1.0, 1.1])
        x = rng.uniform(0.6, 11.4 - size[0])
        y = rng.uniform(0.6, 9.4 - size[1])
        if x < 6.0 < x + size[0] + 0.6:
            x = 6.6
        furniture[kinds[k % 3]] += _box(np.array([x, y, 0]), np.array([x, y, 0]) + size, step)
    return {
        "floor": [_grid(np.zeros(3), np.array([w, 0, 0]), np.array([0, d, 0]), step)],
        "wall_a": walls[:4],
        "wall_b": walls[4:],
        "ceiling": [_grid(np.array([0, 0, h]), np.array([0, d, 0]), np.array([w, 0, 0]), step)],
        **furniture,
    }


def write_scan(directory: Path, target_faces: int) -> tuple[Path, int]:
    """Write ``scan.obj`` + ``scan.mtl`` + JPEGs with about ``target_faces`` triangles."""
    from PIL import Image

    rng = np.random.default_rng(0)
    probe = scan_parts(0.5, np.random.default_rng(0))
    n_probe = sum(len(f) for parts in probe.values() for _, f, _ in parts)
    step = 0.5 * math.sqrt(n_probe / target_faces)
    parts = scan_parts(step, rng)
    textured = {"floor": 0, "wall_a": 1, "wall_b": 2, "ceiling": 3, "wood": 4}
    mtl, obj, base, base_vt, total = [], ["mtllib scan.mtl"], 1, 1, 0
    for name, k in textured.items():
        img = rng.integers(60, 230, size=(64, 64, 3), dtype=np.uint8)
        Image.fromarray(img).resize((2048, 2048), Image.Resampling.BICUBIC).save(
            directory / f"scan_{k:03d}.jpg", quality=90
        )
        mtl.append(f"newmtl {name}\nKd 1 1 1\nmap_Kd scan_{k:03d}.jpg")
    mtl += ["newmtl fabric\nKd 0.3 0.35 0.6", "newmtl white\nKd 0.92 0.92 0.9"]
    (directory / "scan.mtl").write_text("\n".join(mtl) + "\n")
    with open(directory / "scan.obj", "w") as fh:
        fh.write("mtllib scan.mtl\n")
        for name, surfaces in parts.items():
            v = np.concatenate([p[0] for p in surfaces])
            v = v + rng.uniform(-0.003, 0.003, v.shape)
            offsets = np.cumsum([0] + [len(p[0]) for p in surfaces])
            f = np.concatenate([p[1] + o for p, o in zip(surfaces, offsets[:-1], strict=True)])
            np.savetxt(fh, v, fmt="v %.4f %.4f %.4f")
            fh.write(f"usemtl {name}\n")
            if name in textured:
                uv = np.concatenate([p[2] for p in surfaces])
                np.savetxt(fh, uv, fmt="vt %.5f %.5f")
                np.savetxt(
                    fh,
                    np.stack([f[:, 0] + base, f[:, 0] + base_vt, f[:, 1] + base, f[:, 1] + base_vt,
                              f[:, 2] + base, f[:, 2] + base_vt], axis=1),
                    fmt="f %d/%d %d/%d %d/%d",
                )  # fmt: skip
                base_vt += len(uv)
            else:
                np.savetxt(fh, f + base, fmt="f %d %d %d")
            base += len(v)
            total += len(f)
    del obj
    return directory / "scan.obj", total


def render_rate(scene_dir: Path, steps: int) -> tuple[float, int]:
    """Four-camera 224 px fast renders per second; and the scene's rendered triangles."""
    import mujoco
    from clipnav.sim.control import RobotHandles
    from clipnav.sim.geometry import Pose2D
    from clipnav.sim.render import CameraRig
    from clipnav.sim.robot import RobotConfig
    from clipnav.sim.scene import load_scene

    robot = RobotConfig()
    scene = load_scene(scene_dir, robot)
    data = mujoco.MjData(scene.model)
    handles = RobotHandles.of(scene.model)
    handles.set_pose(scene.model, data, Pose2D(3.0, 5.0, 0.0))
    with CameraRig(scene.model, robot) as rig:
        rig.render(data)
        t0 = time.perf_counter()
        for i in range(steps):
            handles.set_pose(scene.model, data, Pose2D(3.0, 5.0, 0.05 * i))
            rig.render(data)
        dt = (time.perf_counter() - t0) / steps
    mesh = scene.model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    tris = int(scene.model.mesh_facenum[scene.model.geom_dataid[mesh]].sum())
    return 1.0 / dt, tris


def physics_rate(scene_dir: Path, n: int = 5000) -> float:
    import mujoco
    from clipnav.sim.scene import load_scene

    scene = load_scene(scene_dir)
    data = mujoco.MjData(scene.model)
    data.ctrl[:] = np.array([0.3, 0.0, 0.2])
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(scene.model, data)
    return n / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--faces", type=int, default=1_000_000)
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--full", action="store_true", help="also import and render undecimated")
    a = p.parse_args()
    backend = gl.configure()
    from clipnav.sim.importer import ImportConfig, import_scene

    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        obj, n_faces = write_scan(root, a.faces)
        rows.append(
            ("generate OBJ (not import)", f"{time.perf_counter() - t0:.1f} s", f"{n_faces:,} faces")
        )
        configs = [("default budget", ImportConfig(mesh=obj, out=root / "scene"))]
        if a.full:
            configs.append(
                ("no decimation", ImportConfig(mesh=obj, out=root / "full", max_faces=n_faces + 1))
            )
        for label, config in configs:
            s = import_scene(config, progress=False)
            rows.append((f"import, {label}", f"{s.seconds:.1f} s",
                         f"{s.faces_in:,} -> {s.faces_out:,} faces, {s.parts} parts, "
                         f"{s.collision_boxes} boxes, {s.navigable_area_m2:.1f} m2"))  # fmt: skip
            for stage, sec in s.stage_seconds:
                rows.append((f"  {stage}", f"{sec:.1f} s", ""))
            rate, tris = render_rate(config.out, a.steps)
            rows.append((f"render 4x224 px, {label}", f"{rate:.1f} steps/s", f"{tris:,} triangles"))
            rows.append(
                (f"physics mj_step, {label}", f"{physics_rate(config.out):,.0f} steps/s", "")
            )
    print(f"clipnav import benchmark (MUJOCO_GL={backend})")
    w = max(len(r[0]) for r in rows)
    for r in rows:
        print(f"  {r[0]:<{w}}  {r[1]:>16}  {r[2]}")


if __name__ == "__main__":
    main()
