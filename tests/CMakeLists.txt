find_package(GTest REQUIRED)
include(GoogleTest)

# Few executables: header-only code compiles slowly, so tests are grouped by layer.
function(sdv_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE sdv_project_options GTest::gtest GTest::gtest_main)
  # One thread unless a test sets its own: the CI machine is shared and small.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
endfunction()

sdv_test(sdv_test_core test_core.cpp test_nn.cpp test_gaussian.cpp test_backend.cpp)
# Counts every heap allocation across steps (it replaces malloc, and wraps oneDNN's execute to tell
# oneDNN's own allocations apart), hence its own executable.
# Not in sanitizer builds: ASan owns malloc there.
if(NOT SDV_SANITIZE)
  sdv_test(sdv_test_alloc_count test_alloc_count.cpp)
  target_link_libraries(sdv_test_alloc_count PRIVATE ${CMAKE_DL_LIBS})
  set_target_properties(sdv_test_alloc_count PROPERTIES ENABLE_EXPORTS ON)  # readable SDV_ALLOC_TRACE stacks
endif()
sdv_test(sdv_test_data test_envs_data.cpp)
# Signals while oneDNN computes: held back by io::DeferredSignals, handled between products, never
# during one. ONEDNN_MAX_CPU_ISA=AVX2 makes oneDNN pick its gemm:jit kernels, whatever this CPU
# has: those under a running handler corrupt the heap (oneDNN issue #4845; `sdv_signal_stress --raw`).
if(SDV_DNNL_FOUND)
  find_package(Threads REQUIRED)
  add_executable(sdv_signal_stress signals/signal_stress.cpp)
  target_link_libraries(sdv_signal_stress PRIVATE sdv_project_options Threads::Threads)
  add_test(NAME signals_during_onednn COMMAND sdv_signal_stress 3)
  set_tests_properties(signals_during_onednn PROPERTIES TIMEOUT 60
                       ENVIRONMENT "ONEDNN_MAX_CPU_ISA=AVX2;OMP_NUM_THREADS=1")
endif()
# The no-allocation test defines EIGEN_RUNTIME_NO_MALLOC, so it is its own translation unit and
# executable (the macro changes Eigen's code paths).
sdv_test(sdv_test_no_malloc test_no_malloc.cpp)
sdv_test(sdv_test_rl test_sac.cpp)
sdv_test(sdv_test_sdv test_sdv.cpp)
# Dataset, normaliser, reward scale and the D4RL HDF5 loader; turns on Eigen's no-allocation
# guard (EIGEN_RUNTIME_NO_MALLOC) for the normaliser, hence its own executable.
sdv_test(sdv_test_dataset test_dataset.cpp)
# Dataset collection (random / medium / medium-replay / expert) with tiny SAC networks.
sdv_test(sdv_test_collect test_collect.cpp)

# D4RL files as h5py writes them (bool flags, vlen strings) through sdv_dataset_info, when a
# python3 with h5py is there (Debian: python3-h5py). sdv_dataset_info is defined later (examples/),
# so test for what it needs rather than for the target.
if(TARGET sdv_hdf5 AND SDV_BUILD_EXAMPLES)
  find_program(SDV_PYTHON3 python3 HINTS /usr/bin)
  if(SDV_PYTHON3)
    execute_process(COMMAND ${SDV_PYTHON3} -c "import h5py, numpy"
                    RESULT_VARIABLE SDV_H5PY_RC OUTPUT_QUIET ERROR_QUIET)
    if(SDV_H5PY_RC EQUAL 0)
      add_test(NAME d4rl_external_check
        COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/d4rl_external_check.sh $<TARGET_FILE:sdv_dataset_info>
                ${SDV_PYTHON3} ${PROJECT_SOURCE_DIR}/benchmarks/make_d4rl_file.py
                ${CMAKE_CURRENT_BINARY_DIR}/d4rl_external_check)
      set_tests_properties(d4rl_external_check PROPERTIES TIMEOUT 300)
    else()
      message(STATUS "sdv: ${SDV_PYTHON3} has no h5py; skipping the d4rl_external_check test")
    endif()
  endif()
endif()

