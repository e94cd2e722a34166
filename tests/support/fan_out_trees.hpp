// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav::testing {

/// `levels` <BehaviorTree>s t0 .. t(levels-1), each a Sequence of two SubTrees of the next, the last
/// using "Leaf" (an AlwaysSuccess), which is written after them: a tree whose SubTree t0 expands to
/// 2^(levels+2) - 2 nodes from a few hundred bytes per level, for the node bounds.
inline std::string subTreeFanOut(int levels) {
  std::string trees;
  for (int i = 0; i < levels; ++i) {
    const std::string next = i == levels - 1 ? "Leaf" : "t" + std::to_string(i + 1);
    trees += "<BehaviorTree ID=\"t" + std::to_string(i) + "\"><Sequence><SubTree ID=\"" + next + "\"/><SubTree ID=\"" +
             next + "\"/></Sequence></BehaviorTree>";
  }
  trees += "<BehaviorTree ID=\"Leaf\"><AlwaysSuccess/></BehaviorTree>";
  return trees;
}

}  // namespace aonav::testing
