#pragma once
// The programs' --threads flag, read and handed to OpenMP in one place. The library itself never
// sets a thread count (it runs in whatever OpenMP team its caller gives it); a program does, once,
// before any work, from its own flag.
#include <sdv/io/cli.hpp>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace sdv::programs {

/// Reads --threads (1 to 256: InvalidArgument, exit code 2, names the flag and the value
/// otherwise, with or without OpenMP) and makes it OpenMP's thread count.
inline void use_threads_flag(const io::Cli& cli) {
  const int threads = static_cast<int>(cli.integer("threads", 1, 256));
#if defined(_OPENMP)
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
}

}  // namespace sdv::programs
