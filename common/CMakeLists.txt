# SPDX-License-Identifier: Apache-2.0
aonav_library(common
  SOURCES src/agent_params.cpp src/camera_model.cpp src/depth_proof.cpp src/geometry.cpp src/markers.cpp src/output_paths.cpp
          src/path_io.cpp src/record_file_reader.cpp src/scene_loading.cpp src/text.cpp src/thread_pool.cpp
  PUBLIC Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
