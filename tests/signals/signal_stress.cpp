// Signals while oneDNN computes (sdv/io/deferred_signals.hpp). The main thread runs f32 products
// through sdv's oneDNN backend in a loop, a second thread sends the process SIGUSR1 every 50 us,
// and SIGUSR1 has a handler (as Python's SIGINT has).
//   signal_stress [SECONDS]        the signal is held back by io::DeferredSignals and let through
//                                  with deliver() between products: must end cleanly, with every
//                                  handler call outside a product (exit 1 otherwise).
//   signal_stress --raw [SECONDS]  nothing held back, as a program with a plain handler: on
//                                  oneDNN 2.x's gemm:jit kernels (ONEDNN_MAX_CPU_ISA=AVX2, or any
//                                  CPU without AVX-512) glibc soon aborts on a corrupted heap,
//                                  oneDNN's bug (issue #4845); not run by the tests.
#include <sdv/io/deferred_signals.hpp>
#include <sdv/nn/dnnl_matmul.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <thread>
#include <vector>

#include <unistd.h>

namespace {
volatile std::sig_atomic_t g_in_product = 0;   // set around each product
std::atomic<long> g_handled{0}, g_inside{0};  // handler calls; those that came during a product
extern "C" void on_signal(int) {
  g_handled.fetch_add(1, std::memory_order_relaxed);
  if (g_in_product) g_inside.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace sdv;
  int a = 1;
  const bool raw = argc > a && std::strcmp(argv[a], "--raw") == 0;
  if (raw) ++a;
  if (argc > a + 1 || (argc > a && std::atof(argv[a]) <= 0)) {
    std::fprintf(stderr, "usage: signal_stress [--raw] [SECONDS > 0]\n");
    return 2;
  }
  const double seconds = argc > a ? std::atof(argv[a]) : 3.0;
  std::signal(SIGUSR1, on_signal);

  // A layer's product, as in training: 256 x 256 weights on a batch of 256 columns.
  nn::dnnl_backend::MatmulKey key;
  key.m = key.n = key.k = key.lda = key.ldb = key.ldc = 256;
  nn::dnnl_backend::Matmuls mm;
  std::printf("oneDNN implementation: %s; %s\n", mm.implementation(key).c_str(),
              raw ? "signals not held back" : "signals held back (io::DeferredSignals)");
  std::fflush(stdout);

  std::atomic<bool> done{false};
  std::thread sender;
  long products = 0, wrong = 0;
  {
    std::optional<io::DeferredSignals> held;
    if (!raw) held.emplace(std::initializer_list<int>{SIGUSR1});
    sender = std::thread([&] {
      const io::DeferredSignals own({SIGUSR1});  // never handled on this thread
      while (!done.load()) {
        kill(getpid(), SIGUSR1);
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
    });
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
      // Fresh buffers each time, so that a damaged heap shows in malloc's own checks.
      std::vector<float> A(256 * 256, 1.f), B(256 * 256, 1.f), C(256 * 256, 0.f);
      g_in_product = 1;
      mm.run(key, A.data(), B.data(), C.data());
      g_in_product = 0;
      if (C[0] != 256.f || C.back() != 256.f) ++wrong;
      ++products;
      if (held) held->deliver();
    }
    done = true;
    sender.join();
  }
  std::printf("%ld products (%ld wrong), %ld handler calls, %ld of them during a product\n", products, wrong,
              g_handled.load(), g_inside.load());
  if (raw) return 0;
  if (wrong != 0 || g_handled.load() == 0 || g_inside.load() != 0) {
    std::printf("FAILED: expected right products, some handler calls, none during a product\n");
    return 1;
  }
  std::printf("signals held back: handled only between products\n");
  return 0;
}
