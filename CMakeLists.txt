cmake_minimum_required(VERSION 3.20)
project(sdv VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 library for model-based offline RL (SDV)")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SDV_IS_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(SDV_IS_TOP_LEVEL ON)
endif()

option(SDV_BUILD_TESTS      "Build sdv's tests"                       ${SDV_IS_TOP_LEVEL})
option(SDV_BUILD_EXAMPLES   "Build sdv's example programs"            ${SDV_IS_TOP_LEVEL})
option(SDV_BUILD_BENCHMARKS "Build sdv's benchmarks (sdv_bench)"      ${SDV_IS_TOP_LEVEL})
option(SDV_INSTALL          "Generate sdv's install rules"            ON)
# Project-only build options: they affect sdv's own executables, never consumers of sdv::sdv.
option(SDV_NATIVE  "Compile sdv's own programs with -march=native"    ${SDV_IS_TOP_LEVEL})
option(SDV_OPENMP  "Let sdv's own programs use OpenMP threads in Eigen" ON)
option(SDV_USE_BLAS "Link sdv's own programs to a BLAS: MLP products and Eigen products use ?gemm" OFF)
option(SDV_WITH_HDF5 "Enable D4RL HDF5 support when HDF5 is found"    ON)
option(SDV_SANITIZE "Build sdv's tests with ASan and UBSan"           OFF)
option(SDV_WITH_MUJOCO "Enable the MuJoCo locomotion environments when MuJoCo 2.2 is found" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(sdv INTERFACE)
add_library(sdv::sdv ALIAS sdv)
target_compile_features(sdv INTERFACE cxx_std_20)
target_include_directories(sdv INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sdv INTERFACE Eigen3::Eigen)

# MuJoCo locomotion environments (include/sdv/envs/mujoco.hpp): optional, the core needs Eigen only.
# sdv::mujoco links MuJoCo, defines SDV_WITH_MUJOCO (builtin.hpp then registers halfcheetah, hopper
# and walker2d) and SDV_MUJOCO_MODEL_DIR, where the bundled MJCF models are found at run time: the
# source tree's assets/mujoco in a build tree, <prefix>/share/sdv/mujoco once installed.
set(SDV_MUJOCO_FOUND OFF)
set(SDV_MUJOCO_VIA_CONFIG OFF)
if(SDV_WITH_MUJOCO)
  find_package(mujoco CONFIG QUIET)
  if(mujoco_FOUND AND TARGET mujoco::mujoco AND NOT mujoco_VERSION VERSION_LESS 2.2)
    set(SDV_MUJOCO_FOUND ON)
    set(SDV_MUJOCO_VIA_CONFIG ON)
    set(SDV_MUJOCO_LINK mujoco::mujoco)
  else()
    # Packages without a CMake config: the header and the library.
    find_path(SDV_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
    find_library(SDV_MUJOCO_LIBRARY NAMES mujoco)
    if(SDV_MUJOCO_INCLUDE_DIR AND SDV_MUJOCO_LIBRARY)
      set(SDV_MUJOCO_FOUND ON)
      set(SDV_MUJOCO_LINK ${SDV_MUJOCO_LIBRARY})
    endif()
  endif()
  if(SDV_MUJOCO_FOUND)
    add_library(sdv_mujoco INTERFACE)
    add_library(sdv::mujoco ALIAS sdv_mujoco)
    set_target_properties(sdv_mujoco PROPERTIES EXPORT_NAME mujoco)
    target_link_libraries(sdv_mujoco INTERFACE sdv ${SDV_MUJOCO_LINK})
    if(SDV_MUJOCO_INCLUDE_DIR)
      target_include_directories(sdv_mujoco INTERFACE ${SDV_MUJOCO_INCLUDE_DIR})
    endif()
    target_compile_definitions(sdv_mujoco INTERFACE SDV_WITH_MUJOCO=1
      $<BUILD_INTERFACE:SDV_MUJOCO_MODEL_DIR="${PROJECT_SOURCE_DIR}/assets/mujoco">
      $<INSTALL_INTERFACE:SDV_MUJOCO_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/sdv/mujoco">)
    message(STATUS "sdv: MuJoCo found (${SDV_MUJOCO_LINK}); building the MuJoCo environments")
  else()
    message(STATUS "sdv: MuJoCo not found; the MuJoCo environments are not built (SDV_WITH_MUJOCO)")
  endif()
endif()

if(SDV_INSTALL)
  install(DIRECTORY assets/mujoco/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sdv/mujoco
          FILES_MATCHING PATTERN "*.xml")
  if(SDV_MUJOCO_FOUND)
    install(TARGETS sdv_mujoco EXPORT sdvMujocoTargets)
    install(EXPORT sdvMujocoTargets NAMESPACE sdv:: DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/sdv)
  endif()
  install(TARGETS sdv EXPORT sdvTargets)
  install(DIRECTORY include/sdv DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(SDV_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/sdv)
  install(EXPORT sdvTargets NAMESPACE sdv:: DESTINATION ${SDV_CMAKE_DIR})
  configure_package_config_file(cmake/sdvConfig.cmake.in
    ${PROJECT_BINARY_DIR}/sdvConfig.cmake INSTALL_DESTINATION ${SDV_CMAKE_DIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/sdvConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${PROJECT_BINARY_DIR}/sdvConfig.cmake ${PROJECT_BINARY_DIR}/sdvConfigVersion.cmake
    DESTINATION ${SDV_CMAKE_DIR})
endif()

if(SDV_BUILD_TESTS OR SDV_BUILD_EXAMPLES OR SDV_BUILD_BENCHMARKS)
  # Private settings for sdv's own executables only.
  add_library(sdv_project_options INTERFACE)
  target_link_libraries(sdv_project_options INTERFACE sdv::sdv)
  # GCC 12 warns spuriously inside its own AVX-512 intrinsics headers when Eigen uses them, and
  # about std::string copies (-Wrestrict, GCC bug 105329).
  target_compile_options(sdv_project_options INTERFACE -Wall -Wextra
    $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized -Wno-restrict>)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  if(SDV_NATIVE)
    target_compile_options(sdv_project_options INTERFACE -march=native)
  endif()
  if(SDV_OPENMP)
    find_package(OpenMP)
    if(OpenMP_CXX_FOUND)
      target_link_libraries(sdv_project_options INTERFACE OpenMP::OpenMP_CXX)
    endif()
  endif()
  if(SDV_USE_BLAS)
    find_package(BLAS REQUIRED)
    target_compile_definitions(sdv_project_options INTERFACE SDV_USE_BLAS EIGEN_USE_BLAS)
    target_link_libraries(sdv_project_options INTERFACE BLAS::BLAS)
  endif()
  if(SDV_WITH_HDF5)
    enable_language(C)
    find_package(HDF5 COMPONENTS C)
    if(HDF5_FOUND)
      add_library(sdv_hdf5 INTERFACE)
      target_include_directories(sdv_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
      target_link_libraries(sdv_hdf5 INTERFACE ${HDF5_LIBRARIES})
      target_compile_definitions(sdv_hdf5 INTERFACE SDV_WITH_HDF5=1 ${HDF5_DEFINITIONS})
      target_link_libraries(sdv_project_options INTERFACE sdv_hdf5)
    endif()
  endif()
  if(SDV_SANITIZE)
    target_compile_options(sdv_project_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(sdv_project_options INTERFACE -fsanitize=address,undefined)
  endif()
endif()

# Examples first: some tests drive the programs.
if(SDV_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SDV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SDV_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
