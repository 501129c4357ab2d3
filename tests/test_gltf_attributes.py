"""Quantized glTF as tools write it (sim/importer/gltf_attributes, through decode_glb):
KHR_mesh_quantization, KHR_texture_transform and EXT_texture_webp on files built here.

The conventions follow the tools: gltfpack stores positions as unnormalized uint16 with the
dequantization in the node's scale and translation, texcoords as 12-bit values in
normalized uint16 with a KHR_texture_transform scale of 65535 / 4095; gltf-transform's
``quantize`` (run by ``gltf-transform meshopt``) stores positions as normalized int16 in
[-1, 1] with the node scaled by the half extent. Both put normals in normalized int8, pad
every vertex element to 4 bytes, and meshopt-compress the views.
"""

from __future__ import annotations

import io
import json
import math
import struct
from pathlib import Path
from typing import Any

import meshopt
import numpy as np
import pytest
import trimesh
from clipnav.sim.importer import ImportConfig, ScanImportError, import_scene
from clipnav.sim.importer.gltf import decode_glb, read_gltf, write_glb
from clipnav.sim.importer.gltf_attributes import texture_matrix, to_float
from PIL import Image

from tests import hm3d_fixtures as hx
from tests import scan_fixtures as fx

TEXEL = (10, 200, 30)
"""The colour of the 4x4 PNG the cube's material uses."""


