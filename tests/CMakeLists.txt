# SPDX-License-Identifier: Apache-2.0
include(GoogleTest)

add_library(aonav_test_support INTERFACE)
target_include_directories(aonav_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(aonav_test_support INTERFACE
  AONAV_SHARED_DATA_DIR="${AONAV_SHARED_DATA_DIR}")

# One gtest binary per folder: aonav_add_test_suite(<folder> SOURCES ... LIBS ...)
function(aonav_add_test_suite folder)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  set(target aonav_${folder}_tests)
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} aonav_test_support GTest::gtest_main
                        aonav_warnings)
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

aonav_add_test_suite(common
  SOURCES common/path_io_test.cpp common/frames_test.cpp common/camera_model_test.cpp common/geometry_test.cpp
          common/thread_pool_test.cpp common/text_test.cpp
          common/parse_numbers_test.cpp common/output_paths_test.cpp
          common/record_file_reader_test.cpp common/subvoxel_evidence_test.cpp common/depth_proof_test.cpp
  LIBS aonav::common)

aonav_add_test_suite(perception
  SOURCES perception/occupancy_map_builder_test.cpp perception/map_update_agreement_test.cpp
          perception/map_io_test.cpp perception/frame_sequence_test.cpp
          perception/ground_segmenters_test.cpp perception/writes_test.cpp
          perception/top_down_image_test.cpp perception/annotation_test.cpp
  LIBS aonav::perception aonav::sim opencv_core opencv_imgcodecs)
