find_package(GTest REQUIRED)
include(GoogleTest)

# Few executables: header-only code compiles slowly, so tests are grouped by layer.
function(sdv_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE sdv_project_options GTest::gtest GTest::gtest_main)
  # One thread unless a test sets its own: the CI machine is shared and small.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT OMP_NUM_THREADS=1)
endfunction()

sdv_test(sdv_test_core test_core.cpp test_nn.cpp test_gaussian.cpp)
# The no-allocation test defines EIGEN_RUNTIME_NO_MALLOC, so it is its own translation unit and
# executable (the macro changes Eigen's code paths).
sdv_test(sdv_test_no_malloc test_no_malloc.cpp)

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
