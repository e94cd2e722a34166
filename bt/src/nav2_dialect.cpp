// SPDX-License-Identifier: Apache-2.0
#include "aonav/bt/nav2_dialect.hpp"

namespace aonav::bt {

namespace {

NodeModel node(const char* id, NodeKind kind, std::vector<PortInfo> ports, const char* description) {
  NodeModel m;
  m.id = id;
  m.kind = kind;
  m.ports = std::move(ports);
  m.description = description;
  return m;
}

}  // namespace

std::vector<NodeModel> nav2ControlAndDecoratorModels() {
  const std::string pose = "geometry_msgs::msg::PoseStamped";
  const std::string goals = "nav_msgs::msg::Goals";
  const std::string frame_note = " (Nav2: the BT navigator's parameter when left out)";
  return {
      // Control nodes of nav2_behavior_tree (newer Nav2 releases).
      node("NonblockingSequence", NodeKind::kControl, {},
           "Nav2: ticks every child each tick without restarting the finished ones; fails on a failure"),
      // Decorators of nav2_behavior_tree.
      node("DistanceController", NodeKind::kDecorator,
           {inputPort("distance", "double", "1.0", "distance travelled before the child is ticked again (m)"),
            optionalInputPort("global_frame", "std::string", "reference frame" + frame_note),
            optionalInputPort("robot_base_frame", "std::string", "robot base frame" + frame_note)},
           "Nav2: ticks its child each time the robot has travelled `distance`"),
      node("SpeedController", NodeKind::kDecorator,
           {inputPort("min_rate", "double", "0.1", "lowest rate the child is ticked at (Hz)"),
            inputPort("max_rate", "double", "1.0", "highest rate the child is ticked at (Hz)"),
            inputPort("min_speed", "double", "0.0", "robot speed at and below which min_rate applies (m/s)"),
            inputPort("max_speed", "double", "0.5", "robot speed at and above which max_rate applies (m/s)"),
            inputPort("filter_duration", "double", "0.3", "duration the robot speed is smoothed over (s; older Nav2)"),
            inputPort("goal", pose, "{goal}", "the goal, to restart when it changes"),
            inputPort("goals", goals, "{goals}", "the goals, to restart when they change")},
           "Nav2: ticks its child at a rate that grows with the robot's speed"),
      node("GoalUpdater", NodeKind::kDecorator,
           {optionalInputPort("input_goal", pose, "the goal as commanded"),
            optionalInputPort("input_goals", goals, "the goals as commanded"),
            outputPort("output_goal", pose, "the goal, replaced by one received on the goal update topic"),
            outputPort("output_goals", goals, "the goals, replaced by ones received on the goals update topic")},
           "Nav2: replaces the goal by an updated one received on a topic (following a moving target)"),
      node("GoalUpdatedController", NodeKind::kDecorator,
           {inputPort("goal", pose, "{goal}", "the goal to watch"), inputPort("goals", goals, "{goals}", "the goals to watch")},
           "Nav2: ticks its child only when the goal has changed"),
      node("PathLongerOnApproach", NodeKind::kDecorator,
           {optionalInputPort("path", "nav_msgs::msg::Path", "the new path (a blackboard key)"),
            inputPort("prox_len", "double", "3.0", "distance to the goal within which paths are compared (m)"),
            inputPort("length_factor", "double", "2.0", "how much longer the new path must be to tick the child")},
           "Nav2: ticks its child when, near the goal, the new path is much longer than the old one"),
      node("SingleTrigger", NodeKind::kDecorator, {}, "Nav2: ticks its child once, then fails"),
      // BehaviorTree.CPP built-ins that Nav2 trees use and aonav does not register.
      node("SequenceWithMemory", NodeKind::kControl, {},
           "BehaviorTree.CPP: a Sequence that does not restart the children that succeeded after a failure"),
      node("Delay", NodeKind::kDecorator,
           {requiredInputPort("delay_msec", "unsigned", "time before the child is ticked (ms)")},
           "BehaviorTree.CPP: ticks its child after a delay, RUNNING until then"),
  };
}

}  // namespace aonav::bt
