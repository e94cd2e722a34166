# SPDX-License-Identifier: Apache-2.0
add_executable(aonav
  main.cpp
  cli_commands.cpp
  commands.cpp
  demo.cpp
  demo_scene.cpp
  episode_records.cpp
  interval_text.cpp
  bench.cpp
  compare_command.cpp
  cost_control.cpp
  json_output.cpp
  pictures.cpp
  propose_command.cpp
  pseudolabels_command.cpp
  regress_command.cpp
  run_command.cpp
  run_setup.cpp
  safety_cost_command.cpp
  sim_commands.cpp
  tree_command.cpp
)
target_include_directories(aonav SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav PRIVATE
  aonav::benchmarks aonav::distill aonav::evaluation aonav::executive aonav::perception aonav::planning aonav::control aonav::sim aonav::llm
  nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp aonav_warnings)
# The version recorded in every run's setup (run_setup.cpp): git describe at every build.
add_custom_target(aonav_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/aonav_version.h
          -P ${CMAKE_CURRENT_SOURCE_DIR}/version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/aonav_version.h
  COMMENT "aonav version (git describe)")
add_dependencies(aonav aonav_version)
target_include_directories(aonav PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
