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
option(AONAV_BUILD_FUZZERS "Build the libFuzzer targets (clang)" OFF)
option(AONAV_ASAN "Build with AddressSanitizer" OFF)
option(AONAV_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
option(AONAV_TSAN "Build with ThreadSanitizer" OFF)
option(AONAV_SANITIZE "Build everything with ASan + UBSan, aborting on the first report (CI's sanitizer stage)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The Python module (python/): on by default when pybind11 and an interpreter with numpy are found.
# The interpreter is Debian's /usr/bin/python3 when it exists (-DPython3_EXECUTABLE=... overrides).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the aonav module")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy QUIET)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  set(_aonav_python_default ON)
else()
  set(_aonav_python_default OFF)
endif()
option(AONAV_BUILD_PYTHON "Build the Python module aonav (pybind11)" ${_aonav_python_default})
if(AONAV_BUILD_PYTHON)
  # The module links our static libraries into a shared object.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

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
if(AONAV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_compile_options(-fsanitize-ignorelist=${CMAKE_SOURCE_DIR}/tests/sanitizers/ubsan_ignorelist.txt)
  endif()
  # With the fuzzers in the same build, our libraries carry libFuzzer's coverage instrumentation
  # too (without it the fuzzers would only see the coverage of their own few lines).
  if(AONAV_BUILD_FUZZERS)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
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
find_package(tinyxml2 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(ZLIB REQUIRED)
find_package(CURL REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(PCL 1.12 REQUIRED COMPONENTS common sample_consensus segmentation)

# Where tests look for the read-only real data (skipped when absent).
set(AONAV_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Directory of the optional real data sets")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(AonavLibrary)  # aonav_library(): how every folder declares its library

add_subdirectory(common)
add_subdirectory(config)
add_subdirectory(perception)
add_subdirectory(planning)
add_subdirectory(control)
add_subdirectory(llm)
add_subdirectory(sim)
add_subdirectory(bt)
add_subdirectory(executive)
add_subdirectory(evaluation)
add_subdirectory(distill)
if(AONAV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
add_subdirectory(benchmarks)  # the bench measurements (always: the CLI calls them); Google Benchmark behind the option
add_subdirectory(apps)

if(AONAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# After enable_testing(): the module's pytest suite is a ctest test.
if(AONAV_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(AONAV_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

