# SPDX-License-Identifier: Apache-2.0
"""The simulator from Python: scenes, the environment's habitat-like dicts, episodes, metrics."""
import math

import numpy as np
import pytest

import aonav


def test_scene_answers_geodesics_and_surfaces(scene):
    assert scene.id == "builtin:1"
    pose = scene.random_agent_pose(seed=5)
    assert scene.is_navigable(pose.p_WB)
    assert scene.geodesic_distance(pose.p_WB, pose.p_WB) == pytest.approx(0.0, abs=1e-6)
    other = scene.random_agent_pose(seed=6).p_WB
    path = scene.shortest_path(pose.p_WB, other)
    # A geodesic is at least the straight line and equals the length of its own corners.
    assert scene.geodesic_distance(pose.p_WB, other) >= np.linalg.norm(other[:2] - pose.p_WB[:2]) - 1e-6
    assert aonav.path_length(path) == pytest.approx(scene.geodesic_distance(pose.p_WB, other), rel=1e-3, abs=1e-3)


def test_environment_returns_habitat_shaped_views_of_the_cpp_buffers(scene, episodes):
    env = aonav.Environment(scene, view_size=64)
    obs = env.reset(episodes[0])
    for suffix in ("", "_90", "_180", "_270"):
        assert obs["depth" + suffix].shape == (64, 64, 1) and obs["depth" + suffix].dtype == np.float32
        assert obs["rgb" + suffix].shape == (64, 64, 3) and obs["rgb" + suffix].dtype == np.uint8
        assert not obs["depth" + suffix].flags.writeable
    assert obs["instruction"]["text"] == episodes[0].instruction
    # The dict's arrays are the Observation's buffers, not copies.
    front = env.observation.views[0]
    assert front.direction == "front"
    assert np.shares_memory(front.depth, obs["depth"])
    assert np.array_equal(front.depth, obs["depth"][:, :, 0])
    state = env.agent_state()
    assert np.allclose(aonav.y_up_to_z_up(state["position"]), env.pose.p_WB)
    assert aonav.habitat_rotation_to_yaw(state["rotation"]) == pytest.approx(env.pose.yaw)


def test_environment_steps_move_a_quarter_metre_and_turn_15_degrees(scene, episodes):
    env = aonav.Environment(scene, view_size=32)
    env.reset(episodes[0])
    yaw = env.pose.yaw
    env.step("TURN_LEFT")
    assert aonav.wrap_to_pi(env.pose.yaw - yaw) == pytest.approx(math.radians(15))
    before = env.pose.p_WB
    env.step(1)
    moved = np.linalg.norm(env.pose.p_WB[:2] - before[:2])
    assert moved <= 0.25 + 1e-6
    if not env.collided:
        assert moved == pytest.approx(0.25, abs=1e-3)
    env.step(0)
    assert env.episode_over and env.trajectory.called_stop and env.trajectory.steps == 3
    with pytest.raises(ValueError, match="action"):
        env.step(7)


def test_normalized_depth_is_habitats_clip_and_scale(scene, episodes):
    metres = aonav.Environment(scene, view_size=32).reset(episodes[0])["depth"]
    normalized = aonav.Environment(scene, view_size=32, normalize_depth=True, max_depth=5.0).reset(episodes[0])["depth"]
    expected = np.clip(np.nan_to_num(metres, posinf=5.0), 0.0, 5.0) / 5.0
    assert np.allclose(normalized, expected, atol=1e-6)


def test_episodes_round_trip_through_habitats_y_up_file(episodes, tmp_path):
    filename = str(tmp_path / "val.json.gz")
    aonav.write_episodes(episodes, filename)
    back = aonav.read_episodes(filename)
    assert [e.episode_id for e in back] == [e.episode_id for e in episodes]
    for a, b in zip(episodes, back):
        assert np.allclose(a.start.p_WB, b.start.p_WB, atol=1e-9)
        assert aonav.wrap_to_pi(a.start.yaw - b.start.yaw) == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(a.goals[0].position, b.goals[0].position)
        assert b.instruction == a.instruction
    with pytest.raises(ValueError, match="missing.json"):
        aonav.read_episodes(str(tmp_path / "missing.json"))


