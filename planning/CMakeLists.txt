# SPDX-License-Identifier: Apache-2.0
aonav_library(planning OCTOMAP_HEADERS
  SOURCES src/path_validator.cpp src/path_repairer.cpp src/execution_guard.cpp
  PUBLIC aonav::common ${OCTOMAP_LIBRARIES}
  PRIVATE fcl ${AONAV_OMPL_LIBRARY})
target_include_directories(aonav_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
