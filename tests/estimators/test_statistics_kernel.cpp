// The inner loop of the sufficient statistics against its definition: each entry of the
// triangle is the plain sum, in sample order, of single products z_i z_j. Every variant
// (the portable one and, where the processor has them, the AVX and AVX-512 ones) must
// give it to the last bit, over groups of every size and sums that do not start from zero.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "estimators/problem.hpp"
#include "estimators/statistics_kernel.hpp"
#include "model/gradiometer.hpp"
#include "model/rng.hpp"
#include "fixtures.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using Variant = void (*)(ProductSums&, const ProductGroup&, std::size_t);

void ExpectPlainSums(Variant add, const char* name) {
  Rng rng(77);
  // Values of very different sizes, so that any other order of the additions would
  // round differently somewhere.
  std::vector<std::array<double, kProductWidth>> samples(1000);
  for (auto& z : samples)
    for (int i = 0; i < kProductWidth; ++i) z[static_cast<std::size_t>(i)] = rng.Normal() * std::pow(10.0, rng.Uniform(-3, 5));
  double plain[kProductWidth][kProductWidth] = {};
  ProductSums sums;
  std::size_t s = 0;
  for (std::size_t size = 1; s < samples.size(); size = size % ProductGroup::kSamples + 1) {
    ProductGroup group;
    const std::size_t n = std::min(size, samples.size() - s);
    for (std::size_t k = 0; k < n; ++k, ++s) {
      for (int i = 0; i < kProductWidth; ++i) group.z[k][i] = samples[s][static_cast<std::size_t>(i)];
      for (int i = 0; i < kProductWidth; ++i)
        for (int j = i; j < kProductWidth; ++j)
          plain[i][j] += samples[s][static_cast<std::size_t>(i)] * samples[s][static_cast<std::size_t>(j)];
    }
    add(sums, group, n);
  }
  for (int i = 0; i < kProductWidth; ++i)
    for (int j = i; j < kProductWidth; ++j) EXPECT_EQ(sums.At(i, j), plain[i][j]) << name << " (" << i << ", " << j << ")";
}

TEST(StatisticsKernel, EachVariantIsThePlainSumInSampleOrder) {
  ExpectPlainSums(&AddProductsPortable, "portable");
  ExpectPlainSums(&AddProducts, "dispatched");
  if (HasAvx()) ExpectPlainSums(&AddProductsAvx, "avx");
  else GTEST_SKIP() << "no AVX on this processor: its variant is not run";
}

TEST(StatisticsKernel, TheAvx512VariantIsThePlainSumInSampleOrder) {
  if (!HasAvx512()) GTEST_SKIP() << "no AVX-512 on this processor: its variant is not run";
  ExpectPlainSums(&AddProductsAvx512, "avx512");
}

using Fill = void (*)(ProductGroup&, const double*, std::size_t, const double*, std::size_t, const Mat3&, double,
                     double);

// z of random readings against the definition: B_1 scaled, the constant, and G_m - G_ref
// with G_m's entries summed in the order the header states.
void ExpectDefinedZ(Fill fill, const char* name) {
  Rng rng(91);
  const auto value = [&rng] { return rng.Normal() * std::pow(10.0, rng.Uniform(-3, 5)); };
  for (const std::size_t stride : {std::size_t{12}, std::size_t{15}})
    for (const bool with_gref : {false, true}) {
      SCOPED_TRACE(fmt::format("{} stride {} gref {}", name, stride, with_gref));
      Mat3 a;
      for (int i = 0; i < 9; ++i) a(i / 3, i % 3) = value();
      std::vector<double> b(stride * ProductGroup::kSamples), gref(9 * ProductGroup::kSamples);
      for (double& v : b) v = value();
      for (double& v : gref) v = value();
      ProductGroup group;
      fill(group, b.data(), stride, with_gref ? gref.data() : nullptr, ProductGroup::kSamples, a, 1e-3, 10.0);
      for (std::size_t k = 0; k < ProductGroup::kSamples; ++k) {
        const double* bk = b.data() + stride * k;
        for (int c = 0; c < 3; ++c) EXPECT_EQ(group.z[k][c], bk[c] * 1e-3);
        EXPECT_EQ(group.z[k][3], 10.0);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) {
            double p[3];
            for (int i = 0; i < 3; ++i) p[i] = (bk[3 * (i + 1) + r] - bk[r]) * a(i, c);
            const double g = r < 2 ? (p[0] + p[1]) + p[2] : p[0] + (p[1] + p[2]);
            EXPECT_EQ(group.z[k][4 + 3 * r + c], with_gref ? g - gref[9 * k + 3 * static_cast<std::size_t>(r) + static_cast<std::size_t>(c)] : g)
                << "sample " << k << " (" << r << ", " << c << ")";
          }
      }
    }
}

TEST(StatisticsKernel, PortableAndDispatchedFillsGiveTheDefinedZ) {
  ExpectDefinedZ(&FillGroupPortable, "portable");
  ExpectDefinedZ(&FillGroup, "dispatched");
}

TEST(StatisticsKernel, AvxFillGivesTheDefinedZ) {
  if (!HasAvx()) GTEST_SKIP() << "no AVX on this processor: its variant is not run";
  ExpectDefinedZ(&FillGroupAvx, "avx");
}

// The block sums against the difference tensor of the model (seed eq. 5) and its
// products, summed sample by sample: the same figures to rounding.
TEST(StatisticsKernel, BlockStatisticsAreTheSumsOfTheSamplesProducts) {
  const Recording rec = test::MakeDataset(300, 5).rec;
  ASSERT_TRUE(rec.has_gref);
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  for (bool use_gref : {false, true}) {
    const ProblemStatistics st = AccumulateBlock(rec, grad.a(), use_gref, 3, 290);
    EXPECT_EQ(st.samples, 290u);
    Eigen::Matrix4d phi = Eigen::Matrix4d::Zero();
    Eigen::Matrix<double, 4, 9> y = Eigen::Matrix<double, 4, 9>::Zero();
    Eigen::Matrix<double, 9, 9> s_gg = Eigen::Matrix<double, 9, 9>::Zero();
    for (std::size_t s = 3; s < 293; ++s) {
      std::array<Vec3, 4> b;
      for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = rec.B(s, i);
      const Mat3 g = grad.DifferenceTensor(b) - (use_gref ? rec.Gref(s) : Mat3::Zero());
      const Tensor9 v = Flatten(g);
      const Eigen::Vector4d f(b[0][0] * kScaleK, b[0][1] * kScaleK, b[0][2] * kScaleK, kScaleB_nT);
      phi += f * f.transpose(), y += f * v.transpose(), s_gg += v * v.transpose();
    }
    EXPECT_LT((st.phi - phi).norm(), 1e-13 * phi.norm());
    EXPECT_LT((st.yfull - y).norm(), 1e-12 * y.norm());
    EXPECT_LT((st.s_gg - s_gg).norm(), 1e-12 * s_gg.norm());
    EXPECT_EQ(st.phi, st.phi.transpose());
    EXPECT_EQ(st.s_gg, st.s_gg.transpose());
  }
}

}  // namespace
}  // namespace gradcomp
