# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets (clang only):
#   cmake -S . -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DAONAV_BUILD_FUZZERS=ON
#   cmake --build build-fuzz --target aonav_answer_parser_fuzz
#   build-fuzz/bin/aonav_answer_parser_fuzz -max_total_time=60
# The parser source is compiled into the target so that libFuzzer's coverage instruments it.
add_executable(aonav_answer_parser_fuzz answer_parser_fuzz.cpp ${PROJECT_SOURCE_DIR}/llm/src/answer_parser.cpp)
target_include_directories(aonav_answer_parser_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/llm/include)
target_compile_options(aonav_answer_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(aonav_answer_parser_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(aonav_answer_parser_fuzz PRIVATE aonav::common nlohmann_json::nlohmann_json)
