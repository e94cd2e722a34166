# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.22)
# C is declared because PCL (used by later components) pulls in VTK, whose MPI target needs MPI's C API.
project(aonav VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AONAV_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(AONAV_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AONAV_BUILD_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(AONAV_ASAN "Build with AddressSanitizer" OFF)
option(AONAV_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
option(AONAV_TSAN "Build with ThreadSanitizer" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_library(aonav_warnings INTERFACE)
target_compile_options(aonav_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(AONAV_WARNINGS_AS_ERRORS)
  target_compile_options(aonav_warnings INTERFACE -Werror)
endif()

set(_aonav_sanitizers "")
if(AONAV_ASAN)
  list(APPEND _aonav_sanitizers address)
endif()
if(AONAV_UBSAN)
  list(APPEND _aonav_sanitizers undefined)
endif()
if(AONAV_TSAN)
  list(APPEND _aonav_sanitizers thread)
endif()
if(_aonav_sanitizers)
  string(REPLACE ";" "," _aonav_san "${_aonav_sanitizers}")
  add_compile_options(-fsanitize=${_aonav_san} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_aonav_san})
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)
find_package(fcl REQUIRED)
find_package(ompl REQUIRED)
# OMPL's config appends Boost libraries whose development symlinks Debian does not install;
# libompl.so already carries them as runtime dependencies.
find_library(AONAV_OMPL_LIBRARY NAMES ompl HINTS ${OMPL_LIBRARY_DIRS} REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)

# Where tests look for the read-only real data (skipped when absent).
set(AONAV_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Directory of the optional real data sets")

add_subdirectory(common)
add_subdirectory(perception)
add_subdirectory(planning)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(apps)

if(AONAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(AONAV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()
