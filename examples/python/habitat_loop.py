#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""A habitat-lab-shaped agent loop with aonav's safety layer, without habitat installed.

``HabitatLikeEnv`` has the calls a habitat-lab VLN-CE loop uses (``reset()``, ``step(action)``,
``episode_over``, ``current_episode``, ``sim.get_agent_state()``, ``get_metrics()``) and returns
habitat-like observation dicts (``rgb``, ``depth`` normalised to [0, 1] over 0..10 m, ``rgb_90``,
``depth_90``, ... for the left, back and right views, ``instruction``), backed by aonav's own
simulator (``aonav.Environment``). With habitat-lab, replace it by ``habitat.Env`` with the same
sensors; the agent does not change.

The agent takes one Habitat action per ``env.step``. When it has no proven actions left it consults
the safety layer: ``SafetyFilter.observe`` (the depth views into the map) and ``SafetyFilter.propose``
(one AO-Planner decision by aonav's offline proposers on the RGB views, checked and repaired, the
chosen path's actions proven by the execution guard). It executes only that proven prefix; with
nothing safe it turns left and looks again; it stops when the PathAgent says STOP or after
``--max-steps`` actions.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/habitat_loop.py --episodes 1 --max-steps 40
"""
import argparse
import collections

import numpy as np

import aonav
from aonav.habitat import SafetyFilter

STOP, FORWARD, LEFT, RIGHT = (aonav.ACTIONS[name] for name in ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT"))
Quaternion = collections.namedtuple("Quaternion", "x y z w")  # numpy-quaternion's attribute names


class AgentState:
    """habitat_sim.AgentState's two fields: position (y up) and rotation (a quaternion object)."""

    def __init__(self, position, rotation):
        self.position = np.asarray(position, dtype=np.float64)
        self.rotation = Quaternion(*[float(c) for c in rotation])


class _Sim:
    def __init__(self, env):
        self._env = env

    def get_agent_state(self):
        state = self._env.agent_state()
        return AgentState(state["position"], state["rotation"])


class HabitatLikeEnv:
    """habitat.Env's loop interface over aonav.Environment (one scene, a list of episodes in turn)."""

    def __init__(self, scene, episodes, sim_params, max_depth=10.0):
        self._env = aonav.Environment(scene, params=sim_params, normalize_depth=True, min_depth=0.0,
                                      max_depth=max_depth)
        self._episodes = list(episodes)
        self._next = 0
        self.current_episode = None
        self.sim = _Sim(self._env)

    def reset(self):
        if not self._episodes:
            raise ValueError("episodes: none to reset to")
        self.current_episode = self._episodes[self._next % len(self._episodes)]
        self._next += 1
        return self._env.reset(self.current_episode)

    def step(self, action):
        """action: a Habitat id, a name, or habitat-lab's {"action": id}."""
        if isinstance(action, dict):
            action = action["action"]
        if self._env.episode_over:
            raise ValueError("step: the episode is over (call reset)")
        return self._env.step(action)

    @property
    def episode_over(self):
        return self._env.episode_over

    def get_metrics(self):
        return self._env.get_metrics()


class SafeAgent:
    """Acts on the safety layer's proven actions only, one per step."""

    def __init__(self, config):
        self.filter = SafetyFilter(config, hfov=config.sim.hfov, camera_height=config.sim.camera_height,
                                   normalized_depth=True, min_depth=0.0, max_depth=10.0)
        self.step_model = aonav.ProposalStep(config)  # aonav's offline proposers; or low_answer=your model
        self.reset()

    def reset(self):
        self.filter.reset()
        self.queue = []
        self.history = []
        self.decisions = []  # per consultation: {"chosen", "stop", "proven", "guard"}

    def act(self, observations, agent_state):
        """The next Habitat action id."""
        if not self.queue:
            self.filter.observe(observations, agent_state)
            result = self.filter.propose(self.step_model, observations, agent_state,
                                         observations["instruction"]["text"], self.history, len(self.decisions))
            chosen = result.proposal.chosen
            self.decisions.append({"chosen": None if chosen is None else chosen.id,
                                   "stop": result.proposal.choice["stop"], "proven": list(result.actions),
                                   "guard": result.guard})
            if result.proposal.choice["stop"]:
                return STOP
            # Only the guard-proven prefix runs; STOP inside it is left to the PathAgent's own STOP.
            self.queue = [a for a in result.actions if a != STOP]
            if not self.queue:
                self.history.append("turned left: nothing proven safe")
                return LEFT
            self.history.append("moved along candidate %d" % chosen.id)
        return self.queue.pop(0)


def run(episodes=1, max_steps=60, view_size=64, seed=5):
    config = aonav.Config(sets=["sim.view_size=%d" % view_size])
    scene = aonav.Scene.load(config.scene)
    env = HabitatLikeEnv(scene, aonav.generate_episodes(scene, count=episodes, seed=seed, min_geodesic=3.0,
                                                        max_geodesic=8.0), config.sim)
    agent = SafeAgent(config)
    records = []
    for _ in range(episodes):
        observations = env.reset()
        agent.reset()
        actions = []
        ended = None
        while not env.episode_over:
            if len(actions) >= max_steps:
                observations = env.step({"action": STOP})
                actions.append(STOP)
                ended = "max_steps"
                break
            action = agent.act(observations, env.sim.get_agent_state())
            observations = env.step({"action": action})
            actions.append(action)
            if action == STOP:
                ended = "STOP"
        ended = ended or "environment"  # the environment ended the episode itself
        metrics = env.get_metrics()
        records.append({"episode_id": env.current_episode.episode_id, "ended": ended, "actions": actions,
                        "decisions": agent.decisions, "metrics": metrics})
        print("episode %s: ended by %s after %d actions, safety layer consulted %d times; NE %.2f m, SR %.0f, "
              "collisions %d" % (env.current_episode.episode_id, ended, len(actions), len(agent.decisions),
                                 metrics["navigation_error"], metrics["success"], metrics["collisions"]))
    return records


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=60)
    parser.add_argument("--view-size", type=int, default=64)
    args = parser.parse_args()
    for name in ("episodes", "max_steps", "view_size"):
        if getattr(args, name) < 1:
            parser.error("--%s = %d: must be >= 1" % (name.replace("_", "-"), getattr(args, name)))
    run(args.episodes, args.max_steps, args.view_size)


if __name__ == "__main__":
    main()
