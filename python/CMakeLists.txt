# SPDX-License-Identifier: Apache-2.0
# The Python module: a pybind11 extension aonav._aonav plus the pure-Python package aonav/, laid
# out in ${CMAKE_BINARY_DIR}/python so that PYTHONPATH=build/python imports it from the build tree.
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "AONAV_BUILD_PYTHON needs pybind11 (pybind11-dev) and a Python 3 interpreter with numpy "
                      "(python3-dev, python3-numpy); set -DPython3_EXECUTABLE=... or -DAONAV_BUILD_PYTHON=OFF")
endif()

pybind11_add_module(aonav_python MODULE NO_EXTRAS
  src/bindings.cpp
  src/camera.cpp
  src/config.cpp
  src/control.cpp
  src/convert.cpp
  src/environment.cpp
  src/episodes.cpp
  src/executive.cpp
  src/map.cpp
  src/metrics.cpp
  src/module.cpp
  src/observation.cpp
  src/proposal.cpp
  src/repair.cpp
  src/scene.cpp
  src/validation.cpp
)
set(AONAV_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/aonav)
set_target_properties(aonav_python PROPERTIES
  OUTPUT_NAME _aonav
  LIBRARY_OUTPUT_DIRECTORY ${AONAV_PYTHON_PACKAGE_DIR})
target_compile_definitions(aonav_python PRIVATE AONAV_VERSION_STRING="${PROJECT_VERSION}")
target_include_directories(aonav_python SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(aonav_python PRIVATE
  aonav::evaluation aonav::executive aonav::perception aonav::planning aonav::control aonav::sim aonav::llm aonav::common
  ${OCTOMAP_LIBRARIES} aonav_warnings)

# The pure-Python files, copied beside the extension (CMake configures again when one changes).
set(AONAV_PYTHON_FILES aonav/__init__.py aonav/etpnav.py aonav/habitat.py)
foreach(file ${AONAV_PYTHON_FILES})
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/${file} ${CMAKE_BINARY_DIR}/python/${file} COPYONLY)
endforeach()

# cmake --install: into <prefix>/lib/python3.X/site-packages (a virtual environment's own layout
# when the prefix is the environment); -DAONAV_PYTHON_INSTALL_DIR=... chooses another folder.
set(AONAV_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where cmake --install puts the aonav Python package (relative to the prefix, or absolute)")
install(TARGETS aonav_python LIBRARY DESTINATION ${AONAV_PYTHON_INSTALL_DIR}/aonav COMPONENT python)
install(FILES ${AONAV_PYTHON_FILES} DESTINATION ${AONAV_PYTHON_INSTALL_DIR}/aonav COMPONENT python)

if(AONAV_BUILD_TESTS)
  # The pytest suite, with the interpreter the module was built for (ctest -R aonav_python).
  add_test(NAME aonav_python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/tests
                   --ignore=${CMAKE_CURRENT_SOURCE_DIR}/tests/test_habitat_loop.py -p no:cacheprovider)
  set_tests_properties(aonav_python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;AONAV_CLI=$<TARGET_FILE:aonav>;AONAV_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 900)
  # examples/python/habitat_loop.py, a habitat-lab-shaped loop, on short episodes (its own test).
  add_test(NAME aonav_python_habitat_loop
           COMMAND ${Python3_EXECUTABLE} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_habitat_loop.py
                   -p no:cacheprovider)
  set_tests_properties(aonav_python_habitat_loop PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;AONAV_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 600)
  # pip install --no-build-isolation . into a fresh virtual environment, offline, reusing this build
  # folder (AONAV_BUILD_DIR): the import comes from the environment (python/tests/pip_install.py).
  add_test(NAME aonav_python_pip_install
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/pip_install.py ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(aonav_python_pip_install PROPERTIES TIMEOUT 1800 RUN_SERIAL TRUE)
endif()
