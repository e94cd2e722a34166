# SPDX-License-Identifier: Apache-2.0
# xtensor writes the .npy files of `aonav pseudolabels` (waypoint_labels.cpp; Debian xtensor-dev).
find_package(xtensor REQUIRED)
aonav_library(sim
  SOURCES src/apartment_generator.cpp src/box_scene.cpp src/embree_renderer.cpp src/environment.cpp
          src/episode.cpp src/episode_ids.cpp src/episode_generator.cpp src/furniture.cpp
          src/mesh_collision_oracle.cpp src/mesh_checks.cpp src/mesh_checks_gltf.cpp src/mesh_checks_obj.cpp
          src/mesh_checks_off.cpp src/mesh_checks_ply.cpp src/mesh_loader.cpp src/mesh_textures.cpp
          src/mesh_writer.cpp src/metrics.cpp src/scene.cpp src/scene_catalog.cpp src/scene_cache.cpp
          src/nav_mesh.cpp src/reference_waypoints.cpp src/waypoint_labels.cpp src/triangle_mesh.cpp
  PUBLIC aonav::common
  PRIVATE embree assimp::assimp opencv_core opencv_imgcodecs opencv_imgproc xtensor Recast Detour fcl
          nlohmann_json::nlohmann_json ZLIB::ZLIB Threads::Threads)
