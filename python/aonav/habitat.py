# SPDX-License-Identifier: Apache-2.0
"""A habitat-lab adapter for aonav's safety layer, in pure Python (habitat is not imported).

A VLN-CE agent in habitat-lab sees observation dicts with four depth views and knows its agent state
(position and rotation quaternion in Habitat's frame: y up, yaw 0 facing -z). Its model proposes
paths as pixels on those views (AO-Planner's marker chains). :class:`SafetyFilter` turns them into
safe paths in aonav's world frame W (z up) and the next VLN-CE actions:

    filt = SafetyFilter()                           # config/default.yaml; or SafetyFilter(aonav.Config(...))
    filt.observe(observations, agent_state)         # insert the four depth views into the map
    result = filt.filter(observations, agent_state, {"front": [[(256, 500), (256, 400)]]})
    actions = result.actions                        # Habitat ids: the guard-proven prefix of the chosen path

or, with aonav's AO-Planner step asking your model on the RGB views (markers drawn on them):

    step = aonav.ProposalStep(config, low_answer=my_model, high_answer=my_model)
    filt.observe(observations, agent_state)
    result = filt.propose(step, observations, agent_state, instruction)   # rgb, rgb_90, ... required

Frame conversion (the same as the C++ side, ``aonav::yUpToZUp`` and ``sim::habitatRotationToYaw``):
a Habitat point (x, y, z) is (x, -z, y) in W, and the yaw in W is the heading of the quaternion's
forward axis (0, 0, -1) after that conversion, ``atan2(f_y, f_x)``. Cameras are level, mounted
``camera_height`` above the foot point, looking along the yaw plus 0 (front), +90 (left), 180 (back)
and -90 deg (right), as aonav's simulator renders them; depth is Habitat's planar z-depth.
"""
import math

import numpy as np

import aonav

#: The observation keys of the four depth views (ETPNav / AO-Planner sensor naming).
DEFAULT_DEPTH_KEYS = {"front": "depth", "left": "depth_90", "back": "depth_180", "right": "depth_270"}
#: The observation keys of the four RGB views (the same naming).
DEFAULT_RGB_KEYS = {"front": "rgb", "left": "rgb_90", "back": "rgb_180", "right": "rgb_270"}

_VIEW_YAW = {"front": 0.0, "left": math.pi / 2, "back": math.pi, "right": -math.pi / 2}


def y_up_to_z_up(p):
    """Habitat / glTF point (x, y, z), y up, to W (z up): (x, -z, y)."""
    p = np.asarray(p, dtype=np.float64)
    if p.shape != (3,):
        raise ValueError("position: expected three numbers (x, y, z), got shape %s" % (p.shape,))
    return np.array([p[0], -p[2], p[1]])


def quaternion_xyzw(rotation):
    """[x, y, z, w] of a Habitat rotation: a numpy-quaternion / Magnum-like object with x, y, z, w
    attributes, or a sequence [x, y, z, w] (the order of Habitat's episode files)."""
    if all(hasattr(rotation, name) for name in ("x", "y", "z", "w")):
        q = np.array([rotation.x, rotation.y, rotation.z, rotation.w], dtype=np.float64)
    else:
        q = np.asarray(rotation, dtype=np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) == 0.0:
        raise ValueError("rotation: expected a finite non-zero quaternion [x, y, z, w], got %r" % (rotation,))
    return q / np.linalg.norm(q)


def rotation_to_yaw(rotation):
    """Yaw about +z in W (rad) of a Habitat rotation quaternion (y up, yaw 0 facing -z)."""
    x, y, z, w = quaternion_xyzw(rotation)
    v = np.array([0.0, 0.0, -1.0])
    u = np.array([x, y, z])
    # q v q*, for a unit quaternion: v + 2 w (u x v) + 2 u x (u x v)
    t = 2.0 * np.cross(u, v)
    forward_h = v + w * t + np.cross(u, t)
    forward_w = y_up_to_z_up(forward_h)
    return math.atan2(forward_w[1], forward_w[0])


def _state_field(agent_state, name):
    if isinstance(agent_state, dict):
        if name not in agent_state:
            raise ValueError("agent_state: no %r (expected position and rotation)" % name)
        return agent_state[name]
    if not hasattr(agent_state, name):
        raise ValueError("agent_state: no attribute %r (expected position and rotation)" % name)
    return getattr(agent_state, name)


