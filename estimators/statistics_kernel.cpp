#include "estimators/statistics_kernel.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <utility>

namespace gradcomp {

namespace {

// Four doubles as one value (GCC vector extension): on an AVX target one 256-bit
// operation, otherwise two SSE2 ones; lane-wise IEEE multiplications and additions
// either way, never fused.
typedef double V4 __attribute__((vector_size(32), aligned(32)));

// The vectors of the triangle: row i, columns 4 v ... 4 v + 3 for v >= i / 4 (37 of
// them; a vector's columns below i or beyond 12 are computed and not used).
struct TriangleVector {
  int row, column;
};
constexpr auto kRowVectors = [] {
  std::array<TriangleVector, 37> t{};
  int n = 0;
  for (int i = 0; i < kProductWidth; ++i)
    for (int v = i / 4; v < kProductStride / 4; ++v) t[static_cast<std::size_t>(n++)] = {i, 4 * v};
  return t;
}();
constexpr int kSlice = 8;  // vectors accumulated together: independent additions in flight

// (Everything below is inlined into each variant, so that it is compiled for its target.)
// Vectors [kSlice S, kSlice S + kSlice) of the triangle, accumulated over the group in
// registers, sample after sample: each vector's sum in sample order, several sums
// interleaved so that the additions' latency overlaps.
template <int S>
[[gnu::always_inline]] inline void AddSlice(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  constexpr int kFirst = kSlice * S;
  constexpr int kCount = std::min<int>(kSlice, static_cast<int>(kRowVectors.size()) - kFirst);
  V4 acc[kCount];
  for (int q = 0; q < kCount; ++q) {
    const TriangleVector& rv = kRowVectors[static_cast<std::size_t>(kFirst + q)];
    std::memcpy(&acc[q], &sums.sum[rv.row][rv.column], sizeof(V4));
  }
  for (std::size_t k = 0; k < count; ++k) {
    const double* z = group.z[k];
    for (int q = 0; q < kCount; ++q) {
      const TriangleVector& rv = kRowVectors[static_cast<std::size_t>(kFirst + q)];
      const double zi = z[rv.row];
      const V4 b = {zi, zi, zi, zi};
      V4 zj;
      std::memcpy(&zj, z + rv.column, sizeof(V4));
      acc[q] = acc[q] + b * zj;
    }
  }
  for (int q = 0; q < kCount; ++q) {
    const TriangleVector& rv = kRowVectors[static_cast<std::size_t>(kFirst + q)];
    std::memcpy(&sums.sum[rv.row][rv.column], &acc[q], sizeof(V4));
  }
}

template <int... S>
[[gnu::always_inline]] inline void AddRows(ProductSums& sums, const ProductGroup& group, std::size_t count,
                                           std::integer_sequence<int, S...>) {
  (AddSlice<S>(sums, group, count), ...);
}
constexpr int kSlices = (static_cast<int>(kRowVectors.size()) + kSlice - 1) / kSlice;

}  // namespace

void AddProductsPortable(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  AddRows(sums, group, count, std::make_integer_sequence<int, kSlices>());
}

__attribute__((target("avx"))) void AddProductsAvx(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  AddRows(sums, group, count, std::make_integer_sequence<int, kSlices>());
}

bool HasAvx() {
  static const bool avx = __builtin_cpu_supports("avx");
  return avx;
}

void AddProducts(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  if (HasAvx()) AddProductsAvx(sums, group, count);
  else AddProductsPortable(sums, group, count);
}

}  // namespace gradcomp
