# SPDX-License-Identifier: Apache-2.0
add_library(aonav_perception
  src/annotation.cpp
  src/depth_view.cpp
  src/frame_sequence.cpp
  src/ground_segmenters.cpp
  src/map_io.cpp
  src/markers.cpp
  src/observation_io.cpp
  src/occupancy_map_builder.cpp
  src/top_down_image.cpp
)
add_library(aonav::perception ALIAS aonav_perception)
target_include_directories(aonav_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(aonav_perception SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_perception
  PUBLIC aonav::common ${OCTOMAP_LIBRARIES}
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads aonav_warnings)

# PCL stays inside ground_segmenters.cpp.
target_include_directories(aonav_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(aonav_perception PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(aonav_perception PRIVATE ${PCL_LIBRARIES})
