# SPDX-License-Identifier: Apache-2.0
add_library(aonav_common
  src/camera_model.cpp
  src/geometry.cpp
  src/markers.cpp
  src/output_paths.cpp
  src/path_io.cpp
  src/record_file_reader.cpp
  src/text.cpp
  src/thread_pool.cpp
)
add_library(aonav::common ALIAS aonav_common)
target_include_directories(aonav_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aonav_common
  PUBLIC Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads aonav_warnings)
