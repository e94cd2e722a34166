# SPDX-License-Identifier: Apache-2.0
"""aonav: a safety layer for LLM navigation agents (VLN-CE, AO-Planner-style pipelines).

The C++ library through pybind11: the camera model, the OctoMap occupancy map, exact swept-volume
path validation (FCL), OMPL repair, the VLN-CE controller, ProposalStep (one AO-Planner decision),
the configuration and the in-process simulator. ``aonav.habitat`` adapts habitat-lab observations;
``aonav.observation_from_12_views`` maps ETPNav's 12 views to the four-view Observation.

Frames: W is z up (REP 103), cameras use OpenCV axes, units are SI. Habitat's y-up data is converted
by ``aonav.habitat`` and ``aonav.read_episodes`` exactly as the C++ side does.
"""
from ._aonav import *  # noqa: F401,F403
from ._aonav import __version__  # noqa: F401
from .etpnav import etpnav_views, observation_from_12_views  # noqa: F401

#: The Habitat sensor suffix of each view (ETPNav / AO-Planner naming: rotation about +y in degrees).
HABITAT_VIEW_SUFFIX = {"front": "", "left": "_90", "back": "_180", "right": "_270"}
#: Habitat's action ids.
ACTIONS = {"STOP": 0, "MOVE_FORWARD": 1, "TURN_LEFT": 2, "TURN_RIGHT": 3}
