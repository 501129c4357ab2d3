"""Textures of scan meshes: what a file asks for, and PNG conversion for MuJoCo.

MuJoCo reads PNG (or KTX) textures only, so every texture a mesh carries (Matterport's
JPEGs, glTF-embedded JPEG/PNG) is written as an RGB PNG, downscaled so its longer side is
at most ``max_size`` pixels (scan textures are 2048 px; 224 px cameras gain nothing from
more, and MuJoCo keeps every texture in memory). Basis/KTX2 textures (HM3D's
``.basis.glb``) are transcoded to PNG before trimesh reads the file (:mod:`sim.importer.gltf`).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

_GLB_MAGIC = 0x46546C67  # b"glTF" little-endian
_JSON_CHUNK = 0x4E4F534A  # b"JSON"


def mtl_texture_refs(obj_path: Path) -> dict[str, str]:
    """``newmtl`` name -> ``map_Kd`` file (as written) for the MTL files an OBJ names.

    Only the ``mtllib`` lines before the first face are read, so a 100 MB OBJ costs
    nothing. Options before the file name (``map_Kd -s 1 1 1 file.jpg``) are skipped:
    the file is the last token.
    """
    libs: list[Path] = []
    with open(obj_path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("mtllib"):
                libs += [obj_path.parent / name for name in line.split()[1:]]
            elif line.startswith("f "):
                break
    refs: dict[str, str] = {}
    for lib in libs:
        if not lib.is_file():
            continue
        current = None
        for line in lib.read_text(encoding="utf-8", errors="replace").splitlines():
            tokens = line.split()
            if not tokens:
                continue
            if tokens[0] == "newmtl" and len(tokens) > 1:
                current = " ".join(tokens[1:])
            elif tokens[0] == "map_Kd" and len(tokens) > 1 and current is not None:
                refs[current] = tokens[-1]
    return refs


@dataclass(frozen=True)
class GltfTextures:
    """What a glTF file's JSON says about its textures.

    textured_materials: names of materials with a ``baseColorTexture``.
    """

    textured_materials: tuple[str, ...]


def gltf_textures(path: Path) -> GltfTextures:
    """Read the JSON chunk of a ``.glb`` (or a ``.gltf``) and describe its textures."""
    try:
        if path.suffix.lower() == ".gltf":
            header = json.loads(path.read_text(encoding="utf-8"))
        else:
            with open(path, "rb") as fh:
                magic, _, _ = struct.unpack("<III", fh.read(12))
                length, kind = struct.unpack("<II", fh.read(8))
                if magic != _GLB_MAGIC or kind != _JSON_CHUNK:
                    return GltfTextures(())
                header = json.loads(fh.read(length))
    except (OSError, ValueError, struct.error):
        return GltfTextures(())
    textured = tuple(
        str(m.get("name", f"material_{i}"))
        for i, m in enumerate(header.get("materials", []))
        if "baseColorTexture" in m.get("pbrMetallicRoughness", {})
    )
    return GltfTextures(textured)


def to_texture(image: Image.Image, max_size: int) -> np.ndarray:
    """(H, W, 3) uint8 RGB of ``image`` with its longer side <= ``max_size`` pixels.

    Alpha is dropped (scan textures are opaque); palette and greyscale images are
    expanded; downscaling uses a Lanczos filter and keeps the aspect ratio.
    """
    rgb = image.convert("RGB")
    w, h = rgb.size
    if max(w, h) > max_size:
        scale = max_size / max(w, h)
        rgb = rgb.resize(
            (max(1, round(w * scale)), max(1, round(h * scale))), Image.Resampling.LANCZOS
        )
    return np.asarray(rgb, dtype=np.uint8)


def save_png(pixels: np.ndarray, path: Path) -> None:
    """Write (H, W, 3) uint8 as PNG without metadata (bytes depend on pixels only).

    compress_level 3: about half the encoding time of pillow's default 6 for photo
    textures, a few percent larger files.
    """
    Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8), mode="RGB").save(
        path, format="PNG", optimize=False, compress_level=3
    )
