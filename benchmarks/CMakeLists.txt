find_package(benchmark REQUIRED)
add_executable(sdv_bench bench_main.cpp bench_nn.cpp bench_rl.cpp bench_sdv.cpp)
target_link_libraries(sdv_bench PRIVATE sdv_project_options benchmark::benchmark)
