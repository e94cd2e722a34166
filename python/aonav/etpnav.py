# SPDX-License-Identifier: Apache-2.0
"""ETPNav's 12 views as aonav's four-view Observation (pure Python).

ETPNav (An et al., "ETPNav: Evolving Topological Planning for Vision-Language Navigation in
Continuous Environments", TPAMI 2024) mounts 12 RGB-D cameras 30 degrees apart. Their Habitat
sensor uuids are ``depth``, ``depth_30``, ..., ``depth_330`` (and ``rgb``, ``rgb_30``, ...): the
sensor ``depth_<a>`` has the orientation [0, a, 0] (rad from degrees), a rotation by a about
Habitat's +y (up) axis, so a grows *counterclockwise seen from above*: ``depth_90`` looks left,
``depth_270`` right (``vlnce_baselines/common/utils.py: get_camera_orientations12``). Its waypoint
predictor takes the 12 views stacked *clockwise* ("reverse the order of input images to
clockwise"): stack index i holds the sensor at a = (360 - 30 i) mod 360, so index 0 is the front,
3 the right, 6 the back and 9 the left view.

aonav's Observation has four level views at the yaw plus 0 (front), +90 (left), 180 (back) and
-90 deg (right), yaw counterclockwise about +z. :func:`observation_from_12_views` takes every
third of the 12 views, and only when each is a 90-degree-HFOV view at the heading it must have:

    views = etpnav_views(observations)                       # Habitat dict -> 12, counterclockwise
    obs = observation_from_12_views(views, agent, order="counterclockwise", rgb=etpnav_views(observations, "rgb"))
    obs = observation_from_12_views(stack, agent, order="clockwise")   # the waypoint predictor's stack
"""
import math

import numpy as np

from . import _aonav

#: The 4-view names and the 30-degree step (counterclockwise) of each.
FOUR_VIEW_STEPS = {"front": 0, "left": 3, "back": 6, "right": 9}
#: "clockwise": ETPNav's waypoint-predictor stack (index i at heading -30 i deg);
#: "counterclockwise": Habitat's sensor order depth, depth_30, ..., depth_330 (index k at +30 k deg).
ORDERS = ("clockwise", "counterclockwise")


def _heading_deg(index, order):
    """Heading of stack index `index` relative to the agent (deg, counterclockwise, in [0, 360))."""
    return (30 * index) % 360 if order == "counterclockwise" else (-30 * index) % 360


def _sensor_key(observations, prefix, angle):
    if angle == 0:
        names = [prefix]
    else:
        names = ["%s_%d" % (prefix, angle), "%s_%d.0" % (prefix, angle)]  # some ETPNav forks use "depth_30.0"
    for name in names:
        if name in observations:
            return name
    raise ValueError("observations: no %r (ETPNav's %s view at %d deg)" % (names[0], prefix, angle))


def etpnav_views(observations, prefix="depth"):
    """The 12 images of a Habitat observation dict with ETPNav's sensors, counterclockwise:
    [obs[prefix], obs[prefix + "_30"], ..., obs[prefix + "_330"]]. A missing one is a ValueError
    naming its key."""
    return [observations[_sensor_key(observations, prefix, 30 * k)] for k in range(12)]


def _twelve(images, field):
    if isinstance(images, np.ndarray):
        images = list(images)
    elif isinstance(images, dict):
        raise ValueError("%s: expected 12 images in a sequence, got a dict (etpnav_views(observations) reads "
                         "ETPNav's sensor keys)" % field)
    else:
        images = list(images)
    if len(images) != 12:
        raise ValueError("%s: expected 12 views (ETPNav's 30-degree steps), got %d" % (field, len(images)))
    return images


def _depth_metres(depth, field, depth_range):
    depth = np.asarray(depth)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    if depth_range is None:
        return depth
    min_depth, max_depth = depth_range
    if depth.ndim != 2 or depth.dtype.kind != "f":
        raise ValueError("%s: normalised depth must be float (H, W) or (H, W, 1), got %s %s"
                         % (field, depth.dtype, depth.shape))
    # Habitat's NORMALIZE_DEPTH undone (as aonav.habitat.SafetyFilter does): 1 is a clipped "no return".
    metres = (min_depth + depth.astype(np.float64) * (max_depth - min_depth)).astype(np.float32)
    metres[depth >= 1.0] = np.inf
    return metres


