// The inner loop of the sufficient statistics (problem.hpp, AccumulateBlock): the sums of
// the products z_i z_j over samples of the 13-vector z = [phi~; vec(G_m - G_ref)], whose
// upper triangle holds Phi (i, j < 4), Y_full (i < 4 <= j) and S (4 <= i, j).
//
// Every sum is the one plain sum of single products in sample order, so the result is
// the same to the last bit however it is vectorised: the vectors run across entries of
// the triangle, never across samples, and no product is fused with its addition (the
// file is compiled without contraction). On a processor with AVX-512 the loop runs eight
// entries at a time, with AVX four, else two (SSE2).
#pragma once

#include <cstddef>

#include "model/common.hpp"

namespace gradcomp {

inline constexpr int kProductWidth = 13;  // entries of z
inline constexpr int kProductStride = 16;  // z padded for 4-wide vectors

// The triangle in two parts, so that no vector is mostly padding: `sum` holds the
// columns j < 12 (row i, column j for i <= j; the columns before i of its first vector
// of four hold whatever that vector computed, not part of the result), `last` the
// column j = 12 (entry i, i <= 12). At(i, j) is sum_s z_i z_j for i <= j.
struct alignas(32) ProductSums {
  double sum[kProductWidth - 1][kProductWidth - 1] = {};
  double last[kProductStride] = {};
  double At(int i, int j) const { return j == kProductWidth - 1 ? last[i] : sum[i][j]; }
};

// A group of samples, z[k][0 .. 12] the k-th (entries 13 .. 15 ignored), added in order k.
struct alignas(32) ProductGroup {
  static constexpr std::size_t kSamples = 32;
  double z[kSamples][kProductStride] = {};
};

// The z of `count` samples (count <= ProductGroup::kSamples) into group.z[0 ..): sample k's
// readings at b[stride k ..] (sensor 1, 2, 3, 4: three components each), its reference
// tensor (row-major) at gref[9 k ..] or none (gref null), z = [B_1 kScaleK; kScaleB_nT;
// vec(G_m - G_ref)] with G_m = [B21 B31 B41] a (seed eq. 5). Each entry is the one
// Eigen's product delta * a gives (rows 0 and 1 of G_m summed (p0 + p1) + p2, row 2
// p0 + (p1 + p2), pk = delta(r, k) a(k, c)), so every variant gives the same bits.
void FillGroup(ProductGroup& group, const double* b, std::size_t stride, const double* gref, std::size_t count,
               const Mat3& a, double scale_k, double scale_b);

// sums += the products of samples 0 .. count - 1 of group (count <= kSamples), in order.
void AddProducts(ProductSums& sums, const ProductGroup& group, std::size_t count);

// The variants behind each, for the tests that they agree with the definitions: the
// Avx ones need a processor with AVX (HasAvx()), the Avx512 one AVX-512F (HasAvx512()).
void FillGroupPortable(ProductGroup& group, const double* b, std::size_t stride, const double* gref,
                       std::size_t count, const Mat3& a, double scale_k, double scale_b);
void FillGroupAvx(ProductGroup& group, const double* b, std::size_t stride, const double* gref, std::size_t count,
                  const Mat3& a, double scale_k, double scale_b);
void AddProductsPortable(ProductSums& sums, const ProductGroup& group, std::size_t count);
void AddProductsAvx(ProductSums& sums, const ProductGroup& group, std::size_t count);
void AddProductsAvx512(ProductSums& sums, const ProductGroup& group, std::size_t count);
bool HasAvx();
bool HasAvx512();

}  // namespace gradcomp