target_include_directories(aonav_perception_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

aonav_add_test_suite(planning
  SOURCES planning/path_validator_test.cpp planning/path_repairer_test.cpp planning/differential_test.cpp
          planning/execution_guard_test.cpp
  LIBS aonav::planning aonav::perception aonav::sim aonav::control)
target_include_directories(aonav_planning_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

aonav_add_test_suite(benchmarks
  SOURCES benchmarks/existence_oracle_test.cpp benchmarks/statistics_test.cpp benchmarks/overlap_test.cpp
  LIBS aonav::benchmarks aonav::planning)
target_include_directories(aonav_benchmarks_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

aonav_add_test_suite(control
  SOURCES control/rotate_then_forward_controller_test.cpp
  LIBS aonav::control)

add_test(NAME aonav_cli_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/cli_test.sh $<TARGET_FILE:aonav>)
add_test(NAME aonav_cli_pseudolabels
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/pseudolabels_test.sh $<TARGET_FILE:aonav>)
add_test(NAME aonav_cli_protocol
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/apps/protocol_test.sh $<TARGET_FILE:aonav> ${PROJECT_SOURCE_DIR})
# No tracked text file names one machine's absolute path (under /work, /root or /home): a fresh
# clone elsewhere must find every path the README and the tests name. Skipped outside a git checkout.
add_test(NAME aonav_no_machine_paths
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/repository/machine_paths_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(aonav_no_machine_paths PROPERTIES SKIP_RETURN_CODE 77)

aonav_add_test_suite(sim
  SOURCES sim/embree_renderer_test.cpp sim/nav_mesh_test.cpp sim/mesh_collision_oracle_test.cpp
          sim/episode_test.cpp sim/metrics_test.cpp sim/environment_test.cpp sim/writes_test.cpp
          sim/mesh_loader_test.cpp sim/scene_catalog_test.cpp sim/episode_generator_test.cpp sim/scene_cache_test.cpp
          sim/waypoint_labels_test.cpp
  LIBS aonav::sim opencv_core opencv_imgcodecs)

aonav_add_test_suite(llm
  SOURCES llm/llm_client_test.cpp llm/cassette_test.cpp llm/answer_parser_test.cpp llm/proposers_test.cpp
          llm/http_segmenter_test.cpp llm/redaction_test.cpp
  LIBS aonav::llm aonav::resources nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads opencv_core opencv_imgcodecs)

aonav_add_test_suite(bt
  SOURCES bt/behavior_tree_test.cpp bt/bt_factory_test.cpp bt/tree_nodes_model_test.cpp bt/groot2_log_test.cpp
  LIBS aonav::bt tinyxml2::tinyxml2)

aonav_add_test_suite(executive
  SOURCES executive/config_test.cpp executive/proposal_step_test.cpp
          executive/navigation_test.cpp
  LIBS aonav::executive aonav::evaluation aonav::resources nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
       Threads::Threads)
target_include_directories(aonav_executive_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

# The runtime on its seam: a whole episode against a scripted aonav::Environment, in a binary that
# links the executive and not the simulator (its headers are not even on the include path).
aonav_add_test_suite(executive_seam
  SOURCES executive/navigation_seam_test.cpp
  LIBS aonav::executive)
target_include_directories(aonav_executive_seam_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

aonav_add_test_suite(evaluation
  SOURCES evaluation/regression_test.cpp evaluation/mesh_judge_test.cpp evaluation/execution_guard_mesh_test.cpp
          evaluation/mesh_validator_test.cpp evaluation/comparison_pictures_test.cpp
  LIBS aonav::evaluation aonav::control aonav::resources nlohmann_json::nlohmann_json yaml-cpp opencv_core
       opencv_imgcodecs)
target_include_directories(aonav_evaluation_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})

aonav_add_test_suite(distill
  SOURCES distill/label_check_test.cpp distill/label_records_test.cpp
  LIBS aonav::distill aonav::evaluation aonav::sim)

# The collision regression corpus: one test per case folder, discovered when ctest runs (a case
# added under tests/regression/cases is picked up without rebuilding).
add_executable(aonav_regression_tests regression/regression_cases_test.cpp)
target_link_libraries(aonav_regression_tests PRIVATE aonav::evaluation GTest::gtest aonav_warnings)
target_compile_definitions(aonav_regression_tests PRIVATE
  AONAV_REGRESSION_CASES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/regression/cases")
gtest_discover_tests(aonav_regression_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# Hostile input against the CLI (issue 11): each test runs `aonav` as a child under a time limit and
# an address-space cap and asserts exit 2 with a message naming the input, never a signal or a hang.
aonav_add_test_suite(robustness
  SOURCES robustness/writes_test.cpp robustness/map_files_test.cpp robustness/meshes_test.cpp
          robustness/trees_test.cpp robustness/llm_test.cpp robustness/cli_test.cpp
          robustness/episodes_test.cpp robustness/record_files_test.cpp
  LIBS Threads::Threads ZLIB::ZLIB nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
target_compile_definitions(aonav_robustness_tests PRIVATE AONAV_BINARY="$<TARGET_FILE:aonav>")
add_dependencies(aonav_robustness_tests aonav)

# The CLI end to end on a fake Habitat scene dataset written in the test (sim.scenes_dir, grouping
# by scene, shards by scene): runs the built aonav as a child.
aonav_add_test_suite(apps
  SOURCES apps/multi_scene_test.cpp apps/tree_command_test.cpp apps/run_command_test.cpp
          apps/safety_cost_command_test.cpp apps/pseudolabels_command_test.cpp
          apps/config_command_test.cpp apps/sim_commands_test.cpp apps/compare_command_test.cpp
          apps/propose_command_test.cpp apps/main_test.cpp
  LIBS aonav::sim aonav::bt aonav::executive aonav::perception tinyxml2::tinyxml2 assimp::assimp Threads::Threads
       nlohmann_json::nlohmann_json PkgConfig::HTTPLIB opencv_core opencv_imgcodecs)
target_include_directories(aonav_apps_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps)
target_include_directories(aonav_apps_tests SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(aonav_apps_tests PRIVATE AONAV_BINARY="$<TARGET_FILE:aonav>"
                           AONAV_TREES_DIR="${PROJECT_SOURCE_DIR}/config/trees"
                           AONAV_NAV2_TREES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bt/data/nav2")
add_dependencies(aonav_apps_tests aonav)
