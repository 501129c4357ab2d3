"""The scan importer (sim/importer) on a small textured room built in tests/scan_fixtures."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import cast

import mujoco
import numpy as np
import pytest
import trimesh
from clipnav.sim.control import ControlConfig, RobotHandles, drive_to
from clipnav.sim.geometry import Pose2D
from clipnav.sim.importer import ImportConfig, ImportSummary, ScanImportError, import_scene
from clipnav.sim.importer.collision import rectangles
from clipnav.sim.importer.house import HouseError
from clipnav.sim.importer.levels import TriangleStats, detect_levels
from clipnav.sim.navmap import NavMap
from clipnav.sim.render import CameraRig
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.sim.visibility import geom_ids_by_label, object_visible, visible_objects

from tests import scan_fixtures as fx

ROBOT = RobotConfig(width=96, height=96)


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ImportSummary]:
    root = tmp_path_factory.mktemp("scan")
    obj = fx.write_room_obj(root / "src")
    house = fx.write_house(root / f"{fx.SCAN}.house")
    summary = import_scene(ImportConfig(mesh=obj, out=root / "scene", house=house), progress=False)
    return root / "scene", summary


@pytest.fixture(scope="module")
def scene(imported: tuple[Path, ImportSummary]) -> Scene:
    return load_scene(imported[0], ROBOT)


def _placed(scene: Scene, pose: Pose2D) -> mujoco.MjData:
    data = mujoco.MjData(scene.model)
    RobotHandles.of(scene.model).set_pose(scene.model, data, pose)
    return data


def _leftovers(directory: Path) -> list[str]:
    return sorted(
        p.name for p in directory.iterdir() if ".importing-" in p.name or ".old-" in p.name
    )


# ----------------------------------------------------------------------------- output


def test_scene_directory_layout_and_metadata(imported: tuple[Path, ImportSummary]) -> None:
    out, summary = imported
    assert {p.name for p in out.iterdir()} == {
        "scene.xml",
        "robot.xml",
        "scene.json",
        "assets",
        "navmap.npz",
    }
    suffixes = {p.suffix for p in (out / "assets").iterdir()}
    assert suffixes == {".obj", ".png"}  # JPEG converted, one OBJ per part
    assert '<include file="robot.xml"/>' in (out / "scene.xml").read_text()
    meta = json.loads((out / "scene.json").read_text())
    assert meta["source"] == "import" and meta["geometry_only"] is False and meta["name"] == fx.SCAN
    assert meta["bounds"] == [[0.0, 0.0], [fx.W, fx.D]]
    assert [(r["id"], r["type"], r["name"]) for r in meta["rooms"]] == [
        ("room_0", "living room", "living room"),
        ("room_1", "kitchen", "kitchen"),
    ]
    assert meta["rooms"][0]["polygon"] == [[0, 0], [3.5, 0], [3.5, 5], [0, 5]]
    assert [d["rooms"] for d in meta["doors"]] == [["room_0", "room_1"]]
    by_id = {o["id"]: o for o in meta["objects"]}
    assert set(by_id) == {"obj_0", "obj_1"}  # the wall (structural) left out
    table = by_id["obj_1"]
    assert (table["category"], table["room_id"]) == ("dining table", "room_1")
    assert table["position"] == pytest.approx(fx.TABLE[0])
    assert table["size"] == pytest.approx(fx.TABLE[1])
    assert table["yaw"] == pytest.approx(fx.TABLE_YAW)
    assert summary.faces_in == summary.faces_out  # under the budget: not decimated
    assert (summary.textures, summary.objects, summary.structural_objects) == (3, 2, 1)
    assert "faces" in summary.text() and "navigable area" in summary.text()


def test_navmap_cache_matches_the_scene(imported: tuple[Path, ImportSummary], scene: Scene) -> None:
    from clipnav.sim.navmap import NAVMAP_FILE, NavMapConfig

    cached = NavMap.load(imported[0] / NAVMAP_FILE, model=scene.model, config=NavMapConfig())
    assert cached.area_m2 == pytest.approx(imported[1].navigable_area_m2)


def test_meshes_are_visual_only_and_boxes_invisible(scene: Scene) -> None:
    m = scene.model
    mesh = m.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    assert mesh.sum() >= 5 and not m.geom_contype[mesh].any() and not m.geom_conaffinity[mesh].any()
    boxes = [g for g in range(m.ngeom) if (scene.label_of_geom(g) or "") == "collision"]
    assert boxes and all(m.geom_rgba[g][3] == 0 and m.geom_group[g] == 4 for g in boxes)
    assert all(m.geom_contype[g] == 1 for g in boxes)


def _centroids(scene: Scene, geoms: np.ndarray) -> np.ndarray:
    """(T, 3) world centroids of the triangles of mesh geoms."""
    m = scene.model
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    out = []
    for g in geoms:
        mid = m.geom_dataid[g]
        va, fa, fn = m.mesh_vertadr[mid], m.mesh_faceadr[mid], m.mesh_facenum[mid]
        tri = m.mesh_vert[va + m.mesh_face[fa : fa + fn]]  # [T, 3, 3] mesh frame
        out.append(tri.mean(axis=1) @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    return np.concatenate(out)


def test_house_objects_own_the_triangles_inside_their_boxes(scene: Scene) -> None:
    ids = geom_ids_by_label(scene.model)
    for oid, ((cx, cy, cz), size) in {"obj_0": fx.SOFA, "obj_1": fx.TABLE}.items():
        yaw = fx.TABLE_YAW if oid == "obj_1" else 0.0
        c, s = math.cos(yaw), math.sin(yaw)
        local = (_centroids(scene, ids[oid]) - [cx, cy, cz]) @ np.array(
            [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        )
        assert np.all(np.abs(local) <= np.asarray(size) / 2 + 0.031), oid
        # all 12 triangles of the object's own box mesh are its own
        assert len(local) >= 12, oid
    others = np.concatenate([v for k, v in ids.items() if k not in ("obj_0", "obj_1", "robot")])
    rest = _centroids(scene, others[scene.model.geom_type[others] == mujoco.mjtGeom.mjGEOM_MESH])
    (tx, ty, _), (sx, sy, _) = fx.TABLE
    c, s = math.cos(fx.TABLE_YAW), math.sin(fx.TABLE_YAW)
    d = rest[:, :2] - [tx, ty]
    inside = (np.abs(c * d[:, 0] + s * d[:, 1]) < sx / 2 - 0.05) & (
        np.abs(-s * d[:, 0] + c * d[:, 1]) < sy / 2 - 0.05
    )
    assert np.all(rest[inside, 2] < 0.01)  # under the table only the floor stays the room's


def test_renders_the_converted_textures_and_segments_objects(scene: Scene) -> None:
    data = _placed(scene, Pose2D(3.0, 2.5, -math.pi / 2))  # front camera faces the y = 0 wall
    with CameraRig(scene.model, ROBOT) as rig:
        views = rig.render(data, segmentation=True)
    front = views.rgb[0].reshape(-1, 3).astype(np.int64)

    def share(rgb: tuple[int, int, int]) -> float:
        return float(np.mean(np.abs(front - np.asarray(rgb)).sum(axis=1) < 90))

    for color in (*fx.WALL_COLORS, *fx.FLOOR_COLORS):
        assert share(color) > 0.03, color
    seg = views.segmentation
    assert seg is not None
    table = geom_ids_by_label(scene.model)["obj_1"]
    assert np.isin(seg, table).any()  # the table's own triangles carry its id


def test_semantic_oracle_labels_the_scan_geoms(scene: Scene) -> None:
    from clipnav.navigator.scorers.semantic import SemanticScorer

    scorer = SemanticScorer.from_scene(scene)
    ids = geom_ids_by_label(scene.model)
    assert all(scorer.labels[int(g)].names == ("dining table",) for g in ids["obj_1"])
    assert all(scorer.labels[int(g)].names == ("kitchen",) for g in ids["room_1"])
    collision = ids["collision"]
    assert not any(int(g) in scorer.labels for g in collision)


def test_visibility_and_success_see_the_object_through_its_triangles(scene: Scene) -> None:
    data = _placed(scene, Pose2D(2.0, 1.0, 0.0))
    ids = geom_ids_by_label(scene.model)
    table = scene.meta.object("obj_1")
    assert object_visible(scene.model, data, table, ids["obj_1"], (2.0, 1.0, 1.3))
    assert "obj_1" in visible_objects(scene.model, data, scene.meta, (2.0, 1.0, 1.3))
    # outside the room, behind the wall at x = 6, the table is hidden by the wall mesh
    assert not object_visible(scene.model, data, table, ids["obj_1"], (7.0, 2.13, 1.3))


def test_walls_block_the_robot(scene: Scene) -> None:
    data = _placed(scene, Pose2D(1.0, 2.5, math.pi))
    result = drive_to(scene.model, data, np.array([-1.0, 2.5]), ControlConfig(timeout=20.0))
    assert result.status == "blocked"
    assert result.trajectory[:, 0].min() > 0.1  # the base (radius 0.2) never crosses x = 0
    assert result.final_pose.x < 0.4  # it did drive up to the wall


def test_navigable_area_matches_hand_computation(
    imported: tuple[Path, ImportSummary], scene: Scene
) -> None:
    """Room 6 x 5 m, robot radius r = 0.2: (6 - 2r)(5 - 2r) = 25.76 m2 (24.75 when each wall
    sits a cell (5 cm) inward), minus the sofa against a wall (2 x 0.8 grown by r on three
    sides: 1.6 + 0.24 + pi r^2 / 2 = 1.90) and the table (1.2 x 0.8: 0.96 + 2 r (2.0) +
    pi r^2 = 1.89), minus up to one cell along their free outlines (~0.6 m2)."""
    navmap = NavMap.from_model(scene.model)
    assert navmap.area_m2 == pytest.approx(imported[1].navigable_area_m2)
    assert 24.75 - 1.90 - 1.89 - 0.6 <= navmap.area_m2 <= 25.76 - 1.90 - 1.89
    assert navmap.is_free((3.0, 1.0)) and navmap.is_free((0.5, 0.5))
    assert not navmap.is_free(fx.TABLE[0][:2]) and not navmap.is_free(fx.SOFA[0][:2])
    assert not navmap.is_free((-1.0, 2.5)) and not navmap.is_free((7.0, 2.5))


# ----------------------------------------------------------------------------- inputs


def test_habitat_glb_with_up_y_lands_where_the_obj_does(
    tmp_path: Path, imported: tuple[Path, ImportSummary]
) -> None:
    glb = fx.write_room_glb(tmp_path / "src")
    house = fx.write_house(tmp_path / f"{fx.SCAN}.house")
    summary = import_scene(
        ImportConfig(mesh=glb, out=tmp_path / "glb", house=house), progress=False
    )
    assert summary.up == "y" and summary.textures == 3  # glTF defaults to Y up
    meta = json.loads((tmp_path / "glb" / "scene.json").read_text())
    ref = json.loads((imported[0] / "scene.json").read_text())
    assert np.allclose(meta["bounds"], ref["bounds"], atol=1e-3)
    assert [o["position"] for o in meta["objects"]] == [o["position"] for o in ref["objects"]]
    assert summary.navigable_area_m2 == pytest.approx(imported[1].navigable_area_m2, abs=0.6)


def test_wrong_up_axis_is_detected_with_the_fix(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src")
    with pytest.raises(ScanImportError, match=r"wrong up axis\?.*try --up z"):
        import_scene(ImportConfig(mesh=obj, out=tmp_path / "a", up="y"), progress=False)
    glb = fx.write_room_glb(tmp_path / "src2")
    with pytest.raises(ScanImportError, match=r"wrong up axis\?.*try --up y"):
        import_scene(ImportConfig(mesh=glb, out=tmp_path / "b", up="z"), progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    x_up = trimesh.load(obj, force="scene")
    x_up.apply_transform(np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]]))
    x_up.export(tmp_path / "x_up.glb")
    with pytest.raises(ScanImportError, match=r"cannot tell the up axis: .* x looks vertical"):
        import_scene(ImportConfig(mesh=tmp_path / "x_up.glb", out=tmp_path / "c"), progress=False)


def test_missing_texture_warns_and_uses_a_flat_colour(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src", missing_texture=True)
    with pytest.warns(UserWarning, match=r"material 'wall': texture wall_001.jpg could not be"):
        summary = import_scene(ImportConfig(mesh=obj, out=tmp_path / "s"), progress=False)
    assert summary.textures == 2 and summary.geometry_only
    assert any("wall_001.jpg" in n for n in summary.notes)
    assert any("geometry only" in n for n in summary.notes)


def test_a_ktx2_image_that_is_not_ktx2_fails_clearly(tmp_path: Path) -> None:
    """The glTF declares KTX2/Basis images whose bytes are JPEG/PNG (real KTX2: test_hm3d)."""
    glb = fx.write_room_glb(tmp_path / "src")
    blob = glb.read_bytes()
    length = struct.unpack("<I", blob[12:16])[0]
    header = json.loads(blob[20 : 20 + length])
    header["extensionsUsed"] = [*header.get("extensionsUsed", []), "KHR_texture_basisu"]
    for img in header["images"]:
        img["mimeType"] = "image/ktx2"
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 4)
    rest = blob[20 + length :]
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    glb.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    with pytest.raises(
        ScanImportError, match=r"room.glb image 0: KTX2/Basis texture cannot be decoded: "
    ):
        import_scene(ImportConfig(mesh=glb, out=tmp_path / "s"), progress=False)
    assert not (tmp_path / "s").exists() and _leftovers(tmp_path) == []


def test_vertex_coloured_ply_and_collada(tmp_path: Path) -> None:
    parts = fx.room_parts()
    meshes = []
    for k, (v, f, _) in enumerate(parts.values()):
        color = np.array([[60 * k, 200 - 30 * k, 90, 255]], dtype=np.uint8)
        meshes.append(
            trimesh.Trimesh(v, f, vertex_colors=np.repeat(color, len(v), 0), process=False)
        )
    room = cast(trimesh.Trimesh, trimesh.util.concatenate(meshes))
    room.export(tmp_path / "room.ply")
    with pytest.warns(UserWarning, match="vertex colours quantised to 5 flat materials"):  # noqa: E501
        summary = import_scene(
            ImportConfig(mesh=tmp_path / "room.ply", out=tmp_path / "ply"), progress=False
        )
    assert summary.materials == 5 and summary.textures == 0
    pytest.importorskip("collada")
    trimesh.Trimesh(room.vertices, room.faces).export(tmp_path / "room.dae")
    summary = import_scene(
        ImportConfig(mesh=tmp_path / "room.dae", out=tmp_path / "dae"), progress=False
    )
    assert summary.faces_out == len(room.faces) and load_scene(tmp_path / "dae").model.ngeom > 1


def test_decimation_meets_the_budget_and_keeps_textures(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src", density=6)
    summary = import_scene(
        ImportConfig(mesh=obj, out=tmp_path / "s", max_faces=3000), progress=False
    )
    assert summary.faces_in > 20_000 and 1500 <= summary.faces_out <= 3000
    assert summary.decimation_cell > 0 and summary.textures == 3
    scene = load_scene(tmp_path / "s", ROBOT)
    assert scene.model.mesh_texcoordnum.sum() > 0
    # quadric representatives keep the walls flat: every wall-material vertex on a wall plane
    data = _placed(scene, Pose2D(3.0, 2.5, -math.pi / 2))
    with CameraRig(scene.model, ROBOT) as rig:
        front = rig.render(data).rgb[0].reshape(-1, 3).astype(np.int64)
    for color in (*fx.WALL_COLORS, *fx.FLOOR_COLORS):
        assert np.mean(np.abs(front - np.asarray(color)).sum(axis=1) < 90) > 0.03, color
    assert 18.5 <= summary.navigable_area_m2 <= 22.5


def test_levels_are_detected_and_one_can_be_imported(tmp_path: Path) -> None:
    parts = fx.room_parts()
    two = []
    for dz in (0.0, 3.0):
        for v, f, _ in parts.values():
            two.append(trimesh.Trimesh(v + [0, 0, dz], f, process=False))
    house2 = cast(trimesh.Trimesh, trimesh.util.concatenate(two))
    stats = TriangleStats.of(house2.vertices[house2.faces])
    levels = detect_levels(stats, "z")
    assert [lv.floor_z for lv in levels] == [0.0, 3.0]
    assert levels[0].area == pytest.approx(30.0)  # the floor; tops (0.75, 0.8 m) are not in +-0.1 m
    house2.export(tmp_path / "two.obj")
    summary = import_scene(
        ImportConfig(mesh=tmp_path / "two.obj", out=tmp_path / "upper", level=1), progress=False
    )
    assert (summary.level, summary.floor_z, summary.levels) == (1, 3.0, (0.0, 3.0))
    model = load_scene(tmp_path / "upper").model
    mesh = model.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    assert model.geom_aabb[mesh].shape[0] > 0
    assert 20.0 <= summary.navigable_area_m2 <= 22.5  # the upper room alone, moved to z = 0
    every = import_scene(
        ImportConfig(mesh=tmp_path / "two.obj", out=tmp_path / "all"), progress=False
    )
    assert every.level is None and any("2 levels" in n for n in every.notes)
    with pytest.raises(ScanImportError, match=r"--level 2 does not exist; levels found: 0: floor"):
        import_scene(
            ImportConfig(mesh=tmp_path / "two.obj", out=tmp_path / "x", level=2), progress=False
        )


# ----------------------------------------------------------------------------- bad input


def test_bad_inputs_fail_clearly_and_leave_nothing(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src")
    out = tmp_path / "out"
    cases: list[tuple[Path, Path | None, type[Exception], str]] = [
        (tmp_path / "none.obj", None, ScanImportError, r"no mesh file at"),
        (tmp_path / "bad.txt", None, ScanImportError, r"unsupported mesh file 'bad.txt'"),
        (tmp_path / "garbage.glb", None, ScanImportError, r"cannot read mesh .*garbage.glb"),
        (tmp_path / "empty.obj", None, ScanImportError, r"holds no triangles"),
        (obj, fx.write_house(tmp_path / "far.house", shift=(40.0, 0.0, 0.0)), ScanImportError,
         r"far.house does not match the mesh: the .house spans x \[40.00, 46.00\]"),
        (obj, tmp_path / "broken.house", HouseError, r"broken.house:2: H record needs >= 24"),
    ]  # fmt: skip
    (tmp_path / "bad.txt").write_text("x")
    (tmp_path / "garbage.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage")
    (tmp_path / "empty.obj").write_text("v 0 0 0\nv 1 0 0\n")
    (tmp_path / "broken.house").write_text("ASCII 1.1\nH name\n")
    for mesh, house, kind, pattern in cases:
        with pytest.raises(kind, match=pattern):
            import_scene(ImportConfig(mesh=mesh, out=out, house=house), progress=False)
        assert not out.exists() and _leftovers(tmp_path) == []


def test_a_failure_late_in_the_import_removes_the_temporary_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import clipnav.sim.importer.convert as convert

    def broken(*args: object, **kwargs: object) -> None:
        raise ScanImportError("injected")

    monkeypatch.setattr(convert, "collision_grid", broken)
    obj = fx.write_room_obj(tmp_path / "src")
    with pytest.raises(ScanImportError, match="injected"):
        import_scene(ImportConfig(mesh=obj, out=tmp_path / "out"), progress=False)
    assert not (tmp_path / "out").exists() and _leftovers(tmp_path) == []


def test_existing_output_is_kept_unless_overwrite(tmp_path: Path) -> None:
    obj = fx.write_room_obj(tmp_path / "src")
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(ScanImportError, match=r"already exists; pass --overwrite"):
        import_scene(ImportConfig(mesh=obj, out=out), progress=False)
    assert (out / "keep.txt").read_text() == "mine"
    import_scene(ImportConfig(mesh=obj, out=out, overwrite=True), progress=False)
    assert not (out / "keep.txt").exists() and (out / "scene.xml").is_file()
    assert _leftovers(tmp_path) == []


def test_config_is_validated() -> None:
    from clipnav.sim.errors import ConfigError

    for bad in (
        {"up": "x"},
        {"max_faces": 10},
        {"scale": 0.0},
        {"level": -1},
        {"max_texture_size": 4},
    ):
        with pytest.raises(ConfigError):
            ImportConfig(mesh=Path("a.obj"), out=Path("b"), **bad)  # type: ignore[arg-type]
    assert ImportConfig(mesh=Path("x/abc.basis.glb"), out=Path("o")).scene_name == "abc"


def test_rectangles_cover_the_mask_exactly() -> None:
    rng = np.random.default_rng(0)
    mask = rng.random((40, 30)) < 0.3
    mask[5:20, 3:12] = True
    rects = rectangles(mask)
    cover = np.zeros_like(mask, dtype=np.int64)
    for r0, r1, c0, c1 in rects:
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, mask.astype(np.int64))  # disjoint and exact
    assert len(rects) < mask.sum()
