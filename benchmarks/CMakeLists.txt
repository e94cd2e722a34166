# SPDX-License-Identifier: Apache-2.0
# The measurements of `aonav bench` (a library the CLI calls) and, behind AONAV_BUILD_BENCHMARKS, the
# Google Benchmark program over the same kernels. Neither is part of ctest's pass/fail.
aonav_library(benchmarks OCTOMAP_HEADERS
  SOURCES src/statistics.cpp src/existence_oracle.cpp src/map_update.cpp src/swept_check.cpp src/route.cpp
          src/repair.cpp src/decisions.cpp src/rendering_and_models.cpp src/loopback_llm_server.cpp
          src/overlap.cpp src/report.cpp src/throughput.cpp src/bench_sections.cpp src/bench_driver.cpp
  PUBLIC aonav::executive aonav::perception aonav::planning nlohmann_json::nlohmann_json
  PRIVATE aonav::control aonav::evaluation aonav::sim aonav::llm PkgConfig::HTTPLIB Threads::Threads)

if(AONAV_BUILD_BENCHMARKS)
  add_executable(aonav_core_benchmarks core_benchmarks.cpp)
  target_include_directories(aonav_core_benchmarks SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(aonav_core_benchmarks PRIVATE
    aonav::benchmarks aonav::evaluation aonav::executive aonav::control aonav::perception aonav::planning aonav::sim
    benchmark::benchmark aonav_warnings)
endif()
