# SPDX-License-Identifier: Apache-2.0
aonav_library(executive OCTOMAP_HEADERS
  SOURCES src/components.cpp src/config.cpp src/navigation.cpp src/proposal_step.cpp
  PUBLIC aonav::bt aonav::perception aonav::planning aonav::control aonav::llm
  PRIVATE aonav::resources yaml-cpp tinyxml2::tinyxml2 nlohmann_json::nlohmann_json)
