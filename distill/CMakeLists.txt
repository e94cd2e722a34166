# SPDX-License-Identifier: Apache-2.0
# Waypoint distillation (issue 16): the proposer's waypoints as training labels for ETPNav's waypoint
# predictor, checked, exported and evaluated. `aonav pseudolabels` parses options and calls it.
add_library(aonav_distill
  src/label_check.cpp
  src/label_evaluation.cpp
  src/label_export.cpp
  src/label_records.cpp
  src/label_scenes.cpp
  src/labelling.cpp
)
add_library(aonav::distill ALIAS aonav_distill)
target_include_directories(aonav_distill PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(aonav_distill SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_distill
  PUBLIC aonav::evaluation aonav::executive aonav::sim nlohmann_json::nlohmann_json
  PRIVATE aonav::perception aonav::planning aonav::llm aonav_warnings)
