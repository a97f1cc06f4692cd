// Metric functions against hand-computed values.
#include <gtest/gtest.h>

#include "experiments/run/metrics.hpp"
#include "model/recording.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

TEST(Metrics, CompPercentOnATinyExample) {
  // before 2 + 4 = 6, after 1 + 0.5 = 1.5: 100 (1 - 1.5 / 6) = 75 %.
  EXPECT_DOUBLE_EQ(CompPercent({2.0, 4.0}, {1.0, 0.5}), 75.0);
  EXPECT_DOUBLE_EQ(CompPercent({3.0}, {3.0}), 0.0);
  EXPECT_DOUBLE_EQ(CompPercent({1.0}, {2.0}), -100.0);  // made worse
  EXPECT_TRUE(std::isnan(CompPercent({}, {})));
  EXPECT_TRUE(std::isnan(CompPercent({0.0}, {0.0})));
}

// One sample, trirectangular 1 m array (a = I): G_m = [B21 B31 B41].
Recording OneSample(const Mat3& gm, const Vec3& b1, const Mat3& gref) {
  Recording r;
  r.rows = 1;
  r.has_gref = true;
  for (int c = 0; c < 3; ++c) r.b_nT.push_back(b1[c]);
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) r.b_nT.push_back(b1[c] + gm(c, i));
  const Tensor9 g = Flatten(gref);
  r.gref.assign(g.data(), g.data() + 9);
  return r;
}

TEST(Metrics, EvaluateCompensationByHand) {
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  // G_m - G_ref = diag(3, 0, -4): spectral norm 4.
  Mat3 gref;
  gref << 1, 2, 0, 2, -1, 0, 0, 0, 0;
  const Mat3 gm = gref + Vec3(3, 0, -4).asDiagonal().toDenseMatrix();
  const Recording rec = OneSample(gm, Vec3(100, 0, 0), gref);
  Coefficients none;
  CompensationMetrics m = EvaluateCompensation(rec, grad, none, 1);
  EXPECT_NEAR(m.before_nT_m, 4.0, 1e-12);
  EXPECT_NEAR(m.after_nT_m, 4.0, 1e-12);
  EXPECT_NEAR(m.comp_percent, 0.0, 1e-12);
  // With a = I, D = M: column j of M is k_(j+2)1 B1' + b_(j+2)1 (seed eq. 17).
  // b41 = (0, 0, -4) removes the -4 and leaves diag(3, 0, 0): norm 3, 25 %.
  Coefficients c;
  c.b_nT(2, 2) = -4.0;
  m = EvaluateCompensation(rec, grad, c, 1);
  EXPECT_NEAR(m.after_nT_m, 3.0, 1e-12);
  EXPECT_NEAR(m.comp_percent, 25.0, 1e-12);
  // k: D column 0 = k21 B1' = k21 (100, 0, 0): k21(0,0) = 0.03 removes the 3.
  c.k(0, 0) = 0.03;
  m = EvaluateCompensation(rec, grad, c, 1);
  EXPECT_NEAR(m.after_nT_m, 0.0, 1e-12);
  EXPECT_NEAR(m.comp_percent, 100.0, 1e-10);
  ASSERT_EQ(m.before_each.size(), 1u);
  EXPECT_NEAR(m.before_each[0], 4.0, 1e-12);
  EXPECT_TRUE(std::isnan(m.after_true_nT_m));  // no gtrue_* columns
}

TEST(Metrics, FrobeniusCompensationPerSampleSummed) {
  // Two samples, a = I. Before: G_m - G_ref = diag(3, 0, -4) (spectral 4, Frobenius 5) and
  // diag(0, 0, -4) (4 and 4). b41 = (0, 0, -4) leaves diag(3, 0, 0) (3 and 3) and zero.
  // Spectral: 100 (1 - 3 / 8) = 62.5 %; Frobenius per sample, summed: 100 (1 - 3 / 9) =
  // 66.67 % (the Frobenius norm of the stacked samples would give 100 (1 - 3 / sqrt 41)).
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  Mat3 gref;
  gref << 1, 2, 0, 2, -1, 0, 0, 0, 0;
  Recording rec = OneSample(gref + Vec3(3, 0, -4).asDiagonal().toDenseMatrix(), Vec3(100, 0, 0), gref);
  const Recording second = OneSample(gref + Vec3(0, 0, -4).asDiagonal().toDenseMatrix(), Vec3(0, 50, 0), gref);
  rec.rows = 2;
  rec.b_nT.insert(rec.b_nT.end(), second.b_nT.begin(), second.b_nT.end());
  rec.gref.insert(rec.gref.end(), second.gref.begin(), second.gref.end());
  Coefficients c;
  c.b_nT(2, 2) = -4.0;
  const CompensationMetrics m = EvaluateCompensation(rec, grad, c, 2);
  EXPECT_NEAR(m.comp_percent, 62.5, 1e-10);
  EXPECT_NEAR(m.comp_frobenius_percent, 100.0 * (1.0 - 3.0 / 9.0), 1e-10);
  // Nothing removed: 0 % in both norms.
  EXPECT_NEAR(EvaluateCompensation(rec, grad, Coefficients{}).comp_frobenius_percent, 0.0, 1e-12);
}

TEST(Metrics, ThetaErrorInInternalScaling) {
  Theta truth = Theta::Zero(), est = Theta::Zero();
  truth[0] = 1e-3;   // internal 1
  truth[27] = 10.0;  // internal 1
  est = truth;
  est[27] = 13.0;  // internal error 0.3 against |x| = sqrt(2)
  EXPECT_NEAR(ThetaError(est, truth), 0.3 / std::sqrt(2.0), 1e-12);
  EXPECT_EQ(ThetaError(truth, truth), 0.0);
}

}  // namespace
}  // namespace gradcomp
