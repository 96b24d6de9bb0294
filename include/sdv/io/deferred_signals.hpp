#pragma once
// Signals held back while sdv computes, and taken or let through where it is safe.
//
// Why: oneDNN 2.x's generated f32 GEMM kernels ("gemm:jit", which oneDNN picks for every f32
// product on a CPU without AVX-512, and with ONEDNN_MAX_CPU_ISA=AVX2) point the stack register at
// a heap buffer while they run (oneDNN issue #4845, fixed in oneDNN 3.11.2 by pull request #4855;
// Debian 12 ships 2.6). A signal handler that runs on such a thread has its frame written into
// the heap, and glibc aborts later ("corrupted size vs. prev_size while consolidating", seen
// after SIGTERM in sdv_train). tests/signals/signal_stress.cpp shows it in seconds. So no handler
// may run on a thread that is inside oneDNN:
// - programs block SIGINT and SIGTERM in every thread and read them from their stop test (take());
// - embedders with handlers of their own (Python's Ctrl-C) hold the signals back while sdv
//   computes and let them through at points of sdv's own code (deliver()).
// POSIX only. The mask is the calling thread's: construct, use and destroy on one thread.
#include <csignal>
#include <ctime>
#include <initializer_list>

#include <pthread.h>
#include <signal.h>  // POSIX: sigset_t, pthread_sigmask, sigtimedwait, sigpending

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace sdv::io {

class DeferredSignals {
 public:
  /// Blocks `signals` in the calling thread and so in every thread it starts from now on (they
  /// inherit its mask: OpenMP's pool, std::thread). `openmp_pool`: also in the OpenMP threads that
  /// exist already (they keep it blocked; they only compute).
  explicit DeferredSignals(std::initializer_list<int> signals = {SIGINT, SIGTERM}, bool openmp_pool = false) {
    sigemptyset(&set_);
    for (int s : signals) sigaddset(&set_, s);
    block(openmp_pool);
  }

  /// Every asynchronous signal: all but the faults a thread raises itself, which cannot wait
  /// (and SIGKILL and SIGSTOP, which nothing can block).
  struct AllAsynchronous {};
  explicit DeferredSignals(AllAsynchronous, bool openmp_pool = false) {
    sigfillset(&set_);
    for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGABRT, SIGSYS, SIGKILL, SIGSTOP}) sigdelset(&set_, s);
    block(openmp_pool);
  }

  DeferredSignals(const DeferredSignals&) = delete;
  DeferredSignals& operator=(const DeferredSignals&) = delete;

  /// Restores the thread's mask: signals still pending are delivered now, as they would have been.
  ~DeferredSignals() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }

  /// A pending signal of the set, consumed (no handler runs for it), or 0 when none is pending.
  int take() {
    const timespec zero{0, 0};
    const int s = sigtimedwait(&set_, nullptr, &zero);
    return s > 0 ? s : 0;
  }

  /// Lets the set's pending signals through here, where this thread runs sdv's own code (their
  /// handlers run now, on a sound stack), and holds the set back again. Cheap when none waits.
  void deliver() {
    if (!pending()) return;
    pthread_sigmask(SIG_SETMASK, &previous_, nullptr);  // the kernel delivers them on the way back
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
  }

  /// Whether a signal of the set is waiting.
  bool pending() const {
    sigset_t p;
    sigpending(&p);
    for (int s = 1; s < NSIG; ++s)
      if (sigismember(&set_, s) == 1 && sigismember(&p, s) == 1) return true;
    return false;
  }

  /// Whether `signal` is blocked in the calling thread (for tests and checks).
  static bool blocked_here(int signal) {
    sigset_t now;
    pthread_sigmask(SIG_BLOCK, nullptr, &now);
    return sigismember(&now, signal) == 1;
  }

 private:
  void block(bool openmp_pool) {
    pthread_sigmask(SIG_BLOCK, &set_, &previous_);
#if defined(_OPENMP)
    if (openmp_pool && !omp_in_parallel() && omp_get_max_threads() > 1) {
#pragma omp parallel
      {
        if (omp_get_thread_num() != 0) pthread_sigmask(SIG_BLOCK, &set_, nullptr);
      }
    }
#else
    (void)openmp_pool;
#endif
  }

  sigset_t set_;
  sigset_t previous_;
};

}  // namespace sdv::io
