"""Write an imported scan as MJCF: one OBJ per (owner, material) part, PNG textures,
visual-only mesh geoms and invisible collision boxes.

Geoms: ``<owner>/m<material>`` mesh geoms (``contype="0" conaffinity="0"``, group 1 for
objects, 0 for rooms and the rest of the scan) with ``inertia="shell"`` meshes (scans are
open surfaces); ``collision/box_<n>`` boxes with ``rgba`` alpha 0 in group 4: alpha 0
keeps them out of RGB, depth and segmentation renders and out of ``mj_ray`` (so they do
not hide objects from the visibility check), yet they collide with the robot.
MuJoCo needs >= 4 vertices per mesh: smaller parts get their last vertex repeated.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from clipnav.sim.importer.collision import Box
from clipnav.sim.importer.mesh import MaterialSpec, Surface
from clipnav.sim.importer.textures import save_png, to_texture
from tqdm import tqdm

GROUP_STRUCTURE = 0
GROUP_OBJECT = 1
GROUP_COLLISION = 4
HEADLIGHT = 'ambient="0.72 0.72 0.72" diffuse="0.3 0.3 0.3" specular="0 0 0"'
"""Scan textures carry baked lighting: a strong ambient term and a weak headlight show
them nearly as captured (MuJoCo colour = ambient * texture + diffuse * n.l * texture)."""


SKY = (
    '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.86 0.86 0.84" '
    'rgb2="0.62 0.63 0.64" width="64" height="64"/>'
)
"""A neutral light-grey sky: scans without a ceiling (HM3D's open tops, cropped levels)
show it above the walls instead of black. A skybox is no geom: depth, segmentation and
``mj_ray`` (visibility, the oracle) do not see it."""


def _num(v: float) -> str:
    text = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _nums(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(_num(float(v)) for v in values)


def write_obj(path: Path, surface: Surface) -> None:
    """One OBJ group: ``v``, ``vt`` (when textured) and ``f v/vt`` lines, 1-based.

    Positions with 0.1 mm precision, UVs with 1e-6. Fewer than 4 vertices are padded by
    repeating the last one (unreferenced), which MuJoCo accepts.
    """
    verts, uv = surface.vertices, surface.uv
    if len(verts) < 4:
        pad = 4 - len(verts)
        verts = np.concatenate([verts, np.repeat(verts[-1:], pad, axis=0)])
        uv = None if uv is None else np.concatenate([uv, np.repeat(uv[-1:], pad, axis=0)])
    f = surface.faces + 1
    with open(path, "w", encoding="ascii") as fh:
        np.savetxt(fh, verts, fmt="v %.4f %.4f %.4f")
        if uv is not None:
            np.savetxt(fh, uv, fmt="vt %.6f %.6f")
            np.savetxt(fh, np.repeat(f, 2, axis=1), fmt="f %d/%d %d/%d %d/%d")
        else:
            np.savetxt(fh, f, fmt="f %d %d %d")


@dataclass(frozen=True)
class MeshGeom:
    """A written part: geom name, mesh file (relative to ``assets/``), material name."""

    name: str
    file: str
    material: str
    group: int


def material_xml(index: int, spec: MaterialSpec, textured: bool) -> list[str]:
    """``<texture>`` (if any) and ``<material>`` lines for material ``mat_<index>``."""
    lines = []
    attrs = f'name="mat_{index}" rgba="{_nums(spec.rgba)}" specular="0" shininess="0"'
    if textured:
        lines.append(f'    <texture name="tex_{index}" type="2d" file="tex_{index}.png"/>')
        attrs += f' texture="tex_{index}"'
    lines.append(f"    <material {attrs}/>")
    return lines


def scene_xml(
    name: str,
    material_lines: list[str],
    geoms: list[MeshGeom],
    boxes: list[Box],
    *,
    robot: bool = True,
) -> str:
    """The ``scene.xml`` text; ``robot=False`` leaves out ``<include file="robot.xml"/>``
    (the visual-only model the collision boxes are computed from)."""
    meshes = [
        f'    <mesh name="mesh_{i}" file="{g.file}" inertia="shell"/>' for i, g in enumerate(geoms)
    ]
    mesh_geoms = [
        f'    <geom name="{g.name}" type="mesh" mesh="mesh_{i}" material="{g.material}" '
        f'group="{g.group}" contype="0" conaffinity="0"/>'
        for i, g in enumerate(geoms)
    ]
    box_geoms = [
        f'    <geom name="collision/box_{i}" type="box" '
        f'size="{_nums(((b.x1 - b.x0) / 2, (b.y1 - b.y0) / 2, b.top / 2))}" '
        f'pos="{_nums(((b.x0 + b.x1) / 2, (b.y0 + b.y1) / 2, b.top / 2))}" '
        f'rgba="0 0 0 0" group="{GROUP_COLLISION}"/>'
        for i, b in enumerate(boxes)
    ]
    lines = [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" texturedir="assets" meshdir="assets"/>',
        '  <option timestep="0.005"/>',
        "  <visual>",
        '    <global offwidth="1280" offheight="960"/>',
        '    <quality shadowsize="2048" offsamples="4"/>',
        f"    <headlight {HEADLIGHT}/>",
        "  </visual>",
        "  <asset>",
        SKY,
        *material_lines,
        *meshes,
        "  </asset>",
        "  <worldbody>",
        *mesh_geoms,
        *box_geoms,
        "  </worldbody>",
    ]
    if robot:
        lines.append('  <include file="robot.xml"/>')
    lines += ["</mujoco>", ""]
    return "\n".join(lines)


def write_assets(
    assets: Path,
    materials: list[MaterialSpec],
    surfaces: list[Surface],
    max_texture_size: int,
    progress: bool = False,
) -> tuple[list[str], list[MeshGeom], int]:
    """Write ``tex_<k>.png`` for every used, textured material and ``part_<i>.obj`` for
    every surface into ``assets``; return the ``<asset>`` lines for the materials, the
    mesh geoms, and the number of textures written. Geom names are ``<owner>/m<k>``
    (``_2``, ``_3``... if an owner has several parts of one material)."""
    assets.mkdir(parents=True)
    lines: list[str] = []
    textured: set[int] = set()
    for k in tqdm(sorted({s.material for s in surfaces}), desc="import: textures",
                  disable=not progress, unit="mat"):  # fmt: skip
        spec = materials[k]
        has_uv = any(s.uv is not None for s in surfaces if s.material == k)
        if spec.image is not None and has_uv:
            save_png(to_texture(spec.image, max_texture_size), assets / f"tex_{k}.png")
            textured.add(k)
        lines += material_xml(k, spec, k in textured)
    geoms: list[MeshGeom] = []
    seen: dict[str, int] = {}
    for i, s in enumerate(tqdm(surfaces, desc="import: meshes", disable=not progress, unit="part")):
        if s.material not in textured:
            s = Surface(s.material, s.vertices, s.faces, None, s.owner)
        write_obj(assets / f"part_{i}.obj", s)
        base = f"{s.owner}/m{s.material}"
        seen[base] = seen.get(base, 0) + 1
        name = base if seen[base] == 1 else f"{base}_{seen[base]}"
        group = GROUP_OBJECT if s.owner.startswith("obj_") else GROUP_STRUCTURE
        geoms.append(MeshGeom(name, f"part_{i}.obj", f"mat_{s.material}", group))
    return lines, geoms, len(textured)
