# SPDX-License-Identifier: Apache-2.0
# What judges and records runs (ground truth, regression cases, the run driver and its records),
# not what drives the robot.
aonav_library(evaluation OCTOMAP_HEADERS
  SOURCES src/mesh_judge.cpp src/mesh_validator.cpp src/regression.cpp src/regression_corpus.cpp
          src/arm_runner.cpp src/arm_summary.cpp src/comparison.cpp src/comparison_pictures.cpp
          src/comparison_report.cpp src/config_redaction.cpp src/cost_control.cpp
          src/episode_records.cpp src/folder_lock.cpp src/interval_text.cpp src/json_output.cpp
          src/prediction_metrics.cpp src/result_rows.cpp src/run_folder.cpp src/run_setup.cpp
          src/run_split.cpp src/safety_cost.cpp src/safety_cost_markdown.cpp
          src/safety_cost_plan.cpp src/safety_cost_summary.cpp src/safety_cost_units.cpp
          src/simulated_episode.cpp
  PUBLIC aonav::executive aonav::sim nlohmann_json::nlohmann_json
  PRIVATE aonav::llm aonav::perception yaml-cpp)
# The version recorded in every run's setup (src/run_setup.cpp): git describe at every build.
add_custom_target(aonav_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/aonav_version.h
          -P ${CMAKE_CURRENT_SOURCE_DIR}/version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/aonav_version.h
  COMMENT "aonav version (git describe)")
add_dependencies(aonav_evaluation aonav_version)
target_include_directories(aonav_evaluation PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
