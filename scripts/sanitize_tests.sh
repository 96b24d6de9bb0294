#!/usr/bin/env bash
# Sanitizers (Reliability, item 4): builds sdv's tests and programs in a separate directory with
# -DSDV_SANITIZE=ON (AddressSanitizer + UndefinedBehaviorSanitizer on sdv's own targets), with
# UBSan aborting on the first error (-fno-sanitize-recover=undefined), and runs them with ctest.
# Everything runs but the few tests that train for a minute or more and the consumer builds
# (SANITIZE_EXCLUDE, below; all run unsanitized in scripts/run_tests.sh): unit, gradient,
# no-allocation, loader, D4RL and bad-input tests, the programs' bad-input campaign included.
#
#   bash scripts/sanitize_tests.sh        # BUILD_DIR (build-sanitize), JOBS (nproc)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
BUILD=${BUILD_DIR:-build-sanitize}
JOBS=${JOBS:-$(nproc)}
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# -O1: compiles ~40% faster than -O3 and is what the sanitizers are tuned for; -g1 gives file:line
# in reports; NDEBUG as in the Release run. -Wno-uninitialized: at -O1 GCC 12 warns hundreds of
# times inside its own AVX-512 intrinsics headers (immintrin.h) as Eigen uses them. Benchmarks are not tests: not built.
# The Eigen backend only (-DSDV_WITH_DNNL=OFF): the sanitizers check sdv's own code, and oneDNN's
# uninstrumented JIT kernels and process-lifetime caches are not sdv's to report on.
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DSDV_SANITIZE=ON -DSDV_BUILD_BENCHMARKS=OFF -DSDV_WITH_DNNL=OFF \
  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DCMAKE_CXX_FLAGS="-fno-sanitize-recover=undefined -g1 -Wno-uninitialized" \
  "${launcher[@]}"
t0=$SECONDS
cmake --build "$BUILD" -j"$JOBS"
echo "sanitize_tests.sh: build took $((SECONDS - t0))s"

# allocator_may_return_null=1: libhdf5 mallocs sizes read from corrupt headers and handles NULL
# (the loader tests feed it such files); glibc returns NULL there too. A C++ `new` that fails
# still aborts with a report, so sdv's own allocations stay checked.
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/fuzz/lsan.supp:print_suppressions=0}
# Excluded: the tests that train for a minute or more (SAC solving Pendulum, the toy tasks'
# SDV-vs-SDV-n claim, kill-and-resume and determinism, which train every program twice; the
# sweep tool's tests, which train some 15 tiny runs each and start a Slurm) and the consumer builds
# and the Eigen-only build (separate projects, built without sanitizers). All of them run unsanitized in
# scripts/run_tests.sh.
exclude=${SANITIZE_EXCLUDE:-'^consumer_|^eigen_only_build$|SacPendulum|ToyClaim|^determinism_all_programs$|^kill_and_resume$|^sweep_'}
echo "sanitize_tests.sh: ctest -E '$exclude'"
t0=$SECONDS
ctest --test-dir "$BUILD" --output-on-failure -j"$JOBS" -E "$exclude"
echo "sanitize_tests.sh: tests took $((SECONDS - t0))s"
