# SPDX-License-Identifier: Apache-2.0
# What judges and records runs (ground truth, regression cases), not what drives the robot.
add_library(aonav_evaluation
  src/mesh_judge.cpp
  src/mesh_validator.cpp
  src/regression.cpp
  src/regression_corpus.cpp
)
add_library(aonav::evaluation ALIAS aonav_evaluation)
target_include_directories(aonav_evaluation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(aonav_evaluation SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_evaluation
  PUBLIC aonav::executive aonav::sim
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json aonav_warnings)
