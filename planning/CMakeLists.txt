# SPDX-License-Identifier: Apache-2.0
add_library(aonav_planning
  src/path_validator.cpp
  src/path_repairer.cpp
  src/execution_guard.cpp
)
add_library(aonav::planning ALIAS aonav_planning)
target_include_directories(aonav_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(aonav_planning SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS})
target_link_libraries(aonav_planning
  PUBLIC aonav::common ${OCTOMAP_LIBRARIES}
  PRIVATE fcl ${AONAV_OMPL_LIBRARY} aonav_warnings)
