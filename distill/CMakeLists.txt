# SPDX-License-Identifier: Apache-2.0
# Waypoint distillation (issue 16): the proposer's waypoints as training labels for ETPNav's waypoint
# predictor, checked, exported and evaluated. `aonav pseudolabels` parses options and calls it.
aonav_library(distill OCTOMAP_HEADERS
  SOURCES src/label_check.cpp src/label_evaluation.cpp src/label_export.cpp src/label_records.cpp
          src/label_scenes.cpp src/labelling.cpp src/labelling_run.cpp
  PUBLIC aonav::evaluation aonav::executive aonav::sim nlohmann_json::nlohmann_json
  PRIVATE aonav::perception aonav::planning aonav::llm)
