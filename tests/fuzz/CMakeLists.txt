# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets (clang only). Any input must give a value or one of the project's documented
# errors (InvalidArgument and the types derived from it); a crash, another exception, a hang or a
# sanitizer report is a finding.
#
#   aonav_answer_parser_fuzz    LLM answers (llm/answer_parser)
#   aonav_path_json_fuzz        PATH.json (common/path_io: parsePathJson)
#   aonav_config_yaml_fuzz      executive config: YAML (configFromYaml) or "--set" lines (loadConfig)
#   aonav_bt_xml_fuzz           behaviour-tree XML: registerTreesFromText + createTree, navigation nodes registered;
#                               the nav2 dialect (v3 documents) + checkTrees
#   aonav_regression_case_fuzz  regression case folders: case.yaml, proposals.json, expect.yaml (readCase)
#   aonav_map_file_fuzz         OctoMap .bt / .ot bytes (perception/map_io: parseOcTree, as readOcTree)
#   aonav_mesh_fuzz             scene meshes PLY/OFF/OBJ/STL from memory (sim/mesh_loader: loadMeshFromMemory)
#   aonav_episode_file_fuzz     R2R-CE episode and ground-truth files, plain or gzip (readEpisodes, readGroundTruth)
#
# Build them in the ASan + UBSan build that CI uses (AONAV_SANITIZE also gives our libraries the
# fuzzer's coverage instrumentation), then run one, or all with run.sh (seeds: corpus/<name>/ and
# the repository's own config, tree and regression cases; token dictionaries: dict/; new inputs go
# to BUILD/fuzz-corpus/, reproducers to BUILD/fuzz-artifacts/<target>/):
#   cmake -S . -B build-asan -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
#     -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAONAV_SANITIZE=ON -DAONAV_BUILD_FUZZERS=ON  # (+ -O1 flags: scripts/test.sh)
#   cmake --build build-asan --target aonav_fuzzers
#   bash tests/fuzz/run.sh build-asan 60                        # every target, 60 s each
#   bash tests/fuzz/run.sh build-asan 600 aonav_bt_xml_fuzz     # one target, 10 minutes
#   build-asan/bin/aonav_bt_xml_fuzz -dict=tests/fuzz/dict/xml.dict -max_total_time=60 \
#     build-asan/fuzz-corpus/aonav_bt_xml_fuzz tests/fuzz/corpus/bt_xml  # by hand
#   build-asan/bin/aonav_bt_xml_fuzz crash-<sha1>               # replay a reproducer (crash-, leak-,
#                                                               # timeout- or oom-<sha1>)
# (ASAN_OPTIONS, UBSAN_OPTIONS and LSAN_OPTIONS as run.sh sets them; exclusions in tests/sanitizers/.)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "AONAV_BUILD_FUZZERS needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
if(NOT AONAV_SANITIZE)
  message(WARNING "AONAV_BUILD_FUZZERS without AONAV_SANITIZE: the libraries are neither sanitized nor "
                  "coverage-instrumented, so only the targets' own sources guide the fuzzers")
endif()

add_custom_target(aonav_fuzzers)

# aonav_add_fuzzer(<name> SOURCES ... LIBS ...): target aonav_<name>_fuzz.
function(aonav_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  set(target aonav_${name}_fuzz)
  add_executable(${target} ${ARG_SOURCES})
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${target} PRIVATE ${ARG_LIBS})
  add_dependencies(aonav_fuzzers ${target})
endfunction()

# The small parsers' sources are compiled into their targets so that libFuzzer's coverage
# instruments them in any build.
aonav_add_fuzzer(answer_parser
  SOURCES answer_parser_fuzz.cpp ${PROJECT_SOURCE_DIR}/llm/src/answer_parser.cpp
  LIBS aonav::common nlohmann_json::nlohmann_json)
target_include_directories(aonav_answer_parser_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/llm/include)

aonav_add_fuzzer(path_json
  SOURCES path_json_fuzz.cpp ${PROJECT_SOURCE_DIR}/common/src/path_io.cpp ${PROJECT_SOURCE_DIR}/common/src/text.cpp
  LIBS Eigen3::Eigen nlohmann_json::nlohmann_json aonav_warnings)
target_include_directories(aonav_path_json_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/common/include)

aonav_add_fuzzer(config_yaml SOURCES config_yaml_fuzz.cpp LIBS aonav::executive aonav_warnings)
aonav_add_fuzzer(bt_xml SOURCES bt_xml_fuzz.cpp LIBS aonav::executive aonav_warnings)
aonav_add_fuzzer(regression_case SOURCES regression_case_fuzz.cpp LIBS aonav::evaluation aonav_warnings)

# The file readers (issue 11): each input is one file, the first byte picking its format.
aonav_add_fuzzer(map_file SOURCES map_file_fuzz.cpp LIBS aonav::perception aonav_warnings)
target_include_directories(aonav_map_file_fuzz SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
aonav_add_fuzzer(mesh SOURCES mesh_fuzz.cpp LIBS aonav::sim aonav_warnings)
aonav_add_fuzzer(episode_file SOURCES episode_file_fuzz.cpp LIBS aonav::sim aonav_warnings)
