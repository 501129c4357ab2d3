"""Grounding data on disk: one compressed ``.npz`` shard per scene and a ``manifest.json``.

    DATA/manifest.json          format, image size, config, per scene: split, shard file,
                                view count and its things; counts per label
    DATA/shards/<scene>.npz     images (N, S, S, 3) uint8, records: UTF-8 JSON of the
                                N :class:`~tools.grounding.labels.ViewRecord` s, and
                                surfaces (N, S, S) uint8: each pixel's
                                :data:`~tools.grounding.labels.SURFACES` id (data made
                                before surfaces were kept has none)

A shard is written to a temporary name and renamed, and the manifest is rewritten after
each scene, so an interrupted run resumes at the first scene without a shard.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Annotated, Any, Literal

import numpy as np
from clipnav.sim.errors import ClipNavError
from clipnav.sim.schema import (
    Name,
    Strict,
    StrictOpen,
    Unit,
    check_header,
    items_named,
    problem,
    read_json,
    validate,
)
from clipnav.tools.grounding.captions import content_of
from clipnav.tools.grounding.config import DEFAULT_APARTMENTS
from clipnav.tools.grounding.labels import Thing, ViewRecord
from pydantic import AfterValidator, Field

DATA_FORMAT = "clipnav-grounding-data"
DATA_VERSION = 1
MANIFEST = "manifest.json"


class DataError(ClipNavError):
    """A grounding data directory or shard is missing, corrupt or inconsistent."""


Count = Annotated[int, Field(ge=0)]


def _inside(path: str) -> str:
    """A shard path relative to the data directory that stays inside it (``shards/x.npz``)."""
    p = PurePosixPath(path)
    if p.is_absolute() or ".." in p.parts or p.suffix != ".npz":
        raise ValueError(f"must be a .npz path inside the data directory, got {path!r}")
    return path


class ThingModel(Strict):
    kind: Literal["room", "object"]
    name: Name
    colors: list[str] = []
    room: Name | None = None


class SceneEntryModel(Strict):
    name: Name
    split: Name
    shard: Annotated[str, AfterValidator(_inside)]
    views: Count
    style: str
    things: dict[str, ThingModel]


class DataConfigModel(StrictOpen):
    """The :class:`~tools.grounding.config.DataConfig` the data was made with: its
    fields typed when present (others are kept: they are compared, not used)."""

    views_per_scene: Annotated[int, Field(ge=4)] | None = None
    size: Annotated[int, Field(ge=16)] | None = None
    render_size: Annotated[int, Field(ge=16)] | None = None
    seed: int | None = None
    episode_share: Unit | None = None
    door_share: Unit | None = None
    appearance: Literal["mixed", "random", "style"] | None = None
    variants: bool | None = None
    val_scenes: Count | None = None


class ManifestModel(Strict):
    """``manifest.json``."""

    format: Literal["clipnav-grounding-data"]
    version: int = 1
    size: Annotated[int, Field(ge=16)]
    config: DataConfigModel
    views: Count
    scenes: list[SceneEntryModel]
    counts: dict[str, Count]


@dataclass(frozen=True)
class SceneEntry:
    """One scene of a data directory: its split ("train", "val", "seen", "unseen", ...),
    shard path relative to the data directory, view count and labelled things."""

    name: str
    split: str
    shard: str
    views: int
    style: str
    things: dict[str, Thing]

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "split": self.split,
            "shard": self.shard,
            "views": self.views,
            "style": self.style,
            "things": {
                k: {"kind": t.kind, "name": t.name, "colors": list(t.colors)}
                | ({} if t.room is None else {"room": t.room})
                for k, t in self.things.items()
            },
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> SceneEntry:
        things = {
            k: Thing(k, v["kind"], v["name"], tuple(v["colors"]), v.get("room"))
            for k, v in d["things"].items()
        }
        return cls(d["name"], d["split"], d["shard"], int(d["views"]), d["style"], things)


@dataclass
class Shard:
    """One scene's views: images (N, S, S, 3) uint8, records, surfaces (N, S, S) uint8
    or None (data made before surfaces were kept)."""

    images: np.ndarray
    records: list[ViewRecord]
    surfaces: np.ndarray | None = None


def write_shard(
    path: Path,
    images: np.ndarray,
    records: list[ViewRecord],
    surfaces: np.ndarray | None = None,
) -> None:
    """Write (N, S, S, 3) uint8 images, their N records and (N, S, S) uint8 surface ids
    to ``path`` atomically."""
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise DataError(f"images must be (N, S, S, 3) uint8, got {images.shape} {images.dtype}")
    if len(images) != len(records):
        raise DataError(f"{len(images)} images but {len(records)} records")
    if surfaces is not None and (surfaces.shape != images.shape[:3] or surfaces.dtype != np.uint8):
        raise DataError(
            f"surfaces must be {images.shape[:3]} uint8, got {surfaces.shape} {surfaces.dtype}"
        )
    payload = np.frombuffer(json.dumps([r.to_json() for r in records]).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        if surfaces is None:
            np.savez_compressed(f, images=images, records=payload)
        else:
            np.savez_compressed(f, images=images, records=payload, surfaces=surfaces)
    os.replace(tmp, path)


def read_shard(path: Path) -> Shard:
    """One shard's views; DataError if it is corrupt."""
    if not path.is_file():
        raise DataError(f"shard {path} does not exist; rerun `clipnav grounding-data` to resume")
    try:
        with np.load(path, allow_pickle=False) as z:
            images = z["images"]
            raw = z["records"].tobytes()
            surfaces = z["surfaces"] if "surfaces" in z.files else None
        records = [ViewRecord.from_json(d) for d in json.loads(raw.decode())]
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise DataError(
            f"shard {path} is corrupt ({type(exc).__name__}: {exc}); delete it and rerun "
            "`clipnav grounding-data` to render that scene again"
        ) from None
    if images.ndim != 4 or images.dtype != np.uint8 or len(images) != len(records):
        raise DataError(
            f"shard {path} holds images {images.shape} {images.dtype} and {len(records)} records"
        )
    if surfaces is not None and surfaces.shape != images.shape[:3]:
        raise DataError(f"shard {path} holds surfaces {surfaces.shape} for images {images.shape}")
    return Shard(images, records, surfaces)


