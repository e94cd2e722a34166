# SPDX-License-Identifier: Apache-2.0
aonav_library(perception OCTOMAP_HEADERS
  SOURCES src/annotation.cpp src/depth_view.cpp src/frame_sequence.cpp src/ground_segmenters.cpp
          src/map_io.cpp src/markers.cpp src/observation_io.cpp
          # The occupancy map: the builder and the stages of one map update, then footprint clearing.
          src/occupancy_map_builder.cpp src/return_gathering.cpp src/return_surfaces.cpp
          src/ray_traversal.cpp src/brick_tree_update.cpp src/footprint_clearing.cpp
          src/top_down_image.cpp
  PUBLIC aonav::common ${OCTOMAP_LIBRARIES}
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads)

# PCL stays inside ground_segmenters.cpp.
target_include_directories(aonav_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(aonav_perception PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(aonav_perception PRIVATE ${PCL_LIBRARIES})
