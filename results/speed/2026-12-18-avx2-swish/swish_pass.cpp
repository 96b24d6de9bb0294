#include <Eigen/Dense>
#include <chrono>
#include <ctime>
static double cpu_now() { timespec ts; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }
#include <cstdio>
using M = Eigen::MatrixXf;
int main() {
  const int R = 256, C = 256, L = 3, N = 400;
  M z0 = M::Random(R, C) * 4, z(R, C), a(R, C);
  Eigen::VectorXf b = Eigen::VectorXf::Random(R);
  auto t = [&](auto&& f) {
    double best = 1e9;
    for (int rep = 0; rep < 5; ++rep) {
      double t0 = cpu_now();
      for (int i = 0; i < N; ++i) for (int l = 0; l < L; ++l) { z = z0; f(); }
      best = std::min(best, (cpu_now() - t0) / N);
    }
    return best * 1e3;
  };
  auto copy_only = t([&] {});
  auto cur = t([&] {
    for (int j = 0; j < C; ++j) {
      auto zc = z.col(j).array();
      a.col(j).array() = zc;
      zc = (1.0f + (-zc).exp()).inverse();
      a.col(j).array() *= zc;
    }
  });
  M a2 = a, z2 = z;
  auto tanh_v = t([&] {
    for (int j = 0; j < C; ++j) {
      auto zc = z.col(j).array();
      a.col(j).array() = zc;
      zc = (0.5f * zc).tanh() * 0.5f + 0.5f;
      a.col(j).array() *= zc;
    }
  });
  std::printf("copy %.4f ms, current swish pass %.4f ms (net %.4f), tanh form %.4f ms (net %.4f) per 3 layers\n", copy_only, cur,
              cur - copy_only, tanh_v, tanh_v - copy_only);
  // accuracy of tanh form vs exp form
  M s1 = (1.0f + (-z0.array()).exp()).inverse().matrix(), s2 = ((0.5f * z0.array()).tanh() * 0.5f + 0.5f).matrix();
  std::printf("max |diff| %.3g\n", (s1 - s2).cwiseAbs().maxCoeff());
}
