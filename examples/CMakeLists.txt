# Build information for --version and report.json (examples/build_info.hpp): regenerated on every
# build, recompiled only when the commit changes.
set(SDV_BUILD_INFO_CPP ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_custom_target(sdv_build_info_gen
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DSDV_VERSION=${PROJECT_VERSION}
          "-DSDV_BUILD_TYPE=${CMAKE_BUILD_TYPE}"
          -DTEMPLATE=${CMAKE_CURRENT_SOURCE_DIR}/build_info.cpp.in -DOUT=${SDV_BUILD_INFO_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/build_info.cmake
  BYPRODUCTS ${SDV_BUILD_INFO_CPP}
  VERBATIM)
# With it, what every program calls first: the OpenMP wait policy (examples/wait_policy.hpp).
add_library(sdv_build_info STATIC ${SDV_BUILD_INFO_CPP} wait_policy.cpp)
add_dependencies(sdv_build_info sdv_build_info_gen)
set_target_properties(sdv_build_info PROPERTIES POSITION_INDEPENDENT_CODE ON)  # the Python module links it too
target_include_directories(sdv_build_info PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(sdv_online_sac sdv_online_sac.cpp)
target_link_libraries(sdv_online_sac PRIVATE sdv_project_options)

# Writes HDF5 files when HDF5 was found; otherwise it makes the datasets and prints summaries.
add_executable(sdv_make_dataset sdv_make_dataset.cpp)
target_link_libraries(sdv_make_dataset PRIVATE sdv_project_options)

# Needs HDF5 (the sdv_hdf5 target exists only when it was found).
if(TARGET sdv_hdf5)
  add_executable(sdv_dataset_info sdv_dataset_info.cpp)
  target_link_libraries(sdv_dataset_info PRIVATE sdv_project_options)
  # Per-dimension errors of a phase-1 fit's models on its dataset, and the penalty they imply.
  add_executable(sdv_fit_info sdv_fit_info.cpp)
  target_link_libraries(sdv_fit_info PRIVATE sdv_project_options)
endif()

add_executable(sdv_quickstart sdv_quickstart.cpp)
target_link_libraries(sdv_quickstart PRIVATE sdv_project_options)
target_compile_definitions(sdv_quickstart PRIVATE SDV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
find_package(Threads REQUIRED)
target_link_libraries(sdv_quickstart PRIVATE Threads::Threads)

add_executable(sdv_train sdv_train.cpp)
# Threads: the progress display's ticker (io/progress.hpp).
target_link_libraries(sdv_train PRIVATE sdv_project_options Threads::Threads)

# The paper's toy tasks (appendix B): SDV and SDV-n side by side, seconds per run.
add_executable(sdv_toy sdv_toy.cpp)
target_link_libraries(sdv_toy PRIVATE sdv_project_options)

# The MuJoCo locomotion environments where MuJoCo was found: --env halfcheetah|hopper|walker2d.
if(TARGET sdv_mujoco)
  foreach(t sdv_online_sac sdv_train sdv_make_dataset)
    target_link_libraries(${t} PRIVATE sdv_mujoco)
  endforeach()
  if(TARGET sdv_fit_info)
    target_link_libraries(sdv_fit_info PRIVATE sdv_mujoco)
  endif()
endif()

foreach(t sdv_online_sac sdv_make_dataset sdv_quickstart sdv_train sdv_toy sdv_fit_info sdv_dataset_info)
  if(TARGET ${t})
    target_link_libraries(${t} PRIVATE sdv_build_info)
  endif()
endforeach()
