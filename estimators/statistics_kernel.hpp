// The inner loop of the sufficient statistics (problem.hpp, AccumulateBlock): the sums of
// the products z_i z_j over samples of the 13-vector z = [phi~; vec(G_m - G_ref)], whose
// upper triangle holds Phi (i, j < 4), Y_full (i < 4 <= j) and S (4 <= i, j).
//
// Every sum is the one plain sum of single products in sample order, so the result is
// the same to the last bit however it is vectorised: the vectors run across entries of
// the triangle, never across samples, and no product is fused with its addition. On a
// processor with AVX the loop runs four entries at a time, else two (SSE2).
#pragma once

#include <cstddef>

namespace gradcomp {

inline constexpr int kProductWidth = 13;  // entries of z
inline constexpr int kProductStride = 16;  // z and each row of the sums, padded for 4-wide vectors

// Row i of `sum` holds sum_s z_i z_j at column j for j >= i (the columns before i of
// its first vector of four hold whatever that vector computed: not part of the result).
struct alignas(32) ProductSums {
  double sum[kProductWidth][kProductStride] = {};
};

// A group of samples, z[k][0 .. 12] the k-th (entries 13 .. 15 ignored), added in order k.
struct alignas(32) ProductGroup {
  static constexpr std::size_t kSamples = 32;
  double z[kSamples][kProductStride] = {};
};

// sums += the products of samples 0 .. count - 1 of group (count <= kSamples), in order.
void AddProducts(ProductSums& sums, const ProductGroup& group, std::size_t count);

// The two variants behind AddProducts, for the test that they agree with the plain sum:
// AddProductsAvx needs a processor with AVX (HasAvx()).
void AddProductsPortable(ProductSums& sums, const ProductGroup& group, std::size_t count);
void AddProductsAvx(ProductSums& sums, const ProductGroup& group, std::size_t count);
bool HasAvx();

}  // namespace gradcomp
