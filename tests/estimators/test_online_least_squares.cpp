// Online least squares against independent truth: the batch solutions its recursion
// must equal (a QR of the stacked, weighted rows), the chi-squared law of the Kalman
// filter's normalised estimation error over a Monte Carlo, and the forgetting factor's
// window after a step.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <random>
#include <vector>

#include "estimators/online_least_squares.hpp"

namespace gradcomp {
namespace {

constexpr int kN = 6;  // parameters
constexpr int kM = 3;  // residual rows per sample

struct Sample {
  Eigen::MatrixXd a;
  Eigen::VectorXd y;
};

// Samples y = A x_true + sigma e, A of standard normal entries.
std::vector<Sample> Samples(int count, const Eigen::VectorXd& x_true, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  std::vector<Sample> out;
  for (int t = 0; t < count; ++t) {
    Sample s{Eigen::MatrixXd(kM, kN), Eigen::VectorXd(kM)};
    for (int i = 0; i < kM; ++i)
      for (int j = 0; j < kN; ++j) s.a(i, j) = g(rng);
    s.y = s.a * x_true;
    for (int i = 0; i < kM; ++i) s.y[i] += sigma * g(rng);
    out.push_back(std::move(s));
  }
  return out;
}

// The batch solution of min sum_t w_t |y_t - A_t x|^2 / sigma^2 + w0 (x - x0)^T P0^-1
// (x - x0) by a Householder QR of the stacked rows (never the normal equations), and
// its covariance (W^T W)^-1.
struct Batch {
  Eigen::VectorXd x;
  Eigen::MatrixXd covariance;
};
Batch BatchSolution(const std::vector<Sample>& samples, const std::vector<double>& w, double sigma,
                    const Eigen::VectorXd& x0, const Eigen::MatrixXd& p0, double w0) {
  const int rows = kN + kM * static_cast<int>(samples.size());
  Eigen::MatrixXd stacked(rows, kN);
  Eigen::VectorXd rhs(rows);
  // The prior as rows: L^-1 (x - x0), P0 = L L^T.
  const Eigen::MatrixXd l_inv = Eigen::MatrixXd(p0.llt().matrixL()).inverse();
  stacked.topRows(kN) = std::sqrt(w0) * l_inv;
  rhs.head(kN) = std::sqrt(w0) * l_inv * x0;
  for (std::size_t t = 0; t < samples.size(); ++t) {
    const double f = std::sqrt(w[t]) / sigma;
    stacked.middleRows(kN + kM * static_cast<int>(t), kM) = f * samples[t].a;
    rhs.segment(kN + kM * static_cast<int>(t), kM) = f * samples[t].y;
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stacked);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(kN).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd r_inv = r.inverse();
  return {qr.solve(rhs), r_inv * r_inv.transpose()};
}

double RelativeError(const Eigen::MatrixXd& got, const Eigen::MatrixXd& want) {
  return (got - want).norm() / want.norm();
}

class OnlineLeastSquaresTest : public ::testing::Test {
 protected:
  OnlineLeastSquaresTest() : x_true(kN), x0(kN), p0(kN, kN) {
    x_true << 1.0, -2.0, 0.5, 3.0, -0.25, 1.5;
    // A prior off the truth, with correlated covariance.
    x0 = x_true + Eigen::VectorXd::Constant(kN, 0.3);
    Eigen::MatrixXd b = Eigen::MatrixXd::Random(kN, kN);
    p0 = 0.2 * b * b.transpose() + 0.1 * Eigen::MatrixXd::Identity(kN, kN);
  }
  std::mt19937_64 rng{20261225};
  Eigen::VectorXd x_true, x0;
  Eigen::MatrixXd p0;
};

// Forgetting 1: after every sample, the batch MAP estimate and its covariance over the
// samples so far (here checked after 1, 10 and 300 samples), to 1e-9.
TEST_F(OnlineLeastSquaresTest, WithoutForgettingIsTheBatchEstimateWithThePrior) {
  const double sigma = 0.7;
  const auto samples = Samples(300, x_true, sigma, rng);
  OnlineOptions o;
  o.sigma = sigma;
  OnlineLeastSquares rls(x0, p0, o);
  for (std::size_t t = 0; t < samples.size(); ++t) {
    rls.Update(samples[t].a, samples[t].y);
    if (t != 0 && t != 9 && t != 299) continue;
    const std::vector<Sample> seen(samples.begin(), samples.begin() + static_cast<long>(t) + 1);
    const Batch b = BatchSolution(seen, std::vector<double>(seen.size(), 1.0), sigma, x0, p0, 1.0);
    EXPECT_LT(RelativeError(rls.x(), b.x), 1e-9) << "after " << t + 1;
    EXPECT_LT(RelativeError(rls.covariance(), b.covariance), 1e-9) << "after " << t + 1;
  }
  EXPECT_EQ(rls.samples(), 300);
}

// A diffuse prior (P0 = 1e6 I on parameters of order 1, 900 residual rows): the plain
// least-squares solution of the rows alone, to 1e-9 (the prior's pull is ~ |x| / (1e6
// lambda_min(A^T A)) ~ 1e-9 |x| here).
TEST_F(OnlineLeastSquaresTest, WithADiffusePriorIsTheBatchLeastSquaresSolution) {
  const auto samples = Samples(300, x_true, 0.5, rng);
  OnlineOptions o;
  o.sigma = 0.5;
  OnlineLeastSquares rls(Eigen::VectorXd::Zero(kN), 1e6 * Eigen::MatrixXd::Identity(kN, kN), o);
  Eigen::MatrixXd a(kM * 300, kN);
  Eigen::VectorXd y(kM * 300);
  for (int t = 0; t < 300; ++t) {
    rls.Update(samples[static_cast<std::size_t>(t)].a, samples[static_cast<std::size_t>(t)].y);
    a.middleRows(kM * t, kM) = samples[static_cast<std::size_t>(t)].a;
    y.segment(kM * t, kM) = samples[static_cast<std::size_t>(t)].y;
  }
  const Eigen::VectorXd ls = a.householderQr().solve(y);
  EXPECT_LT(RelativeError(rls.x(), ls), 1e-9);
}

// Forgetting lambda: the batch estimate with weight lambda^(T-t) on sample t and
// lambda^T on the prior, to 1e-9.
TEST_F(OnlineLeastSquaresTest, ForgettingWeighsSampleTByLambdaToTheTMinusT) {
  const double sigma = 0.3, lambda = 0.97;
  const auto samples = Samples(200, x_true, sigma, rng);
  OnlineOptions o;
  o.sigma = sigma;
  o.forgetting = lambda;
  OnlineLeastSquares rls(x0, p0, o);
  for (const Sample& s : samples) rls.Update(s.a, s.y);
  std::vector<double> w;
  for (std::size_t t = 0; t < samples.size(); ++t) w.push_back(std::pow(lambda, static_cast<double>(199 - t)));
  const Batch b = BatchSolution(samples, w, sigma, x0, p0, std::pow(lambda, 200.0));
  EXPECT_LT(RelativeError(rls.x(), b.x), 1e-9);
  EXPECT_LT(RelativeError(rls.covariance(), b.covariance), 1e-9);
}

// A prior that holds a direction exactly (P0 = U S U^T of rank n - 1, as a constraint-
// mode calibration's covariance is zero on what that mode cannot see): with forgetting
// 0.9 over 2000 samples (0.9^-2000 = 1e91 would multiply any rounding left on it), the
// estimate is the batch one restricted to x0 + range(U), to 1e-9, and the covariance
// stays zero on the held direction.
TEST_F(OnlineLeastSquaresTest, AHeldDirectionStaysHeldUnderForgetting) {
  const double sigma = 0.4, lambda = 0.9;
  const int count = 2000;
  Eigen::MatrixXd q = Eigen::MatrixXd::Random(kN, kN).householderQr().householderQ();
  const Eigen::MatrixXd u = q.leftCols(kN - 1);
  const Eigen::VectorXd held = q.col(kN - 1);
  const Eigen::VectorXd s = Eigen::VectorXd::LinSpaced(kN - 1, 0.1, 0.6);
  const Eigen::MatrixXd p_held = u * s.asDiagonal() * u.transpose();
  const auto samples = Samples(count, x_true, sigma, rng);
  OnlineOptions o;
  o.sigma = sigma;
  o.forgetting = lambda;
  OnlineLeastSquares rls(x0, p_held, o);
  EXPECT_EQ(rls.held_directions(), 1);
  for (const Sample& smp : samples) rls.Update(smp.a, smp.y);
  // Batch in z (x = x0 + U z): weights lambda^(T-t), prior z ~ N(0, S) weighted lambda^T.
  const int rows = (kN - 1) + kM * count;
  Eigen::MatrixXd stacked = Eigen::MatrixXd::Zero(rows, kN - 1);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(rows);
  stacked.topRows(kN - 1) = std::pow(lambda, count / 2.0) * s.cwiseSqrt().cwiseInverse().asDiagonal();
  for (int t = 0; t < count; ++t) {
    const Sample& smp = samples[static_cast<std::size_t>(t)];
    const double f = std::pow(lambda, (count - 1 - t) / 2.0) / sigma;
    stacked.middleRows(kN - 1 + kM * t, kM) = f * smp.a * u;
    rhs.segment(kN - 1 + kM * t, kM) = f * (smp.y - smp.a * x0);
  }
  const Eigen::VectorXd z = stacked.householderQr().solve(rhs);
  EXPECT_LT(RelativeError(rls.x(), x0 + u * z), 1e-9);
  EXPECT_NEAR(held.dot(rls.x() - x0), 0.0, 1e-12);
  EXPECT_LT((rls.covariance() * held).norm(), 1e-12 * rls.covariance().norm());
  EXPECT_TRUE(rls.covariance().allFinite());
}

// A step in the truth after 100 noise-free samples, then 100 more. Forgetting 0.9 keeps
// a window of ~10 samples: the old data weigh 0.9^100 = 2.7e-5 of their first weight,
// so the estimate reaches the new truth; forgetting 1 weighs both halves alike and ends
// near their middle (about half the step away).
TEST_F(OnlineLeastSquaresTest, ForgettingFollowsAStepThatBatchAverages) {
  Eigen::VectorXd after = x_true;
  after[1] += 4.0;  // the step
  auto samples = Samples(100, x_true, 0.0, rng);
  const auto later = Samples(100, after, 0.0, rng);
  samples.insert(samples.end(), later.begin(), later.end());
  const auto run = [&](double lambda) {
    OnlineOptions o;
    o.sigma = 1e-3;
    o.forgetting = lambda;
    OnlineLeastSquares rls(x0, p0, o);
    for (const Sample& s : samples) rls.Update(s.a, s.y);
    return (rls.x() - after).norm() / 4.0;  // error as a fraction of the step
  };
  EXPECT_LT(run(0.9), 1e-3);
  const double batch = run(1.0);
  EXPECT_GT(batch, 0.3);
  EXPECT_LT(batch, 0.7);
}

// The Kalman filter on the random walk it assumes (x_t = x_(t-1) + w, w ~ N(0, Q dt)),
// started from x0 ~ N(x_true, P0): over 400 independent runs, the mean normalised
// estimation error squared at the end and at a middle sample lies in its 99.9%
// interval (the sum of 400 chi-squared(6) variables: 400 * 6 +- 3.29 sqrt(2 * 2400)).
TEST_F(OnlineLeastSquaresTest, KalmanCovarianceIsConsistentOverAMonteCarlo) {
  const double sigma = 0.5, dt = 0.1;
  const Eigen::VectorXd q = Eigen::VectorXd::LinSpaced(kN, 0.01, 0.2);  // per s
  const int runs = 400, steps = 60;
  const Eigen::MatrixXd l0 = p0.llt().matrixL();
  std::normal_distribution<double> g;
  const auto normal = [&](int n) {
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = g(rng);
    return v;
  };
  double nees_mid = 0, nees_end = 0;
  for (int run = 0; run < runs; ++run) {
    Eigen::VectorXd truth = x_true;
    OnlineOptions o;
    o.kind = OnlineKind::kKalman;
    o.sigma = sigma;
    o.drift_variance_per_s = q;
    OnlineLeastSquares kf(truth + l0 * normal(kN), p0, o);
    for (int t = 0; t < steps; ++t) {
      truth += (q * dt).cwiseSqrt().cwiseProduct(normal(kN));
      Eigen::MatrixXd a(kM, kN);
      for (int i = 0; i < kM; ++i) a.row(i) = normal(kN).transpose();
      kf.Update(a, a * truth + sigma * normal(kM), dt);
      const Eigen::VectorXd e = kf.x() - truth;
      const double nees = e.dot(kf.covariance().ldlt().solve(e));
      if (t == steps / 2) nees_mid += nees;
      if (t == steps - 1) nees_end += nees;
    }
  }
  const double mean = runs * kN, half = 3.29 * std::sqrt(2.0 * runs * kN);
  EXPECT_NEAR(nees_mid, mean, half);
  EXPECT_NEAR(nees_end, mean, half);
}

// The Kalman filter's prediction: with no data (A = 0 rows) its covariance grows by
// Q dt per sample and the estimate stays put.
TEST_F(OnlineLeastSquaresTest, KalmanPredictionAddsQDt) {
  OnlineOptions o;
  o.kind = OnlineKind::kKalman;
  o.drift_variance_per_s = Eigen::VectorXd::Constant(kN, 0.5);
  OnlineLeastSquares kf(x0, p0, o);
  kf.Update(Eigen::MatrixXd::Zero(1, kN), Eigen::VectorXd::Zero(1), 2.0);
  EXPECT_LT((kf.covariance() - (p0 + Eigen::MatrixXd::Identity(kN, kN))).norm(), 1e-12);
  EXPECT_EQ(kf.x(), x0);
}

TEST(OnlineLeastSquares, RefusesBadOptions) {
  const Eigen::VectorXd x = Eigen::VectorXd::Zero(2);
  const Eigen::MatrixXd p = Eigen::MatrixXd::Identity(2, 2);
  OnlineOptions o;
  o.forgetting = 0.0;
  EXPECT_THROW(OnlineLeastSquares(x, p, o), std::invalid_argument);
  o.forgetting = 1.5;
  EXPECT_THROW(OnlineLeastSquares(x, p, o), std::invalid_argument);
  o = OnlineOptions{};
  o.sigma = 0.0;
  EXPECT_THROW(OnlineLeastSquares(x, p, o), std::invalid_argument);
  o = OnlineOptions{};
  o.kind = OnlineKind::kKalman;
  o.drift_variance_per_s = Eigen::VectorXd::Constant(1, 1.0);  // wrong size
  EXPECT_THROW(OnlineLeastSquares(x, p, o), std::invalid_argument);
  EXPECT_THROW(OnlineLeastSquares(x, Eigen::MatrixXd::Identity(3, 3), OnlineOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace gradcomp
