# SPDX-License-Identifier: Apache-2.0
"""aonav.observation_from_12_views: ETPNav's 12 views (30 deg apart) as the four-view Observation.

The oracle is aonav's own renderer: the front view of the agent turned by +30 k deg (counterclockwise,
Habitat's sensor depth_<30k>) is view k; every third one must equal the renderer's front, left, back
and right views of the unturned agent."""
import math

import numpy as np
import pytest

import aonav

VIEW_SIZE = 48


@pytest.fixture(scope="module")
def twelve(scene):
    """12 views counterclockwise (Habitat's sensor order) and the 4-view rendering, at 3 seeded poses."""
    params = aonav.SimParams()
    params.view_size = VIEW_SIZE
    params.floor_cameras = False
    cases = []
    for seed in (3, 8, 21):
        pose = scene.random_agent_pose(seed=seed)
        depth, rgb = [], []
        for k in range(12):
            turned = aonav.AgentPose(pose.p_WB, pose.yaw + k * math.pi / 6)
            front = [v for v in scene.render(turned, params).views if v.direction == "front"][0]
            depth.append(np.array(front.depth))
            rgb.append(np.array(front.rgb))
        cases.append((pose, depth, rgb, scene.render(pose, params)))
    return cases


def _by_direction(obs):
    return {v.direction: v for v in obs.views}


def _assert_same_views(got, expected):
    got, expected = _by_direction(got), _by_direction(expected)
    assert sorted(got) == sorted(expected) == ["back", "front", "left", "right"]
    for name in expected:
        assert np.allclose(got[name].X_WC, expected[name].X_WC, atol=1e-9), name
        a, b = np.asarray(got[name].depth), np.asarray(expected[name].depth)
        same = np.isclose(a, b, atol=1e-3) | (np.isinf(a) & np.isinf(b))
        assert same.mean() > 0.99, "%s: %.3f of the pixels agree" % (name, same.mean())
        if expected[name].rgb is not None and got[name].rgb is not None:
            assert (np.asarray(got[name].rgb) == np.asarray(expected[name].rgb)).all(axis=2).mean() > 0.99, name


def test_the_views_differ_so_a_swap_would_show(twelve):
    # Positive control of the comparison: left and right (and front and back) are different images.
    for _, depth, _, _ in twelve:
        assert not np.allclose(depth[3], depth[9], atol=1e-3, equal_nan=True)
        assert not np.allclose(depth[0], depth[6], atol=1e-3, equal_nan=True)


def test_habitat_sensor_order_takes_views_0_3_6_9_as_front_left_back_right(twelve):
    for pose, depth, rgb, rendered in twelve:
        obs = aonav.observation_from_12_views(depth, pose, order="counterclockwise", rgb=rgb)
        _assert_same_views(obs, rendered)
        assert obs.agent.yaw == pytest.approx(pose.yaw)


def test_the_waypoint_predictors_clockwise_stack_takes_views_0_9_6_3(twelve):
    for pose, depth, rgb, rendered in twelve:
        stack = [depth[(12 - i) % 12] for i in range(12)]  # ETPNav: ra_count = (12 - a_count) % 12
        stack_rgb = [rgb[(12 - i) % 12] for i in range(12)]
        obs = aonav.observation_from_12_views(np.stack(stack), pose, order="clockwise", rgb=stack_rgb,
                                              headings_deg=[(-30 * i) % 360 for i in range(12)])
        _assert_same_views(obs, rendered)
        # The wrong order is not silently right: its "left" is the real right view.
        swapped = _by_direction(aonav.observation_from_12_views(stack, pose, order="counterclockwise"))
        real = _by_direction(rendered)
        assert np.allclose(np.asarray(swapped["left"].depth), np.asarray(real["right"].depth), atol=1e-3)
        assert not np.allclose(np.asarray(swapped["left"].depth), np.asarray(real["left"].depth), atol=1e-3)


def test_a_habitat_dict_with_etpnavs_sensor_keys_is_read_counterclockwise(twelve):
    pose, depth, rgb, rendered = twelve[0]
    observations = {"depth": depth[0][:, :, None], "rgb": rgb[0]}
    for k in range(1, 12):
        observations["depth_%d" % (30 * k)] = depth[k][:, :, None]
        observations["rgb_%d.0" % (30 * k)] = rgb[k]  # the forks' "rgb_30.0" spelling
    views = aonav.etpnav_views(observations)
    assert all(np.array_equal(v[:, :, 0], d) for v, d in zip(views, depth))
    obs = aonav.observation_from_12_views(views, pose, order="counterclockwise",
                                          rgb=aonav.etpnav_views(observations, "rgb"))
    _assert_same_views(obs, rendered)
    del observations["depth_210"]
    with pytest.raises(ValueError, match="depth_210"):
        aonav.etpnav_views(observations)


def test_normalised_depth_is_converted_and_a_clipped_one_is_no_return():
    views = [np.full((8, 8, 1), 0.25, np.float32) for _ in range(12)]
    views[0][0, 0, 0] = 1.0
    obs = aonav.observation_from_12_views(views, (0, 0, 0, 0), order="clockwise", depth_range=(0.5, 4.5))
    front = np.asarray(_by_direction(obs)["front"].depth)
    assert front[1, 1] == pytest.approx(1.5) and math.isinf(front[0, 0])
    with pytest.raises(ValueError, match="depth_range"):
        aonav.observation_from_12_views(views, (0, 0, 0, 0), order="clockwise", depth_range=(2.0, 1.0))


def test_refusals_name_what_is_wrong():
    views = [np.ones((8, 8), np.float32)] * 12
    agent = (0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="order = None"):
        aonav.observation_from_12_views(views, agent, order=None)
    with pytest.raises(TypeError):
        aonav.observation_from_12_views(views, agent)  # no default order: a guess could swap left and right
    with pytest.raises(ValueError, match="hfov = 1.0471"):
        aonav.observation_from_12_views(views, agent, order="clockwise", hfov=math.pi / 3)
    with pytest.raises(ValueError, match="expected 12 views .* got 4"):
        aonav.observation_from_12_views(views[:4], agent, order="clockwise")
    with pytest.raises(ValueError, match="dict"):
        aonav.observation_from_12_views({"front": views[0]}, agent, order="clockwise")
    with pytest.raises(ValueError, match=r"headings_deg\[1\] = 30: the clockwise order has 330 deg"):
        aonav.observation_from_12_views(views, agent, order="clockwise", headings_deg=[30 * k for k in range(12)])
    with pytest.raises(ValueError, match="expected 12 headings"):
        aonav.observation_from_12_views(views, agent, order="clockwise", headings_deg=[0, 330])
    with pytest.raises(ValueError, match="rgb: expected 12 views"):
        aonav.observation_from_12_views(views, agent, order="clockwise", rgb=[np.zeros((8, 8, 3), np.uint8)])
    with pytest.raises(ValueError, match="rgb"):  # the C++ Observation refuses an RGB of another size
        aonav.observation_from_12_views(views, agent, order="clockwise", rgb=[np.zeros((4, 4, 3), np.uint8)] * 12)
    # A Habitat agent state (y up) is converted as aonav.habitat does.
    obs = aonav.observation_from_12_views(views, {"position": [1.0, 0.2, -3.0], "rotation": [0, 0, 0, 1]},
                                          order="counterclockwise",
                                          headings_deg=[30 * k - 360 * (k > 6) for k in range(12)])
    assert np.allclose(obs.agent.p_WB, [1.0, 3.0, 0.2])
