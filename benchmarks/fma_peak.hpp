#pragma once
// The core's FP32 peak, measured: 12 independent chains of fused multiply-adds (enough to cover the
// FMA latency on both FMA pipes of Zen 3 / Zen 4 / Skylake-X), 2 FLOPs per lane, 512-bit where the
// CPU has AVX-512, else 256-bit (AVX2 + FMA). Compiled with function attributes (nothing is pushed
// onto the rest of the build) and run only where the CPU has them; NaN elsewhere.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define SDV_BENCH_HAVE_FMA_PEAK 1
#endif

namespace sdv::bench {

#if defined(SDV_BENCH_HAVE_FMA_PEAK)
__attribute__((target("avx512f"))) inline double fma_chains_seconds(long iters, float& sink) {
  __m512 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm512_set1_ps(1.0f + 0.001f * static_cast<float>(i));
  const __m512 m = _mm512_set1_ps(0.9999999f), a = _mm512_set1_ps(1e-7f);
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < iters; ++k)
    for (int i = 0; i < 12; ++i) acc[i] = _mm512_fmadd_ps(acc[i], m, a);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  __m512 t = acc[0];
  for (int i = 1; i < 12; ++i) t = _mm512_add_ps(t, acc[i]);
  sink += _mm512_reduce_add_ps(t);  // keeps the chains alive
  return s;
}

__attribute__((target("avx2,fma"))) inline double fma_chains_seconds_256(long iters, float& sink) {
  __m256 acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm256_set1_ps(1.0f + 0.001f * static_cast<float>(i));
  const __m256 m = _mm256_set1_ps(0.9999999f), a = _mm256_set1_ps(1e-7f);
  const auto t0 = std::chrono::steady_clock::now();
  for (long k = 0; k < iters; ++k)
    for (int i = 0; i < 12; ++i) acc[i] = _mm256_fmadd_ps(acc[i], m, a);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  __m256 t = acc[0];
  for (int i = 1; i < 12; ++i) t = _mm256_add_ps(t, acc[i]);
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, t);
  for (float x : lanes) sink += x;  // keeps the chains alive
  return s;
}
#endif

/// The vector width fma_peak_gflops measures: "AVX-512", "AVX2" or "" (none: NaN).
inline const char* fma_peak_isa() {
#if defined(SDV_BENCH_HAVE_FMA_PEAK)
  if (__builtin_cpu_supports("avx512f")) return "AVX-512";
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return "AVX2";
#endif
  return "";
}

/// GFLOP/s of one thread at the FP32 FMA peak (best of 5 runs of about 40 ms); NaN without
/// AVX-512 or AVX2 + FMA.
inline double fma_peak_gflops() {
#if defined(SDV_BENCH_HAVE_FMA_PEAK)
  const std::string isa = fma_peak_isa();
  if (isa.empty()) return std::numeric_limits<double>::quiet_NaN();
  const bool wide = isa == "AVX-512";
  const long iters = wide ? 20000000 : 40000000;
  float sink = 0;
  double best = 1e30;
  for (int r = 0; r < 5; ++r)
    best = std::min(best, wide ? fma_chains_seconds(iters, sink) : fma_chains_seconds_256(iters, sink));
  volatile float keep = sink;
  (void)keep;
  return 12.0 * (wide ? 16 : 8) * 2 * static_cast<double>(iters) / best * 1e-9;
#else
  return std::numeric_limits<double>::quiet_NaN();
#endif
}

}  // namespace sdv::bench
