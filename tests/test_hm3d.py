"""HM3D import: compressed glTF (sim/importer/gltf) and semantics (sim/importer/hm3d) on
the room of tests/hm3d_fixtures, and the sky that scans without a ceiling show."""

from __future__ import annotations

import io
import json
import math
import shutil
import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh
from clipnav.sim.control import RobotHandles
from clipnav.sim.geometry import Pose2D
from clipnav.sim.importer import ImportConfig, ImportSummary, ScanImportError, import_scene
from clipnav.sim.importer.gltf import decode_glb, read_gltf, write_glb
from clipnav.sim.importer.hm3d import parse_semantic_txt
from clipnav.sim.render import CameraRig
from clipnav.sim.robot import RobotConfig
from clipnav.sim.scene import Scene, load_scene
from clipnav.sim.visibility import geom_ids_by_label, object_visible, visible_objects
from PIL import Image

from tests import hm3d_fixtures as hx
from tests import scan_fixtures as fx

ROBOT = RobotConfig(width=96, height=96, depth=True, segmentation=True)


@pytest.fixture(scope="module")
def hm3d(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ImportSummary]:
    root = tmp_path_factory.mktemp("hm3d")
    basis = hx.write_hm3d(root / "src")
    summary = import_scene(ImportConfig(mesh=basis, out=root / "scene"), progress=False)
    return root / "scene", summary


@pytest.fixture(scope="module")
def scene(hm3d: tuple[Path, ImportSummary]) -> Scene:
    return load_scene(hm3d[0], ROBOT)


def _placed(scene: Scene, pose: Pose2D) -> mujoco.MjData:
    data = mujoco.MjData(scene.model)
    RobotHandles.of(scene.model).set_pose(scene.model, data, pose)
    mujoco.mj_forward(scene.model, data)
    return data


# ----------------------------------------------------------------------------- glTF


def test_decoding_restores_draco_meshopt_and_ktx2_content(tmp_path: Path) -> None:
    basis = hx.write_hm3d(tmp_path)
    header, _ = read_gltf(basis)
    assert set(header["extensionsRequired"]) == {
        "KHR_draco_mesh_compression",
        "EXT_meshopt_compression",
        "KHR_texture_basisu",
    }
    blob, decoded = decode_glb(basis)
    assert (decoded.draco_primitives, decoded.meshopt_views, decoded.ktx2_images) == (3, 2, 2)
    scene = trimesh.load(io.BytesIO(blob), file_type="glb", force="scene", process=False)
    parts = fx.room_parts()
    meshes = [scene.geometry[k] for k in ("floor", "wall", "sofa", "table")]
    expect = [parts[k] for k in ("floor", "wall", "sofa", "table")]
    assert [len(m.faces) for m in meshes] == [len(f) for _, f, _ in expect]
    for mesh, (v, f, _) in zip(meshes, expect, strict=True):
        got = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
        # Draco quantises positions to 14 bits over the part's extent (< 6 m / 2^14 ~ 0.4 mm)
        assert np.abs(got - (v @ hx.HABITAT.T)[f]).max() < 1e-3
    table = np.asarray(meshes[3].vertices)
    assert np.array_equal(table, (parts["table"][0] @ hx.HABITAT.T).astype(np.float32))  # meshopt
    floor_tex = meshes[0].visual.material.baseColorTexture
    pixels = np.asarray(floor_tex.convert("RGB"), dtype=np.int64)
    # the checker's quadrants come back in their colours (ETC1S is lossy: within 30)
    assert np.abs(pixels[8, 8] - fx.FLOOR_COLORS[0]).max() < 30
    assert np.abs(pixels[8, 40] - fx.FLOOR_COLORS[1]).max() < 30


def test_unknown_required_extension_is_refused_with_the_supported_list(tmp_path: Path) -> None:
    basis = hx.write_hm3d(tmp_path / "src")
    blob = basis.read_bytes()
    length = struct.unpack("<I", blob[12:16])[0]
    header = json.loads(blob[20 : 20 + length])
    header["extensionsRequired"].append("EXT_made_up")
    header["extensionsUsed"].append("EXT_made_up")
    binary = blob[20 + length + 8 :]
    (tmp_path / "bad.glb").write_bytes(write_glb(header, binary))
    with pytest.raises(
        ScanImportError,
        match=r"bad.glb requires glTF extension\(s\) EXT_made_up, which cannot be decoded; "
        r"supported: .*KHR_draco_mesh_compression.*KHR_texture_basisu",
    ):
        import_scene(ImportConfig(mesh=tmp_path / "bad.glb", out=tmp_path / "o"), progress=False)
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- semantics


