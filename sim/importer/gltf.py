"""Compressed glTF -> plain glTF: Draco and meshopt geometry, quantized attributes, KTX2 /
Basis and WebP textures.

trimesh reads plain glTF only. Habitat / HM3D files use the first three extensions, files
written by gltfpack or ``gltf-transform meshopt`` the meshopt and quantization ones:

- ``KHR_draco_mesh_compression``: a primitive's attributes and indices live in one Draco
  blob (a bufferView); its accessors have no bufferView. Decoded with DracoPy, attributes
  matched by their Draco unique ids (the extension's ``attributes`` map).
- ``EXT_meshopt_compression``: a bufferView's bytes are a meshopt stream in another
  buffer (``mode`` ATTRIBUTES / TRIANGLES / INDICES, optional ``filter``); the view's own
  buffer may be an empty fallback. Decoded with ``meshopt.decode_gltf_buffer``.
- ``KHR_texture_basisu``: a texture's ``extensions.KHR_texture_basisu.source`` names an
  ``image/ktx2`` image (Basis Universal ETC1S / UASTC). Transcoded to RGBA8 PNG with
  alktx2 (a binding of Binomial's basisu).
- ``KHR_mesh_quantization`` and ``KHR_texture_transform``: integer attributes rewritten
  as floats, base colour texture transforms baked into the texcoords
  (:mod:`sim.importer.gltf_attributes`).
- ``EXT_texture_webp``: a texture's ``extensions.EXT_texture_webp.source`` names an
  ``image/webp`` image, preferred over any fallback ``source``. Converted to PNG with Pillow.

:func:`decode_glb` rewrites the file as one GLB with a single buffer, every view plain
and those extensions removed. A file that *requires* any other extension is refused
with the list of supported ones.
"""

from __future__ import annotations

import base64
import io
import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from clipnav.sim.importer.errors import ScanImportError
from clipnav.sim.importer.gltf_attributes import (
    COMPONENT,
    QUANTIZATION,
    TEXTURE_TRANSFORM,
    WIDTH,
    BufferViews,
    bake_texture_transforms,
    dequantize_attributes,
)
from PIL import Image, UnidentifiedImageError

DRACO = "KHR_draco_mesh_compression"
MESHOPT = "EXT_meshopt_compression"
MESHOPT_KHR = "KHR_meshopt_compression"
BASISU = "KHR_texture_basisu"
WEBP = "EXT_texture_webp"
HANDLED = (DRACO, MESHOPT, MESHOPT_KHR, BASISU, QUANTIZATION, TEXTURE_TRANSFORM, WEBP)
"""Extensions decoded here (and removed from the output)."""
PLAIN_OK = (
    "KHR_materials_unlit",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_materials_ior",
)
"""Required extensions trimesh can ignore without getting the geometry wrong."""

_GLB_MAGIC = 0x46546C67  # b"glTF"
_JSON = 0x4E4F534A  # b"JSON"
_BIN = 0x004E4942  # b"BIN\0"


@dataclass(frozen=True)
class Decoded:
    """What :func:`decode_glb` decoded: Draco primitives, meshopt views, KTX2 images,
    dequantized accessors, baked texture transforms (primitives), WebP images."""

    draco_primitives: int = 0
    meshopt_views: int = 0
    ktx2_images: int = 0
    quantized_accessors: int = 0
    texture_transforms: int = 0
    webp_images: int = 0

    @property
    def any(self) -> bool:
        return any(getattr(self, f) for f in self.__dataclass_fields__)

    def note(self) -> str:
        text = (
            f"decoded compressed glTF: {self.draco_primitives} Draco primitive(s), "
            f"{self.meshopt_views} meshopt buffer view(s), {self.ktx2_images} KTX2/Basis "
            "texture(s) (converted to PNG)"
        )
        extra = [
            f"{n} {what}"
            for n, what in (
                (self.quantized_accessors, "quantized accessor(s) as float"),
                (self.texture_transforms, "texture transform(s) baked into texcoords"),
                (self.webp_images, "WebP texture(s) converted to PNG"),
            )
            if n
        ]
        return text + "".join(f", {e}" for e in extra)


