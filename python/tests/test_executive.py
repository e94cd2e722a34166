# SPDX-License-Identifier: Apache-2.0
"""ProposalStep with aonav's offline providers and with answers from Python; episodes from Python."""
import json
import re

import numpy as np
import pytest

import aonav


def _observe(env, episode, config):
    env.reset(episode)
    m = aonav.OccupancyMap(config.map)
    m.insert_observation(env.observation, robot=config.validator.robot)
    return m


def test_an_episode_runs_from_python_with_the_offline_proposers(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=96"])
    assert config.low_provider == "heuristic"
    env = aonav.Environment(scene, params=config.sim)
    episode = episodes[0]
    m = _observe(env, episode, config)
    step = aonav.ProposalStep(config)
    controller = aonav.Controller(config.control)
    executed = 0
    history = []
    for decision in range(4):
        result = step.run(env.observation, m, episode.instruction, history, decision)
        assert len(result.views) == 4
        for c in result.candidates:
            # The repair arm offers only what the validator passed (free) or re-checked (repaired, or
            # the proven prefix of a failed repair: the receding horizon).
            if c.usable:
                assert c.safety in ("free", "repaired", "proven prefix")
                assert c.raw_verdict.collision_free or (
                    c.repair.status in ("repaired", "failed") and c.repair.verdict.collision_free
                    and (c.repair.status == "repaired" or c.safety == "proven prefix"))
        chosen = result.chosen
        if chosen is None and result.choice["no_safe_candidate"]:
            for _ in range(3):  # recover as the executive does: turn and look again
                env.step("TURN_LEFT")
                executed += 1
                m.insert_observation(env.observation, robot=config.validator.robot)
            continue
        if chosen is None:
            break
        assert chosen.usable
        plan = controller.plan(chosen.path, env.pose)
        for action in plan.action_ids:
            env.step(int(action))
            executed += 1
            m.insert_observation(env.observation, robot=config.validator.robot)
            if env.episode_over:
                break
        history.append("decision %d: candidate %d" % (decision, chosen.id))
        if env.episode_over:
            break
    trajectory = env.trajectory
    assert executed > 0 and trajectory.steps == executed
    metrics = env.get_metrics()
    steps = np.diff(trajectory.positions, axis=0)
    assert metrics["path_length"] == pytest.approx(np.linalg.norm(steps, axis=1).sum(), rel=1e-9, abs=1e-9)
    assert metrics["steps"] == executed


def test_run_episode_runs_the_whole_tree(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=64", "executive.max_decisions=2"])
    outcome = aonav.run_episode(episodes[1], scene, config)
    assert outcome["episode_id"] == episodes[1].episode_id
    assert 1 <= outcome["stats"]["decisions"] <= 3
    assert outcome["metrics"]["steps"] == outcome["trajectory"].steps


def _ids(user_text):
    found = re.search(r"Markers on the floor in this view: ([0-9, ]+)\.", user_text)
    return [int(x) for x in found.group(1).split(",")] if found else []


def test_proposal_step_takes_the_models_answers_from_python(scene, episodes):
    # The off arm: every candidate reaches the PathAgent (the safety layer may leave none usable at an
    # episode's first decision, and then the PathAgent is not asked).
    config = aonav.Config(sets=["sim.view_size=128", "safety.mode=off"])
    env = aonav.Environment(scene, params=config.sim)
    m = _observe(env, episodes[0], config)
    low_calls = []

    def low(requests):
        answers = []
        for r in requests:
            low_calls.append(r)
            ids = _ids(r["user"])
            answers.append(json.dumps({"Waypoints": [ids[-1]], "Paths": [[ids[0], ids[-1]]]}))
        return answers

    def high(requests):
        assert len(requests) == 1
        return ['{"Thought": "t", "New Planning": "p", "Action": "Stop"}']

    result = aonav.ProposalStep(config, low_answer=low, high_answer=high).run(env.observation, m, "go")
    assert low_calls, "no view had markers"
    for r in low_calls:
        assert r["tag"].startswith("low:") and r["images"][0][:4] == b"\x89PNG"
    # Each candidate is the chain we answered: foot point 0, then the first and the last marker.
    by_view = {r["tag"][4:]: _ids(r["user"]) for r in low_calls}
    assert len(result.candidates) == len(low_calls)
    for c in result.candidates:
        ids = by_view[c.view]
        assert c.markers == [0, ids[0], ids[-1]]
    assert result.choice["stop"] and result.chosen is None


def test_a_failing_python_model_fails_closed(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=128"])
    env = aonav.Environment(scene, params=config.sim)
    m = _observe(env, episodes[0], config)

    def broken(requests):
        raise RuntimeError("model down")

    result = aonav.ProposalStep(config, low_answer=broken).run(env.observation, m, "go")
    assert result.candidates == [] and result.chosen is None
    assert result.llm_failed and any("model down" in e for e in result.llm_errors)


def test_proposal_step_safety_modes(scene, episodes):
    config = aonav.Config(sets=["sim.view_size=96"])
    env = aonav.Environment(scene, params=config.sim)
    m = _observe(env, episodes[2], config)
    off = aonav.ProposalStep(config, safety="off").run(env.observation, m, episodes[2].instruction)
    check = aonav.ProposalStep(config, safety="check").run(env.observation, m, episodes[2].instruction)
    assert off.candidates and all(c.usable and c.safety == "unchecked" for c in off.candidates)
    for c in check.candidates:
        assert c.usable == c.raw_verdict.collision_free
    with pytest.raises(ValueError):
        aonav.ProposalStep(config, safety="sometimes")


def test_the_oracle_arm_is_refused_outside_aonav_run_and_the_new_settings_are_exposed():
    config = aonav.Config(sets=["sim.view_size=96"])
    with pytest.raises(ValueError, match="oracle"):
        aonav.ProposalStep(config, safety="oracle")
    assert aonav.OccupancyMapParams().subvoxel_evidence is False  # opt-in
    assert aonav.OccupancyMapParams().evidence_noise == pytest.approx(0.005)
    assert aonav.RepairParams().prefix_min_length == pytest.approx(0.5)