# Consumers: a tiny project against the installed package, and one through add_subdirectory.
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND} -DSDV_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_install -DMODE=install
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
add_test(NAME consumer_add_subdirectory
  COMMAND ${CMAKE_COMMAND} -DSDV_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_subdir -DMODE=subdirectory
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(consumer_find_package consumer_add_subdirectory PROPERTIES TIMEOUT 600)

# Eigen alone: the programs (and the Python module) built with HDF5, MuJoCo and oneDNN switched off,
# linking none of them; each header compiled on its own; the quickstart run end to end; and what
# needs a missing dependency refused by name (exit code 2, sdv.InvalidArgument).
add_test(NAME eigen_only_build
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/eigen_only/run.sh ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/eigen_only "${CMAKE_CXX_COMPILER_LAUNCHER}")
set_tests_properties(eigen_only_build PROPERTIES TIMEOUT 900 COST 300)

# Kill-and-resume: SIGKILL at random points, --resume, bitwise identical policy and scores.
if(TARGET sdv_train AND TARGET sdv_make_dataset)
  add_test(NAME kill_and_resume
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/resume/kill_resume.sh $<TARGET_FILE_DIR:sdv_train>
            ${CMAKE_CURRENT_BINARY_DIR}/kill_resume)
  set_tests_properties(kill_and_resume PROPERTIES TIMEOUT 300 COST 40 ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# Bad-input campaign (Reliability, item 3): every loader fed malformed files in C++ (one process,
# so it prints the number of cases), and every program fed bad flags and files by a shell driver.
add_executable(sdv_test_bad_input bad_input/test_bad_input.cpp)
target_link_libraries(sdv_test_bad_input PRIVATE sdv_project_options GTest::gtest GTest::gtest_main)
add_test(NAME bad_input_loaders COMMAND sdv_test_bad_input)
set_tests_properties(bad_input_loaders PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
if(SDV_BUILD_EXAMPLES)
  set(SDV_BAD_FILES_HELPER "")
  if(TARGET sdv_hdf5)
    add_executable(sdv_bad_input_files bad_input/make_bad_files.cpp)
    target_link_libraries(sdv_bad_input_files PRIVATE sdv_project_options)
    set(SDV_BAD_FILES_HELPER $<TARGET_FILE:sdv_bad_input_files>)
  endif()
  # The examples are defined after tests/, so they are named by generator expressions.
  add_test(NAME bad_input_programs
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/run_bad_input.sh $<TARGET_FILE_DIR:sdv_train>
            ${CMAKE_CURRENT_BINARY_DIR}/bad_input_programs ${SDV_BAD_FILES_HELPER})
  set_tests_properties(bad_input_programs PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# COST on the long tests here and below (seconds, ctest -j1 beside a training run): a clean clone
# has no ctest cost data, so without it ctest starts them last and the suite ends waiting on them
# (sweep_slurm alone took 703 s on a loaded 2-core machine); with it they start first.
# The sweep tool (scripts/sdv_sweep, Python 3 standard library): on this machine, with the tool
# and its runs killed at random moments (same table after rerunning), bad sweep files, refused
# run directories and a failing run; and on a real single-node Slurm on localhost (installed from
# Debian's packages by the test itself; skipped, saying why, where that is impossible), with
# preempted and requeued array tasks ending bitwise identical to local runs.
if(TARGET sdv_train AND TARGET sdv_make_dataset AND EXISTS /usr/bin/python3)
  add_test(NAME sweep_local
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/local_sweep.sh $<TARGET_FILE_DIR:sdv_train>
            ${CMAKE_CURRENT_BINARY_DIR}/sweep_local)
  set_tests_properties(sweep_local PROPERTIES TIMEOUT 900 COST 170 ENVIRONMENT OMP_NUM_THREADS=1)
  add_test(NAME sweep_slurm
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/slurm_sweep.sh $<TARGET_FILE_DIR:sdv_train>
            ${CMAKE_CURRENT_BINARY_DIR}/sweep_slurm)
  set_tests_properties(sweep_slurm PROPERTIES TIMEOUT 900 COST 430 SKIP_RETURN_CODE 77 ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# `sdv_sweep table` (the README's results table from the results folders' results.csv): cells,
# bars, --into and bad input, on hand-written CSV files (Python alone, a second).
if(EXISTS /usr/bin/python3)
  add_test(NAME sweep_table
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/table.sh ${CMAKE_CURRENT_BINARY_DIR}/sweep_table)
  set_tests_properties(sweep_table PROPERTIES TIMEOUT 120)
endif()

# Same seed and thread count: bitwise identical outputs from every program.
if(TARGET sdv_train AND TARGET sdv_make_dataset AND TARGET sdv_dataset_info)
  add_test(NAME determinism_all_programs
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/determinism.sh $<TARGET_FILE_DIR:sdv_train>
            ${CMAKE_CURRENT_BINARY_DIR}/determinism)
  set_tests_properties(determinism_all_programs PROPERTIES TIMEOUT 900 COST 270)
endif()
# sdv_make_dataset writes data that miss their level, names the level, and exits 1 (seconds).
if(TARGET sdv_make_dataset)
  add_test(NAME make_dataset_levels
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_dataset_levels.sh $<TARGET_FILE_DIR:sdv_make_dataset>
            ${CMAKE_CURRENT_BINARY_DIR}/make_dataset_levels)
  set_tests_properties(make_dataset_levels PROPERTIES TIMEOUT 300 ENVIRONMENT OMP_NUM_THREADS=1)
endif()
# The paper's toy tasks: environments, datasets, and SDV against SDV-n (about a minute).
sdv_test(sdv_test_toy test_toy.cpp)

# MuJoCo locomotion environments, only where MuJoCo was found (the sdv_mujoco target). The unit
# tests run with Eigen's no-allocation guard compiled in (the step test turns it on).
if(TARGET sdv_mujoco)
  add_executable(sdv_test_mujoco test_mujoco.cpp)
  target_link_libraries(sdv_test_mujoco PRIVATE sdv_project_options sdv_mujoco GTest::gtest GTest::gtest_main)
  target_compile_definitions(sdv_test_mujoco PRIVATE EIGEN_RUNTIME_NO_MALLOC)
  gtest_discover_tests(sdv_test_mujoco TEST_PREFIX "mujoco." DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
  # Equivalence with Gym v3 (issue 6's bar): each class against a re-implementation on raw
  # mjModel/mjData; and, when Gym's model files are given (-DSDV_GYM_MUJOCO_ASSETS=DIR or the
  # environment variable of that name at test time), Gym's files against the bundled ones.
  add_executable(sdv_mujoco_equivalence mujoco_equivalence.cpp)
  target_link_libraries(sdv_mujoco_equivalence PRIVATE sdv_project_options sdv_mujoco)
  set(SDV_GYM_MUJOCO_ASSETS "" CACHE PATH "Directory with Gym's half_cheetah.xml, hopper.xml, walker2d.xml (optional)")
  if(SDV_GYM_MUJOCO_ASSETS)
    add_test(NAME mujoco_equivalence COMMAND sdv_mujoco_equivalence --gym-dir ${SDV_GYM_MUJOCO_ASSETS})
  else()
    add_test(NAME mujoco_equivalence COMMAND sdv_mujoco_equivalence)
  endif()
  set_tests_properties(mujoco_equivalence PROPERTIES TIMEOUT 600)
endif()
