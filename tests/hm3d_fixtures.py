"""HM3D-shaped fixtures made in code: the scan_fixtures room as ``<id>.basis.glb`` (Y up;
KTX2/Basis textures, Draco and meshopt geometry, encoded with alktx2, DracoPy and meshopt)
plus ``<id>.semantic.glb`` (vertex colours) and ``<id>.semantic.txt``.

Regions: 0 (x < 3.5, the sofa: a living room) and 1 (x >= 3.5, the dining table: a dining
room). The floor and walls are split between them by triangle centroid.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import alktx2
import DracoPy
import meshopt
import numpy as np
from clipnav.sim.importer.gltf import write_glb
from PIL import Image

from tests import scan_fixtures as fx

HM3D_ID = "00800-TEEsavR23oF"
STEM = HM3D_ID.split("-")[1]
ENTRIES = (
    (1, "floor", 0),
    (2, "floor", 1),
    (3, "wall", 0),
    (4, "wall", 1),
    (5, "sofa", 0),
    (6, "dining table", 1),
    (7, "ceiling", 0),
)
"""(instance id, category, region); colours from :func:`color_of`."""
HABITAT = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
"""p_habitat = HABITAT @ p_mp3d: (x, y, z)_habitat = (x, z, -y)_mp3d."""


def color_of(instance: int) -> int:
    """0xRRGGBB of an instance: distinct, easy to tell apart."""
    return (37 * instance % 256) << 16 | (91 * instance % 256) << 8 | (173 * instance % 256)


def _ktx2(colors: tuple[tuple[int, int, int], ...], stripes: bool) -> bytes:
    img = np.zeros((64, 64, 4), np.uint8)
    img[..., 3] = 255
    y, x = np.mgrid[0:64, 0:64]
    pick = (x // 16) % 2 if stripes else ((x // 32) + (y // 32)) % 2
    img[pick == 0, :3], img[pick == 1, :3] = colors[0], colors[1]
    return bytes(alktx2.encode_raw_rgba_to_ktx2(img.tobytes(), 64, 64, False, threads=1))


class _Builder:
    """Accumulates a glTF JSON and one binary buffer."""

    def __init__(self) -> None:
        self.binary = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []
        self.meshes: list[dict[str, Any]] = []
        self.images: list[dict[str, Any]] = []
        self.textures: list[dict[str, Any]] = []
        self.materials: list[dict[str, Any]] = []
        self.used: set[str] = set()

    def view(self, data: bytes, **extra: Any) -> int:
        self.binary += b"\0" * (-len(self.binary) % 4)
        self.views.append(
            {"buffer": 0, "byteOffset": len(self.binary), "byteLength": len(data), **extra}
        )
        self.binary += data
        return len(self.views) - 1

    def accessor(
        self, kind: str, count: int, component: int, view: int | None, **extra: Any
    ) -> int:
        acc = {"componentType": component, "count": count, "type": kind, **extra}
        if view is not None:
            acc["bufferView"] = view
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def plain(
        self,
        v: np.ndarray,
        f: np.ndarray,
        color: np.ndarray | None = None,
        uv: np.ndarray | None = None,
    ) -> dict[str, Any]:
        pos = v.astype(np.float32)
        attrs = {
            "POSITION": self.accessor(
                "VEC3",
                len(v),
                5126,
                self.view(pos.tobytes()),
                min=pos.min(0).tolist(),
                max=pos.max(0).tolist(),
            )
        }
        if color is not None:
            attrs["COLOR_0"] = self.accessor(
                "VEC3", len(v), 5121, self.view(color.tobytes()), normalized=True
            )
        if uv is not None:
            tex = uv.astype(np.float32).tobytes()
            attrs["TEXCOORD_0"] = self.accessor("VEC2", len(v), 5126, self.view(tex))
        idx = self.accessor("SCALAR", f.size, 5125, self.view(f.astype(np.uint32).tobytes()))
        return {"attributes": attrs, "indices": idx}

    def draco(self, v: np.ndarray, f: np.ndarray, uv: np.ndarray | None) -> dict[str, Any]:
        blob = DracoPy.encode(
            v.astype(np.float32),
            f.astype(np.uint32),
            preserve_order=True,
            tex_coord=None if uv is None else uv.astype(np.float64),
        )
        ids = {a["attribute_type"]: a["unique_id"] for a in DracoPy.decode(blob).attributes}
        self.used.add("KHR_draco_mesh_compression")
        attrs = {
            "POSITION": self.accessor(
                "VEC3", len(v), 5126, None, min=v.min(0).tolist(), max=v.max(0).tolist()
            )
        }
        ext = {"bufferView": self.view(blob), "attributes": {"POSITION": ids[0]}}
        if uv is not None:
            attrs["TEXCOORD_0"] = self.accessor("VEC2", len(v), 5126, None)
            ext["attributes"]["TEXCOORD_0"] = ids[3]
        idx = self.accessor("SCALAR", f.size, 5125, None)
        return {
            "attributes": attrs,
            "indices": idx,
            "extensions": {"KHR_draco_mesh_compression": ext},
        }

    def meshopt(self, v: np.ndarray, f: np.ndarray) -> dict[str, Any]:
        """Positions and indices as EXT_meshopt_compression views (fallback buffer 1)."""
        self.used.add("EXT_meshopt_compression")
        pos = np.ascontiguousarray(v, dtype=np.float32)
        idx = np.ascontiguousarray(f, dtype=np.uint32).reshape(-1)
        out = []
        for data, count, stride, mode in (
            (pos, len(pos), 12, "ATTRIBUTES"),
            (idx, len(idx), 4, "TRIANGLES"),
        ):
            enc = meshopt.encode_gltf_buffer(data, mode)  # type: ignore[arg-type]
            self.binary += b"\0" * (-len(self.binary) % 4)
            ext = {
                "buffer": 0,
                "byteOffset": len(self.binary),
                "byteLength": len(enc),
                "byteStride": stride,
                "count": count,
                "mode": mode,
            }
            self.binary += enc
            view = {
                "buffer": 1,
                "byteLength": count * stride,
                "extensions": {"EXT_meshopt_compression": ext},
            }
            if mode == "ATTRIBUTES":
                view["byteStride"] = stride
            self.views.append(view)
            out.append(len(self.views) - 1)
        attrs = {
            "POSITION": self.accessor(
                "VEC3", len(pos), 5126, out[0], min=pos.min(0).tolist(), max=pos.max(0).tolist()
            )
        }
        return {"attributes": attrs, "indices": self.accessor("SCALAR", len(idx), 5125, out[1])}

    def ktx2_material(self, name: str, data: bytes) -> int:
        self.used.add("KHR_texture_basisu")
        self.images.append({"bufferView": self.view(data), "mimeType": "image/ktx2"})
        self.textures.append(
            {"extensions": {"KHR_texture_basisu": {"source": len(self.images) - 1}}}
        )
        self.materials.append(
            {
                "name": name,
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": len(self.textures) - 1},
                    "metallicFactor": 0.0,
                },
            }
        )
        return len(self.materials) - 1

    def png_material(self, name: str, image: np.ndarray) -> int:
        buf = io.BytesIO()
        Image.fromarray(image).save(buf, format="PNG")
        self.images.append({"bufferView": self.view(buf.getvalue()), "mimeType": "image/png"})
        self.textures.append({"source": len(self.images) - 1})
        self.materials.append(
            {
                "name": name,
                "pbrMetallicRoughness": {"baseColorTexture": {"index": len(self.textures) - 1}},
            }
        )
        return len(self.materials) - 1

    def flat_material(self, name: str, rgb: tuple[float, float, float]) -> int:
        self.materials.append(
            {
                "name": name,
                "pbrMetallicRoughness": {"baseColorFactor": [*rgb, 1.0], "metallicFactor": 0.0},
            }
        )
        return len(self.materials) - 1

    def write(self, path: Path, fallback: bool = False) -> Path:
        nodes = [{"mesh": i} for i in range(len(self.meshes))]
        header: dict[str, Any] = {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": list(range(len(nodes)))}],
            "nodes": nodes,
            "meshes": self.meshes,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": len(self.binary)}],
        }
        if "EXT_meshopt_compression" in self.used:
            header["buffers"].append(
                {"byteLength": 4096, "extensions": {"EXT_meshopt_compression": {"fallback": True}}}
            )
        for key in ("images", "textures", "materials"):
            if getattr(self, key):
                header[key] = getattr(self, key)
        if self.used:
            header["extensionsUsed"] = sorted(self.used)
            header["extensionsRequired"] = sorted(self.used)
        path.write_bytes(write_glb(header, bytes(self.binary)))
        return path


def _habitat(v: np.ndarray) -> np.ndarray:
    return v @ HABITAT.T


def _split(v: np.ndarray, f: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, int]]:
    """(vertices, faces, region) pieces of a part split at x = 3.5 by triangle centroid."""
    left = v[f].mean(axis=1)[:, 0] < 3.5
    return [(v, f[sel], r) for r, sel in ((0, left), (1, ~left)) if sel.any()]


def write_hm3d(
    directory: Path,
    ceiling: bool = False,
    drop_color: int | None = None,
    semantic_texture: bool = False,
) -> Path:
    """``<STEM>.basis.glb`` + ``.semantic.glb`` + ``.semantic.txt`` in ``directory``; returns
    the basis.glb. ``drop_color``: the instance whose .txt line is left out (to mismatch).
    ``semantic_texture``: the semantic mesh carries its colours in a palette texture (one
    pixel per instance, glTF UVs at pixel centres) instead of per-vertex colours."""
    directory.mkdir(parents=True, exist_ok=True)
    parts = fx.room_parts()
    render = _Builder()
    floor = render.ktx2_material("floor", _ktx2(fx.FLOOR_COLORS, stripes=False))
    wall = render.ktx2_material("wall", _ktx2(fx.WALL_COLORS, stripes=True))
    sofa = render.flat_material("sofa", (0.2, 0.3, 0.8))
    table = render.flat_material("table", (0.55, 0.37, 0.2))
    ceil = render.flat_material("ceiling", (0.9, 0.9, 0.88))
    for name, mat in (("floor", floor), ("wall", wall), ("sofa", sofa), ("ceiling", ceil)):
        if name == "ceiling" and not ceiling:
            continue
        v, f, uv = parts[name]
        prim = render.draco(_habitat(v), f, uv if name in ("floor", "wall") else None)
        render.meshes.append({"name": name, "primitives": [{**prim, "material": mat}]})
    v, f, _ = parts["table"]
    prim = render.meshopt(_habitat(v), f)
    render.meshes.append({"name": "table", "primitives": [{**prim, "material": table}]})
    basis = render.write(directory / f"{STEM}.basis.glb")

    semantic = _Builder()
    palette = np.array(
        [[[c >> 16, (c >> 8) & 255, c & 255] for c in map(color_of, range(8))]], dtype=np.uint8
    )  # (1, 8, 3): pixel i is instance i's colour
    if semantic_texture:
        semantic.png_material("palette", palette)
    instance = {
        ("floor", 0): 1,
        ("floor", 1): 2,
        ("wall", 0): 3,
        ("wall", 1): 4,
        ("sofa", 0): 5,
        ("table", 1): 6,
        ("ceiling", 0): 7,
        ("ceiling", 1): 7,
    }
    for name in ("floor", "wall", "sofa", "table", "ceiling"):
        if name == "ceiling" and not ceiling:
            continue
        v, f, _ = parts[name]
        for pv, pf, region in _split(v, f):
            c = color_of(instance[(name, region)])
            rgb = np.array([[c >> 16, (c >> 8) & 255, c & 255]], dtype=np.uint8)
            used = np.unique(pf)
            remap = np.full(len(pv), -1)
            remap[used] = np.arange(len(used))
            iid = instance[(name, region)]
            if semantic_texture:
                uv = np.tile([(iid + 0.5) / 8, 0.5], (len(used), 1))  # glTF: v down
                prim = {**semantic.plain(_habitat(pv[used]), remap[pf], uv=uv), "material": 0}
            else:
                prim = semantic.plain(_habitat(pv[used]), remap[pf], np.repeat(rgb, len(used), 0))
            semantic.meshes.append({"primitives": [prim]})
    semantic.write(directory / f"{STEM}.semantic.glb")
    lines = ["HM3D Semantic Annotations"]
    for iid, category, region in ENTRIES:
        if iid != drop_color and (category != "ceiling" or ceiling):
            lines.append(f'{iid},{color_of(iid):06X},"{category}",{region}')
    (directory / f"{STEM}.semantic.txt").write_text("\n".join(lines) + "\n")
    return basis
