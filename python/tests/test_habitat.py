# SPDX-License-Identifier: Apache-2.0
"""aonav.habitat: pure Python, converting Habitat's frame as the C++ side does, fed habitat-shaped
dicts from aonav's own simulator."""
import math
import subprocess
import sys

import numpy as np
import pytest

import aonav
import aonav.habitat as habitat


def test_it_imports_without_habitat():
    code = "import sys, aonav.habitat; assert 'habitat' not in sys.modules and 'habitat_sim' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_frame_conversion_equals_the_cpp_one():
    rng = np.random.default_rng(2)
    for _ in range(50):
        p = rng.uniform(-10, 10, 3)
        assert np.array_equal(habitat.y_up_to_z_up(p), aonav.y_up_to_z_up(p))
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert habitat.rotation_to_yaw(q) == pytest.approx(aonav.habitat_rotation_to_yaw(q), abs=1e-12)


def test_quaternion_objects_with_xyzw_attributes_are_read():
    class Quaternion:  # numpy-quaternion / Magnum-like
        def __init__(self, w, x, y, z):
            self.w, self.x, self.y, self.z = w, x, y, z

    yaw = 0.7
    x, y, z, w = aonav.yaw_to_habitat_rotation(yaw)
    assert habitat.rotation_to_yaw(Quaternion(w, x, y, z)) == pytest.approx(yaw)
    state = {"position": [1.0, 0.2, -3.0], "rotation": [x, y, z, w]}
    pose = habitat.agent_pose(state)
    assert np.allclose(pose.p_WB, [1.0, 3.0, 0.2]) and pose.yaw == pytest.approx(yaw)
    with pytest.raises(ValueError, match="rotation"):
        habitat.agent_pose({"position": [0, 0, 0], "rotation": [0, 0, 0, 0]})
    with pytest.raises(ValueError, match="position"):
        habitat.agent_pose({"rotation": [0, 0, 0, 1]})


def test_the_map_from_habitat_dicts_equals_the_map_from_the_simulators_views(scene, episodes, tmp_path):
    config = aonav.Config(sets=["sim.view_size=64"])
    env = aonav.Environment(scene, params=config.sim)
    obs = env.reset(episodes[0])
    state = env.agent_state()
    filt = habitat.SafetyFilter(config, normalized_depth=False, hfov=config.sim.hfov,
                                camera_height=config.sim.camera_height, clear_footprint=False)
    filt.observe(obs, state)
    direct = aonav.OccupancyMap(config.map)
    direct.insert_views([(v.depth, v.camera, v.X_WC) for v in env.observation.views])
    filt.map.save(str(tmp_path / "habitat.bt"))
    direct.save(str(tmp_path / "direct.bt"))
    assert (tmp_path / "habitat.bt").read_bytes() == (tmp_path / "direct.bt").read_bytes()
    # The adapter's cameras are the simulator's.
    pose = habitat.agent_pose(state)
    assert np.allclose(pose.p_WB, env.pose.p_WB, atol=1e-9)
    for view in env.observation.views:
        assert np.allclose(filt.camera_pose(pose, view.direction), view.X_WC, atol=1e-9)


def _floor_pixels(depth_hw1, camera_height):
    """Bottom-centre pixels of a view whose depth is the floor's, for a path straight ahead."""
    h, w = depth_hw1.shape[:2]
    return [(w / 2, h - 1 - 2 * i) for i in range(1, 4)]


def test_filter_gives_safe_paths_and_actions_on_normalized_habitat_depth(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=128"])
    env = aonav.Environment(scene, params=config.sim, normalize_depth=True, max_depth=10.0)
    filt = habitat.SafetyFilter(config, hfov=config.sim.hfov, camera_height=config.sim.camera_height)
    for episode in episodes:
        obs = env.reset(episode)
        state = env.agent_state()
        filt.reset()
        filt.observe(obs, state)
        pixel_paths = {view: [_floor_pixels(obs[key], 1.25)] for view, key in habitat.DEFAULT_DEPTH_KEYS.items()}
        pixel_paths["front"].append([(0, 0)])  # the top-left corner: a wall or the ceiling, never the floor
        result = filt.filter(obs, state, pixel_paths)
        assert len(result.paths) == 5
        agent = habitat.agent_pose(state)
        for p in result.paths:
            if p.raw is not None:
                assert np.allclose(p.raw[0], agent.p_WB)
                # Each pixel's point lies on its camera's ray through that pixel.
                X_WC = filt.camera_pose(agent, p.view)
                camera = filt.camera(obs, p.view)
                for (u, v), q in zip(p.pixels, p.raw[1:]):
                    p_C = X_WC[:3, :3].T @ (q - X_WC[:3, 3])
                    assert camera.project(p_C) == pytest.approx((u, v), abs=1e-6)
            if p.usable:
                assert p.safety in ("free", "repaired")
                validator = filt.validator(agent, obs["depth"].shape[:2])
                assert validator.check(p.path).collision_free
        corner = result.paths[1]
        assert corner.view == "front"
        if corner.usable:
            assert corner.path[-1][2] - agent.p_WB[2] < 0.2
        if result.chosen is not None:
            assert result.actions == filt.actions(result.chosen.path, state)
            assert set(result.actions) <= {0, 1, 2, 3}
        else:
            assert result.actions == []


def test_depth_conversion_follows_habitats_normalization():
    filt = habitat.SafetyFilter(normalized_depth=True, min_depth=0.5, max_depth=5.0)
    obs = {"depth": np.array([[[0.0], [0.5], [1.0]]], dtype=np.float32)}
    d = filt.depth_metres(obs, "front")
    assert d[0, 0] == pytest.approx(0.5) and d[0, 1] == pytest.approx(2.75) and math.isinf(d[0, 2])
    with pytest.raises(ValueError, match="depth_90"):
        filt.depth_metres(obs, "left")
    with pytest.raises(ValueError, match="float depth"):
        filt.depth_metres({"depth": np.zeros((4, 4), np.uint8)}, "front")
    with pytest.raises(ValueError, match="unknown view"):
        habitat.SafetyFilter(depth_keys={"up": "depth"})
