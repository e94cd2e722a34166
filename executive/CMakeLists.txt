# SPDX-License-Identifier: Apache-2.0
add_library(aonav_executive
  src/components.cpp
  src/config.cpp
  src/navigation.cpp
  src/proposal_step.cpp
)
add_library(aonav::executive ALIAS aonav_executive)
target_include_directories(aonav_executive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(aonav_executive SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_executive
  PUBLIC aonav::bt aonav::perception aonav::planning aonav::control aonav::llm aonav::sim
  PRIVATE aonav::resources yaml-cpp tinyxml2::tinyxml2 nlohmann_json::nlohmann_json aonav_warnings)