def read_gltf(path: Path) -> tuple[dict[str, Any], list[bytes]]:
    """(JSON, buffers' bytes) of a ``.glb`` or ``.gltf`` (external and ``data:`` URIs)."""
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise ScanImportError(f"cannot read mesh {path}: {exc}") from exc
    try:
        if path.suffix.lower() == ".gltf":
            header, binary = json.loads(blob), b""
        else:
            magic, _, _ = struct.unpack("<III", blob[:12])
            length, kind = struct.unpack("<II", blob[12:20])
            if magic != _GLB_MAGIC or kind != _JSON:
                raise ValueError("not a GLB (bad magic or first chunk)")
            header = json.loads(blob[20 : 20 + length])
            rest = blob[20 + length :]
            binary = b""
            if len(rest) >= 8:
                blen, bkind = struct.unpack("<II", rest[:8])
                binary = rest[8 : 8 + blen] if bkind == _BIN else b""
    except (ValueError, struct.error) as exc:
        raise ScanImportError(f"cannot read mesh {path}: {exc}") from exc
    buffers = []
    for i, buf in enumerate(header.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None:
            buffers.append(binary if i == 0 else b"")
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        elif (path.parent / uri).is_file():
            buffers.append((path.parent / uri).read_bytes())
        else:
            raise ScanImportError(f"{path.name}: buffer {i} file {uri!r} not found next to it")
    return header, buffers


def needs_decoding(header: dict[str, Any]) -> bool:
    """The file uses an extension :func:`decode_glb` handles."""
    return bool(set(header.get("extensionsUsed", [])) & set(HANDLED))


def check_extensions(header: dict[str, Any], source: str) -> None:
    """Raise :class:`ScanImportError` for a required extension nobody here can read."""
    known = set(HANDLED) | set(PLAIN_OK)
    unknown = [e for e in header.get("extensionsRequired", []) if e not in known]
    if unknown:
        raise ScanImportError(
            f"{source} requires glTF extension(s) {', '.join(unknown)}, which cannot be "
            f"decoded; supported: {', '.join(sorted(known))}"
        )


def _view_bytes(view: dict[str, Any], buffers: list[bytes]) -> tuple[bytes, bool]:
    """(plain bytes of a bufferView, whether it was meshopt-decoded)."""
    ext = view.get("extensions", {})
    mo = ext.get(MESHOPT) or ext.get(MESHOPT_KHR)
    if mo is None:
        start = int(view.get("byteOffset", 0))
        return buffers[int(view["buffer"])][start : start + int(view["byteLength"])], False
    import meshopt

    start = int(mo.get("byteOffset", 0))
    raw = buffers[int(mo["buffer"])][start : start + int(mo["byteLength"])]
    filt = mo.get("filter", "NONE")
    try:
        rows = meshopt.decode_gltf_buffer(
            raw,
            int(mo["count"]),
            int(mo["byteStride"]),
            mo["mode"],
            None if filt == "NONE" else filt,
        )
    except (ValueError, RuntimeError) as exc:
        raise ScanImportError(f"meshopt buffer view cannot be decoded: {exc}") from exc
    return np.ascontiguousarray(rows).tobytes(), True


def _decode_draco(
    prim: dict[str, Any], accessors: list[dict[str, Any]], views: BufferViews, plain: list[bytes]
) -> None:
    """Replace a Draco primitive's accessors by plain ones (new views in ``views``)."""
    import DracoPy

    ext = prim["extensions"].pop(DRACO)
    try:
        mesh = DracoPy.decode(plain[int(ext["bufferView"])])
    except Exception as exc:  # noqa: BLE001 - DracoPy raises its own and ValueError
        raise ScanImportError(f"Draco primitive cannot be decoded: {exc}") from exc
    for name, unique_id in ext["attributes"].items():
        if name not in prim["attributes"]:
            continue
        attr = mesh.get_attribute_by_unique_id(int(unique_id))
        if attr is None:
            raise ScanImportError(f"Draco blob has no attribute {unique_id} for {name}")
        acc = accessors[prim["attributes"][name]]
        dtype = COMPONENT[int(acc["componentType"])]
        data = np.asarray(attr["data"]).astype(dtype).reshape(-1, WIDTH[acc["type"]])
        acc.update(bufferView=views.add(data.tobytes()), byteOffset=0, count=len(data))
        if name == "POSITION":
            acc.update(min=data.min(axis=0).tolist(), max=data.max(axis=0).tolist())
    if "indices" in prim:
        faces = np.asarray(mesh.faces, dtype=np.uint32).reshape(-1)
        acc = accessors[prim["indices"]]
        acc.update(
            bufferView=views.add(faces.tobytes()),
            byteOffset=0,
            count=len(faces),
            componentType=5125,
        )
    if not prim["extensions"]:
        del prim["extensions"]


def _ktx2_to_png(data: bytes, what: str) -> bytes:
    try:
        import alktx2
    except ImportError as exc:
        raise ScanImportError(
            f"{what}: decoding KTX2/Basis textures needs alktx2 (Python >= 3.11): "
            "pip install alktx2"
        ) from exc

    try:
        png, _ = alktx2.decode_ktx2_to_bytes(data, format="png")
    except RuntimeError as exc:
        raise ScanImportError(f"{what}: KTX2/Basis texture cannot be decoded: {exc}") from exc
    return bytes(png)


def _webp_to_png(data: bytes, what: str) -> bytes:
    try:
        with Image.open(io.BytesIO(data)) as image:
            out = io.BytesIO()
            image.save(out, format="PNG")
    except (OSError, UnidentifiedImageError) as exc:
        raise ScanImportError(f"{what}: WebP texture cannot be decoded: {exc}") from exc
    return out.getvalue()


def _image_bytes(image: dict[str, Any], plain: list[bytes], path: Path, i: int) -> bytes:
    uri = str(image.get("uri", ""))
    if "bufferView" in image:
        return plain[int(image["bufferView"])]
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    try:  # a file next to a .gltf: embedded, as the output is one GLB
        return (path.parent / uri).read_bytes()
    except OSError as exc:
        raise ScanImportError(f"{path.name} image {i}: cannot read {uri!r}: {exc}") from exc


def _decode_images(
    header: dict[str, Any], views: BufferViews, plain: list[bytes], path: Path
) -> tuple[int, int]:
    """Textures point at their KTX2 / WebP source; every image becomes an embedded PNG
    (from KTX2 or WebP) or stays JPEG / PNG. Returns (KTX2 images, WebP images)."""
    for tex in header.get("textures", []):
        for name in (BASISU, WEBP):
            ext = tex.get("extensions", {}).pop(name, None)
            if ext is not None:
                tex["source"] = ext["source"]
        if "extensions" in tex and not tex["extensions"]:
            del tex["extensions"]
    n_ktx2 = n_webp = 0
    for i, image in enumerate(header.get("images", [])):
        uri = str(image.get("uri", "")).lower()
        mime = image.get("mimeType")
        data = _image_bytes(image, plain, path, i)
        image.pop("uri", None)
        if mime == "image/ktx2" or uri.endswith(".ktx2"):
            data, n_ktx2 = _ktx2_to_png(data, f"{path.name} image {i}"), n_ktx2 + 1
            image["mimeType"] = "image/png"
        elif mime == "image/webp" or uri.endswith(".webp"):
            data, n_webp = _webp_to_png(data, f"{path.name} image {i}"), n_webp + 1
            image["mimeType"] = "image/png"
        elif mime is None:
            image["mimeType"] = "image/png" if uri.endswith(".png") else "image/jpeg"
        image["bufferView"] = views.add(data)
    return n_ktx2, n_webp


def decode_glb(path: Path) -> tuple[bytes, Decoded]:
    """The file at ``path`` as plain GLB bytes (module docstring) and what was decoded."""
    header, buffers = read_gltf(path)
    check_extensions(header, path.name)
    views = BufferViews()
    plain: list[bytes] = []
    n_meshopt = 0
    for view in header.get("bufferViews", []):
        data, was = _view_bytes(view, buffers)
        n_meshopt += was
        plain.append(data)
        keep = {k: view[k] for k in ("byteStride", "target") if k in view}
        views.add(data, **keep)
    accessors = header.get("accessors", [])
    n_draco = 0
    for mesh in header.get("meshes", []):
        for prim in mesh.get("primitives", []):
            if DRACO in prim.get("extensions", {}):
                _decode_draco(prim, accessors, views, plain)
                n_draco += 1
    n_quantized = dequantize_attributes(header, views)
    n_transforms = bake_texture_transforms(header, views)
    n_ktx2, n_webp = _decode_images(header, views, plain, path)
    for buf in header.get("buffers", []):
        buf.pop("extensions", None)
    meta, binary = views.pack()
    header["bufferViews"] = meta
    header["buffers"] = [{"byteLength": len(binary)}]
    for key in ("extensionsUsed", "extensionsRequired"):
        left = [e for e in header.get(key, []) if e not in HANDLED]
        if left:
            header[key] = left
        else:
            header.pop(key, None)
    decoded = Decoded(n_draco, n_meshopt, n_ktx2, n_quantized, n_transforms, n_webp)
    return write_glb(header, binary), decoded


def write_glb(header: dict[str, Any], binary: bytes) -> bytes:
    """A GLB container: 12-byte header, JSON chunk (space-padded), BIN chunk (0-padded)."""
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(text), _JSON) + text
    if binary:
        body += struct.pack("<II", len(binary), _BIN) + binary
    return struct.pack("<III", _GLB_MAGIC, 2, 12 + len(body)) + body
