#include "wait_policy.hpp"

#include <cstdlib>
#if defined(__linux__)
#include <unistd.h>
#endif

namespace sdv::programs {

void wait_passively_unless_chosen(char** argv) {
#if defined(__linux__)
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  // The program's own file, by its real path: exec'd as /proc/self/exe, the process would be
  // named "exe" (ps, top, pgrep and kill by name would no longer find it).
  char path[4096];
  const ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
  if (n <= 0 || n >= static_cast<ssize_t>(sizeof path - 1)) return;
  path[n] = '\0';
  // The variable is also what stops a second exec: the new process finds it set.
  if (setenv("OMP_WAIT_POLICY", "passive", 0) != 0) return;
  execv(path, argv);
  // Not reached unless the exec failed: run on as started (the variable stays set, harmlessly,
  // for any child process).
#else
  (void)argv;
#endif
}

}  // namespace sdv::programs
