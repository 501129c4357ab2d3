"""glTF vertex attributes as plain floats: quantized attributes and texture transforms.

Tools that compress glTF (``gltfpack``, ``gltf-transform meshopt`` / ``quantize``) always
quantize, and trimesh reads integer attributes as raw integers. Two extensions are undone
here, so the file reads as float glTF:

- ``KHR_mesh_quantization``: POSITION, NORMAL, TANGENT and TEXCOORD_n accessors (also of
  morph targets) stored as (unsigned) byte or short, normalized or not. Each is rewritten
  as FLOAT: an unnormalized integer keeps its value, a normalized one maps by the glTF
  rules ``max(c / 127, -1)`` (byte), ``c / 255`` (unsigned byte), ``max(c / 32767, -1)``
  (short), ``c / 65535`` (unsigned short). The dequantization scale and offset of
  positions live in the node transform (or skin), which trimesh applies anyway; min/max
  are recomputed from the floats (the spec stores them quantized).
- ``KHR_texture_transform`` on a material's base colour texture (the one the importer
  draws; gltfpack puts the texcoord dequantization there): the primitive's texcoords are
  baked as ``offset + R(rotation) @ (scale * uv)`` into a new TEXCOORD_0 (the set trimesh
  reads, also when the texture named another ``texCoord``). R is ``[[cos, sin], [-sin,
  cos]]``: the rotation as the extension's sample model and three.js / Babylon.js apply it
  (its text's GLSL matrix is the transpose, KhronosGroup/glTF issue 1563). Transforms of
  other textures are dropped with the extension.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from clipnav.sim.importer.errors import ScanImportError

QUANTIZATION = "KHR_mesh_quantization"
TEXTURE_TRANSFORM = "KHR_texture_transform"

COMPONENT = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
"""glTF componentType -> numpy dtype."""
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_FLOAT = 5126
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
"""Divisor of a normalized integer component (glTF 2.0 / KHR_mesh_quantization)."""


class BufferViews:
    """The output's buffer views: bytes each, written one after another (4-aligned)."""

    def __init__(self) -> None:
        self.data: list[bytes] = []
        self.meta: list[dict[str, Any]] = []

    def add(self, data: bytes, **meta: Any) -> int:
        self.data.append(data)
        self.meta.append(meta)
        return len(self.data) - 1

    def pack(self) -> tuple[list[dict[str, Any]], bytes]:
        out, chunks, offset = [], [], 0
        for data, meta in zip(self.data, self.meta, strict=True):
            out.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data), **meta})
            pad = -len(data) % 4
            chunks.append(data + b"\0" * pad)
            offset += len(data) + pad
        return out, b"".join(chunks)


def _strided(
    views: BufferViews, view: int, offset: int, count: int, dtype: Any, width: int
) -> np.ndarray:
    """(count, width) ``dtype`` elements of a view from byte ``offset``, honouring its
    byteStride (elements of quantized attributes are padded to 4 bytes)."""
    data = views.data[view]
    item = np.dtype(dtype).itemsize * width
    stride = int(views.meta[view].get("byteStride", item))
    end = offset + (count - 1) * stride + item if count else offset
    if end > len(data) or stride < item:
        raise ScanImportError(
            f"glTF accessor needs bytes [{offset}, {end}) with stride {stride} of a "
            f"{len(data)}-byte buffer view"
        )
    rows = np.frombuffer(data, np.uint8, count=end - offset, offset=offset) if count else None
    if rows is None:
        return np.zeros((0, width), dtype)
    padded = np.lib.stride_tricks.as_strided(rows, (count, item), (stride, 1))
    return np.ascontiguousarray(padded).view(dtype).reshape(count, width)


def accessor_array(acc: dict[str, Any], views: BufferViews) -> np.ndarray:
    """(count, width) of an accessor in its stored dtype, sparse values applied."""
    try:
        dtype, width = COMPONENT[int(acc["componentType"])], WIDTH[acc["type"]]
        count = int(acc["count"])
    except KeyError as exc:
        raise ScanImportError(f"glTF accessor {acc!r} has no readable layout: {exc}") from exc
    if "bufferView" in acc:
        values = _strided(
            views, int(acc["bufferView"]), int(acc.get("byteOffset", 0)), count, dtype, width
        )
    else:
        values = np.zeros((count, width), dtype)
    sparse = acc.get("sparse")
    if sparse:
        n = int(sparse["count"])
        ind, val = sparse["indices"], sparse["values"]
        where = _strided(
            views, int(ind["bufferView"]), int(ind.get("byteOffset", 0)), n,
            COMPONENT[int(ind["componentType"])], 1,
        )  # fmt: skip
        values = values.copy()
        values[where[:, 0].astype(np.int64)] = _strided(
            views, int(val["bufferView"]), int(val.get("byteOffset", 0)), n, dtype, width
        )
    return values


def to_float(values: np.ndarray, component_type: int, normalized: bool) -> np.ndarray:
    """float32 values of integer components, by the glTF rules (module docstring)."""
    out = values.astype(np.float64)
    if normalized and component_type in _NORMALIZE:
        out = out / _NORMALIZE[component_type]
        if component_type in (5120, 5122):
            out = np.maximum(out, -1.0)
    return out.astype(np.float32)


