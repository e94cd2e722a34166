# SPDX-License-Identifier: Apache-2.0
# The behaviour-tree engine (BehaviorTree.CPP v4 dialect): tree, nodes, factory, XML loading, logs.
add_library(aonav_bt
  src/behavior_tree.cpp
  src/bt_factory.cpp
  src/bt_nodes.cpp
  src/groot2_log.cpp
  src/nav2_dialect.cpp
  src/tree_nodes_model.cpp
)
add_library(aonav::bt ALIAS aonav_bt)
target_include_directories(aonav_bt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aonav_bt
  PUBLIC aonav::common
  PRIVATE tinyxml2::tinyxml2 aonav_warnings)