def test_yaw_and_habitat_quaternions_agree_with_the_definition():
    # Habitat's yaw 0 faces -z (y up), which is +y in W: yaw pi/2.
    assert aonav.habitat_rotation_to_yaw([0.0, 0.0, 0.0, 1.0]) == pytest.approx(math.pi / 2)
    for yaw in np.linspace(-3.0, 3.0, 13):
        assert aonav.wrap_to_pi(aonav.habitat_rotation_to_yaw(aonav.yaw_to_habitat_rotation(yaw)) - yaw) == \
            pytest.approx(0.0, abs=1e-12)


def test_metrics_of_a_straight_walk_to_the_goal_are_perfect():
    e = aonav.Episode()
    e.episode_id = "1"
    e.start = aonav.AgentPose((0.0, 0.0, 0.0), 0.0)
    e.goals = [aonav.EpisodeGoal((4.0, 0.0, 0.0), 3.0)]
    e.reference_path = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    t = aonav.Trajectory()
    t.positions = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    t.called_stop = True
    t.steps = 2
    m = aonav.compute_metrics(e, t)
    assert m["navigation_error"] == pytest.approx(0.0) and m["success"] == 1.0 and m["spl"] == pytest.approx(1.0)
    assert m["path_length"] == pytest.approx(4.0)
    # DTW of [0, 2, 4] against [0, 4]: 0 + min(2, 2) + 0 = 2; nDTW = exp(-2 / (2 * 3)).
    assert m["ndtw"] == pytest.approx(math.exp(-2.0 / 6.0))
    t.called_stop = False
    t.positions = np.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    m = aonav.compute_metrics(e, t)
    assert m["success"] == 0.0 and m["navigation_error"] == pytest.approx(5.0) and m["oracle_success"] == 0.0
    mean = aonav.average_metrics([aonav.compute_metrics(e, t), aonav.compute_metrics(e, t)])
    assert mean["navigation_error"] == pytest.approx(5.0)
    assert aonav.dtw(np.zeros((1, 3)), np.array([[3.0, 4.0, 0.0]])) == pytest.approx(5.0)


def test_environment_metrics_use_the_navmesh(scene, episodes):
    env = aonav.Environment(scene, view_size=32)
    env.reset(episodes[0])
    env.step("STOP")
    m = env.get_metrics()
    goal = episodes[0].goals[0].position
    assert m["navigation_error"] == pytest.approx(scene.geodesic_distance(env.pose.p_WB, goal), rel=1e-6)
    assert m["path_length"] == 0.0 and m["steps"] == 1


def test_floor_cameras_reach_the_map_but_never_the_proposers_views(scene):
    """Issue 23: floor cameras (a depth sensor tilted 45 deg down, as a Habitat sensor with
    orientation [-pi/4, 0, 0]) are map views only; the map then holds the floor the level views
    cannot see (within 1.25 m of the foot), given by the simulator or rebuilt from numpy."""
    pose = scene.random_agent_pose(seed=3)
    level = scene.render(pose, aonav.SimParams(view_size=64, floor_cameras=False))
    floor = scene.render(pose, aonav.SimParams(view_size=64, floor_camera_size=48))
    assert aonav.SimParams().floor_cameras, "on by default, as config sim.floor_cameras"
    assert len(level.map_views) == 0 and len(floor.map_views) == 4
    assert [v.direction for v in floor.map_views] == ["front", "left", "back", "right"]
    assert floor.map_views[0].rgb is None and floor.map_views[0].depth.shape == (48, 48)
    for a, b in zip(level.views, floor.views):
        np.testing.assert_array_equal(a.depth, b.depth)
    rebuilt = aonav.Observation({v.direction: v.depth for v in floor.views}, pose,
                                floor_depth={v.direction: v.depth for v in floor.map_views})
    for a, b in zip(rebuilt.map_views, floor.map_views):
        np.testing.assert_allclose(a.X_WC, b.X_WC, atol=1e-12)
    seen_level, seen_floor = aonav.OccupancyMap(), aonav.OccupancyMap()
    seen_level.insert_observation(level)
    seen_floor.insert_observation(rebuilt)
    foot = np.asarray(pose.p_WB)
    # The floor's voxel and the one above it (the floor lies at a voxel face), 0.5 m around the foot.
    angles = np.linspace(0, 2 * math.pi, 12, endpoint=False)
    ring = np.array([foot + [0.5 * math.cos(a), 0.5 * math.sin(a), dz] for a in angles for dz in (-0.025, 0.025)])

    def observed(m):
        return (m.query(ring).reshape(12, 2) != -1).any(axis=1)

    assert not observed(seen_level).any(), "the level views never see the floor 0.5 m away"
    assert observed(seen_floor).sum() >= 10, seen_floor.query(ring)
    with pytest.raises(ValueError, match="floor_pitch_deg"):
        aonav.Observation({"front": floor.views[0].depth}, pose, floor_depth={"front": floor.map_views[0].depth},
                          floor_pitch_deg=0.0)
    with pytest.raises(ValueError, match="down"):
        aonav.Observation({"front": floor.views[0].depth}, pose, floor_depth={"down": floor.map_views[0].depth})


