#include "estimators/statistics_kernel.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <immintrin.h>
#include <utility>

namespace gradcomp {

namespace {

// Doubles as one value (GCC vector extension): four, one 256-bit operation, on an AVX
// target; two, one SSE2 operation, otherwise. Lane-wise IEEE multiplications and
// additions either way, never fused.
template <bool kAvx>
struct Lanes {
  typedef double type __attribute__((vector_size(kAvx ? 32 : 16), aligned(kAvx ? 32 : 16)));
};

// The vectors of four entries, each acc += z[broadcast] * z[column .. column + 3] into
// `to`: for the columns below 12, row i's vectors at columns 4 v, v = i / 4 .. 2 (24);
// for column 12, the vectors of entries 4 g .. 4 g + 3 times z_12, g = 0 .. 3 (4; the
// last holds z_12 z_12 and three padding lanes). 28 vectors for the 91 sums.
enum class Part { kSum, kLast };
struct TriangleVector {
  int broadcast, column;  // in `sum` (Part::kSum), broadcast is also the row
  Part part;
  double* To(ProductSums& s) const { return part == Part::kSum ? &s.sum[broadcast][column] : &s.last[column]; }
};
constexpr int kLastColumn = kProductWidth - 1;
constexpr auto kRowVectors = [] {
  std::array<TriangleVector, 28> t{};
  int n = 0;
  for (int i = 0; i < kLastColumn; ++i)
    for (int v = i / 4; v < kLastColumn / 4; ++v) t[static_cast<std::size_t>(n++)] = {i, 4 * v, Part::kSum};
  for (int g = 0; g < kProductStride / 4; ++g) t[static_cast<std::size_t>(n++)] = {kLastColumn, 4 * g, Part::kLast};
  return t;
}();
// Vectors accumulated together (independent additions in flight), as many as the
// sixteen registers hold beside the operands: 10 of four doubles (one AVX register
// each; 4, 7, 9, 12 and 14 measured slower), 4 on SSE2 (two registers each).
template <bool kAvx>
constexpr int kSlice = kAvx ? 10 : 4;

// (Everything below is inlined into each variant, so that it is compiled for its target.)
// Vectors [kSlice S, kSlice S + kSlice) of the triangle, accumulated over the group in
// registers, sample after sample: each vector's sum in sample order, several sums
// interleaved so that the additions' latency overlaps. Without AVX each vector of
// four is two of two.
template <bool kAvx, int S>
[[gnu::always_inline]] inline void AddSlice(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  using V = typename Lanes<kAvx>::type;
  constexpr int kWidth = sizeof(V) / sizeof(double), kParts = 4 / kWidth;
  constexpr int kFirst = kSlice<kAvx> * S;
  constexpr int kCount = std::min<int>(kSlice<kAvx>, static_cast<int>(kRowVectors.size()) - kFirst);
  V acc[kCount * kParts];
  for (int q = 0; q < kCount; ++q)
    std::memcpy(&acc[kParts * q], kRowVectors[static_cast<std::size_t>(kFirst + q)].To(sums), 4 * sizeof(double));
  for (std::size_t k = 0; k < count; ++k) {
    const double* z = group.z[k];
    for (int q = 0; q < kCount; ++q) {
      const TriangleVector& rv = kRowVectors[static_cast<std::size_t>(kFirst + q)];
      const double zi = z[rv.broadcast];
      V b;
      if constexpr (kAvx) b = V{zi, zi, zi, zi};
      else b = V{zi, zi};
      for (int part = 0; part < kParts; ++part) {
        V zj;
        std::memcpy(&zj, z + rv.column + kWidth * part, sizeof(V));
        acc[kParts * q + part] = acc[kParts * q + part] + b * zj;
      }
    }
  }
  for (int q = 0; q < kCount; ++q)
    std::memcpy(kRowVectors[static_cast<std::size_t>(kFirst + q)].To(sums), &acc[kParts * q], 4 * sizeof(double));
}

template <bool kAvx, int... S>
[[gnu::always_inline]] inline void AddRows(ProductSums& sums, const ProductGroup& group, std::size_t count,
                                           std::integer_sequence<int, S...>) {
  (AddSlice<kAvx, S>(sums, group, count), ...);
}
template <bool kAvx>
constexpr int kSlices = (static_cast<int>(kRowVectors.size()) + kSlice<kAvx> - 1) / kSlice<kAvx>;

// With AVX-512 the triangle takes 18 vectors of eight, few enough that all their sums
// stay in registers for the whole group (32 registers): rows 0 .. 3 at columns 0 and 8,
// rows 4 .. 7 at column 4, rows 8 .. 11 at column 8, and column 12 at entries 0 and 8.
// Each multiplies a broadcast entry by z[column .. column + 7]; a vector at column 8 of
// `sum` writes back its first four lanes only (columns 8 .. 11: the other four are the
// products of entries 12 .. 15, not part of the triangle).
struct WideVector : TriangleVector {
  int lanes;  // written back: 8, or 4 at column 8 of `sum`
};
constexpr auto kWideVectors = [] {
  std::array<WideVector, 18> t{};
  int n = 0;
  for (int i = 0; i < kLastColumn; ++i) {
    if (i < 4) t[static_cast<std::size_t>(n++)] = {{i, 0, Part::kSum}, 8};
    if (i < 4 || i >= 8) t[static_cast<std::size_t>(n++)] = {{i, 8, Part::kSum}, 4};
    else t[static_cast<std::size_t>(n++)] = {{i, 4, Part::kSum}, 8};
  }
  t[static_cast<std::size_t>(n++)] = {{kLastColumn, 0, Part::kLast}, 8};
  t[static_cast<std::size_t>(n++)] = {{kLastColumn, 8, Part::kLast}, 8};
  return t;
}();

template <std::size_t... V>
__attribute__((target("avx512f"), always_inline)) inline void AddWide(ProductSums& sums, const ProductGroup& group,
                                                                     std::size_t count, std::index_sequence<V...>) {
  __m512d acc[sizeof...(V)];
  constexpr auto mask = [](const WideVector& v) { return static_cast<__mmask8>(v.lanes == 8 ? 0xff : 0x0f); };
  ((acc[V] = _mm512_maskz_loadu_pd(mask(kWideVectors[V]), kWideVectors[V].To(sums))), ...);
  for (std::size_t k = 0; k < count; ++k) {
    const double* z = group.z[k];
    const __m512d columns[3] = {_mm512_loadu_pd(z), _mm512_loadu_pd(z + 4), _mm512_loadu_pd(z + 8)};
    ((acc[V] = _mm512_add_pd(acc[V], _mm512_mul_pd(_mm512_set1_pd(z[kWideVectors[V].broadcast]),
                                                   columns[kWideVectors[V].column / 4]))),
     ...);
  }
  (_mm512_mask_storeu_pd(kWideVectors[V].To(sums), mask(kWideVectors[V]), acc[V]), ...);
}

}  // namespace

void FillGroupPortable(ProductGroup& group, const double* b, std::size_t stride, const double* gref,
                       std::size_t count, const Mat3& a, double scale_k, double scale_b) {
  for (std::size_t k = 0; k < count; ++k, b += stride) {
    // G_m = [B21 B31 B41] a (seed eq. 5) by Eigen's product (the definition of the
    // order), then G_m - G_ref in Flatten's order (row r, column c at 3 r + c).
    Mat3 delta;
    for (int i = 0; i < 3; ++i)
      for (int c = 0; c < 3; ++c) delta(c, i) = b[3 * (i + 1) + c] - b[c];
    const Mat3 g = delta * a;
    double* z = group.z[k];
    z[0] = b[0] * scale_k, z[1] = b[1] * scale_k, z[2] = b[2] * scale_k, z[3] = scale_b;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) z[4 + 3 * r + c] = gref ? g(r, c) - gref[9 * k + 3 * r + c] : g(r, c);
  }
}

