# SPDX-License-Identifier: Apache-2.0
"""RepairResult.to_dict() reports a span's approach (as the CLI's JSON does): a failing repair whose
goal lies beyond never-observed space ends at the proven point nearest the goal (approached, with its
gain), and RepairParams(approach=False) keeps only the robot's own point. The world is the C++ test's
(OmplPathRepairer.AnApproachEndsAFailedRepairAtTheProvenPointNearestItsGoal): a corridor observed
except a band 3 < x < 4 m."""
import numpy as np
import pytest

import aonav

BAND = (3.0, 4.0)


@pytest.fixture(scope="module")
def corridor():
    """Floor (z < 0) and free space up to 1.7 m over 0 < x < 7, |y| < 1.5, except the band: each
    plane x = const is seen from its own middle, so no ray crosses the band."""
    m = aonav.OccupancyMap(resolution=0.05)
    ys, zs = np.arange(-1.475, 1.5, 0.05), np.arange(0.025, 1.7, 0.05)
    for x in np.arange(0.025, 7.0, 0.05):
        if BAND[0] < x < BAND[1]:
            continue
        points = [(x, y, -0.025) for y in ys] + [(x, y, 1.725) for y in ys]
        points += [(x, side * 1.525, z) for side in (-1, 1) for z in zs]
        m.insert_point_cloud(np.array(points), (x, 0.0, 0.85))
    return m


def test_the_band_is_never_observed_and_the_rest_is(corridor):
    q = np.asarray(corridor.query(np.array([[3.5, 0.0, 0.5], [2.0, 0.0, 0.5], [5.0, 0.0, 0.5], [2.0, 0.0, -0.02]])))
    assert q.tolist() == [-1, 0, 0, 1]


def test_a_goal_beyond_unseen_space_is_approached_and_the_dict_says_so(corridor):
    validator = aonav.PathValidator(corridor)  # no viewpoint: unknown space is an obstacle everywhere
    rng = np.random.default_rng(5)
    approached = 0
    for seed in range(20):
        goal = np.array([rng.uniform(4.2, 5.2), rng.uniform(-1.0, 1.0), 0.0])
        path = np.array([[1.0, 0.0, 0.0], goal])
        verdict = validator.check(path)
        assert not verdict.collision_free, seed
        on = aonav.PathRepairer(validator, time_budget=10.0, goal_search_radius=0.1).repair(path, verdict)
        assert on.status == "failed", seed
        span = on.to_dict()["spans"]
        assert len(span) == 1 and span[0]["approached"] == on.spans[0].approached
        assert span[0]["approach_gain_m"] == on.spans[0].approach_gain_m
        if span[0]["approached"]:
            approached += 1
            end = np.asarray(on.points)[-1]
            # The gain is the distance to the goal given up (in the plane), measured here, not copied.
            gain = np.linalg.norm((path[0] - goal)[:2]) - np.linalg.norm((end - goal)[:2])
            assert span[0]["approach_gain_m"] == pytest.approx(gain, abs=1e-9) and gain >= 0.25
            assert end[0] < BAND[0] and validator.check(on.points).collision_free, seed
        off = aonav.PathRepairer(validator, time_budget=10.0, goal_search_radius=0.1, approach=False).repair(
            path, verdict)
        off_span = off.to_dict()["spans"]
        assert off.status == "failed" and len(off.points) == 1
        assert off_span[0]["approached"] is False and off_span[0]["approach_gain_m"] == 0.0
    assert approached >= 18, "most goals lie well beyond the band"
