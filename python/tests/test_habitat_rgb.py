# SPDX-License-Identifier: Apache-2.0
"""RGB through aonav.habitat.SafetyFilter: observation() carries each view's RGB, and propose() runs
ProposalStep on it, so the model is asked about the RGB views with markers drawn on them."""
import numpy as np
import pytest

import aonav
import aonav.habitat as habitat

PNG = b"\x89PNG\r\n\x1a\n"


class Recorder:
    """A stand-in model client: records the low-level requests, answers with the first marker."""

    def __init__(self):
        self.requests = []

    def __call__(self, requests):
        self.requests.extend(requests)
        return ['{"Waypoints": [1], "Paths": [[1]]}' for _ in requests]


@pytest.fixture(scope="module")
def setting(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=64"])
    env = aonav.Environment(scene, params=config.sim, normalize_depth=True, max_depth=10.0)
    obs = env.reset(episodes[0])
    return config, obs, env.agent_state()


def _filter(config):
    return habitat.SafetyFilter(config, hfov=config.sim.hfov, camera_height=config.sim.camera_height)


def test_observation_carries_each_views_rgb(setting):
    config, obs, state = setting
    filt = _filter(config)
    views = {v.direction: v for v in filt.observation(obs, state).views}
    assert sorted(views) == ["back", "front", "left", "right"]
    for view, key in habitat.DEFAULT_RGB_KEYS.items():
        assert np.array_equal(np.asarray(views[view].rgb), obs[key]), view
        assert np.allclose(np.asarray(views[view].X_WC), filt.camera_pose(habitat.agent_pose(state), view))
    no_rgb = {k: v for k, v in obs.items() if not k.startswith("rgb")}
    assert all(v.rgb is None for v in filt.observation(no_rgb, state).views)
    with pytest.raises(ValueError, match="rgb_180"):
        filt.observation({k: v for k, v in obs.items() if k != "rgb_180"}, state, require_rgb=True)


def test_rgba_is_read_as_rgb_and_a_wrong_rgb_is_refused_by_key(setting):
    config, obs, state = setting
    filt = _filter(config)
    rgba = dict(obs)
    rgba["rgb"] = np.dstack([obs["rgb"], np.full(obs["rgb"].shape[:2], 255, np.uint8)])
    front = [v for v in filt.observation(rgba, state).views if v.direction == "front"][0]
    assert np.array_equal(np.asarray(front.rgb), obs["rgb"])
    with pytest.raises(ValueError, match="'rgb_90'.*uint8"):
        filt.observation(dict(obs, rgb_90=obs["rgb_90"].astype(np.float32)), state)
    with pytest.raises(ValueError, match="rgb"):  # ETPNav's 224 x 224 RGB beside 256 x 256 depth: not resized
        filt.observation(dict(obs, rgb=np.zeros((32, 32, 3), np.uint8)), state)
    with pytest.raises(ValueError, match="rgb_keys"):
        habitat.SafetyFilter(config, rgb_keys={"up": "rgb"})


def test_propose_asks_the_model_about_the_rgb_views(setting):
    config, obs, state = setting
    filt = _filter(config)
    model = Recorder()
    step = aonav.ProposalStep(config, low_answer=model)
    with pytest.raises(ValueError, match="observe"):
        filt.propose(step, obs, state, "walk ahead")
    filt.observe(obs, state)
    result = filt.propose(step, obs, state, "walk ahead")
    assert model.requests and all(len(r["images"]) == 1 and r["images"][0].startswith(PNG) for r in model.requests)
    coloured = [r["images"][0] for r in model.requests]
    # The images are drawn on the given RGB: black views give other images.
    model.requests.clear()
    black = dict(obs, **{key: np.zeros_like(obs[key]) for key in habitat.DEFAULT_RGB_KEYS.values()})
    filt.propose(step, black, state, "walk ahead")
    assert [r["images"][0] for r in model.requests] != coloured
    # Positive control of the images: without RGB (allowed explicitly) the model gets no picture
    # (today one empty bytes object per request, from the C++ low-level proposer).
    model.requests.clear()
    filt.propose(step, {k: v for k, v in obs.items() if not k.startswith("rgb")}, state, "walk ahead",
                 require_rgb=False)
    assert model.requests and all(not any(r["images"]) for r in model.requests)
    with pytest.raises(ValueError, match="'rgb'"):
        filt.propose(step, {k: v for k, v in obs.items() if k != "rgb"}, state, "walk ahead")
    # The chosen path's actions are the guard-proven prefix on the filter's map.
    if result.proposal.chosen is not None:
        assert result.guard["used"] and result.guard["guarded_steps"] == len(result.actions)
        assert set(result.actions) <= {0, 1, 2, 3}
    else:
        assert result.actions == [] and result.guard is None


def test_propose_refuses_a_step_of_another_arm(setting):
    config, obs, state = setting
    filt = _filter(config)
    filt.observe(obs, state)
    other = "off" if filt.safety != "off" else "repair"
    with pytest.raises(ValueError, match="step.safety"):
        filt.propose(aonav.ProposalStep(config, safety=other), obs, state, "walk ahead")
