#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""VLN-CE metrics from Python: runs episodes with aonav's executive (offline providers) on the
built-in apartment, writes them as an R2R-CE split, reads them back and scores each trajectory
(NE, SR, OSR, SPL, nDTW, SDTW) with the navmesh's geodesics. Runs offline.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/metrics.py --episodes 2
"""
import argparse
import os
import tempfile

import aonav


def run(episodes=2, view_size=64, decisions=3, seed=5):
    config = aonav.Config(sets=["sim.view_size=%d" % view_size, "executive.max_decisions=%d" % decisions])
    scene = aonav.Scene.load(config.scene)
    generated = aonav.generate_episodes(scene, count=episodes, seed=seed, min_geodesic=3.0, max_geodesic=8.0)
    with tempfile.TemporaryDirectory() as folder:
        split = os.path.join(folder, "val.json.gz")
        aonav.write_episodes(generated, split)   # Habitat's y-up R2R-CE format
        loaded = aonav.read_episodes(split)      # back in W (z up)
    all_metrics = []
    for episode in loaded:
        outcome = aonav.run_episode(episode, scene, config)
        metrics = aonav.compute_metrics(episode, outcome["trajectory"], scene=scene)
        all_metrics.append(metrics)
        print("episode %s: NE %.2f m, SR %.0f, OSR %.0f, SPL %.2f, nDTW %.2f, steps %d" % (
            episode.episode_id, metrics["navigation_error"], metrics["success"], metrics["oracle_success"],
            metrics["spl"], metrics["ndtw"], metrics["steps"]))
    mean = aonav.average_metrics(all_metrics)
    print("mean over %d episodes: NE %.2f m, SR %.2f, SPL %.2f, nDTW %.2f" % (
        len(all_metrics), mean["navigation_error"], mean["success"], mean["spl"], mean["ndtw"]))
    return all_metrics


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--view-size", type=int, default=64)
    parser.add_argument("--decisions", type=int, default=3)
    args = parser.parse_args()
    run(args.episodes, args.view_size, args.decisions)


if __name__ == "__main__":
    main()