def test_hm3d_import_summary_rooms_and_objects(hm3d: tuple[Path, ImportSummary]) -> None:
    directory, summary = hm3d
    assert summary.up == "y" and summary.textures == 2 and not summary.geometry_only
    assert (summary.rooms, summary.objects, summary.structural_objects) == (2, 2, 4)
    assert any("3 Draco primitive(s), 2 meshopt buffer view(s), 2 KTX2" in n for n in summary.notes)
    meta = json.loads((directory / "scene.json").read_text())
    rooms = {r["id"]: r for r in meta["rooms"]}
    assert rooms["room_0"]["type"] == "living room" and rooms["room_1"]["type"] == "dining room"
    assert sorted(map(tuple, rooms["room_0"]["polygon"])) == [(0, 0), (0, 5), (3.5, 0), (3.5, 5)]
    sofa, table = meta["objects"]
    assert (sofa["id"], sofa["category"], sofa["room_id"]) == ("obj_5", "sofa", "room_0")
    assert np.allclose(sofa["position"], fx.SOFA[0], atol=1e-3)
    assert np.allclose(sofa["size"], fx.SOFA[1], atol=1e-3)
    # the table box turned by 0.5 rad: its axis-aligned box is
    # (1.2 cos 0.5 + 0.8 sin 0.5, 1.2 sin 0.5 + 0.8 cos 0.5, 0.75) = (1.4366, 1.2774, 0.75)
    assert (table["id"], table["category"], table["room_id"]) == ("obj_6", "dining table", "room_1")
    assert np.allclose(table["size"], (1.4366, 1.2774, 0.75), atol=1e-3)
    assert np.allclose(table["position"], fx.TABLE[0], atol=1e-3)


def test_render_triangles_belong_to_their_semantic_objects(scene: Scene) -> None:
    from clipnav.navigator.scorers.semantic import SemanticScorer

    ids = geom_ids_by_label(scene.model)
    assert {"obj_5", "obj_6", "room_0", "room_1"} <= set(ids)
    scorer = SemanticScorer.from_scene(scene)
    assert all(scorer.labels[int(g)].names == ("dining table",) for g in ids["obj_6"])
    assert all(scorer.labels[int(g)].names == ("living room",) for g in ids["room_0"])
    data = _placed(scene, Pose2D(2.0, 1.0, 0.0))
    table = scene.meta.object("obj_6")
    assert object_visible(scene.model, data, table, ids["obj_6"], (2.0, 1.0, 1.3))
    assert not object_visible(scene.model, data, table, ids["obj_6"], (7.0, 2.13, 1.3))


def test_textured_views_and_a_neutral_sky_that_nothing_sees(scene: Scene, tmp_path: Path) -> None:
    """The fixture has no ceiling: above the walls the sky is light grey, not black; depth,
    segmentation and visibility are those of the same scene compiled without a sky."""
    pose = Pose2D(3.0, 2.5, -math.pi / 2)  # the front camera faces the y = 0 wall
    data = _placed(scene, pose)
    with CameraRig(scene.model, ROBOT) as rig:
        views = rig.render(data)
    front = views.rgb[0].reshape(-1, 3).astype(np.int64)
    for color in (*fx.WALL_COLORS, *fx.FLOOR_COLORS):  # lit at ~0.75 of the texture
        assert np.mean(np.abs(front - 0.75 * np.asarray(color)).sum(axis=1) < 90) > 0.03, color
    assert views.segmentation is not None and views.depth is not None
    sky = views.segmentation[0] == -1
    assert sky[0].all()  # the top row sees no geom
    assert np.all(views.rgb[0][sky].min(axis=-1) > 140)  # light grey, not black
    assert np.ptp(views.rgb[0][sky].astype(np.int64), axis=-1).max() < 12  # neutral

    xml = (scene.directory / "scene.xml").read_text()
    assert 'type="skybox"' in xml
    bare = tmp_path / "bare"
    shutil.copytree(scene.directory, bare)
    (bare / "scene.xml").write_text("\n".join(ln for ln in xml.splitlines() if "skybox" not in ln))
    plain = load_scene(bare, ROBOT)
    data2 = _placed(plain, pose)
    with CameraRig(plain.model, ROBOT) as rig:
        views2 = rig.render(data2)
    assert np.all(views2.rgb[0][sky] == 0)  # black without the sky
    assert np.array_equal(views.segmentation, views2.segmentation)
    assert np.array_equal(views.depth, views2.depth)
    cam = (3.0, 2.5, 1.3)
    assert visible_objects(scene.model, data, scene.meta, cam) == visible_objects(
        plain.model, data2, plain.meta, cam
    )
    Image.fromarray(np.concatenate(list(views.rgb), axis=1)).save(tmp_path / "views.png")


def test_a_semantic_mesh_with_a_colour_texture_gives_the_same_scene(
    hm3d: tuple[Path, ImportSummary], tmp_path: Path
) -> None:
    basis = hx.write_hm3d(tmp_path / "src", semantic_texture=True)
    import_scene(ImportConfig(mesh=basis, out=tmp_path / "s"), progress=False)
    meta = json.loads((tmp_path / "s" / "scene.json").read_text())
    ref = json.loads((hm3d[0] / "scene.json").read_text())
    assert meta["rooms"] == ref["rooms"] and meta["objects"] == ref["objects"]


