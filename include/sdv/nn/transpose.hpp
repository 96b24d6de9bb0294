#pragma once
// Out-of-place matrix transpose for column-major blocks: dst(j, i) = src(i, j).
//
// Used where a product runs faster on an explicit transpose than on a transposed operand
// (nn/mlp.hpp: the weight gradient dZ A^T on oneDNN's gemm:jit). Floats go through 8 x 8 tiles in
// AVX registers where the compiler targets AVX; everything else through cache-sized scalar tiles.
// Either way every element is copied exactly, so the choice changes no result.
#include <sdv/core/types.hpp>

#include <algorithm>
#include <type_traits>

#if defined(__AVX__)
#include <immintrin.h>
#endif

namespace sdv::nn {

namespace detail {

template <class S>
inline void transpose_scalar(const S* src, Index lds, Index rows, Index cols, S* dst, Index ldd) {
  constexpr Index kTile = 32;
  for (Index j0 = 0; j0 < cols; j0 += kTile)
    for (Index i0 = 0; i0 < rows; i0 += kTile) {
      const Index je = std::min(cols, j0 + kTile), ie = std::min(rows, i0 + kTile);
      for (Index i = i0; i < ie; ++i)
        for (Index j = j0; j < je; ++j) dst[i * ldd + j] = src[j * lds + i];
    }
}

#if defined(__AVX__)
// The 8 x 8 tile at src (leading dimension lds) into dst (leading dimension ldd), transposed.
inline void transpose_tile8(const float* src, Index lds, float* dst, Index ldd) {
  __m256 r0 = _mm256_loadu_ps(src + 0 * lds), r1 = _mm256_loadu_ps(src + 1 * lds);
  __m256 r2 = _mm256_loadu_ps(src + 2 * lds), r3 = _mm256_loadu_ps(src + 3 * lds);
  __m256 r4 = _mm256_loadu_ps(src + 4 * lds), r5 = _mm256_loadu_ps(src + 5 * lds);
  __m256 r6 = _mm256_loadu_ps(src + 6 * lds), r7 = _mm256_loadu_ps(src + 7 * lds);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  const __m256 t4 = _mm256_unpacklo_ps(r4, r5), t5 = _mm256_unpackhi_ps(r4, r5);
  const __m256 t6 = _mm256_unpacklo_ps(r6, r7), t7 = _mm256_unpackhi_ps(r6, r7);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  _mm256_storeu_ps(dst + 0 * ldd, _mm256_permute2f128_ps(u0, u4, 0x20));
  _mm256_storeu_ps(dst + 1 * ldd, _mm256_permute2f128_ps(u1, u5, 0x20));
  _mm256_storeu_ps(dst + 2 * ldd, _mm256_permute2f128_ps(u2, u6, 0x20));
  _mm256_storeu_ps(dst + 3 * ldd, _mm256_permute2f128_ps(u3, u7, 0x20));
  _mm256_storeu_ps(dst + 4 * ldd, _mm256_permute2f128_ps(u0, u4, 0x31));
  _mm256_storeu_ps(dst + 5 * ldd, _mm256_permute2f128_ps(u1, u5, 0x31));
  _mm256_storeu_ps(dst + 6 * ldd, _mm256_permute2f128_ps(u2, u6, 0x31));
  _mm256_storeu_ps(dst + 7 * ldd, _mm256_permute2f128_ps(u3, u7, 0x31));
}
#endif

}  // namespace detail

/// dst (cols x rows, leading dimension ldd) = the transpose of src (rows x cols, leading
/// dimension lds), both column-major. Allocates nothing.
template <class S>
void transpose(const S* src, Index lds, Index rows, Index cols, S* dst, Index ldd) {
#if defined(__AVX__)
  if constexpr (std::is_same_v<S, float>) {
    // 8 x 8 tiles, walked in 32-column panels so the rows written stay in cache; the ragged
    // right and bottom edges go through the scalar loop.
    const Index r8 = rows - rows % 8, c8 = cols - cols % 8;
    constexpr Index kPanel = 32;
    for (Index j0 = 0; j0 < c8; j0 += kPanel) {
      const Index je = std::min(c8, j0 + kPanel);
      for (Index i = 0; i < r8; i += 8)
        for (Index j = j0; j < je; j += 8) detail::transpose_tile8(src + j * lds + i, lds, dst + i * ldd + j, ldd);
    }
    if (r8 < rows) detail::transpose_scalar(src + r8, lds, rows - r8, cols, dst + r8 * ldd, ldd);
    if (c8 < cols) detail::transpose_scalar(src + c8 * lds, lds, r8, cols - c8, dst + c8, ldd);
    return;
  }
#endif
  detail::transpose_scalar(src, lds, rows, cols, dst, ldd);
}

}  // namespace sdv::nn
