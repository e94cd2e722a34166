#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""An agent loop in the shape of AO-Planner's, with aonav as the safety layer. Runs offline.

Each decision: observe (aonav's simulator, habitat-like dicts), update the OccupancyMap, ask a model
for paths (aonav's offline heuristic proposer, or --model fake: a Python function standing in for
your own model client, answering from the prompt aonav rendered), let aonav check and repair them
(ProposalStep in the repair arm), then act on the chosen path with VLN-CE actions: only the prefix
the execution guard proves on the map (each FORWARD's sweep from the pose the controller really
reaches, each TURN in place); where it stops, turn and look again.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/safety_filter.py --episodes 1
"""
import argparse
import json
import re

import aonav


def fake_model(requests):
    """A stand-in for the user's own LLM client: one answer text per request. Low-level prompts
    list the floor markers; this 'model' walks to the farthest-numbered one via the first."""
    answers = []
    for request in requests:
        found = re.search(r"Markers on the floor in this view: ([0-9, ]+)\.", request["user"])
        ids = [int(x) for x in found.group(1).split(",")] if found else [1]
        answers.append(json.dumps({"Waypoints": [ids[-1]], "Paths": [[ids[0], ids[len(ids) // 2], ids[-1]]]}))
    return answers


def run(episodes=1, model="heuristic", decisions=4, view_size=128, seed=2):
    config = aonav.Config(sets=["sim.view_size=%d" % view_size])
    scene = aonav.Scene.load(config.scene)
    env = aonav.Environment(scene, params=config.sim)
    step = aonav.ProposalStep(config, low_answer=fake_model if model == "fake" else None)
    controller = aonav.Controller(config.control)
    results = []
    for episode in aonav.generate_episodes(scene, count=episodes, seed=seed, min_geodesic=3.0, max_geodesic=8.0):
        env.reset(episode)
        world = aonav.OccupancyMap(config.map)
        history = []
        for decision in range(decisions):
            # observe: the four depth views, then the robot's own footprint cleared (as the executive does)
            world.insert_observation(env.observation, robot=config.validator.robot)
            proposal = step.run(env.observation, world, episode.instruction, history, decision)  # ask + check + repair
            counts = {}
            for c in proposal.candidates:
                counts[c.safety.split(":")[0]] = counts.get(c.safety.split(":")[0], 0) + 1
            chosen = proposal.chosen
            print("episode %s decision %d: %d candidates %s, chosen %s" % (
                episode.episode_id, decision, len(proposal.candidates), counts,
                "none" if chosen is None else "%d (%s)" % (chosen.id, chosen.safety)))
            if chosen is None and proposal.choice["no_safe_candidate"]:
                for _ in range(3):                                                          # recover: turn, look again
                    env.step("TURN_LEFT")
                    world.insert_observation(env.observation, robot=config.validator.robot)
                history.append("turned left: nothing safe")
                continue
            if chosen is None:
                break
            # act: the guard proves the controller's real motion on the map this decision judged with
            planned = [int(a) for a in controller.plan(chosen.path, env.pose).action_ids]
            guard = aonav.PathValidator(world, proposal.validator).guard(
                env.pose, planned, forward_step=config.control.forward_step, turn_angle=config.control.turn_angle,
                padding=config.guard_padding)
            for action in guard["action_ids"]:
                env.step(int(action))
                if env.episode_over:
                    break
            if guard["stopped"]:
                print("  guard: stopped before action %d of %d (%s, %s)" % (
                    guard["stop"]["index"], len(planned), guard["stop"]["action"], guard["stop"]["status"]))
                env.step("TURN_LEFT")                                                        # look again
                world.insert_observation(env.observation, robot=config.validator.robot)
                history.append("moved along part of candidate %d: the rest was not proven" % chosen.id)
                continue
            history.append("moved along candidate %d" % chosen.id)
            if env.episode_over:
                break
        if not env.episode_over:
            env.step("STOP")
        metrics = env.get_metrics()
        results.append(metrics)
        print("episode %s: NE %.2f m, SR %.0f, SPL %.2f, collisions %d, steps %d" % (
            episode.episode_id, metrics["navigation_error"], metrics["success"], metrics["spl"],
            metrics["collisions"], metrics["steps"]))
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--model", choices=["heuristic", "fake"], default="heuristic")
    parser.add_argument("--decisions", type=int, default=4)
    parser.add_argument("--view-size", type=int, default=128)
    args = parser.parse_args()
    run(args.episodes, args.model, args.decisions, args.view_size)


if __name__ == "__main__":
    main()
