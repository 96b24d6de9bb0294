#include "wait_policy.hpp"

#include <cstdlib>
#if defined(__linux__)
#include <unistd.h>
#endif

namespace sdv::programs {

void wait_passively_unless_chosen(char** argv) {
#if defined(__linux__)
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  // The variable is also what stops a second exec: the new process finds it set.
  if (setenv("OMP_WAIT_POLICY", "passive", 0) != 0) return;
  execv("/proc/self/exe", argv);
  // Not reached unless the exec failed: run on as started (the variable stays set, harmlessly,
  // for any child process).
#else
  (void)argv;
#endif
}

}  // namespace sdv::programs