def agent_pose(agent_state):
    """aonav.AgentPose (W, z up) of a Habitat agent state (an AgentState or a dict with position and
    rotation)."""
    p_WB = y_up_to_z_up(_state_field(agent_state, "position"))
    return aonav.AgentPose(p_WB, rotation_to_yaw(_state_field(agent_state, "rotation")))


class SafePath:
    """One proposed pixel path after the safety layer."""

    def __init__(self, view, pixels, raw, verdict, repair, path, usable, safety):
        self.view = view          #: "front" | "left" | "back" | "right"
        self.pixels = pixels      #: the given pixels (N x 2, u v)
        self.raw = raw            #: foot point, then each pixel's 3D point (W, m), (N+1) x 3
        self.verdict = verdict    #: aonav.PathVerdict of raw (None when it could not be unprojected)
        self.repair = repair      #: aonav.RepairResult (None unless repaired)
        self.path = path          #: what to follow (N x 3), or None when unusable
        self.usable = usable      #: safe to follow under the safety mode
        self.safety = safety      #: "free", "repaired", "unchecked" or "dropped: <why>"

    def to_dict(self):
        return {"view": self.view, "pixels": self.pixels.tolist(), "raw": None if self.raw is None else self.raw.tolist(),
                "verdict": None if self.verdict is None else self.verdict.to_dict(),
                "repair": None if self.repair is None else self.repair.to_dict(),
                "path": None if self.path is None else self.path.tolist(), "usable": self.usable, "safety": self.safety}

    def __repr__(self):
        return "SafePath(view=%s, usable=%s, safety=%r)" % (self.view, self.usable, self.safety)


class FilterResult:
    """The paths of one step and the actions of the chosen one."""

    def __init__(self, paths, chosen, actions, agent, guard=None):
        self.paths = paths        #: every SafePath, in the order given
        self.chosen = chosen      #: the SafePath followed (the first usable one unless chosen), or None
        #: Habitat action ids towards it ([] when none is usable): only the prefix the execution guard
        #: proved on the map (each FORWARD's sweep from the pose really reached, each TURN in place);
        #: in the off arm every planned action, unchecked
        self.actions = actions
        self.agent = agent        #: aonav.AgentPose the actions start from
        #: the guard's answer: {'used', 'planned', 'guarded_steps', 'stopped', 'stop'} (None without a chosen path)
        self.guard = guard

    @property
    def safe_paths(self):
        return [p for p in self.paths if p.usable]


class ProposeResult:
    """One decision of SafetyFilter.propose()."""

    def __init__(self, proposal, actions, agent, guard):
        self.proposal = proposal  #: aonav.StepProposal (candidates, chosen, the views' annotated images)
        #: Habitat action ids towards proposal.chosen: the guard-proven prefix ([] without a chosen one)
        self.actions = actions
        self.agent = agent        #: aonav.AgentPose the actions start from
        self.guard = guard        #: the guard's answer as in FilterResult.guard (None without a chosen one)


