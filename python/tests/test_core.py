# SPDX-License-Identifier: Apache-2.0
"""The safety layer from Python: camera, map, validator, repairer, controller, config, errors."""
import math

import numpy as np
import pytest

import aonav
from conftest import floor_and_wall_depth


def test_version_is_the_project_version():
    parts = aonav.__version__.split(".")
    assert len(parts) == 3 and all(p.isdigit() for p in parts)


# --- frames and the camera -----------------------------------------------------------------

def test_y_up_conversion_is_a_plus_90_degree_rotation_about_x():
    assert np.allclose(aonav.y_up_to_z_up([1.0, 2.0, 3.0]), [1.0, -3.0, 2.0])
    assert np.allclose(aonav.z_up_to_y_up(aonav.y_up_to_z_up([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])


def test_camera_unprojects_with_the_pinhole_model():
    camera = aonav.CameraModel.from_hfov(512, 512, math.pi / 2)
    k = camera.intrinsics
    assert k.fx == pytest.approx(256.0) and k.cx == pytest.approx(255.5)
    # x = (u - cx) d / fx, y = (v - cy) d / fy, z = d
    assert np.allclose(camera.unproject(511.5, 255.5, 2.0), [(511.5 - 255.5) * 2.0 / 256.0, 0.0, 2.0])
    u, v = camera.project([0.5, -0.25, 1.0])
    assert (u, v) == pytest.approx((255.5 + 128.0, 255.5 - 64.0))
    assert camera.project([0.0, 0.0, -1.0]) is None
    assert np.allclose(np.linalg.norm(camera.ray_direction(10, 20)), 1.0)
    ao = aonav.CameraModel.from_hfov(512, 512, math.pi / 2, convention="ao_planner")
    assert ao.convention == "ao_planner"
    # AO-Planner's formula has no half-pixel offset: x = (u - 0.5 - cx) d / fx.
    assert ao.unproject(256.0, 255.5, 1.0)[0] == pytest.approx(0.0)


def test_front_camera_of_an_agent_at_yaw_zero_looks_along_plus_x():
    X_WC = aonav.camera_pose_for_view((1.0, 2.0, 0.5, 0.0), 1.25, "front")
    assert X_WC.shape == (4, 4) and X_WC.dtype == np.float64
    assert np.allclose(X_WC[:3, 3], [1.0, 2.0, 1.75])
    assert np.allclose(X_WC[:3, 2], [1.0, 0.0, 0.0])   # optical axis z_C
    assert np.allclose(X_WC[:3, 1], [0.0, 0.0, -1.0])  # image down y_C
    left = aonav.camera_pose_for_view((0.0, 0.0, 0.0, 0.0), 1.25, "left")
    assert np.allclose(left[:3, 2], [0.0, 1.0, 0.0])


# --- numpy errors --------------------------------------------------------------------------

@pytest.mark.parametrize("bad, words", [
    (np.zeros((8, 8), dtype=np.float64), ["depth", "float32", "uint16", "float64 (8, 8)"]),
    (np.zeros((8, 8), dtype=np.int32), ["depth", "int32 (8, 8)"]),
    (np.zeros((8, 8, 2), dtype=np.float32), ["depth", "(H, W)", "float32 (8, 8, 2)"]),
    (np.zeros(8, dtype=np.float32), ["depth", "float32 (8,)"]),
])
def test_depth_of_the_wrong_dtype_or_shape_is_a_value_error_naming_both(bad, words):
    m = aonav.OccupancyMap()
    camera = aonav.CameraModel.from_hfov(8, 8, math.pi / 2)
    with pytest.raises(ValueError) as error:
        m.insert_depth(bad, camera, np.eye(4))
    for word in words:
        assert word in str(error.value)


def test_depth_of_another_size_than_the_camera_is_refused():
    camera = aonav.CameraModel.from_hfov(8, 8, math.pi / 2)
    with pytest.raises(ValueError, match="8 x 8"):
        aonav.OccupancyMap().insert_depth(np.ones((6, 8), np.float32), camera, np.eye(4))


def test_poses_must_be_rigid_4x4():
    camera = aonav.CameraModel.from_hfov(8, 8, math.pi / 2)
    depth = np.ones((8, 8), np.float32)
    with pytest.raises(ValueError, match=r"X_WC: expected .*\(4, 4\).*float64 \(3, 3\)"):
        aonav.OccupancyMap().insert_depth(depth, camera, np.eye(3))
    scaled = np.eye(4)
    scaled[0, 0] = 2.0
    with pytest.raises(ValueError, match="not a rigid transform"):
        aonav.OccupancyMap().insert_depth(depth, camera, scaled)


def test_paths_must_be_n_by_3(wall_map):
    v = aonav.PathValidator(wall_map)
    with pytest.raises(ValueError, match=r"path: expected an array of shape \(N, 3\).*float64 \(4, 2\)"):
        v.check(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"path: .*<U1 \(2, 3\)"):
        v.check(np.array([["a"] * 3] * 2))
    with pytest.raises(ValueError, match=r"path: .*\(0, 3\)"):
        v.check(np.zeros((0, 3)))


def test_rgb_must_be_uint8_hxwx3():
    depth = {"front": np.ones((8, 8), np.float32)}
    with pytest.raises(ValueError, match=r'rgb\["front"\]: expected a uint8 array of shape \(H, W, 3\), got float32'):
        aonav.Observation(depth, (0, 0, 0, 0), rgb={"front": np.zeros((8, 8, 3), np.float32)})
    obs = aonav.Observation(depth, (0, 0, 0, 0), rgb={"front": np.full((8, 8, 3), 7, np.uint8)})
    assert obs.views[0].rgb.shape == (8, 8, 3) and int(obs.views[0].rgb[3, 4, 1]) == 7


def test_cpp_invalid_argument_becomes_value_error_with_the_cpp_message():
    with pytest.raises(ValueError, match=r"map\.resolution = -1"):
        aonav.OccupancyMap(resolution=-1.0)
    with pytest.raises(ValueError, match=r"robot\.radius"):
        aonav.RobotShape(radius=0.0)
    with pytest.raises(ValueError, match="unknown"):
        aonav.ValidatorParams(unknown="maybe")
    with pytest.raises(ValueError, match="nope.bt"):
        aonav.OccupancyMap.load("/nonexistent/nope.bt")


def test_unknown_keyword_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="unexpected keyword argument 'radious'"):
        aonav.PathValidator(aonav.OccupancyMap(), radious=0.2)
    with pytest.raises(TypeError, match="'resolutoin'"):
        aonav.OccupancyMapParams(resolutoin=0.1)


def test_parameter_objects_start_at_the_cpp_defaults():
    assert aonav.OccupancyMapParams().resolution == 0.05
    assert aonav.ValidatorParams().unknown == "blind_region"
    assert aonav.RobotShape().radius == 0.1 and aonav.RobotShape().height == 1.5
    assert aonav.RepairParams().max_iterations == 1000 and aonav.RepairParams().on_failure == "truncate"
    assert aonav.ControllerParams().forward_step == 0.25
    assert aonav.ControllerParams().turn_angle == pytest.approx(math.radians(15))
    assert "resolution=0.05" in repr(aonav.OccupancyMapParams())


# --- the map -------------------------------------------------------------------------------

def test_a_wall_seen_head_on_is_occupied_free_before_it_and_unknown_behind(wall_map):
    r = wall_map.resolution
    assert r == pytest.approx(0.05)
    # The wall's surface voxels hold x = 2.0 (voxel [2.0, 2.05)); rays cross [0, 2) at eye height.
    assert wall_map.query([2.0 + r / 2, 0.0, 1.25]) == 1
    assert wall_map.query([1.0, 0.0, 1.25]) == 0
    assert wall_map.query([3.0, 0.0, 1.25]) == -1
    out = wall_map.query(np.array([[2.0 + r / 2, 0.1, 1.0], [1.5, 0.0, 1.0], [2.5, 0.0, 1.0], [0.0, 0.0, -3.0]]))
    assert out.dtype == np.int8 and out.tolist() == [1, 0, -1, -1]


def test_uint16_millimetres_build_the_same_map_as_float32_metres(tmp_path):
    depth, camera = floor_and_wall_depth(64, 64)
    depth = np.round(np.where(np.isfinite(depth), depth, 0.0) * 1000.0) / 1000.0
    X_WC = aonav.camera_pose_for_view((0, 0, 0, 0), 1.25, "front")
    metres = aonav.OccupancyMap(zero_depth="invalid")
    metres.insert_depth(depth.astype(np.float32), camera, X_WC)
    millimetres = aonav.OccupancyMap(zero_depth="invalid")
    millimetres.insert_depth((depth * 1000.0).round().astype(np.uint16), camera, X_WC)
    metres.save(str(tmp_path / "m.bt"))
    millimetres.save(str(tmp_path / "mm.bt"))
    assert (tmp_path / "m.bt").read_bytes() == (tmp_path / "mm.bt").read_bytes()


def test_a_map_survives_a_bt_round_trip(wall_map, tmp_path):
    filename = str(tmp_path / "wall.bt")
    wall_map.save(filename)
    loaded = aonav.OccupancyMap.load(filename)
    assert loaded.resolution == wall_map.resolution
    grid = np.stack(np.meshgrid(np.arange(-0.5, 3.5, 0.05), np.arange(-1.5, 1.5, 0.1), np.arange(0.0, 2.0, 0.1)),
                    axis=-1).reshape(-1, 3) + 0.0125
    before = wall_map.query(grid)
    assert (before == 1).sum() > 100 and (before == 0).sum() > 100 and (before == -1).sum() > 100
    assert np.array_equal(loaded.query(grid), before)
    lo, hi = loaded.bounds
    assert lo[0] <= 0.0 and hi[0] >= 2.05


def test_load_takes_the_files_resolution_and_params_only_where_given(tmp_path):
    # A 0.08 m map, as a map file of another resolution than OccupancyMapParams' default (0.05 m).
    depth, camera = floor_and_wall_depth()
    coarse = aonav.OccupancyMap(resolution=0.08)
    coarse.insert_depth(depth, camera, aonav.camera_pose_for_view((0.0, 0.0, 0.0, 0.0), 1.25, "front"))
    filename = str(tmp_path / "coarse.bt")
    coarse.save(filename)
    loaded = aonav.OccupancyMap.load(filename)
    assert loaded.resolution == pytest.approx(0.08, abs=1e-12)
    assert loaded.params.resolution == pytest.approx(0.08, abs=1e-12)
    grid = np.stack(np.meshgrid(np.arange(-0.5, 3.5, 0.08), np.arange(-1.5, 1.5, 0.16), np.arange(0.0, 2.0, 0.16)),
                    axis=-1).reshape(-1, 3) + 0.02
    assert np.array_equal(loaded.query(grid), coarse.query(grid))
    # The other fields come from the keywords and params where given.
    tuned = aonav.OccupancyMap.load(filename, prob_hit=0.8)
    assert tuned.params.prob_hit == pytest.approx(0.8) and tuned.resolution == pytest.approx(0.08, abs=1e-12)
    ranged = aonav.OccupancyMap.load(filename, params=aonav.OccupancyMapParams(max_range=4.0))
    assert ranged.params.max_range == pytest.approx(4.0) and ranged.resolution == pytest.approx(0.08, abs=1e-12)
    # A resolution given must be the file's.
    assert aonav.OccupancyMap.load(filename, resolution=0.08).resolution == pytest.approx(0.08, abs=1e-12)
    with pytest.raises(ValueError, match=r"coarse\.bt.*0\.05.*0\.08"):
        aonav.OccupancyMap.load(filename, resolution=0.05)
    with pytest.raises(ValueError, match=r"coarse\.bt.*0\.1 .*0\.08"):
        aonav.OccupancyMap.load(filename, params=aonav.OccupancyMapParams(resolution=0.1))
    with pytest.raises(TypeError, match="prob_hti"):
        aonav.OccupancyMap.load(filename, prob_hti=0.8)


def test_point_cloud_insert_marks_the_points_occupied_and_the_rays_free():
    m = aonav.OccupancyMap()
    stats = m.insert_point_cloud(np.array([[1.0, 0.0, 0.5]]), (0.0, 0.0, 0.5))
    assert stats.occupied_updates == 1 and stats.free_updates >= 10
    assert m.query([1.01, 0.01, 0.51]) == 1 and m.query([0.5, 0.01, 0.51]) == 0


def test_clear_cylinder_lowers_occupied_voxels_inside_the_footprint():
    m = aonav.OccupancyMap()
    m.insert_point_cloud(np.array([[0.51, 0.01, 0.51], [1.01, 0.01, 0.51]]), (0.01, 0.01, 0.51))
    assert m.clear_cylinder((0.5, 0.0, 0.0), 0.1, 0.1, 1.5) == 1
    assert m.query([0.51, 0.01, 0.51]) == 0 and m.query([1.01, 0.01, 0.51]) == 1


def test_insert_observation_clears_the_robots_own_cylinder_when_given_the_robot():
    depth, _ = floor_and_wall_depth(64, 64)
    # A spurious return 3 cm in front of the camera: its voxel lies wholly inside the robot (one 5 cm
    # out would reach past the 0.1 m radius, and only voxels wholly inside are cleared).
    depth[30:34, 30:34] = 0.03
    agent = aonav.AgentPose((0.0, 0.0, 0.0), 0.0)
    obs = aonav.Observation({"front": depth}, agent)
    spurious = [0.03, 0.0, 1.25]
    kept = aonav.OccupancyMap()
    kept.insert_observation(obs)
    assert kept.query(spurious) == 1
    cleared = aonav.OccupancyMap()
    cleared.insert_observation(obs, robot=aonav.RobotShape())
    assert cleared.query(spurious) == 0 and cleared.query([2.025, -0.5, 1.25]) == 1  # the wall beside the patch stays


# --- validation ----------------------------------------------------------------------------

def test_a_path_through_the_wall_collides_where_it_reaches_the_wall(wall_map):
    v = aonav.PathValidator(wall_map)
    verdict = v.check(np.array([[1.4, 0.0, 0.0], [1.6, 0.0, 0.0], [2.4, 0.0, 0.0]]))
    assert not verdict.collision_free and not verdict
    assert verdict.first_blocked == 1
    s = verdict.segments[1]
    assert s.index == 1 and s.status == "collision"
    # The robot (radius 0.1 + 1 mm contact margin) touches the wall's face at x = 2.0.
    assert s.first_hit[0] == pytest.approx(2.0 - 0.101, abs=0.011)
    d = verdict.to_dict()
    assert d["segments"][1]["status"] == "collision" and d["first_blocked_segment"] == 1
    assert v.check_segment([1.6, 0.0, 0.0], [2.4, 0.0, 0.0]).status == "collision"
    assert not v.is_segment_free([1.6, 0.0, 0.0], [2.4, 0.0, 0.0])
    assert v.free_fraction([1.6, 0.0, 0.0], [2.4, 0.0, 0.0]) == pytest.approx((2.0 - 0.101 - 1.6) / 0.8, abs=0.02)


def test_space_never_observed_is_unknown_under_the_occupied_policy(wall_map):
    v = aonav.PathValidator(wall_map, unknown="occupied")
    assert v.check_segment([3.0, 0.0, 0.0], [3.5, 0.0, 0.0]).status == "unknown"
    assert not v.is_point_free([3.0, 0.0, 0.0])
    free = v.with_params(unknown="free", floor_check=False)
    assert free.params.unknown == "free" and free.check_segment([3.0, 0.0, 0.0], [3.5, 0.0, 0.0]).status == "free"


def test_validator_checks_the_map_as_it_was_when_made():
    m = aonav.OccupancyMap()
    m.insert_point_cloud(np.array([[3.0, 3.0, 0.5]]), (3.0, 2.0, 0.5))
    v = aonav.PathValidator(m, unknown="free", floor_check=False)
    assert v.is_segment_free([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    m.insert_point_cloud(np.array([[0.5, 0.0, 0.5]]), (0.0, -1.0, 0.5))
    assert v.is_segment_free([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert not aonav.PathValidator(m, unknown="free", floor_check=False).is_segment_free([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])


def test_validator_keywords_reach_the_robot_and_the_viewpoint(wall_map):
    v = aonav.PathValidator(wall_map, radius=0.3, padding=0.05, viewpoint=(0.0, 0.0, 0.0, 0.5))
    assert v.params.robot.radius == 0.3 and v.params.robot.padding == 0.05
    assert v.params.viewpoint == (0.0, 0.0, 0.0, 0.5)
    assert "blind region" in v.policy and "yaw 0.5 rad" in v.policy


# --- repair (an independent oracle: distance to the pillar's box) --------------------------

def _pillar_map():
    """Observed floor (occupied voxels just below z = 0) over x in [0, 4], y in [-2, 2] and a square
    pillar whose voxels fill x, y in [1.85, 2.15] x [-0.15, 0.15] up to 1.6 m, seen from four sides."""
    m = aonav.OccupancyMap()
    xs, ys = np.meshgrid(np.arange(0.0125, 4.0, 0.025), np.arange(-1.9875, 2.0, 0.025))
    floor = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, -0.0125)], axis=1)
    faces = []
    for s in np.arange(-0.1375, 0.15, 0.025):
        for h in np.arange(0.0125, 1.6, 0.025):
            faces += [[1.8625, s, h], [2.1375, s, h], [2.0 + s, -0.1375, h], [2.0 + s, 0.1375, h]]
    cloud = np.vstack([floor, np.array(faces)])
    for origin in ([0.0, 0.0, 1.25], [4.0, 0.0, 1.25], [2.0, 1.9, 1.25], [2.0, -1.9, 1.25]):
        m.insert_point_cloud(cloud, origin)
    return m


def _segment_box_distance(a, b, lo, hi, samples=400):
    t = np.linspace(0.0, 1.0, samples)[:, None]
    p = a[None, :2] + t * (b[None, :2] - a[None, :2])
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.sqrt((d ** 2).sum(axis=1)).min()


def test_repair_goes_around_the_pillar_and_the_detour_clears_it():
    m = _pillar_map()
    # Unknown space is free here: the obstacles are what the oracle knows.
    v = aonav.PathValidator(m, unknown="free")
    path = np.array([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    verdict = v.check(path)
    assert verdict.segments[0].status == "collision"
    result = aonav.PathRepairer(v).repair(path, verdict)
    assert result.status == "repaired" and result.usable
    pts = result.points
    assert np.allclose(pts[0], path[0]) and np.allclose(pts[-1], path[-1])
    assert v.check(pts).collision_free
    lo, hi = np.array([1.85, -0.15]), np.array([2.15, 0.15])
    for a, b in zip(pts[:-1], pts[1:]):
        assert _segment_box_distance(a, b, lo, hi) >= 0.1
    assert result.to_dict()["status"] == "repaired"
    # Without a verdict, the repairer checks the path itself.
    assert aonav.PathRepairer(v).repair(path).status == "repaired"
    with pytest.raises(ValueError, match="verdict"):
        aonav.PathRepairer(v).repair(np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]]), verdict)


def test_a_free_path_is_returned_unchanged():
    v = aonav.PathValidator(_pillar_map(), unknown="free")
    path = np.array([[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]])
    result = aonav.PathRepairer(v, max_iterations=500).repair(path)
    assert result.status == "unchanged" and np.allclose(result.points, path)


# --- control -------------------------------------------------------------------------------

def test_controller_turns_in_15_degree_steps_and_walks_in_quarter_metres():
    c = aonav.Controller()
    ahead = c.plan(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), (0.0, 0.0, 0.0, 0.0))
    assert ahead.actions == ["MOVE_FORWARD"] * 4 and ahead.action_ids.tolist() == [1] * 4
    left = c.plan(np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), aonav.AgentPose((0.0, 0.0, 0.0), 0.0))
    assert left.action_ids.tolist() == [2] * 6 + [1] * 4
    assert left.poses[-1].yaw == pytest.approx(math.pi / 2)
    assert np.allclose(left.poses[-1].p_WB, [0.0, 1.0, 0.0], atol=1e-9)
    right = aonav.Controller(mode="etpnav", stop_at_end=True).plan(np.array([[0.0, 0.0, 0.0], [0.0, -0.5, 0.0]]),
                                                                   (0, 0, 0, 0))
    assert right.actions == ["TURN_RIGHT"] * 6 + ["MOVE_FORWARD"] * 2 + ["STOP"]
    with pytest.raises(ValueError, match=r"path\[1\]"):
        c.plan(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]), (0, 0, 0, 0))
    after = aonav.apply_action((0.0, 0.0, 0.0, 0.0), "MOVE_FORWARD")
    assert np.allclose(after.p_WB, [0.25, 0.0, 0.0])


# --- config --------------------------------------------------------------------------------

def test_config_loads_the_default_sets_keys_and_prints_yaml():
    cfg = aonav.Config()
    assert cfg.repair.time_budget != 0.5
    cfg.set("repair.time_budget=0.5")
    assert cfg.repair.time_budget == 0.5 and "repair.time_budget=0.5" in cfg.sets
    assert "time_budget: 0.5" in cfg.yaml and str(cfg) == cfg.yaml
    with pytest.raises(ValueError, match="repair.no_such_key"):
        cfg.set("repair.no_such_key=1")
    assert cfg.repair.time_budget == 0.5  # a refused set leaves the config as it was
    with pytest.raises(ValueError, match="repair.time_budget"):
        aonav.Config(sets=["repair.time_budget=-1"])
