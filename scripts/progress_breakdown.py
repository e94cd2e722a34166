#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Why an arm of an `aonav safety-cost` run did not get closer: each decision sorted by what its
candidates offered toward the goal.

A candidate "ends closer" when the last point of its raw path (waypoints_W) is at least --margin
metres nearer the episode's goal, in a straight line on the floor plane, than the robot's position
at the decision. Each decision of the arm falls in exactly one class:

  a usable candidate ends closer              the PathAgent had a way forward
  no candidate proposed ends closer           the model proposed none (the same in every arm)
  every closer candidate truly collides       each way forward collides with the mesh and the arm
                                              dropped it (the check arm's design; repair mends it)
  a truly free closer candidate was refused   a false alarm took the way forward

"Truly" is the mesh judge's verdict recorded in decisions.jsonl (truth.raw_truly_collides).

Usage: scripts/progress_breakdown.py OUT [ARM ...] [--margin M]   (OUT: a safety-cost folder)
Reads OUT/scenes/*/episodes.json.gz and OUT/scenes/*/ARM/decisions.jsonl; prints a table on stdout
and exits 2 naming the file when one cannot be read.
"""
import argparse
import glob
import gzip
import json
import math
import os
import sys

CLASSES = [
    "a usable candidate ends closer",
    "no candidate proposed ends closer",
    "every closer candidate truly collides",
    "a truly free closer candidate was refused",
]


def fail(path, why):
    print(f"progress_breakdown: {path}: {why}", file=sys.stderr)
    sys.exit(2)


def goals_of(scene_dir):
    path = os.path.join(scene_dir, "episodes.json.gz")
    try:
        with gzip.open(path, "rt") as f:
            episodes = json.load(f)["episodes"]
        # Habitat's frame (y up): the floor plane's W coordinates are (x, -z).
        return {str(e["episode_id"]): (e["goals"][0]["position"][0], -e["goals"][0]["position"][2])
                for e in episodes}
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:
        fail(path, f"not a generated episode file ({e})")


def classify(decision, goal, margin):
    here = decision["pose"]["position_W"][:2]
    before = math.dist(here, goal)
    closer = [c for c in decision["candidates"]
              if c.get("waypoints_W") and math.dist(c["waypoints_W"][-1][:2], goal) < before - margin]
    if not closer:
        return CLASSES[1]
    if any(c.get("usable") for c in closer):
        return CLASSES[0]
    if any(c.get("truth", {}).get("raw_truly_collides") is False for c in closer):
        return CLASSES[3]
    return CLASSES[2]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="an aonav safety-cost output folder")
    parser.add_argument("arms", nargs="*", default=["off", "check", "repair", "oracle"])
    parser.add_argument("--margin", type=float, default=0.05, help="metres nearer the goal (default 0.05)")
    args = parser.parse_args()
    if not (args.margin >= 0.0 and math.isfinite(args.margin)):
        fail("--margin", f"{args.margin} must be a finite value >= 0")
    scenes = sorted(glob.glob(os.path.join(args.out, "scenes", "*")))
    if not scenes:
        fail(args.out, "no scenes/ folder: not an aonav safety-cost output folder")
    print("| arm | decisions | " + " | ".join(CLASSES) + " |")
    print("|---|---|" + "---|" * len(CLASSES))
    for arm in args.arms:
        counts = dict.fromkeys(CLASSES, 0)
        for scene_dir in scenes:
            path = os.path.join(scene_dir, arm, "decisions.jsonl")
            if not os.path.exists(path):
                continue
            goals = goals_of(scene_dir)
            with open(path) as f:
                for number, line in enumerate(f, 1):
                    try:
                        d = json.loads(line)
                        counts[classify(d, goals[str(d["episode_id"])], args.margin)] += 1
                    except (ValueError, KeyError, IndexError, TypeError) as e:
                        fail(f"{path}:{number}", f"not a decision record ({e})")
        n = sum(counts.values())
        if n == 0:
            print(f"| {arm} | 0 |" + " – |" * len(CLASSES))
            continue
        print(f"| {arm} | {n} | " + " | ".join(f"{counts[c]} ({100.0 * counts[c] / n:.1f} %)" for c in CLASSES) + " |")


if __name__ == "__main__":
    main()
