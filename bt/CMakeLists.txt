# SPDX-License-Identifier: Apache-2.0
# The behaviour-tree engine (BehaviorTree.CPP v4 dialect): tree, nodes, factory, XML loading, logs.
aonav_library(bt
  SOURCES src/behavior_tree.cpp src/bt_factory.cpp src/bt_nodes.cpp src/groot2_log.cpp src/nav2_dialect.cpp
          src/tree_nodes_model.cpp
  PUBLIC aonav::common
  PRIVATE tinyxml2::tinyxml2)
