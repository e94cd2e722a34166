# SPDX-License-Identifier: Apache-2.0
add_executable(aonav
  main.cpp
  cli_commands.cpp
  commands.cpp
  demo.cpp
  demo_scene.cpp
  bench.cpp
  compare_command.cpp
  json_output.cpp
  propose_command.cpp
  pseudolabels_command.cpp
  regress_command.cpp
  run_command.cpp
  safety_cost_command.cpp
  sim_commands.cpp
  tree_command.cpp
)
target_include_directories(aonav SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav PRIVATE
  aonav::benchmarks aonav::distill aonav::evaluation aonav::executive aonav::perception aonav::planning aonav::control aonav::sim aonav::llm
  nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp aonav_warnings)