def test_a_txt_that_misses_a_mesh_colour_is_named(tmp_path: Path) -> None:
    basis = hx.write_hm3d(tmp_path / "src", drop_color=6)
    hexcolor = f"{hx.color_of(6):06X}"
    with pytest.raises(
        ScanImportError,
        match=rf"{hx.STEM}.semantic.txt does not match the semantic mesh: colour {hexcolor} "
        r"\(the first of 1 unmatched colour\(s\), 12 triangles\) has no line in it",
    ):
        import_scene(ImportConfig(mesh=basis, out=tmp_path / "o"), progress=False)
    assert not (tmp_path / "o").exists()


def test_semantic_txt_errors_name_the_line(tmp_path: Path) -> None:
    bad = tmp_path / "a.semantic.txt"
    bad.write_text("ASCII 1.1\n")
    with pytest.raises(ScanImportError, match=r"is not an HM3D .semantic.txt: first line is "):
        parse_semantic_txt(bad)
    bad.write_text('HM3D Semantic Annotations\n1,FF0000,"chair",0\n2,FF00,"x",1\n')
    with pytest.raises(ScanImportError, match=r"a.semantic.txt:3: expected instanceID,HEXRGB"):
        parse_semantic_txt(bad)
    bad.write_text('HM3D Semantic Annotations\n1,FF0000,"chair",0\n2,ff0000,"Lamp",1\n')
    with pytest.raises(ScanImportError, match=r":3: colour FF0000 already used by line 2"):
        parse_semantic_txt(bad)
    bad.write_text('HM3D Semantic Annotations\n1,FF0000,"Kitchen Cabinet",-1\n')
    (entry,) = parse_semantic_txt(bad)
    assert (entry.id, entry.hex, entry.category, entry.region) == (
        1,
        "FF0000",
        "kitchen cabinet",
        -1,
    )


def test_semantic_files_are_found_next_to_the_mesh_or_given(tmp_path: Path) -> None:
    from clipnav.sim.errors import ConfigError

    basis = hx.write_hm3d(tmp_path)
    glb, txt = tmp_path / f"{hx.STEM}.semantic.glb", tmp_path / f"{hx.STEM}.semantic.txt"
    assert ImportConfig(mesh=basis, out=tmp_path / "o").semantic_files() == (glb, txt)
    assert ImportConfig(mesh=basis, out=tmp_path / "o", semantic=glb).semantic_files() == (glb, txt)
    with pytest.raises(ScanImportError, match=r"HM3D semantics: no file at .*nope.semantic.txt"):
        nope = tmp_path / "nope.semantic.txt"
        ImportConfig(
            mesh=basis, out=tmp_path / "o", semantic=glb, semantic_txt=nope
        ).semantic_files()
    with pytest.raises(ConfigError, match=r"either a .house .* or HM3D semantics"):
        ImportConfig(mesh=basis, out=tmp_path / "o", house=tmp_path / "h.house", semantic=glb)
    txt.unlink()
    assert ImportConfig(mesh=basis, out=tmp_path / "o").semantic_files() is None


def test_room_outlines_follow_the_floor_not_a_ceiling_spanning_regions(tmp_path: Path) -> None:
    """With a ceiling, the fixture's one ceiling object (region 0) spans both regions: the
    living room's outline still ends at x = 3.5, where its floor does."""
    basis = hx.write_hm3d(tmp_path / "src", ceiling=True)
    summary = import_scene(ImportConfig(mesh=basis, out=tmp_path / "s"), progress=False)
    assert summary.structural_objects == 5
    rooms = {r["id"]: r for r in json.loads((tmp_path / "s" / "scene.json").read_text())["rooms"]}
    assert sorted(map(tuple, rooms["room_0"]["polygon"])) == [(0, 0), (0, 5), (3.5, 0), (3.5, 5)]
    assert rooms["room_0"]["floor_height"] == 0.0


def test_a_gltf_with_external_buffer_and_ktx2_file_imports_like_the_glb(
    hm3d: tuple[Path, ImportSummary], tmp_path: Path
) -> None:
    basis = hx.write_hm3d(tmp_path / "src")
    header, buffers = read_gltf(basis)
    (tmp_path / "src" / "scan.bin").write_bytes(buffers[0])
    header["buffers"][0]["uri"] = "scan.bin"
    image = header["images"][0]
    view = header["bufferViews"][image.pop("bufferView")]
    start = view.get("byteOffset", 0)
    (tmp_path / "src" / "floor.ktx2").write_bytes(buffers[0][start : start + view["byteLength"]])
    image["uri"] = "floor.ktx2"
    gltf = tmp_path / "src" / f"{hx.STEM}.gltf"
    gltf.write_text(json.dumps(header))
    summary = import_scene(ImportConfig(mesh=gltf, out=tmp_path / "s"), progress=False)
    assert summary.textures == 2 and (summary.rooms, summary.objects) == (2, 2)
    assert summary.navigable_area_m2 == pytest.approx(hm3d[1].navigable_area_m2)