// Row r of G_m as one vector over its columns (lane 3: zero times the deltas): the
// products delta(r, k) a(k, .) added in the order FillGroup states.
__attribute__((target("avx"))) void FillGroupAvx(ProductGroup& group, const double* b, std::size_t stride,
                                                 const double* gref, std::size_t count, const Mat3& a,
                                                 double scale_k, double scale_b) {
  __m256d arow[3];
  for (int k = 0; k < 3; ++k) arow[k] = _mm256_setr_pd(a(k, 0), a(k, 1), a(k, 2), 0.0);
  const __m256d scale = _mm256_setr_pd(scale_k, scale_k, scale_k, 0.0);
  const __m256d last = _mm256_setr_pd(0.0, 0.0, 0.0, scale_b);
  for (std::size_t k = 0; k < count; ++k, b += stride) {
    double* z = group.z[k];
    // z[0 .. 3] = [B_1 scale_k; scale_b] (b[3] is read only to be replaced).
    _mm256_store_pd(z, _mm256_blend_pd(_mm256_mul_pd(_mm256_loadu_pd(b), scale), last, 0b1000));
    // delta(r, k) in every lane, as the difference of the broadcast readings (the same
    // subtraction in each lane, so the same bits as the scalar one).
    __m256d row[3];
    for (int r = 0; r < 3; ++r) {
      const __m256d b1 = _mm256_broadcast_sd(b + r);
      const __m256d p0 = _mm256_mul_pd(_mm256_sub_pd(_mm256_broadcast_sd(b + 3 + r), b1), arow[0]);
      const __m256d p1 = _mm256_mul_pd(_mm256_sub_pd(_mm256_broadcast_sd(b + 6 + r), b1), arow[1]);
      const __m256d p2 = _mm256_mul_pd(_mm256_sub_pd(_mm256_broadcast_sd(b + 9 + r), b1), arow[2]);
      row[r] = r < 2 ? _mm256_add_pd(_mm256_add_pd(p0, p1), p2) : _mm256_add_pd(p0, _mm256_add_pd(p1, p2));
      // G_ref's row r: four values from gref[9 k + 3 r], the fourth (in the next sample)
      // not used; for row 2 of the last sample, whose fourth would lie beyond the array,
      // the three alone.
      if (gref) {
        const double* g = gref + 9 * k + 3 * r;
        const __m256d ref = r < 2 || k + 1 < count ? _mm256_loadu_pd(g) : _mm256_setr_pd(g[0], g[1], g[2], 0.0);
        row[r] = _mm256_sub_pd(row[r], ref);
      }
    }
    // Rows at z[4 + 3 r ..]: each store's fourth lane is overwritten by the next row's
    // first (row 2's lands in z[13], padding).
    for (int r = 0; r < 3; ++r) _mm256_storeu_pd(z + 4 + 3 * r, row[r]);
  }
}

