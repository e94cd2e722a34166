# SPDX-License-Identifier: Apache-2.0
# What judges and records runs (ground truth, regression cases), not what drives the robot.
aonav_library(evaluation OCTOMAP_HEADERS
  SOURCES src/mesh_judge.cpp src/mesh_validator.cpp src/regression.cpp src/regression_corpus.cpp
  PUBLIC aonav::executive aonav::sim
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
