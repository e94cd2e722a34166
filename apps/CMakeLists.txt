# SPDX-License-Identifier: Apache-2.0
add_executable(aonav
  main.cpp
  commands.cpp
  demo.cpp
  demo_scene.cpp
  bench.cpp
  compare_command.cpp
  cost_control.cpp
  json_output.cpp
  propose_command.cpp
  regress_command.cpp
  run_command.cpp
  run_setup.cpp
  sim_commands.cpp
)
target_include_directories(aonav SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav PRIVATE
  aonav::executive aonav::perception aonav::planning aonav::control aonav::sim aonav::llm
  nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::HTTPLIB opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp aonav_warnings)
# The version recorded in every run's setup (run_setup.cpp): git describe when CMake configures.
execute_process(COMMAND git describe --always --dirty --tags WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE AONAV_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _aonav_git)
if(NOT _aonav_git EQUAL 0 OR AONAV_GIT_DESCRIBE STREQUAL "")
  set(AONAV_GIT_DESCRIBE unknown)
endif()
set_source_files_properties(run_setup.cpp PROPERTIES COMPILE_DEFINITIONS "AONAV_VERSION=\"${AONAV_GIT_DESCRIBE}\"")
