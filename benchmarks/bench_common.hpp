#pragma once
// Shared helpers for sdv_bench. Thread counts are benchmark arguments (omp_set_num_threads), so
// one run reports 1 and 2 threads side by side.
#include <benchmark/benchmark.h>
#if defined(_OPENMP)
#include <omp.h>
#endif

namespace sdv::bench {
inline void set_threads(int n) {
#if defined(_OPENMP)
  omp_set_num_threads(n);
#else
  (void)n;
#endif
}
inline void thread_args(benchmark::internal::Benchmark* b) {
  b->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
}
}  // namespace sdv::bench