def _quantized_semantic(name: str) -> bool:
    return name in ("POSITION", "NORMAL", "TANGENT") or name.startswith("TEXCOORD_")


def dequantize_attributes(header: dict[str, Any], views: BufferViews) -> int:
    """Rewrite every integer POSITION / NORMAL / TANGENT / TEXCOORD_n accessor of the
    meshes (and morph targets) as FLOAT in a new view; returns how many were."""
    accessors = header.get("accessors", [])
    todo: set[int] = set()
    for mesh in header.get("meshes", []):
        for prim in mesh.get("primitives", []):
            for attrs in [prim.get("attributes", {}), *prim.get("targets", [])]:
                todo.update(int(i) for k, i in attrs.items() if _quantized_semantic(k))
    done = 0
    for index in sorted(todo):
        acc = accessors[index]
        component = int(acc["componentType"])
        if component == _FLOAT:
            continue
        values = to_float(accessor_array(acc, views), component, bool(acc.get("normalized")))
        _set_float(acc, values, views)
        done += 1
    return done


def _set_float(acc: dict[str, Any], values: np.ndarray, views: BufferViews) -> None:
    """Point ``acc`` at ``values`` (float32, tightly packed) in a new view."""
    for key in ("normalized", "sparse", "byteOffset"):
        acc.pop(key, None)
    acc.update(bufferView=views.add(values.tobytes()), componentType=_FLOAT, count=len(values))
    if len(values):
        acc.update(min=values.min(axis=0).tolist(), max=values.max(axis=0).tolist())
    else:
        acc.pop("min", None)
        acc.pop("max", None)


def texture_matrix(transform: dict[str, Any]) -> np.ndarray:
    """(2, 3) affine map of a KHR_texture_transform: ``uv' = M[:, :2] @ uv + M[:, 2]``."""
    try:
        ox, oy = (float(v) for v in transform.get("offset", (0.0, 0.0)))
        sx, sy = (float(v) for v in transform.get("scale", (1.0, 1.0)))
        r = float(transform.get("rotation", 0.0))
    except (TypeError, ValueError) as exc:
        raise ScanImportError(f"{TEXTURE_TRANSFORM} {transform!r} is malformed: {exc}") from exc
    c, s = math.cos(r), math.sin(r)
    return np.array([[c * sx, s * sy, ox], [-s * sx, c * sy, oy]])


def _base_color(header: dict[str, Any], prim: dict[str, Any]) -> dict[str, Any] | None:
    if "material" not in prim:
        return None
    material = header.get("materials", [])[int(prim["material"])]
    info = material.get("pbrMetallicRoughness", {}).get("baseColorTexture")
    return info if isinstance(info, dict) else None


def bake_texture_transforms(header: dict[str, Any], views: BufferViews) -> int:
    """Bake each primitive's base colour texture transform (and texCoord set) into its
    TEXCOORD_0 (module docstring), then drop the extension from every material; returns
    how many primitives were baked. Texcoords must be FLOAT already."""
    accessors = header.setdefault("accessors", [])
    baked: dict[tuple[int, str], int] = {}
    baked_infos: list[dict[str, Any]] = []
    for mesh in header.get("meshes", []):
        for prim in mesh.get("primitives", []):
            info = _base_color(header, prim)
            if info is None:
                continue
            ext = info.get("extensions", {}).get(TEXTURE_TRANSFORM)
            tex_coord = int((ext or {}).get("texCoord", info.get("texCoord", 0)))
            source = prim.get("attributes", {}).get(f"TEXCOORD_{tex_coord}")
            if source is None or (ext is None and tex_coord == 0):
                continue
            key = (int(source), repr(ext))
            if key not in baked:
                uv = accessor_array(accessors[int(source)], views).astype(np.float64)
                if ext is not None:
                    m = texture_matrix(ext)
                    uv = uv @ m[:, :2].T + m[:, 2]
                accessors.append({"type": "VEC2", "componentType": _FLOAT})
                _set_float(accessors[-1], uv.astype(np.float32), views)
                baked[key] = len(accessors) - 1
            prim["attributes"]["TEXCOORD_0"] = baked[key]
            baked_infos.append(info)
    for info in baked_infos:  # after the loop: primitives may share a material
        info.pop("texCoord", None)
    for material in header.get("materials", []):
        for info in _texture_infos(material):
            exts = info.get("extensions", {})
            exts.pop(TEXTURE_TRANSFORM, None)
            if "extensions" in info and not exts:
                del info["extensions"]
    return len(baked_infos)


def _texture_infos(node: Any) -> list[dict[str, Any]]:
    """Every textureInfo (a dict with an ``index``) inside a material, nested ones too."""
    if isinstance(node, list):
        return [t for item in node for t in _texture_infos(item)]
    if not isinstance(node, dict):
        return []
    found = [node] if "index" in node else []
    return found + [t for v in node.values() for t in _texture_infos(v)]
