find_package(benchmark REQUIRED)
add_executable(sdv_bench bench_main.cpp bench_nn.cpp bench_rl.cpp bench_sdv.cpp)
target_link_libraries(sdv_bench PRIVATE sdv_project_options benchmark::benchmark)
# MuJoCo environment steps against the raw mj_step loop, where MuJoCo was found.
if(TARGET sdv_mujoco)
  target_sources(sdv_bench PRIVATE bench_mujoco.cpp)
  target_link_libraries(sdv_bench PRIVATE sdv_mujoco)
endif()

add_executable(sdv_phase2_memory phase2_memory.cpp)
target_link_libraries(sdv_phase2_memory PRIVATE sdv_project_options)
if(SDV_BUILD_TESTS)
  # The issue's memory bar, checked in CI: a 1M dataset and a full 1M model buffer under 1 GB.
  add_test(NAME phase2_memory_under_1GB COMMAND sdv_phase2_memory --limit-mb 1024)
  set_tests_properties(phase2_memory_under_1GB PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
endif()

# Projected core-hours of one full-protocol run from measured step times (hopper and
# walker2d/halfcheetah shapes; the environment's steps where MuJoCo was found).
add_executable(sdv_protocol_projection protocol_projection.cpp)
target_link_libraries(sdv_protocol_projection PRIVATE sdv_project_options benchmark::benchmark)
if(TARGET sdv_mujoco)
  target_link_libraries(sdv_protocol_projection PRIVATE sdv_mujoco)
endif()

# The FLOP counts of sdv_bench and the projection against hand counts of the layer shapes.
add_executable(sdv_flop_counts_check flop_counts_check.cpp)
target_link_libraries(sdv_flop_counts_check PRIVATE sdv_project_options)
if(SDV_BUILD_TESTS)
  add_test(NAME flop_counts_match_hand_counts COMMAND sdv_flop_counts_check)
endif()

# C++ side of benchmarks/act_timing.py (Python's Policy.act against the same work in C++).
add_executable(sdv_act_timing act_timing.cpp)
target_link_libraries(sdv_act_timing PRIVATE sdv_project_options)

# The weight-gradient product in both layouts, timed call by call in alternation (the figures
# behind Mlp::transposes_input on the machine at hand).
add_executable(sdv_product_layouts product_layouts.cpp)
target_link_libraries(sdv_product_layouts PRIVATE sdv_project_options)