def observation_from_12_views(depth, agent, *, order, rgb=None, headings_deg=None, hfov=math.pi / 2,
                              camera_height=1.25, depth_range=None, step=0):
    """aonav.Observation (front, left, back, right) from ETPNav's 12 views.

    depth: 12 depth images (H x W or H x W x 1; float32 metres or uint16 millimetres, or Habitat's
    normalised [0, 1] with depth_range=(min_depth, max_depth) in m), in `order` (required, no
    default: a wrong guess would swap left and right): "clockwise" (ETPNav's waypoint-predictor
    stack, index i at -30 i deg) or "counterclockwise" (Habitat's sensors depth, depth_30, ...,
    index k at +30 k deg). rgb: 12 H x W x 3 uint8 images in the same order, or None.
    headings_deg: the 12 views' headings if known (deg relative to the agent, counterclockwise as
    Habitat's sensor orientation about +y); each must be the order's (mod 360, within 1e-6 deg).
    hfov (rad): the views' horizontal field of view; must be 90 deg, so every third view is one of
    ours. agent: aonav.AgentPose, (x, y, z, yaw) in W, or a Habitat agent state (position,
    rotation). camera_height (m): the cameras above the foot point.

    Raises ValueError naming the field and value: not 12 views, an unknown order, a heading that
    is not the order's, an hfov other than 90 deg, an unusable image.
    """
    if order not in ORDERS:
        raise ValueError("order = %r: expected 'clockwise' (ETPNav's waypoint-predictor stack) or "
                         "'counterclockwise' (Habitat's sensors depth, depth_30, ...)" % (order,))
    try:
        hfov_rad = float(hfov)
    except (TypeError, ValueError):
        hfov_rad = math.nan
    if not abs(hfov_rad - math.pi / 2) <= 1e-6:
        raise ValueError("hfov = %r rad: the 4-view Observation needs 90-degree views (pi/2; every third of "
                         "12 views at 30-degree steps is then one of front, left, back, right)" % (hfov,))
    depth = _twelve(depth, "depth")
    rgb = None if rgb is None else _twelve(rgb, "rgb")
    if depth_range is not None:
        min_depth, max_depth = depth_range
        if not (max_depth > min_depth >= 0.0):
            raise ValueError("depth_range = %r: need 0 <= min_depth < max_depth (m)" % (depth_range,))
    if headings_deg is not None:
        headings_deg = list(headings_deg)
        if len(headings_deg) != 12:
            raise ValueError("headings_deg: expected 12 headings, got %d" % len(headings_deg))
        for i, heading in enumerate(headings_deg):
            expected = _heading_deg(i, order)
            off = (float(heading) - expected + 180.0) % 360.0 - 180.0
            if not (math.isfinite(float(heading)) and abs(off) <= 1e-6):
                raise ValueError("headings_deg[%d] = %r: the %s order has %d deg there (views 30 deg apart, "
                                 "turning %s)" % (i, heading, order, expected,
                                                  "left" if order == "counterclockwise" else "right"))
    if isinstance(agent, dict) or (hasattr(agent, "position") and hasattr(agent, "rotation")):
        from .habitat import agent_pose  # a Habitat agent state, y up
        agent = agent_pose(agent)
    depths, colours = {}, {}
    for view, steps in FOUR_VIEW_STEPS.items():
        index = steps if order == "counterclockwise" else (12 - steps) % 12
        depths[view] = _depth_metres(depth[index], "depth[%d] (%s)" % (index, view), depth_range)
        if rgb is not None:
            colours[view] = np.asarray(rgb[index])
    return _aonav.Observation(depths, agent, rgb=colours if rgb is not None else None, hfov=math.pi / 2,
                              camera_height=camera_height, step=step)