# Issue 27 item 4: the Python API's bounds are the CLI's, and a NaN point is an error, not a NaN metric.
def test_scene_load_refuses_a_thread_count_outside_the_clis_bound():
    for threads in (0, -1, 65, 100000):
        with pytest.raises(ValueError, match=r"threads = %d: must be in \[1, 64\]" % threads):
            aonav.Scene.load("builtin:1", threads=threads)


def test_dtw_refuses_a_table_over_its_bound_at_once():
    a = np.zeros((40000, 3))
    with pytest.raises(ValueError, match=r"a has 40000 points and b 40000: more than 10\^9 pairs"):
        aonav.dtw(a, a)  # 1.6 x 10^9 pairs: about ten seconds before the bound
    with pytest.raises(ValueError, match=r"trajectory.positions has 40000 points and reference 40000"):
        e = aonav.Episode()
        e.goals = [aonav.EpisodeGoal((4.0, 0.0, 0.0), 3.0)]
        t = aonav.Trajectory()
        t.positions = a
        aonav.compute_metrics(e, t, reference=a)
    assert aonav.dtw(np.zeros((10000, 3)), np.zeros((10000, 3))) == 0.0  # 10^8 pairs: within it


def test_nan_or_infinite_points_are_a_value_error_naming_the_point():
    e = aonav.Episode()
    e.episode_id = "1"
    e.goals = [aonav.EpisodeGoal((4.0, 0.0, 0.0), 3.0)]
    e.reference_path = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    t = aonav.Trajectory()
    with pytest.raises(ValueError, match=r"positions\[1\] = \(nan, 0, 0\): not a finite point"):
        t.positions = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    t.positions = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"reference\[0\]"):
        aonav.compute_metrics(e, t, reference=np.array([[np.inf, 0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"a\[0\]"):
        aonav.dtw(np.array([[np.nan, 0.0, 0.0]]), np.zeros((1, 3)))
    lost = aonav.Episode()
    lost.goals = [aonav.EpisodeGoal((np.nan, 0.0, 0.0), 3.0)]
    with pytest.raises(ValueError, match="a goal's position or radius is not finite"):
        aonav.compute_metrics(lost, t, reference=np.zeros((1, 3)))
    with pytest.raises(ValueError, match="success_distance"):
        aonav.compute_metrics(e, t, success_distance=float("nan"))
    assert math.isfinite(aonav.compute_metrics(e, t)["ndtw"])


def test_validator_params_for_a_floor_camera_observation_shrink_the_blind_region(scene):
    """Issue 23: the map a floor-camera observation built is judged with the blind region of all its
    cameras: validator_params_for sets the viewpoint and camera_steepest_deg; a path through the near
    floor the map never saw is then unknown instead of assumed."""
    pose = scene.random_agent_pose(seed=3)
    obs = scene.render(pose, aonav.SimParams(view_size=64, floor_camera_size=48))
    params = aonav.validator_params_for(aonav.ValidatorParams(), obs)
    assert params.camera_steepest_deg == pytest.approx(45.0 + math.degrees(math.atan(23.5 / 24.0)))
    assert params.viewpoint[:3] == pytest.approx(tuple(pose.p_WB))
    level = scene.render(pose, aonav.SimParams(view_size=64, floor_cameras=False))
    assert aonav.validator_params_for(aonav.ValidatorParams(), level).camera_steepest_deg is None
    # The level views' map judged with the floor cameras' region: the near floor is not blind any more.
    seen = aonav.OccupancyMap()
    seen.insert_observation(level)
    foot = np.asarray(pose.p_WB)
    near = np.array([foot, foot + [0.3, 0.0, 0.0]])
    assert aonav.PathValidator(seen, aonav.validator_params_for(aonav.ValidatorParams(), level)).check(near).segments[0].status != "unknown"
    strict = aonav.PathValidator(seen, params)
    assert strict.check(near).segments[0].status == "unknown"
