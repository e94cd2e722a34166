# SPDX-License-Identifier: Apache-2.0
"""The module and the CLI give the same verdicts and repairs on the same map and paths."""
import json
import subprocess

import numpy as np
import pytest

import aonav
from conftest import cli_path


@pytest.fixture(scope="module")
def apartment_case(scene, tmp_path_factory):
    """A map of four rendered views at a random pose, saved as .bt, and paths fanning out from it."""
    folder = tmp_path_factory.mktemp("parity")
    pose = scene.random_agent_pose(seed=11)
    obs = scene.render(pose, aonav.SimParams(view_size=128))
    m = aonav.OccupancyMap()
    m.insert_views([(v.depth, v.camera, v.X_WC) for v in obs.views])
    bt = str(folder / "map.bt")
    m.save(bt)
    rng = np.random.default_rng(4)
    paths = []
    for i in range(12):
        heading = rng.uniform(-np.pi, np.pi)
        lengths = np.cumsum(rng.uniform(0.3, 1.2, size=3))
        bend = rng.uniform(-0.6, 0.6, size=3)
        pts = [pose.p_WB]
        for length, b in zip(lengths, bend):
            pts.append(pose.p_WB + length * np.array([np.cos(heading + b), np.sin(heading + b), 0.0]))
        path = np.array(pts)
        filename = folder / ("path%d.json" % i)
        filename.write_text(json.dumps({"points": path.tolist()}))
        paths.append((path, str(filename)))
    return bt, paths


def _cli(*args):
    done = subprocess.run([cli_path(), *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_check_gives_the_clis_verdicts(apartment_case):
    bt, paths = apartment_case
    validator = aonav.PathValidator(aonav.OccupancyMap.load(bt))
    statuses = set()
    for path, filename in paths:
        ours = validator.check(path).to_dict()
        theirs = _cli("check", "--map", bt, "--path", filename)
        assert ours["collision_free"] == theirs["collision_free"]
        assert ours["first_blocked_segment"] == theirs["first_blocked_segment"]
        assert [s["status"] for s in ours["segments"]] == [s["status"] for s in theirs["segments"]]
        for a, b in zip(ours["segments"], theirs["segments"]):
            assert (a["first_hit"] is None) == (b["first_hit"] is None)
            if a["first_hit"] is not None:
                assert np.allclose(a["first_hit"], b["first_hit"], atol=1e-9)
            statuses.add(a["status"])
    # The paths exercise more than one verdict, or the comparison would prove little.
    assert len(statuses) >= 2, statuses


def test_repair_gives_the_clis_repairs(apartment_case):
    bt, paths = apartment_case
    validator = aonav.PathValidator(aonav.OccupancyMap.load(bt), radius=0.15, unknown="occupied")
    repairer = aonav.PathRepairer(validator)
    for path, filename in paths[:6]:
        ours = repairer.repair(path).to_dict()
        theirs = _cli("repair", "--map", bt, "--path", filename, "--radius", "0.15", "--unknown", "occupied")
        assert ours["status"] == theirs["status"]
        assert np.allclose(np.array(ours["points"]), np.array(theirs["points"]), atol=1e-9)
        assert [s["status"] for s in ours["output_verdict"]["segments"]] == \
            [s["status"] for s in theirs["output_verdict"]["segments"]]


def test_the_clis_refusal_and_ours_name_the_same_problem(apartment_case, tmp_path):
    bt, _ = apartment_case
    far = np.array([[0.0, 0.0, 0.0], [1e5, 0.0, 0.0]])
    filename = tmp_path / "far.json"
    filename.write_text(json.dumps({"points": far.tolist()}))
    done = subprocess.run([cli_path(), "check", "--map", bt, "--path", str(filename)], capture_output=True, text=True)
    assert done.returncode == 2
    with pytest.raises(ValueError) as error:
        aonav.PathValidator(aonav.OccupancyMap.load(bt)).check(far)
    # The CLI prefixes the file name to the library's message; ours is that message.
    assert str(error.value) and str(error.value) in done.stderr
