# SPDX-License-Identifier: Apache-2.0
aonav_library(planning OCTOMAP_HEADERS
  SOURCES src/validator_params.cpp src/map_bounds.cpp src/fcl_octree.cpp src/unknown_space.cpp
          src/voxel_states.cpp src/floor_height.cpp src/floor_support.cpp src/swept_volume.cpp src/path_validator.cpp
          src/sampled_cylinder_checker.cpp src/span_planner.cpp src/path_repairer.cpp src/execution_guard.cpp
  PUBLIC aonav::common ${OCTOMAP_LIBRARIES}
  PRIVATE fcl ${AONAV_OMPL_LIBRARY})
target_include_directories(aonav_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
