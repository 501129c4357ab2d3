"""REVERIE and R2R-CE import (tools/dataset_episodes.py) against hand-computed values."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from clipnav.tools.episodes.datasets import (
    DatasetError,
    habitat_rotation_to_yaw,
    habitat_to_scene,
    heading_to_yaw,
    import_episodes,
    load_connectivity,
)
from clipnav.tools.episodes.episode import EpisodeError, load_episodes

from tests import scan_fixtures as fx


@pytest.fixture()
def files(tmp_path: Path) -> dict[str, Path]:
    reverie = tmp_path / "REVERIE_val_seen.json"
    reverie.write_text(json.dumps(fx.reverie_data()))
    r2rce = tmp_path / "val_unseen.json.gz"
    with gzip.open(r2rce, "wt") as fh:
        json.dump(fx.r2rce_data(), fh)
    return {
        "reverie": reverie,
        "r2rce": r2rce,
        "connectivity": fx.write_connectivity(tmp_path / "connectivity").parent,
        "house": fx.write_house(tmp_path / f"{fx.SCAN}.house"),
        "out": tmp_path / "out" / "episodes.json",
    }


def test_conventions_against_hand_computed_values() -> None:
    # Matterport heading: 0 = +y, clockwise -> yaw counter-clockwise from +x
    assert heading_to_yaw(0.0) == pytest.approx(math.pi / 2)
    assert heading_to_yaw(math.pi / 2) == pytest.approx(0.0)  # facing +x
    assert heading_to_yaw(math.pi) == pytest.approx(-math.pi / 2)
    assert habitat_to_scene([1.0, 2.0, 3.0]) == (1.0, -3.0, 2.0)
    # habitat forward is -Z: no rotation faces mp3d +y (yaw pi/2); pi/2 about +Y faces -x
    assert habitat_rotation_to_yaw([0, 0, 0, 1]) == pytest.approx(math.pi / 2)
    half = math.sqrt(0.5)
    assert abs(habitat_rotation_to_yaw([0, half, 0, half])) == pytest.approx(math.pi)
    assert habitat_rotation_to_yaw([0, -half, 0, half]) == pytest.approx(0.0, abs=1e-12)
    assert abs(habitat_rotation_to_yaw([0, -half, 0, -half])) == pytest.approx(math.pi)  # -q = q
    # a real pair from val_seen (trajectory 4395): heading 3.864 vs start_rotation
    # [0, 0.9659, 0, 0.2588] (theta = 150 deg): the R2R-CE yaw is the heading rounded to 30 deg
    yaw_ce = habitat_rotation_to_yaw([-0.0, 0.9659258262890682, 0.0, 0.25881904510252096])
    assert yaw_ce == pytest.approx(math.radians(150 + 90 - 360))
    assert abs(math.remainder(heading_to_yaw(3.864) - yaw_ce, 2 * math.pi)) < math.radians(15)
    with pytest.raises(DatasetError, match="not a rotation quaternion"):
        habitat_rotation_to_yaw([0, 0, 0, 0])


def test_connectivity_positions_and_floor_heights(files: dict[str, Path]) -> None:
    vps = load_connectivity(files["connectivity"], fx.SCAN)
    assert set(vps) == set(fx.VIEWPOINTS)
    assert vps["vp_b"].position == (3.0, 2.5, 1.52)
    assert vps["vp_b"].floor_z == pytest.approx(0.02)  # pose z - height


def test_reverie_with_house_targets_the_object(files: dict[str, Path]) -> None:
    eps = import_episodes(
        scan=fx.SCAN,
        out=files["out"],
        reverie=files["reverie"],
        connectivity=files["connectivity"],
        house=files["house"],
    )
    assert [e.id for e in eps] == ["11_1_0", "12_0_0"]  # one per instruction
    first, second = eps
    assert (first.split, first.scene) == ("val_seen", fx.SCAN)
    assert (first.start.x, first.start.y) == (1.0, 2.5)
    assert first.start.yaw == pytest.approx(0.0)  # heading pi/2
    assert first.reference_path == ((1.0, 2.5), (3.0, 2.5), (5.0, 3.5))
    assert first.shortest_path_length == 4.24  # REVERIE's own "distance"
    g = first.goal
    assert (g.object_id, g.category, g.room_id, g.radius) == (
        "obj_1",
        "dining table",
        "room_1",
        3.0,
    )
    assert g.position == pytest.approx(fx.TABLE[0])  # start floor 1.5 - 1.5 = 0
    assert g.size == pytest.approx(fx.TABLE[1]) and g.yaw == pytest.approx(fx.TABLE_YAW)
    assert g.point == (5.0, 3.5)
    assert second.start.yaw == pytest.approx(math.pi / 2 - 3.0)
    # the start viewpoint's floor is 1.52 - 1.5 = 0.02: the sofa centre (z 0.4) is 0.38 above it
    assert second.goal.object_id == "obj_0" and second.goal.position[2] == pytest.approx(0.38)
    assert load_episodes(files["out"]) == eps  # round trip through episodes.json
    assert dict(first.extra)["dataset"] == "reverie" and dict(first.extra)["objId"] == "1"


def test_reverie_without_house_goes_to_the_last_viewpoint(files: dict[str, Path]) -> None:
    eps = import_episodes(
        scan=fx.SCAN, out=files["out"], reverie=files["reverie"], connectivity=files["connectivity"]
    )
    g = eps[0].goal
    assert (g.object_id, g.radius, g.point) == (None, 3.0, (5.0, 3.5))
    assert g.position == pytest.approx((5.0, 3.5, -0.02))  # vp_c floor 1.48 - 1.5


def test_r2rce_converts_habitat_coordinates(files: dict[str, Path]) -> None:
    eps = import_episodes(
        scan=fx.SCAN, out=files["out"], r2rce=files["r2rce"], house=files["house"]
    )
    assert [e.id for e in eps] == ["1", "2"] and eps[0].split == "val_unseen"
    first, second = eps
    assert (first.start.x, first.start.y) == (1.0, 2.5)
    # theta = pi/3 about +Y: forward (-sin, 0, -cos) -> mp3d (-0.866, 0.5): yaw 150 deg
    assert first.start.yaw == pytest.approx(5 * math.pi / 6)
    assert second.start.yaw == pytest.approx(0.0)  # theta = -pi/2: facing +x
    assert first.reference_path == ((1.0, 2.5), (3.0, 2.5), (5.0, 3.5))
    g = first.goal
    assert (g.object_id, g.point, g.radius, g.room_id) == (None, (5.0, 3.5), 3.0, "room_1")
    assert g.position == pytest.approx((5.0, 3.5, 0.0))
    assert first.shortest_path_length == 4.5 and "episode 1" in first.instruction


def test_unknown_scan_lists_the_scans_present(files: dict[str, Path]) -> None:
    for kind in ("reverie", "r2rce"):
        with pytest.raises(
            DatasetError, match=r"no episodes of scan 'nope'.*otherScan01, rooM6x5scan"
        ):
            import_episodes(
                scan="nope",
                out=files["out"],
                connectivity=files["connectivity"],
                **{kind: files[kind]},  # type: ignore[arg-type]
            )
    assert not files["out"].exists()


def test_malformed_inputs_fail_clearly_and_write_nothing(
    files: dict[str, Path], tmp_path: Path
) -> None:
    data = fx.reverie_data()
    del data[0]["heading"]
    bad = tmp_path / "bad_reverie.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(
        DatasetError, match=r"bad_reverie.json: path '11_1' \(\[0\]\): field heading: is required"
    ):
        import_episodes(
            scan=fx.SCAN, out=files["out"], reverie=bad, connectivity=files["connectivity"]
        )
    data = fx.reverie_data()
    data[0]["path"] = ["vp_a", "vp_zz"]
    bad.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=r"viewpoints \['vp_zz'\] are not in the connectivity"):
        import_episodes(
            scan=fx.SCAN, out=files["out"], reverie=bad, connectivity=files["connectivity"]
        )
    data = fx.reverie_data()
    data[0]["objId"] = 99
    bad.write_text(json.dumps(data))
    with pytest.raises(DatasetError, match=r"objId 99: no object 99 in house"):
        import_episodes(
            scan=fx.SCAN, out=files["out"], reverie=bad, connectivity=files["connectivity"],
            house=files["house"],
        )  # fmt: skip
    ce = fx.r2rce_data()
    del ce["episodes"][0]["goals"]  # type: ignore[index]
    bad_ce = tmp_path / "bad.json"
    bad_ce.write_text(json.dumps(ce))
    with pytest.raises(
        DatasetError, match=r"bad.json: episode 1 \(episodes\[0\]\): field goals: is required"
    ):
        import_episodes(scan=fx.SCAN, out=files["out"], r2rce=bad_ce)
    with pytest.raises(DatasetError, match=r"pass --connectivity DIR"):
        import_episodes(scan=fx.SCAN, out=files["out"], reverie=files["reverie"])
    with pytest.raises(DatasetError, match=r"is not valid JSON"):
        (tmp_path / "junk.json").write_text("{")
        import_episodes(scan=fx.SCAN, out=files["out"], r2rce=tmp_path / "junk.json")
    with pytest.raises(DatasetError, match=r"no file at"):
        import_episodes(scan=fx.SCAN, out=files["out"], r2rce=tmp_path / "none.json")
    assert issubclass(DatasetError, EpisodeError)
    assert not files["out"].exists() and not list(files["out"].parent.glob(".*tmp"))


def test_structural_target_falls_back_to_the_last_viewpoint(files: dict[str, Path]) -> None:
    data = fx.reverie_data()
    data[0]["objId"] = fx.WALL_INDEX
    files["reverie"].write_text(json.dumps(data))
    with pytest.warns(UserWarning, match=r"objId 2 is a wall .* the goal is the last viewpoint"):
        eps = import_episodes(
            scan=fx.SCAN, out=files["out"], reverie=files["reverie"],
            connectivity=files["connectivity"], house=files["house"],
        )  # fmt: skip
    assert eps[0].goal.object_id is None and eps[0].goal.point == (5.0, 3.5)


def test_imported_episodes_run_on_the_imported_scan(files: dict[str, Path], tmp_path: Path) -> None:
    """The object ids match the importer's: success is reachable at the REVERIE goal."""
    from clipnav.sim.control import RobotHandles
    from clipnav.sim.geometry import Pose2D
    from clipnav.sim.importer import ImportConfig, import_scene
    from clipnav.sim.navmap import NavMap
    from clipnav.sim.scene import load_scene
    from clipnav.tools.evaluation.evaluate import jobs_from_scenes
    from clipnav.tools.evaluation.success import SuccessChecker

    obj = fx.write_room_obj(tmp_path / "src")
    scene_dir = tmp_path / "scene"
    import_scene(ImportConfig(mesh=obj, out=scene_dir, house=files["house"]), progress=False)
    import_episodes(
        scan=fx.SCAN, out=files["out"], reverie=files["reverie"],
        connectivity=files["connectivity"], house=files["house"],
    )  # fmt: skip
    [job] = jobs_from_scenes([scene_dir], None, files["out"])
    scene = load_scene(scene_dir)
    navmap = NavMap.from_model(scene.model)
    data = mujoco.MjData(scene.model)
    RobotHandles.of(scene.model).set_pose(scene.model, data, Pose2D(0.0, 0.0, 0.0))
    checker = SuccessChecker(scene, data)
    for e in job.episodes:
        assert navmap.is_free(e.start.xy)
        assert checker.at(np.asarray(e.goal.point), e.goal), e.id
        assert not checker.at(np.array([0.4, 0.4]), e.goal) or e.goal.object_id == "obj_0"
