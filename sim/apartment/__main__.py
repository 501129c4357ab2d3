"""``python -m sim.apartment --seed N --style A|B --out DIR [--views DIR]``: generate an
apartment, print its size and timings, optionally render every room (see preview.py)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from clipnav.sim import gl


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.apartment", description=__doc__)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--style", default="A", help="style family: A or B")
    parser.add_argument("--out", type=Path, required=True, help="scene directory to write")
    parser.add_argument("--views", type=Path, default=None, help="folder for rendered PNGs")
    args = parser.parse_args(argv)
    gl.configure()
    import mujoco
    from clipnav.sim.apartment import ApartmentConfig, generate_apartment
    from clipnav.sim.apartment.preview import render_views
    from clipnav.sim.scene import load_scene

    t0 = time.perf_counter()
    meta = generate_apartment(ApartmentConfig(seed=args.seed, style=args.style), args.out)
    gen_s = time.perf_counter() - t0
    model = load_scene(args.out).model
    area = sum(r.area for r in meta.rooms)
    boxes = int((model.geom_type == mujoco.mjtGeom.mjGEOM_BOX).sum())
    print(f"{meta.name}: {len(meta.rooms)} rooms, {area:.0f} m2, {len(meta.objects)} objects")
    print(f"generate {gen_s:.2f} s; {model.ngeom} geoms ({boxes} boxes), {model.nmat} materials")
    if args.views is not None:
        timings = render_views(args.out, args.views)
        worst = max(timings.values())
        mean = sum(timings.values()) / len(timings)
        print(f"fast 4-camera render: mean {mean:.1f} ms, worst room {worst:.1f} ms")
        print(f"views written to {args.views}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
