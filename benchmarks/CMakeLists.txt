# SPDX-License-Identifier: Apache-2.0
# Google Benchmark programs; never part of ctest's pass/fail. `aonav bench` prints the
# anchor-relative figures the issues track.
add_executable(aonav_core_benchmarks core_benchmarks.cpp)
target_include_directories(aonav_core_benchmarks SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_core_benchmarks PRIVATE
  aonav::perception aonav::planning aonav::sim benchmark::benchmark aonav_warnings)
