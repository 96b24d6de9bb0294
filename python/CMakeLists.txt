# The `sdv` Python module (pybind11 + NumPy; Debian: pybind11-dev python3-dev python3-numpy),
# built into ${CMAKE_BINARY_DIR}/python, and its pytest suite (python3-pytest, python3-h5py).
# Debian's /usr/bin/python3 is preferred: a pyenv or venv python3 first on PATH usually lacks
# Debian's numpy, and a module built for another interpreter version does not import.
if(SDV_SANITIZE)
  # An ASan-instrumented extension cannot load into an uninstrumented interpreter.
  message(STATUS "sdv: Python module not built in a sanitizer build (SDV_SANITIZE)")
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
set(_sdv_numpy_rc 1)
if(Python_FOUND)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy" RESULT_VARIABLE _sdv_numpy_rc
                  OUTPUT_QUIET ERROR_QUIET)
endif()
if(NOT (Python_FOUND AND pybind11_FOUND AND _sdv_numpy_rc EQUAL 0))
  message(STATUS "sdv: Python module not built (needs pybind11-dev, python3-dev and python3-numpy; "
                 "python: ${Python_EXECUTABLE})")
  return()
endif()

# NO_EXTRAS: no link-time optimisation (a serial LTO link of this one file takes minutes).
pybind11_add_module(sdv_python NO_EXTRAS src/module.cpp)
set_target_properties(sdv_python PROPERTIES OUTPUT_NAME sdv
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
# sdv's own build settings (OpenMP, -march=native, HDF5): the same arithmetic as the programs,
# so a Python run and a C++ run with the same settings agree bit for bit.
target_link_libraries(sdv_python PRIVATE sdv_project_options)
if(TARGET sdv::mujoco)
  target_link_libraries(sdv_python PRIVATE sdv::mujoco)
endif()
# sdv.__version__, and sdv.build_info: the programs' --version line (examples/build_info.hpp).
target_compile_definitions(sdv_python PRIVATE SDV_VERSION="${PROJECT_VERSION}")
if(TARGET sdv_build_info)
  target_link_libraries(sdv_python PRIVATE sdv_build_info)
  target_compile_definitions(sdv_python PRIVATE SDV_HAVE_BUILD_INFO)
endif()
message(STATUS "sdv: building the Python module for ${Python_EXECUTABLE} (${Python_VERSION})")

if(SDV_BUILD_TESTS)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest" RESULT_VARIABLE _sdv_pytest_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(_sdv_pytest_rc EQUAL 0)
    add_test(NAME python_pytest
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(python_pytest PROPERTIES TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_NUM_THREADS=1;SDV_SOURCE_DIR=${PROJECT_SOURCE_DIR};SDV_BUILD_DIR=${CMAKE_BINARY_DIR}")
  else()
    message(STATUS "sdv: ${Python_EXECUTABLE} has no pytest (python3-pytest); skipping the Python tests")
  endif()
endif()
