// SPDX-License-Identifier: Apache-2.0
#pragma once

/// @file
/// The control and decorator nodes of Nav2's behaviour trees (nav2_behavior_tree and the
/// BehaviorTree.CPP built-ins its trees use) that aonav does not register itself, declared with
/// their ports as Nav2's configuration guide documents them, so that `aonav tree --validate
/// --dialect nav2` can check a Nav2 tree's structure and list the action and condition nodes that
/// aonav does not implement. These models are for checking only: aonav cannot run them.
/// (PipelineSequence, RecoveryNode, RoundRobin and RateController are aonav's own nodes.)

#include <vector>

#include "aonav/bt/tree_nodes_model.hpp"

namespace aonav::bt {

/// Nav2's control and decorator nodes that aonav does not implement (see the file comment).
std::vector<NodeModel> nav2ControlAndDecoratorModels();

}  // namespace aonav::bt