class _Glb:
    """A glTF JSON and one binary buffer, with quantized attributes as the tools write."""

    def __init__(self, meshopt_views: bool = False) -> None:
        self.meshopt = meshopt_views
        self.binary = bytearray()
        self.header: dict[str, Any] = {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": []}],
            "nodes": [],
            "meshes": [],
            "accessors": [],
            "bufferViews": [],
        }
        self.used = {"KHR_mesh_quantization"}

    def _bytes(self, data: bytes) -> int:
        self.binary += b"\0" * (-len(self.binary) % 4) + data
        return len(self.binary) - len(data)

    def view(self, rows: np.ndarray, mode: str | None) -> int:
        """A view of (N, k) rows; with meshopt (mode ATTRIBUTES / TRIANGLES) compressed."""
        rows = np.ascontiguousarray(rows)
        stride = rows.itemsize * (rows.shape[1] if rows.ndim == 2 else 1)
        view: dict[str, Any] = {"buffer": 0, "byteLength": rows.nbytes}
        if mode == "ATTRIBUTES":
            view["byteStride"] = stride
        if self.meshopt and mode is not None:
            enc = meshopt.encode_gltf_buffer(rows, mode)  # type: ignore[arg-type]
            ext = {"buffer": 0, "byteLength": len(enc), "byteStride": stride}
            ext.update(byteOffset=self._bytes(enc), count=len(rows), mode=mode)
            view.update(buffer=1, extensions={"EXT_meshopt_compression": ext})
            self.used.add("EXT_meshopt_compression")
        else:
            view["byteOffset"] = self._bytes(rows.tobytes())
        self.header["bufferViews"].append(view)
        return len(self.header["bufferViews"]) - 1

    def attribute(self, values: np.ndarray, normalized: bool) -> int:
        """An accessor of (N, k) integer values, each row padded to a multiple of 4 bytes."""
        n, k = values.shape
        per_row = -(-values.itemsize * k // 4) * 4 // values.itemsize
        rows = np.zeros((n, per_row), values.dtype)
        rows[:, :k] = values
        code = {np.int8: 5120, np.uint8: 5121, np.int16: 5122, np.uint16: 5123}
        acc = {
            "bufferView": self.view(rows, "ATTRIBUTES"),
            "componentType": code[values.dtype.type],
            "count": n,
            "type": {2: "VEC2", 3: "VEC3"}[k],
            "normalized": normalized,
            "min": values.min(0).tolist(),  # quantized, as the spec stores them
            "max": values.max(0).tolist(),
        }
        self.header["accessors"].append(acc)
        return len(self.header["accessors"]) - 1

    def floats(self, values: np.ndarray) -> int:
        values = np.ascontiguousarray(values, np.float32)
        acc = {"bufferView": self.view(values, None), "componentType": 5126}
        acc.update(count=len(values), type={2: "VEC2", 3: "VEC3"}[values.shape[1]])
        self.header["accessors"].append(acc)
        return len(self.header["accessors"]) - 1

    def mesh(self, attributes: dict[str, int], faces: np.ndarray, node: dict[str, Any]) -> None:
        idx = np.ascontiguousarray(faces.reshape(-1), np.uint16)
        self.header["accessors"].append(
            {
                "bufferView": self.view(idx, "TRIANGLES"),
                "componentType": 5123,
                "count": idx.size,
                "type": "SCALAR",
            }
        )
        prim = {"attributes": attributes, "indices": len(self.header["accessors"]) - 1}
        if "materials" in self.header:
            prim["material"] = 0
        self.header["meshes"].append({"primitives": [prim]})
        self.header["nodes"].append({**node, "mesh": len(self.header["meshes"]) - 1})
        self.header["scenes"][0]["nodes"].append(len(self.header["nodes"]) - 1)

    def material(self, images: list[tuple[bytes, str]], texture: dict[str, Any]) -> None:
        """One material whose base colour texture is ``texture`` (+ images it names)."""
        self.header["images"] = [
            {"bufferView": self.view(np.frombuffer(data, np.uint8), None), "mimeType": mime}
            for data, mime in images
        ]
        self.header["textures"] = [texture]
        self.header["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]

    def texture_info(self) -> dict[str, Any]:
        return self.header["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]

    def write(self, path: Path, extra_used: tuple[str, ...] = ()) -> Path:
        self.header["buffers"] = [{"byteLength": len(self.binary)}]
        if self.meshopt:
            fallback = {"EXT_meshopt_compression": {"fallback": True}}
            self.header["buffers"].append({"byteLength": 1 << 16, "extensions": fallback})
        self.header["extensionsUsed"] = sorted(self.used | set(extra_used))
        self.header["extensionsRequired"] = sorted(self.used)
        path.write_bytes(write_glb(self.header, bytes(self.binary)))
        return path


def _image(color: tuple[int, int, int], fmt: str = "PNG") -> bytes:
    """A 4x4 image of one colour as PNG or lossless WebP bytes."""
    buf = io.BytesIO()
    Image.new("RGB", (4, 4), color).save(buf, format=fmt, lossless=True)
    return buf.getvalue()


def _cube() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(24, 3) positions (a 1 x 0.6 x 0.4 m box at (2, 0.5, -3)), (24, 3) normals,
    (24, 2) UVs in [0, 1], (12, 3) faces: four vertices per side."""
    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    verts, normals, uv, faces = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            side = np.flatnonzero(np.isclose(box.vertices @ n, np.abs(box.vertices @ n).max()))
            a, b = [i for i in range(3) if i != axis]
            pts = box.vertices[side]
            order = np.argsort(np.arctan2(pts[:, b], pts[:, a]) * sign)
            start = len(verts)
            verts += list(pts[order])
            normals += [n] * 4
            uv += [[0.1, 0.2], [0.9, 0.2], [0.9, 0.7], [0.1, 0.7]]
            faces += [[start, start + 1, start + 2], [start, start + 2, start + 3]]
    return (
        np.array(verts) + [2.0, 0.5, -3.0],
        np.array(normals),
        np.array(uv),
        np.array(faces),
    )


def _gltfpack_positions(glb: _Glb, v: np.ndarray, step: float) -> tuple[int, dict[str, Any]]:
    """Unnormalized uint16 positions with the node's scale and translation (gltfpack)."""
    offset = v.min(axis=0)
    q = np.round((v - offset) / step).astype(np.uint16)
    node = {"translation": offset.tolist(), "scale": [step] * 3}
    return glb.attribute(q, normalized=False), node


def _loaded(path: Path) -> tuple[trimesh.Trimesh, np.ndarray]:
    """The decoded file's one mesh and its world-space vertices."""
    blob, _ = decode_glb(path)
    scene = trimesh.load(io.BytesIO(blob), file_type="glb", force="scene", process=False)
    (node,) = scene.graph.nodes_geometry
    transform, name = scene.graph[node]
    mesh = scene.geometry[name]
    return mesh, trimesh.transform_points(np.asarray(mesh.vertices), transform)


# ----------------------------------------------------------------------------- rules


def test_to_float_follows_the_gltf_normalization_rules() -> None:
    got = [
        to_float(np.array(v, dtype), code, True).tolist()
        for v, dtype, code in (
            ([-128, -127, 0, 127], np.int8, 5120),
            ([0, 51, 255], np.uint8, 5121),
            ([-32768, -32767, 16384, 32767], np.int16, 5122),
            ([0, 65535], np.uint16, 5123),
        )
    ]
    assert got[0] == [-1.0, -1.0, 0.0, 1.0]
    assert got[1] == pytest.approx([0.0, 0.2, 1.0])
    assert got[2] == pytest.approx([-1.0, -1.0, 16384 / 32767, 1.0])
    assert got[3] == [0.0, 1.0]
    assert to_float(np.array([-5, 300], np.int16), 5122, False).tolist() == [-5.0, 300.0]


def test_texture_matrix_puts_the_spec_example_in_the_lower_left_quadrant() -> None:
    # KHR_texture_transform's example: offset (0, 1), rotation pi/2, scale 0.5 "utilizes
    # only the lower left quadrant of the source image, rotated clockwise 90 degrees"
    m = texture_matrix({"offset": [0, 1], "rotation": math.pi / 2, "scale": [0.5, 0.5]})
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    got = uv @ m[:, :2].T + m[:, 2]
    assert np.allclose(got, [[0.0, 1.0], [0.0, 0.5], [0.5, 1.0], [0.5, 0.5]])
    assert np.allclose(texture_matrix({}), [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(ScanImportError, match="KHR_texture_transform .* is malformed"):
        texture_matrix({"scale": 2.0})


# ----------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("compressed", [False, True], ids=["plain", "meshopt"])
def test_gltfpack_style_cube_decodes_to_its_float_geometry(
    tmp_path: Path, compressed: bool
) -> None:
    v, n, uv, faces = _cube()
    glb = _Glb(meshopt_views=compressed)
    glb.material([(_image(TEXEL), "image/png")], {"source": 0})
    step = 1.0 / 1024
    pos, node = _gltfpack_positions(glb, v, step)
    normals = glb.attribute(np.round(n * 127).astype(np.int8), normalized=True)
    tex = glb.attribute(np.round(uv * 65535).astype(np.uint16), normalized=True)
    glb.mesh({"POSITION": pos, "NORMAL": normals, "TEXCOORD_0": tex}, faces, node)
    path = glb.write(tmp_path / "cube.glb")
    written = read_gltf(path)[0]
    assert written["accessors"][pos]["componentType"] == 5123  # uint16, padded to 8 bytes
    assert written["bufferViews"][written["accessors"][pos]["bufferView"]]["byteStride"] == 8
    mesh, world = _loaded(path)
    assert np.abs(world - v).max() <= step / 2 + 1e-6  # within half a quantization step
    assert np.abs(np.asarray(mesh.vertex_normals) - n).max() < 1e-6  # +-1 and 0 are exact
    # trimesh flips v (glTF's origin is the top left); 1/65535 per step
    assert np.abs(np.asarray(mesh.visual.uv) - [[u, 1 - t] for u, t in uv]).max() < 1e-5
    pixels = np.asarray(mesh.visual.material.baseColorTexture.convert("RGB"))
    assert tuple(pixels[0, 0]) == TEXEL
    blob, decoded = decode_glb(path)
    assert (decoded.quantized_accessors, decoded.meshopt_views) == (3, 4 if compressed else 0)
    out = json.loads(blob[20 : 20 + struct.unpack("<I", blob[12:16])[0]])
    assert "extensionsRequired" not in out and "extensionsUsed" not in out
    position = out["accessors"][pos]
    assert position["componentType"] == 5126 and "normalized" not in position
    assert np.allclose(position["max"], np.round((v.max(0) - v.min(0)) / step))


def test_gltf_transform_style_normalized_int16_positions_decode(tmp_path: Path) -> None:
    v, _, _, faces = _cube()
    centre = (v.max(0) + v.min(0)) / 2
    half = float((v.max(0) - v.min(0)).max() / 2)
    q = np.round((v - centre) / half * 32767).astype(np.int16)  # [-1, 1] of the half extent
    glb = _Glb(meshopt_views=True)
    pos = glb.attribute(q, normalized=True)
    glb.mesh({"POSITION": pos}, faces, {"translation": centre.tolist(), "scale": [half] * 3})
    _, world = _loaded(glb.write(tmp_path / "cube.glb"))
    assert np.abs(world - v).max() <= half / 32767 + 1e-6


def test_a_view_too_short_for_its_accessor_is_refused_with_the_sizes(tmp_path: Path) -> None:
    v, _, _, faces = _cube()
    glb = _Glb()
    pos, node = _gltfpack_positions(glb, v, 1.0 / 1024)
    glb.mesh({"POSITION": pos}, faces, node)
    glb.header["accessors"][pos]["count"] = 30  # 24 elements of 8 bytes in the view
    with pytest.raises(
        ScanImportError,
        match=r"glTF accessor needs bytes \[0, 238\) with stride 8 of a 192-byte buffer view",
    ):
        decode_glb(glb.write(tmp_path / "short.glb"))


# ----------------------------------------------------------------------------- textures


def _quad_with_transform(
    tmp_path: Path, transform: dict[str, Any], uv1: np.ndarray | None = None
) -> tuple[trimesh.Trimesh, np.ndarray, dict[str, Any]]:
    """A textured quad whose 12-bit texcoords (uint16 normalized, as gltfpack writes
    them) are carried by ``transform``; returns the decoded mesh, the float UVs and the
    decoded JSON."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    q = np.array([[1024, 0], [4095, 0], [4095, 2048], [1024, 2048]], np.uint16)  # 12 bits
    uv = q / 4095
    glb = _Glb()
    glb.material([(_image(TEXEL), "image/png")], {"source": 0})
    glb.texture_info()["extensions"] = {"KHR_texture_transform": transform}
    pos, node = _gltfpack_positions(glb, v, 1.0 / 1024)
    texcoords = glb.attribute(q, normalized=True)
    attrs = {"POSITION": pos, "TEXCOORD_0": texcoords}
    if uv1 is not None:
        attrs["TEXCOORD_1"] = glb.floats(uv1)
    glb.mesh(attrs, np.array([[0, 1, 2], [0, 2, 3]]), node)
    path = glb.write(tmp_path / "quad.glb", extra_used=("KHR_texture_transform",))
    mesh, _ = _loaded(path)
    blob, decoded = decode_glb(path)
    assert decoded.texture_transforms == 1
    out = json.loads(blob[20 : 20 + struct.unpack("<I", blob[12:16])[0]])
    return mesh, uv, out


def test_gltfpack_texcoord_dequantization_in_the_texture_transform_is_baked(
    tmp_path: Path,
) -> None:
    mesh, uv, out = _quad_with_transform(tmp_path, {"scale": [65535 / 4095] * 2})
    got = np.asarray(mesh.visual.uv)
    assert np.abs(got - [[u, 1 - t] for u, t in uv]).max() < 1e-6  # float32 rounding only
    assert "KHR_texture_transform" not in json.dumps(out)  # the extension is gone


def test_offset_rotation_and_scale_are_baked_in_the_spec_order(tmp_path: Path) -> None:
    k = 65535 / 4095  # the 12-bit dequantization, merged with a scale of (0.5, 1)
    transform = {"offset": [0.1, 0.3], "rotation": 0.4, "scale": [0.5 * k, k]}
    mesh, uv, _ = _quad_with_transform(tmp_path, transform)
    c, s = math.cos(0.4), math.sin(0.4)
    su, sv = uv[:, 0] * 0.5, uv[:, 1]
    expect = np.stack([0.1 + c * su + s * sv, 0.3 - s * su + c * sv], axis=1)
    assert np.abs(np.asarray(mesh.visual.uv) - [[u, 1 - t] for u, t in expect]).max() < 1e-6


def test_a_transform_naming_another_texcoord_set_is_baked_into_set_0(tmp_path: Path) -> None:
    uv1 = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])
    mesh, _, out = _quad_with_transform(tmp_path, {"offset": [0.25, 0.0], "texCoord": 1}, uv1)
    assert np.allclose(np.asarray(mesh.visual.uv), [[u + 0.25, 1 - t] for u, t in uv1])
    assert "texCoord" not in out["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]


def test_a_webp_texture_is_preferred_over_its_fallback_and_becomes_image(tmp_path: Path) -> None:
    v, _, uv, faces = _cube()
    glb = _Glb()
    webp = (_image(TEXEL, "WEBP"), "image/webp")
    fallback = (_image((255, 0, 255)), "image/png")
    glb.material([fallback, webp], {"source": 0, "extensions": {"EXT_texture_webp": {"source": 1}}})
    pos, node = _gltfpack_positions(glb, v, 1.0 / 1024)
    tex = glb.attribute(np.round(uv * 65535).astype(np.uint16), normalized=True)
    glb.mesh({"POSITION": pos, "TEXCOORD_0": tex}, faces, node)
    path = glb.write(tmp_path / "webp.glb", extra_used=("EXT_texture_webp",))
    mesh, _ = _loaded(path)
    image = mesh.visual.material.baseColorTexture
    assert image.format == "PNG" and tuple(np.asarray(image.convert("RGB"))[1, 2]) == TEXEL
    blob, decoded = decode_glb(path)
    assert decoded.webp_images == 1
    assert "WebP texture(s) converted to PNG" in decoded.note()


# ----------------------------------------------------------------------------- import


def test_a_quantized_meshopt_room_imports_like_the_float_room(tmp_path: Path) -> None:
    parts = fx.room_parts()
    plain, quantized = _Glb(), _Glb(meshopt_views=True)
    plain.used = set()
    for name in ("floor", "wall", "sofa", "table"):
        v, f, _ = parts[name]
        y_up = v @ hx.HABITAT.T
        plain.mesh({"POSITION": plain.floats(y_up)}, f, {"name": name})
        pos, node = _gltfpack_positions(quantized, y_up, 1.0 / 4096)
        quantized.mesh({"POSITION": pos}, f, {"name": name, **node})
    results = []
    for glb, name in ((plain, "plain"), (quantized, "quantized")):
        mesh = glb.write(tmp_path / f"{name}.glb")
        config = ImportConfig(mesh=mesh, out=tmp_path / f"scene_{name}", up="y")
        results.append(import_scene(config, progress=False))
    a, b = results
    assert (b.faces_in, b.faces_out, b.parts) == (a.faces_in, a.faces_out, a.parts)
    assert abs(b.navigable_area_m2 - a.navigable_area_m2) < 0.05
    assert any("4 quantized accessor(s) as float" in note for note in b.notes)
