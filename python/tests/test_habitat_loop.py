# SPDX-License-Identifier: Apache-2.0
"""examples/python/habitat_loop.py: a habitat-lab-shaped loop without habitat. Every episode ends (STOP
or the step limit), and every action it ran is accounted for by a consultation of the safety layer:
STOP when the PathAgent said so, TURN_LEFT when nothing was proven, else a prefix of the actions the
execution guard proved. The ctest test aonav_python_habitat_loop."""
import importlib.util
import subprocess
import sys

import numpy as np
import pytest

import aonav
from conftest import SOURCE_DIR

EXAMPLE = SOURCE_DIR / "examples" / "python" / "habitat_loop.py"
STOP, LEFT = aonav.ACTIONS["STOP"], aonav.ACTIONS["TURN_LEFT"]


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("habitat_loop", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _account(record, max_steps):
    """Replays the consultations over the actions run; returns the number of proven motions run."""
    actions, i, proven_run = record["actions"], 0, 0
    for decision in record["decisions"]:
        assert i < len(actions), "a consultation whose actions never ran"
        if decision["stop"]:
            assert actions[i] == STOP
            i += 1
            continue
        proven = [a for a in decision["proven"] if a != STOP]
        if not proven:
            assert actions[i] == LEFT
            i += 1
            continue
        guard = decision["guard"]
        # The guard checked each proven action, and the one it stopped at.
        assert guard["used"] and guard["guarded_steps"] == len(decision["proven"]) + (1 if guard["stopped"] else 0)
        run = actions[i:i + len(proven)]
        cut = len(run) if i + len(proven) <= max_steps else max_steps - i
        assert run[:cut] == proven[:cut], "actions run that the guard did not prove"
        i += cut
        proven_run += cut
    if record["ended"] == "max_steps":
        assert i == max_steps and actions[i:] == [STOP]
    else:
        assert record["ended"] == "STOP" and i == len(actions) and actions[-1] == STOP
    return proven_run


def test_each_episode_ends_and_runs_only_what_the_safety_layer_proved(example):
    max_steps = 30
    records = example.run(episodes=3, max_steps=max_steps, view_size=48, seed=5)
    assert len(records) == 3
    for record in records:
        assert record["ended"] in ("STOP", "max_steps")
        assert 1 <= len(record["actions"]) <= max_steps + 1
        assert len(record["decisions"]) >= 1  # the safety layer was consulted
        assert record["metrics"]["steps"] >= 1
    # Positive control of the accounting: some episode ran guard-proven motions, not only turns.
    assert sum(_account(record, max_steps) for record in records) > 0


def test_the_step_limit_ends_an_episode(example):
    records = example.run(episodes=1, max_steps=2, view_size=48, seed=5)
    assert records[0]["ended"] in ("STOP", "max_steps") and len(records[0]["actions"]) <= 3
    _account(records[0], 2)


def test_the_env_is_habitat_shaped(example, scene, episodes):
    env = example.HabitatLikeEnv(scene, episodes[:1], aonav.SimParams())
    obs = env.reset()
    for suffix in ("", "_90", "_180", "_270"):
        assert obs["rgb" + suffix].dtype == np.uint8 and obs["rgb" + suffix].shape[2] == 3
        depth = obs["depth" + suffix]
        assert depth.dtype == np.float32 and depth.shape[2] == 1 and 0.0 <= depth.min() and depth.max() <= 1.0
    assert obs["instruction"]["text"] == episodes[0].instruction
    state = env.sim.get_agent_state()
    assert state.position.shape == (3,) and hasattr(state.rotation, "w")
    env.step({"action": STOP})
    assert env.episode_over
    with pytest.raises(ValueError, match="episode is over"):
        env.step(1)


def test_the_script_runs(example):
    done = subprocess.run([sys.executable, str(EXAMPLE), "--episodes", "1", "--max-steps", "10", "--view-size", "48"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "safety layer consulted" in done.stdout
    bad = subprocess.run([sys.executable, str(EXAMPLE), "--max-steps", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--max-steps = 0" in bad.stderr