void FillGroup(ProductGroup& group, const double* b, std::size_t stride, const double* gref, std::size_t count,
               const Mat3& a, double scale_k, double scale_b) {
  if (HasAvx()) FillGroupAvx(group, b, stride, gref, count, a, scale_k, scale_b);
  else FillGroupPortable(group, b, stride, gref, count, a, scale_k, scale_b);
}

void AddProductsPortable(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  AddRows<false>(sums, group, count, std::make_integer_sequence<int, kSlices<false>>());
}

__attribute__((target("avx"))) void AddProductsAvx(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  AddRows<true>(sums, group, count, std::make_integer_sequence<int, kSlices<true>>());
}

__attribute__((target("avx512f"))) void AddProductsAvx512(ProductSums& sums, const ProductGroup& group,
                                                           std::size_t count) {
  AddWide(sums, group, count, std::make_index_sequence<kWideVectors.size()>());
}

bool HasAvx512() {
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  return avx512;
}

bool HasAvx() {
  static const bool avx = __builtin_cpu_supports("avx");
  return avx;
}

void AddProducts(ProductSums& sums, const ProductGroup& group, std::size_t count) {
  if (HasAvx512()) AddProductsAvx512(sums, group, count);
  else if (HasAvx()) AddProductsAvx(sums, group, count);
  else AddProductsPortable(sums, group, count);
}

}  // namespace gradcomp
