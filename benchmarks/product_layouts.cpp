// The weight-gradient product dW = dZ A^T of a layer in its two forms, timed call by call in
// alternation so that a busy, shared machine slows both alike (separate benchmark processes could
// not tell a 10% difference apart there): oneDNN on the transposed operand as stored, against an
// explicit transposed copy of A (nn/transpose.hpp) and the plain product. nn::Mlp takes the copy
// where this measured it faster (Mlp::transposes_input); this program shows the figures behind
// that rule on the machine at hand, with the implementation oneDNN picks.
//
//   sdv_product_layouts [--calls N]      (1 thread; shapes: rows x inputs x batch)
#include <sdv/core/types.hpp>
#include <sdv/nn/gemm.hpp>
#include <sdv/nn/transpose.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

using namespace sdv;
using Clock = std::chrono::steady_clock;

namespace {

double median_us(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2] * 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  int calls = 1500;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("usage: sdv_product_layouts [--calls N]\n\nTimes dW = dZ A^T on oneDNN, the transposed operand "
                  "as stored against a transposed copy + the plain product, call by call in alternation "
                  "(1 thread; median of N calls each, default 1500).\n");
      return 0;
    }
    if (a == "--calls" && i + 1 < argc) {
      calls = std::atoi(argv[++i]);
      if (calls >= 1) continue;
    }
    std::fprintf(stderr, "sdv_product_layouts: error: bad argument '%s' (expected --calls N, N >= 1)\n", a.c_str());
    return 2;
  }
#if !defined(SDV_WITH_DNNL)
  std::printf("this build has no oneDNN backend: nothing to compare (Eigen packs both layouts alike)\n");
  return 0;
#else
#if defined(_OPENMP)
  omp_set_num_threads(1);
#endif
  // A layer's outputs x inputs, the batch, and the threads its rows are split across (each thread
  // forms its rows of dW from the whole batch, as Mlp::backward_prepared does).
  struct Shape {
    Index outputs, inputs, batch;
    int threads;
  };
  const Shape shapes[] = {{256, 256, 256, 1}, {256, 256, 256, 2}, {128, 128, 256, 1}, {200, 200, 256, 1},
                          {64, 256, 256, 1},  {256, 64, 256, 1},  {64, 64, 256, 1},   {18, 256, 256, 1}};
  std::printf("%-26s %12s %22s %8s  %s\n", "layer out x in, batch", "A^T as is", "copy + plain product", "ratio",
              "oneDNN implementation");
  for (const Shape& s : shapes) {
    const Index ld = s.outputs, m = s.outputs / s.threads, n = s.inputs, k = s.batch;
    nn::GemmArena<float> arena;
    arena.set_backend(nn::Backend::Dnnl);
    const Matrix<float> dz = Matrix<float>::Random(ld, k), a = Matrix<float>::Random(n, k);
    Matrix<float> at(k, n), w1(ld, n), w2(ld, n);
    // One thread's rows (the first m of ld) from the whole batch; the copy is one thread's share of
    // the transpose (its columns of A), as in Mlp.
    auto as_is = [&] { arena.gemm<Eigen::ColMajor, Eigen::RowMajor>(m, n, k, dz.data(), ld, a.data(), n, w1.data(), ld, false); };
    auto copied = [&] {
      nn::transpose(a.data(), n, n, k / s.threads, at.data(), k);
      arena.gemm<Eigen::ColMajor, Eigen::ColMajor>(m, n, k, dz.data(), ld, at.data(), k, w2.data(), ld, false);
    };
    for (int i = 0; i < 20; ++i) as_is(), copied();
    std::vector<double> t1, t2;
    for (int i = 0; i < calls; ++i) {
      const auto c0 = Clock::now();
      as_is();
      const auto c1 = Clock::now();
      copied();
      const auto c2 = Clock::now();
      t1.push_back(std::chrono::duration<double>(c1 - c0).count());
      t2.push_back(std::chrono::duration<double>(c2 - c1).count());
    }
    nn::transpose(a.data(), n, n, k, at.data(), k);  // all of it, for the check
    copied();
    if ((w1.topRows(m) - w2.topRows(m)).cwiseAbs().maxCoeff() > 1e-3f * w1.topRows(m).cwiseAbs().maxCoeff()) {
      std::fprintf(stderr, "sdv_product_layouts: error: the two forms disagree on %ld x %ld x %ld\n", long(m), long(n), long(k));
      return 1;
    }
    nn::dnnl_backend::MatmulKey key;
    key.m = m, key.n = n, key.k = k, key.lda = ld, key.ldb = k, key.ldc = ld;
    const std::string shape = std::to_string(ld) + " x " + std::to_string(n) + ", " + std::to_string(k) +
                              (s.threads > 1 ? ", " + std::to_string(m) + " rows of " + std::to_string(s.threads) : "");
    const double u1 = median_us(t1), u2 = median_us(t2);
    std::printf("%-26s %9.1f us %19.1f us %7.2fx  %s\n", shape.c_str(), u1, u2, u1 / u2,
                arena.dnnl().implementation(key).c_str());
  }
  return 0;
#endif
}
