// Figures of merit of a scalar compensation against hand calculations and the
// filter's own frequency response: sample standard deviations of a small case, and
// the in-band figures of two sinusoids, one in the band and one far outside it.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "model/figures_of_merit.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

TEST(FiguresOfMerit, UnfilteredStandardDeviationsOfASmallCase) {
  Eigen::VectorXd before(4), after(4);
  before << 1, 2, 3, 4;  // mean 2.5, squares 2.25 + 0.25 + 0.25 + 2.25 = 5, / 3
  after << 1, 1, 1, 2;   // mean 1.25, squares 3 * 0.0625 + 0.5625 = 0.75, / 3
  const ScalarFigures f = ScoreScalarCompensation(before, after, std::nullopt);
  EXPECT_EQ(f.samples, 4u);
  EXPECT_NEAR(f.std_before_nT, std::sqrt(5.0 / 3.0), 1e-14);
  EXPECT_NEAR(f.std_after_nT, 0.5, 1e-14);
  EXPECT_FALSE(f.has_band);
  EXPECT_NEAR(f.ImprovementRatio(), std::sqrt(5.0 / 3.0) / 0.5, 1e-13);
}

// 4000 s at 10 Hz: 100 nT at 0.3 Hz (in the 0.1-0.9 Hz band) and 50 nT at 3 Hz (outside),
// on 50,000 nT; the compensation leaves a tenth of the in-band part. (Long enough that the
// filter's start-up transients beyond the trim weigh under 0.5 % of the in-band std.)
TEST(FiguresOfMerit, InBandFiguresFollowTheFiltersResponse) {
  const double fs = 10.0, pi = std::numbers::pi;
  const int n = 40000;
  Eigen::VectorXd before(n), after(n);
  for (int i = 0; i < n; ++i) {
    const double t = i / fs;
    const double slow = std::sin(2 * pi * 0.3 * t), fast = std::sin(2 * pi * 3.0 * t);
    before[i] = 50000 + 100 * slow + 50 * fast;
    after[i] = 50000 + 10 * slow + 50 * fast;
  }
  const FigureBand band{DesignButterworth(4, 0.1, 0.9, fs), 0.1, 0.9, 20};
  const ScalarFigures f = ScoreScalarCompensation(before, after, band);
  // Unfiltered: a whole number of periods of each, so the sums of squares are n / 2.
  const double scale = std::sqrt(n / (n - 1.0));
  EXPECT_NEAR(f.std_before_nT, scale * std::sqrt((100.0 * 100 + 50.0 * 50) / 2), 1e-9);
  EXPECT_NEAR(f.std_after_nT, scale * std::sqrt((10.0 * 10 + 50.0 * 50) / 2), 1e-9);
  // In band: forward and backward, the 0.3 Hz part is scaled by |H|^2, the 3 Hz part
  // all but removed (|H(3 Hz)|^2 below 1e-5 for this filter: under 5e-4 nT of its 50 nT).
  const double h2 = std::pow(band.filter.Magnitude(0.3, fs), 2);
  ASSERT_LT(std::pow(band.filter.Magnitude(3.0, fs), 2), 1e-5);
  EXPECT_TRUE(f.has_band);
  EXPECT_EQ(f.band_samples, static_cast<std::size_t>(n - 40));
  EXPECT_NEAR(f.std_before_band_nT, 100 * h2 / std::sqrt(2.0), 0.01 * 100 * h2);
  EXPECT_NEAR(f.std_after_band_nT, 10 * h2 / std::sqrt(2.0), 0.01 * 10 * h2);
  EXPECT_NEAR(f.ImprovementRatio(), 10.0, 0.05);
}

TEST(FiguresOfMerit, BadInputIsNamed) {
  const Eigen::VectorXd three = Eigen::VectorXd::Ones(3), two = Eigen::VectorXd::Ones(2);
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { ScoreScalarCompensation(three, two, std::nullopt); }),
                             "3 values before and 2 after"));
  const FigureBand band{DesignButterworth(4, 0.1, 0.9, 10.0), 0.1, 0.9, 20};
  EXPECT_TRUE(test::Contains(test::InputErrorMessage([&] { ScoreScalarCompensation(three, three, band); }),
                             "trimming 20 at either end"));
}

}  // namespace
}  // namespace gradcomp