class SafetyFilter:
    """aonav's safety layer for habitat-lab observations.

    config: an aonav.Config (default: config/default.yaml), whose map, validator, repair and control
    sections are used. depth_keys: observation key of each view (any subset of front, left, back,
    right). hfov (rad) and camera_height (m) describe the depth sensors. normalized_depth: the depth
    is Habitat's NORMALIZE_DEPTH output in [0, 1] over [min_depth, max_depth] (VLN-CE's default);
    else metres. A value at max_depth is a clipped "no return" (clears free space only), 0 is no
    measurement. safety: off | check | repair (default: the config's safety.mode). convention:
    pixel_centre | ao_planner (AO-Planner's unprojection formula). rgb_keys: observation key of
    each view's RGB (H x W x 3 uint8, or Habitat's RGBA H x W x 4 whose alpha is dropped; the same
    size as the view's depth), read by observation() and propose().
    """

    def __init__(self, config=None, depth_keys=None, hfov=math.pi / 2, camera_height=1.25, normalized_depth=True,
                 min_depth=0.0, max_depth=10.0, safety=None, convention="pixel_centre", clear_footprint=True,
                 rgb_keys=None):
        self.config = config if config is not None else aonav.Config()
        self.depth_keys = dict(DEFAULT_DEPTH_KEYS if depth_keys is None else depth_keys)
        for view in self.depth_keys:
            if view not in _VIEW_YAW:
                raise ValueError("depth_keys: unknown view %r (expected front, left, back, right)" % view)
        self.rgb_keys = dict(DEFAULT_RGB_KEYS if rgb_keys is None else rgb_keys)
        for view in self.rgb_keys:
            if view not in _VIEW_YAW:
                raise ValueError("rgb_keys: unknown view %r (expected front, left, back, right)" % view)
        if not (0.0 < hfov < math.pi):
            raise ValueError("hfov = %r: must be in (0, pi) rad" % hfov)
        if not (camera_height > 0.0):
            raise ValueError("camera_height = %r: must be > 0 m" % camera_height)
        if not (max_depth > min_depth >= 0.0):
            raise ValueError("min_depth, max_depth = %r, %r: need 0 <= min_depth < max_depth" % (min_depth, max_depth))
        self.hfov = hfov
        self.camera_height = camera_height
        self.normalized_depth = normalized_depth
        self.min_depth = min_depth
        self.max_depth = max_depth
        self.safety = safety if safety is not None else self.config.safety
        if self.safety not in ("off", "check", "repair"):
            raise ValueError("safety = %r: expected off, check or repair" % self.safety)
        self.convention = convention
        self.clear_footprint = clear_footprint
        self.map = aonav.OccupancyMap(self.config.map)
        self.controller = aonav.Controller(self.config.control)
        self._viewpoint = None  # (agent pose, vertical fov in deg) of the last observe(): where the cameras stood

    def reset(self):
        """Empties the map (a new episode)."""
        self.map.clear()
        self._viewpoint = None

    def depth_metres(self, observations, view):
        """The view's depth in metres (H x W float32): +inf where Habitat clipped at max_depth."""
        key = self.depth_keys[view]
        if key not in observations:
            raise ValueError("observations: no %r (the %s view's depth)" % (key, view))
        depth = np.asarray(observations[key])
        if depth.ndim == 3 and depth.shape[2] == 1:
            depth = depth[:, :, 0]
        if depth.ndim != 2 or depth.dtype.kind != "f":
            raise ValueError("observations[%r]: expected float depth of shape (H, W) or (H, W, 1), got %s %s"
                             % (key, depth.dtype, depth.shape))
        if self.normalized_depth:
            metres = self.min_depth + depth.astype(np.float64) * (self.max_depth - self.min_depth)
            clipped = depth >= 1.0
        else:
            metres = depth.astype(np.float64)
            clipped = depth >= self.max_depth
        out = metres.astype(np.float32)
        out[clipped] = np.inf
        return out

    def rgb(self, observations, view):
        """The view's RGB (H x W x 3 uint8), or None when the observations have none for it."""
        key = self.rgb_keys.get(view)
        if key is None or key not in observations:
            return None
        rgb = np.asarray(observations[key])
        if rgb.ndim == 3 and rgb.shape[2] == 4:
            rgb = rgb[:, :, :3]  # habitat-sim's RGBA sensors
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError("observations[%r]: expected uint8 RGB of shape (H, W, 3) or (H, W, 4), got %s %s"
                             % (key, rgb.dtype, rgb.shape))
        return np.ascontiguousarray(rgb)

    def observation(self, observations, agent_state, require_rgb=False):
        """aonav.Observation of the depth views (metres) with each view's RGB where the observations
        have it (require_rgb: a missing one is a ValueError naming its key), at the agent state's pose:
        what aonav.ProposalStep takes."""
        depths, colours = {}, {}
        for view in self.depth_keys:
            depths[view] = self.depth_metres(observations, view)
            rgb = self.rgb(observations, view)
            if rgb is not None:
                colours[view] = rgb
            elif require_rgb:
                raise ValueError("observations: no %r (the %s view's RGB, which the proposal step draws its markers "
                                 "on for the model)" % (self.rgb_keys.get(view, "rgb of " + view), view))
        return aonav.Observation(depths, agent_pose(agent_state), rgb=colours, hfov=self.hfov,
                                 camera_height=self.camera_height)

    def propose(self, step, observations, agent_state, instruction, history=(), decision=0, require_rgb=True):
        """One AO-Planner decision by aonav.ProposalStep `step` on the RGB-D views and the filter's map
        (call observe() with these observations first): the model sees the RGB views with markers,
        aonav checks and repairs its paths, and the chosen one's actions are guarded on the map.
        require_rgb (default): every depth view needs its RGB (a model would otherwise be asked
        about an image it never gets); False proposes on what there is. Returns a ProposeResult."""
        if self._viewpoint is None:
            raise ValueError("propose: call observe(observations, agent_state) first (the map holds no views)")
        if step.safety != self.safety:
            raise ValueError("step.safety = %r differs from the filter's safety = %r: make both the same arm"
                             % (step.safety, self.safety))
        obs = self.observation(observations, agent_state, require_rgb=require_rgb)
        proposal = step.run(obs, self.map, instruction, list(history), decision)
        actions, guard = [], None
        if proposal.chosen is not None:
            validator = aonav.PathValidator(self.map, proposal.validator)
            actions, guard = self.guarded_actions(proposal.chosen.path, obs.agent, validator)
        return ProposeResult(proposal, actions, obs.agent, guard)

    def camera(self, observations, view):
        depth = self.depth_metres(observations, view)
        return aonav.CameraModel.from_hfov(depth.shape[1], depth.shape[0], self.hfov, self.convention)

    def camera_pose(self, agent, view):
        """X_WC (4 x 4) of the view's camera for an aonav.AgentPose."""
        return aonav.camera_pose_for_view(agent, self.camera_height, view)

    def observe(self, observations, agent_state):
        """Inserts the depth views into the map (and clears the robot's own footprint, as the
        executive does). Returns the aonav.InsertStats."""
        agent = agent_pose(agent_state)
        views = []
        shape = None
        for view in self.depth_keys:
            depth = self.depth_metres(observations, view)
            shape = depth.shape
            camera = aonav.CameraModel.from_hfov(depth.shape[1], depth.shape[0], self.hfov, self.convention)
            views.append((depth, camera, self.camera_pose(agent, view)))
        stats = self.map.insert_views(views)
        self._viewpoint = (agent, self._vfov_deg(shape))
        if self.clear_footprint:
            robot = self.config.validator.robot
            self.map.clear_cylinder(agent.p_WB, robot.radius + robot.padding, robot.ground_clearance,
                                    robot.height + robot.padding)
        return stats

    def _vfov_deg(self, depth_shape):
        height, width = depth_shape
        fy = (width / 2.0) / math.tan(self.hfov / 2.0)
        return math.degrees(2.0 * math.atan(0.5 * height / fy))

    def validator(self, agent=None, depth_shape=None):
        """The validator on the current map, with the blind region of the cameras where they really
        stood: the pose of the last observe() (as the executive's validatorParamsFor). Before any
        observe() there is no viewpoint, and blind_region answers as occupied (``effective_unknown``).
        The arguments are kept for compatibility and ignored: the viewpoint is never assumed."""
        del agent, depth_shape
        if self._viewpoint is None:
            return aonav.PathValidator(self.map, self.config.validator, camera_height=self.camera_height)
        seen_from, vfov_deg = self._viewpoint
        p = seen_from.p_WB
        return aonav.PathValidator(self.map, self.config.validator, camera_height=self.camera_height,
                                   camera_vfov_deg=vfov_deg, viewpoint=(p[0], p[1], p[2], seen_from.yaw))

    def guarded_actions(self, path, agent, validator=None):
        """The controller's actions along an N x 3 path from an aonav.AgentPose, and the execution guard's
        answer: only the prefix the guard proves on the map is returned (off arm: every action, unchecked)."""
        planned = [int(a) for a in self.controller.plan(path, agent).action_ids]
        if self.safety == "off":
            return planned, {"used": False, "planned": len(planned), "guarded_steps": 0, "stopped": False,
                             "stop": None}
        if validator is None:
            validator = self.validator()
        control = self.config.control
        g = validator.guard(agent, planned, forward_step=control.forward_step, turn_angle=control.turn_angle,
                            padding=self.config.guard_padding)
        return list(g["action_ids"]), {"used": True, "planned": len(planned), "guarded_steps": g["guarded_steps"],
                                       "stopped": g["stopped"], "stop": g["stop"]}

    def unproject(self, observations, agent, view, pixels):
        """The 3D points (W, m) of pixels (N x 2, u v) on a view, or raises ValueError naming a pixel
        without a depth measurement."""
        depth = self.depth_metres(observations, view)
        camera = aonav.CameraModel.from_hfov(depth.shape[1], depth.shape[0], self.hfov, self.convention)
        X_WC = self.camera_pose(agent, view)
        points = []
        for u, v in pixels:
            iu, iv = int(round(u)), int(round(v))
            if not (0 <= iu < depth.shape[1] and 0 <= iv < depth.shape[0]):
                raise ValueError("pixel (%g, %g) is outside the %s view (%d x %d)" % (u, v, view, depth.shape[1],
                                                                                     depth.shape[0]))
            d = float(depth[iv, iu])
            if not (math.isfinite(d) and d > 0.0):
                raise ValueError("pixel (%g, %g) of the %s view has no depth (%r)" % (u, v, view, d))
            p_C = camera.unproject(u, v, d)
            points.append(X_WC[:3, :3] @ p_C + X_WC[:3, 3])
        return np.array(points, dtype=np.float64).reshape(-1, 3)

    def filter(self, observations, agent_state, pixel_paths, choose=None):
        """Safe paths for pixel paths {view: [[(u, v), ...], ...]} and the actions of the chosen one.

        Each path starts at the robot's foot point and goes through the pixels' ground points. It is
        usable when the validator proves it free (check), when its repair passed the validator
        (repair), or always (off). ``choose(usable_paths) -> index`` picks the path to act on;
        default the first usable one. Call observe() first so the map holds these views.
        """
        agent = agent_pose(agent_state)
        shape = None
        results = []
        for view, paths in pixel_paths.items():
            if view not in self.depth_keys:
                raise ValueError("pixel_paths: unknown view %r (have %s)" % (view, ", ".join(self.depth_keys)))
            for pixels in paths:
                pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
                try:
                    points = self.unproject(observations, agent, view, pixels)
                except ValueError as error:
                    results.append(SafePath(view, pixels, None, None, None, None, False, "dropped: %s" % error))
                    continue
                raw = np.vstack([agent.p_WB.reshape(1, 3), points])
                if self.safety == "off":
                    results.append(SafePath(view, pixels, raw, None, None, raw, True, "unchecked"))
                    continue
                if shape is None:
                    shape = self.depth_metres(observations, view).shape
                    validator = self.validator()
                    repairer = aonav.PathRepairer(validator, self.config.repair)
                verdict = validator.check(raw)
                if verdict.collision_free:
                    results.append(SafePath(view, pixels, raw, verdict, None, raw, True, "free"))
                elif self.safety == "repair":
                    repair = repairer.repair(raw, verdict)
                    if repair.status == "repaired" and repair.verdict.collision_free:
                        results.append(SafePath(view, pixels, raw, verdict, repair, repair.points, True, "repaired"))
                    else:
                        results.append(SafePath(view, pixels, raw, verdict, repair, None, False,
                                                "dropped: repair %s" % repair.status))
                else:
                    results.append(SafePath(view, pixels, raw, verdict, None, None, False,
                                            "dropped: %s" % _first_blocked_status(verdict)))
        usable = [p for p in results if p.usable]
        chosen = None
        if usable:
            index = 0 if choose is None else choose(usable)
            chosen = usable[index] if index is not None else None
        actions, guard = [], None
        if chosen is not None:
            actions, guard = self.guarded_actions(chosen.path, agent, validator if shape is not None else None)
        return FilterResult(results, chosen, actions, agent, guard)

    def actions(self, path, agent_state):
        """Habitat action ids that follow an N x 3 path (W) from the agent state: the prefix the execution
        guard proves on the current map (every action in the off arm)."""
        return self.guarded_actions(path, agent_pose(agent_state))[0]


def _first_blocked_status(verdict):
    index = verdict.first_blocked
    if index is None:
        return "blocked"
    return verdict.segments[index].status
