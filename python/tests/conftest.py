# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: synthetic depth of known geometry, the built-in apartment and its episodes."""
import math
import os
import pathlib
import shutil

import numpy as np
import pytest

import aonav

SOURCE_DIR = pathlib.Path(os.environ.get("AONAV_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


def cli_path():
    """The aonav CLI of this build (ctest passes AONAV_CLI)."""
    given = os.environ.get("AONAV_CLI")
    if given:
        return given
    for candidate in (SOURCE_DIR / "build" / "bin" / "aonav", shutil.which("aonav")):
        if candidate and pathlib.Path(candidate).exists():
            return str(candidate)
    pytest.skip("the aonav CLI is not built (set AONAV_CLI)")


def floor_and_wall_depth(width=256, height=256, hfov=math.pi / 2, camera_height=1.25, wall=2.0):
    """Planar depth (m) seen by a level camera camera_height above a floor (z = 0) facing a wall
    `wall` metres ahead: the floor at z = h fy / (v - cy) below the horizon, the wall at z = wall."""
    intrinsics = aonav.CameraIntrinsics.from_hfov(width, height, hfov)
    v = np.arange(height, dtype=np.float64)[:, None] * np.ones((1, width))
    with np.errstate(divide="ignore"):
        floor = np.where(v > intrinsics.cy, camera_height * intrinsics.fy / (v - intrinsics.cy), np.inf)
    return np.minimum(floor, wall).astype(np.float32), aonav.CameraModel(intrinsics)


@pytest.fixture(scope="session")
def wall_map():
    """A map of a floor and a wall at x = 2 m, seen from the origin facing +x (one view)."""
    depth, camera = floor_and_wall_depth()
    m = aonav.OccupancyMap(resolution=0.05)
    X_WC = aonav.camera_pose_for_view((0.0, 0.0, 0.0, 0.0), 1.25, "front")
    m.insert_depth(depth, camera, X_WC)
    return m


@pytest.fixture(scope="session")
def scene():
    return aonav.Scene.load("builtin:1")


@pytest.fixture(scope="session")
def episodes(scene):
    return aonav.generate_episodes(scene, count=3, seed=3, min_geodesic=3.0, max_geodesic=8.0)
