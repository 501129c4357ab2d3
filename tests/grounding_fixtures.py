"""Tiny grounding data and a tiny open_clip architecture for the grounding tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from clipnav.tools.grounding.labels import Thing, ViewRecord
from clipnav.tools.grounding.shards import SceneEntry, label_counts, write_manifest, write_shard

TINY_GROUNDER = {
    "embed_dim": 16,
    "vision_cfg": {"image_size": 32, "layers": 1, "width": 32, "patch_size": 16, "head_width": 16},
    "text_cfg": {"context_length": 16, "vocab_size": 49408, "width": 32, "heads": 2, "layers": 1},
}
"""Trains a step in milliseconds."""

CATEGORIES = ("sofa", "bed", "plant", "sink", "lamp", "tv", "fridge", "stove")
THINGS = {
    "room_1": Thing("room_1", "room", "bedroom"),
    **{f"obj_{k}": Thing(f"obj_{k}", "object", c, ("white",)) for k, c in enumerate(CATEGORIES)},
}


def tiny_views(scene: str, n: int, seed: int) -> tuple[np.ndarray, list[ViewRecord]]:
    """n views (n a multiple of 4), each showing one object of its own, 32 px noise images."""
    rng = np.random.default_rng(seed)
    images = rng.integers(0, 256, (n, 32, 32, 3), dtype=np.uint8)
    cams = ("front", "left", "back", "right")
    records = [
        ViewRecord(
            scene,
            cams[i % 4],
            (float(i // 4), 0.0, 0.0),
            None,
            {f"obj_{i % len(CATEGORIES)}": 0.2},
        )
        for i in range(n)
    ]
    return images, records


def tiny_surfaces(n: int) -> np.ndarray:
    """(n, 32, 32) uint8: the top quarter ceiling (3), the bottom quarter floor (2), a
    wall (1) between them on the left half, the right half "other" (0)."""
    s = np.zeros((n, 32, 32), np.uint8)
    s[:, 8:24, :16] = 1
    s[:, 24:] = 2
    s[:, :8] = 3
    return s


def write_tiny_data(
    directory: Path, train_views: int = 16, val_views: int = 8, surfaces: bool = True
) -> Path:
    entries = []
    for name, split, n, seed in (("t", "train", train_views, 0), ("v", "val", val_views, 1)):
        if n == 0:
            continue
        images, records = tiny_views(name, n, seed)
        masks = tiny_surfaces(n) if surfaces else None
        write_shard(directory / f"shards/{name}.npz", images, records, masks)
        entries.append((SceneEntry(name, split, f"shards/{name}.npz", n, "A", THINGS), records))
    write_manifest(directory, 32, {"tiny": True}, [e for e, _ in entries], label_counts(entries))
    return directory


def write_tiny_config(path: Path, width: int = 32) -> Path:
    cfg = json.loads(json.dumps(TINY_GROUNDER))
    cfg["vision_cfg"]["width"] = width
    path.write_text(json.dumps(cfg))
    return path