def label_counts(entries: Iterable[tuple[SceneEntry, list[ViewRecord]]]) -> dict[str, int]:
    """Views per caption label: ``room:<type>`` and ``object:<category>``."""
    counts: Counter[str] = Counter()
    for entry, records in entries:
        for r in records:
            c = content_of(r, entry.things)
            if c.room is not None:
                counts[f"room:{c.room}"] += 1
            for cat in dict.fromkeys(cat for cat, _ in c.objects):
                counts[f"object:{cat}"] += 1
    return dict(sorted(counts.items()))


def write_manifest(
    directory: Path,
    size: int,
    config: Mapping[str, Any],
    scenes: list[SceneEntry],
    counts: Mapping[str, int],
) -> None:
    manifest = {
        "format": DATA_FORMAT,
        "version": DATA_VERSION,
        "size": size,
        "config": dict(config),
        "views": sum(s.views for s in scenes),
        "scenes": [s.to_json() for s in scenes],
        "counts": dict(counts),
    }
    tmp = directory / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1) + "\n")
    os.replace(tmp, directory / MANIFEST)


def read_manifest(directory: Path) -> dict[str, Any]:
    """The parsed ``manifest.json`` of a data directory, checked (:func:`check_manifest`)."""
    path = Path(directory) / MANIFEST
    if not path.is_file():
        raise DataError(
            f"{directory} holds no grounding data (no {MANIFEST}); make it with "
            f"`clipnav grounding-data --apartments {DEFAULT_APARTMENTS} --out DIR`"
        )
    data = read_json(path, DataError, MANIFEST)
    check_manifest(data, path)
    return dict(data)


def check_manifest(data: Any, source: Path) -> ManifestModel:
    """``data`` (the parsed manifest ``source``) checked whole: its schema, scene names and
    shards named once, the views adding up, each object's room a room of its scene."""
    check_header(
        data,
        DATA_FORMAT,
        DATA_VERSION,
        source=source,
        error=DataError,
        what="clipnav grounding data manifest",
        called="clipnav grounding data",
    )
    item_of = items_named("scenes", "scene", data, id_field="name")
    model = validate(ManifestModel, data, source=source, error=DataError, item_of=item_of)
    seen: dict[tuple[str, str], int] = {}
    for i, e in enumerate(model.scenes):
        where = f"scene {e.name!r} (scenes[{i}])"
        for field, value in (("name", e.name), ("shard", e.shard)):
            if (field, value) in seen:
                first = seen[(field, value)]
                raise DataError(
                    problem(
                        str(source), where, field, f"{value!r} is named twice (scenes[{first}] too)"
                    )
                )
            seen[(field, value)] = i
        for key, thing in e.things.items():
            room = e.things.get(thing.room) if thing.room is not None else None
            if thing.room is not None and (room is None or room.kind != "room"):
                raise DataError(
                    problem(
                        str(source),
                        where,
                        f"things.{key}.room",
                        f"names no room of the scene, got {thing.room!r}",
                    )
                )
    total = sum(e.views for e in model.scenes)
    if model.views != total:
        raise DataError(
            problem(
                str(source), "", "views", f"is {model.views}, but its scenes hold {total} views"
            )
        )
    if model.config.size is not None and model.config.size != model.size:
        raise DataError(
            problem(
                str(source), "", "size", f"is {model.size}, but config.size is {model.config.size}"
            )
        )
    return model


@dataclass
class GroundingData:
    """A data directory in memory: images (N, S, S, 3) uint8, their records, per view its
    scene entry (things, split), and surfaces (N, S, S) uint8 when every shard has them."""

    images: np.ndarray
    records: list[ViewRecord]
    scenes: dict[str, SceneEntry]
    surfaces: np.ndarray | None = None

    @property
    def size(self) -> int:
        return int(self.images.shape[1])

    def split_indices(self, *splits: str) -> np.ndarray:
        """Indices of the views whose scene is in one of ``splits``."""
        return np.array(
            [i for i, r in enumerate(self.records) if self.scenes[r.scene].split in splits],
            dtype=np.int64,
        )

    def things(self, index: int) -> dict[str, Thing]:
        return self.scenes[self.records[index].scene].things


def load_data(directory: Path, splits: tuple[str, ...] | None = None) -> GroundingData:
    """Read every shard of a data directory (or only the scenes of ``splits``)."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    entries = [SceneEntry.from_json(s) for s in manifest["scenes"]]
    if splits is not None:
        entries = [e for e in entries if e.split in splits]
    if not entries:
        have = sorted({s["split"] for s in manifest["scenes"]})
        raise DataError(f"{directory} has no scenes of splits {splits}; it has {have}")
    images, records = [], []
    surfaces: list[np.ndarray | None] = []
    for e in entries:
        shard = read_shard(directory / e.shard)
        size = shard.images.shape[1]
        if size != manifest["size"]:
            raise DataError(f"shard {e.shard} has size {size}, manifest {manifest['size']}")
        images.append(shard.images)
        records += shard.records
        surfaces.append(shard.surfaces)
    masks = [s for s in surfaces if s is not None]
    return GroundingData(
        np.concatenate(images),
        records,
        {e.name: e for e in entries},
        np.concatenate(masks) if len(masks) == len(surfaces) else None,
    )
