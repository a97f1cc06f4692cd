// StreamingQr: backward-stable streaming least squares. Every expectation is against a
// truth built independently of the class: designs of known singular value
// decomposition (J = U diag(s) V^T with a known solution and a residual orthogonal to
// the range), closed forms, direct sums over the rows, long-double normal equations of
// well-conditioned designs, and Eigen's complete orthogonal decomposition of the whole
// design.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "estimators/pseudo_inverse.hpp"
#include "estimators/streaming_qr.hpp"

namespace gradcomp {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

Eigen::MatrixXd Gaussian(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = normal(rng);
  return m;
}

// cols orthonormal columns of length rows: the Q of a Gaussian matrix.
Eigen::MatrixXd RandomOrthonormal(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Gaussian(rows, cols, rng));
  return qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

// A design of known solution: J = U diag(s) V^T (m x n) with s log-spaced from 1 down to
// 1 / cond, so |J|_2 = 1 and cond_2(J) = cond; x a unit vector; y = J x + r with r
// orthogonal to range(U) = range(J) and |r| = residual_norm. x is then the
// least-squares solution and min |J x - y|^2 = residual_norm^2, up to the rounding of
// J and y themselves (which the forward-error bound below covers: it is the problem's
// own sensitivity to an eps-relative perturbation).
struct KnownDesign {
  Eigen::MatrixXd j;
  Eigen::VectorXd y, x;
  Eigen::VectorXd r;  // y - J x, orthogonal to range(J)
  double residual_norm = 0;
};

KnownDesign MakeKnownDesign(Eigen::Index m, Eigen::Index n, double cond, double residual_norm, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  KnownDesign d;
  const Eigen::MatrixXd u = RandomOrthonormal(m, n, rng), v = RandomOrthonormal(n, n, rng);
  Eigen::VectorXd s(n);
  for (Eigen::Index i = 0; i < n; ++i)
    s[i] = std::pow(cond, -static_cast<double>(i) / static_cast<double>(n - 1));
  d.j = u * s.asDiagonal() * v.transpose();
  d.x = Gaussian(n, 1, rng).col(0).normalized();
  d.r = Gaussian(m, 1, rng).col(0);
  for (int pass = 0; pass < 2; ++pass) d.r -= u * (u.transpose() * d.r);  // twice: orthogonal to rounding
  d.r *= residual_norm / d.r.norm();
  d.y = d.j * d.x + d.r;
  d.residual_norm = residual_norm;
  return d;
}

StreamingQr FactorWhole(const Eigen::MatrixXd& j, const Eigen::VectorXd& y) {
  StreamingQr qr(static_cast<int>(j.cols()));
  qr.AddRows(j, y);
  return qr;
}

// R with every row's sign chosen so that its diagonal is >= 0 (R is unique up to them).
Eigen::MatrixXd SignNormalised(Eigen::MatrixXd r) {
  for (Eigen::Index i = 0; i < r.rows(); ++i)
    if (r(i, i) < 0) r.row(i) *= -1.0;
  return r;
}

bool BitwiseEqual(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

double RelativeError(const Eigen::VectorXd& got, const Eigen::VectorXd& want) {
  return (got - want).norm() / want.norm();
}

// --- Known solutions across condition numbers. ---

// (log10 cond, log10 |r|): the cond^2 |r| term of the bound matters for |r| = 1e-2, the
// cond term alone for |r| = 1e-10.
class ConditionedDesign : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(ConditionedDesign, SolutionWithinBackwardStableBoundAndResidualExact) {
  const auto [cond_exp, residual_exp] = GetParam();
  const double cond = std::pow(10.0, cond_exp), rho = std::pow(10.0, residual_exp);
  const Eigen::Index m = 3000, n = 18;  // 11 chunks of 256 rows and a partial one
  const KnownDesign d = MakeKnownDesign(m, n, cond, rho, 1000 + static_cast<std::uint64_t>(cond_exp));
  const StreamingQr qr = FactorWhole(d.j, d.y);
  // A tolerance well above eps and below 1 / cond: every direction is resolved.
  const QrSolution s = qr.Solve(1e-12);
  ASSERT_EQ(s.rank, n);

  // Backward stability: the relative forward error is bounded by
  //   c (cond eps + cond^2 eps |r| / (|J| |x|)),   |J| = |x| = 1 here,
  // with c = 4 (over 20 seeds per case the worst ratio observed was 0.75).
  const double bound = 4.0 * (cond * kEps + cond * cond * kEps * rho);
  EXPECT_LE(RelativeError(s.x, d.x), bound) << "cond " << cond << ", |r| " << rho;

  // The residual norm is carried exactly: |sqrt(F) - |r|| <= eps |J| |x| (the backward
  // error of the data, independent of cond; observed below 0.04 eps). Relative to F
  // that is 2 eps / |r|: within 1e-12 for |r| = 1e-2.
  EXPECT_LE(std::abs(std::sqrt(s.residual_sum_of_squares) - rho), kEps);
  if (rho >= 1e-2) {
    EXPECT_NEAR(s.residual_sum_of_squares / (rho * rho), 1.0, 1e-12);
  }

  // The scales are J's column norms, and the equilibrated condition number is bounded
  // by van der Sluis above (sqrt(n) cond(J)) and by cond(J) <= cond(J D^-1) cond(D)
  // below.
  for (Eigen::Index k = 0; k < n; ++k) EXPECT_NEAR(s.column_scales[k] / d.j.col(k).norm(), 1.0, 1e-13);
  const double cond_d = s.column_scales.maxCoeff() / s.column_scales.minCoeff();
  EXPECT_LE(s.condition_number, std::sqrt(static_cast<double>(n)) * cond * (1 + 1e-6));
  EXPECT_GE(s.condition_number * cond_d, cond * (1 - 1e-6));
}

INSTANTIATE_TEST_SUITE_P(StreamingQr, ConditionedDesign,
                         ::testing::Combine(::testing::Values(2, 4, 6, 8), ::testing::Values(-2, -10)),
                         [](const ::testing::TestParamInfo<ConditionedDesign::ParamType>& p) {
                           return "Cond1e" + std::to_string(std::get<0>(p.param)) + "_Residual1em" +
                                  std::to_string(-std::get<1>(p.param));
                         });

TEST(StreamingQr, NormalEquationsFailWhereQrHolds) {
  // cond 1e8, nearly consistent: the normal equations' error is ~ cond^2 eps = O(1),
  // the QR's ~ cond eps. Both with the same singular-value tolerance 1e-12 (an
  // eigenvalue tolerance of 1e-24 for the pseudo-inverse, as lls squares rank_tol).
  const Eigen::Index m = 3000, n = 18;
  const KnownDesign d = MakeKnownDesign(m, n, 1e8, 1e-10, 77);
  const double qr_error = RelativeError(FactorWhole(d.j, d.y).Solve(1e-12).x, d.x);
  const Eigen::MatrixXd h = d.j.transpose() * d.j;
  const Eigen::VectorXd rhs = d.j.transpose() * d.y;  // H x = -g, g = -J^T y
  const double cholesky_error = RelativeError(h.ldlt().solve(rhs), d.x);
  const double pinv_error = RelativeError(PseudoInverseOfSymmetricDynamic(h, 1e-24).inverse * rhs, d.x);
  EXPECT_LT(qr_error, 1e-6);
  EXPECT_GE(cholesky_error, 100 * qr_error) << "QR " << qr_error << ", Cholesky " << cholesky_error;
  EXPECT_GE(pinv_error, 100 * qr_error) << "QR " << qr_error << ", pseudo-inverse " << pinv_error;
}

// --- Streaming. ---

TEST(StreamingQr, SameRowsInAnySplitGiveTheSameFactor) {
  const Eigen::Index m = 2000, n = 18;
  const KnownDesign d = MakeKnownDesign(m, n, 10.0, 1e-3, 5);
  const StreamingQr whole = FactorWhole(d.j, d.y);
  const Eigen::MatrixXd r_whole = whole.R();
  const QrSolution s_whole = whole.Solve(1e-10);

  // Blocks of 1, 7 and 1000 rows (the last block shorter): the chunk boundaries depend
  // only on the row count, so the factor is the same to the last bit.
  for (const Eigen::Index block : {1, 7, 1000}) {
    StreamingQr qr(static_cast<int>(n));
    for (Eigen::Index first = 0; first < m; first += block) {
      const Eigen::Index count = std::min(block, m - first);
      qr.AddRows(d.j.middleRows(first, count), d.y.segment(first, count));
    }
    EXPECT_EQ(qr.rows(), m);
    EXPECT_TRUE(BitwiseEqual(qr.R(), r_whole)) << "blocks of " << block;
    EXPECT_LT(RelativeError(qr.Solve(1e-10).x, s_whole.x), 1e-12) << "blocks of " << block;
  }

  // One row at a time from a row-major copy, reading the factor mid-stream (which must
  // not change the state).
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = d.j;
  StreamingQr by_row(static_cast<int>(n));
  for (Eigen::Index i = 0; i < m; ++i) {
    by_row.AddRow(rows.row(i).data(), d.y[i]);
    if (i == 300) {
      EXPECT_EQ(by_row.R().rows(), n + 1);
    }
  }
  EXPECT_TRUE(BitwiseEqual(by_row.R(), r_whole));

  // Two factors merged: another sequence of rotations, so equal up to row signs and
  // rounding (the design is well conditioned: R is perturbed by ~cond eps).
  const Eigen::Index split = 1234;
  StreamingQr a = FactorWhole(d.j.topRows(split), d.y.head(split));
  const StreamingQr b = FactorWhole(d.j.bottomRows(m - split), d.y.tail(m - split));
  a.Merge(b);
  EXPECT_EQ(a.rows(), m);
  const Eigen::MatrixXd r_merged = SignNormalised(a.R()), r_ref = SignNormalised(r_whole);
  EXPECT_LE((r_merged - r_ref).cwiseAbs().maxCoeff(), 1e-12 * r_ref.cwiseAbs().maxCoeff());
  EXPECT_LT(RelativeError(a.Solve(1e-10).x, s_whole.x), 1e-12);
  EXPECT_LT(RelativeError(a.Solve(1e-10).x, d.x), 1e-12);
}

TEST(StreamingQr, FixedOrderReductionDoesNotDependOnTheThreadCount) {
  // Fixed blocks of 700 rows, factored by whichever thread, merged in block order.
  const Eigen::Index m = 5000, n = 12, block = 700;
  const KnownDesign d = MakeKnownDesign(m, n, 100.0, 1e-2, 9);
  const Eigen::Index blocks = (m + block - 1) / block;
  auto reduce = [&](int threads) {
    std::vector<StreamingQr> parts(static_cast<std::size_t>(blocks), StreamingQr(static_cast<int>(n)));
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        for (Eigen::Index k = t; k < blocks; k += threads) {
          const Eigen::Index first = k * block, count = std::min(block, m - first);
          parts[static_cast<std::size_t>(k)].AddRows(d.j.middleRows(first, count), d.y.segment(first, count));
        }
      });
    for (auto& th : pool) th.join();
    StreamingQr total(static_cast<int>(n));
    for (const auto& p : parts) total.Merge(p);
    return total;
  };
  const StreamingQr one = reduce(1);
  for (const int threads : {2, 3, 7}) EXPECT_TRUE(BitwiseEqual(reduce(threads).R(), one.R())) << threads << " threads";
  EXPECT_EQ(one.rows(), m);
  EXPECT_LT(RelativeError(one.Solve(1e-10).x, d.x), 1e-12);
}

// --- Rank deficiency. ---

TEST(StreamingQr, DuplicatedColumnSplitsTheCoefficientEqually) {
  // J = [J', J'_k]: J x = J' x' whenever x_k + x_n = x'_k, and the smallest |D x| (both
  // columns have the same scale) splits x'_k equally.
  const Eigen::Index m = 1500, n = 10, k = 3;
  const KnownDesign d = MakeKnownDesign(m, n - 1, 20.0, 1e-2, 11);
  Eigen::MatrixXd j(m, n);
  j << d.j, d.j.col(k);
  const QrSolution s = FactorWhole(j, d.y).Solve(1e-10);
  EXPECT_EQ(s.rank, n - 1);
  EXPECT_TRUE(std::isinf(s.condition_number) || s.condition_number > 1e13);
  Eigen::VectorXd want(n);
  want << d.x, d.x[k] / 2;
  want[k] = d.x[k] / 2;
  EXPECT_LT(RelativeError(s.x, want), 1e-12);
  EXPECT_NEAR(s.residual_sum_of_squares / (d.residual_norm * d.residual_norm), 1.0, 1e-12);
}

TEST(StreamingQr, MinimumNormIsTakenInTheSolvesCoordinates) {
  // Column n = 3 x column k: J x depends on c = x_k + 3 x_n only. The smallest |x| has
  // (x_k, x_n) along (1, 3): (c / 10, 3c / 10). The smallest |D x| (D_n = 3 D_k) has
  // D_k x_k = D_n x_n: (c / 2, c / 6).
  const Eigen::Index m = 1500, n = 8, k = 2;
  const KnownDesign d = MakeKnownDesign(m, n - 1, 20.0, 1e-2, 13);
  Eigen::MatrixXd j(m, n);
  j << d.j, 3.0 * d.j.col(k);
  const StreamingQr qr = FactorWhole(j, d.y);
  const double c = d.x[k];
  Eigen::VectorXd equilibrated(n), plain(n);
  equilibrated << d.x, c / 6;
  equilibrated[k] = c / 2;
  plain << d.x, 3 * c / 10;
  plain[k] = c / 10;
  const QrSolution se = qr.Solve(1e-10, ColumnScaling::kEquilibrate);
  const QrSolution sn = qr.Solve(1e-10, ColumnScaling::kNone);
  EXPECT_EQ(se.rank, n - 1);
  EXPECT_EQ(sn.rank, n - 1);
  EXPECT_LT(RelativeError(se.x, equilibrated), 1e-12);
  EXPECT_LT(RelativeError(sn.x, plain), 1e-12);
  EXPECT_TRUE((sn.column_scales.array() == 1.0).all());
}

TEST(StreamingQr, RankDeficientMatchesCompleteOrthogonalDecomposition) {
  // J = A B (rank n - 3) with columns scaled over four decades and an inconsistent y.
  // Truth: Eigen's complete orthogonal decomposition of the whole design, of J D^-1
  // (D its column norms, computed here from J) and of J itself.
  const Eigen::Index m = 2000, n = 15, r = n - 3;
  std::mt19937_64 rng(17);
  Eigen::MatrixXd j = Gaussian(m, r, rng) * Gaussian(r, n, rng);
  std::uniform_real_distribution<double> decades(-2.0, 2.0);
  for (Eigen::Index c = 0; c < n; ++c) j.col(c) *= std::pow(10.0, decades(rng));
  const Eigen::VectorXd y = Gaussian(m, 1, rng).col(0);
  const StreamingQr qr = FactorWhole(j, y);

  Eigen::VectorXd norms(n);
  for (Eigen::Index c = 0; c < n; ++c) norms[c] = j.col(c).norm();
  // The threshold before compute(): the decomposition's Z factor is built for the rank
  // found then, and a threshold set afterwards would not rebuild it.
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod_scaled, cod_plain;
  cod_scaled.setThreshold(1e-10).compute(j * norms.cwiseInverse().asDiagonal());
  cod_plain.setThreshold(1e-10).compute(j);
  const Eigen::VectorXd want_equilibrated = cod_scaled.solve(y).cwiseQuotient(norms);
  const Eigen::VectorXd want_plain = cod_plain.solve(y);
  ASSERT_EQ(cod_scaled.rank(), r);
  ASSERT_EQ(cod_plain.rank(), r);

  const QrSolution se = qr.Solve(1e-10, ColumnScaling::kEquilibrate);
  const QrSolution sn = qr.Solve(1e-10, ColumnScaling::kNone);
  EXPECT_EQ(se.rank, r);
  EXPECT_EQ(sn.rank, r);
  EXPECT_LT(RelativeError(se.x, want_equilibrated), 1e-10);
  EXPECT_LT(RelativeError(sn.x, want_plain), 1e-10);
  // The two minimisers differ (the point of saying which norm), yet reach the same F.
  EXPECT_GT(RelativeError(se.x, sn.x), 1e-3);
  const double f_direct = (j * want_plain - y).squaredNorm();
  EXPECT_NEAR(se.residual_sum_of_squares / f_direct, 1.0, 1e-12);
  EXPECT_NEAR(sn.residual_sum_of_squares / f_direct, 1.0, 1e-12);
}

TEST(StreamingQr, ZeroColumnCostsOneRankAndGetsCoefficientZero) {
  const Eigen::Index m = 1000, n = 9, k = 4;
  const KnownDesign d = MakeKnownDesign(m, n - 1, 30.0, 1e-2, 19);
  Eigen::MatrixXd j(m, n);
  j << d.j.leftCols(k), Eigen::VectorXd::Zero(m), d.j.rightCols(n - 1 - k);
  for (const ColumnScaling scaling : {ColumnScaling::kEquilibrate, ColumnScaling::kNone}) {
    const QrSolution s = FactorWhole(j, d.y).Solve(1e-10, scaling);
    EXPECT_EQ(s.rank, n - 1);
    EXPECT_TRUE(std::isinf(s.condition_number));
    EXPECT_EQ(s.x[k], 0.0);
    EXPECT_EQ(s.column_scales[k], 1.0);
    Eigen::VectorXd rest(n - 1);
    rest << s.x.head(k), s.x.tail(n - 1 - k);
    EXPECT_LT(RelativeError(rest, d.x), 1e-12);
  }
}

// --- Ridge, objective, normal equations. ---

TEST(StreamingQr, RidgeMatchesTheClosedForm) {
  const Eigen::Index m = 1200, n = 11;
  const KnownDesign d = MakeKnownDesign(m, n, 10.0, 0.5, 23);
  std::mt19937_64 rng(29);
  const Eigen::MatrixXd t = Gaussian(7, n, rng);  // fewer rows than unknowns: T^T T singular
  const double lambda = 0.37;
  StreamingQr qr = FactorWhole(d.j, d.y);
  qr.AppendRidge(t, lambda);
  EXPECT_EQ(qr.rows(), m + t.rows());
  const QrSolution s = qr.Solve(1e-10);
  // (J^T J + lambda T^T T) x = J^T y, well conditioned: Cholesky is accurate here.
  const Eigen::MatrixXd a = d.j.transpose() * d.j + lambda * t.transpose() * t;
  const Eigen::VectorXd want = a.llt().solve(d.j.transpose() * d.y);
  EXPECT_LT(RelativeError(s.x, want), 1e-12);
  // The penalty is part of F, at the minimiser and anywhere else.
  auto direct = [&](const Eigen::VectorXd& x) { return (d.j * x - d.y).squaredNorm() + lambda * (t * x).squaredNorm(); };
  EXPECT_NEAR(s.residual_sum_of_squares / direct(want), 1.0, 1e-12);
  const Eigen::VectorXd elsewhere = want + Gaussian(n, 1, rng).col(0);
  EXPECT_NEAR(qr.Objective(elsewhere) / direct(elsewhere), 1.0, 1e-13);
  EXPECT_THROW(qr.AppendRidge(t, -1.0), std::invalid_argument);
  EXPECT_THROW(qr.AppendRidge(Gaussian(2, n + 1, rng), 1.0), std::invalid_argument);
}

TEST(StreamingQr, ObjectiveGradientAndNormalEquationsFromR) {
  const Eigen::Index m = 900, n = 14;
  KnownDesign d = MakeKnownDesign(m, n, 100.0, 1e-3, 31);
  // A large solution: |y|^2 ~ 3e7 against a minimum of 1e-6, so Syy + 2 x^T g + x^T H x
  // cancels 13 digits at the optimum (an error ~eps |y|^2: half a percent of F here).
  d.x *= 1e4;
  d.y = d.j * d.x + d.r;
  const StreamingQr qr = FactorWhole(d.j, d.y);
  const Eigen::MatrixXd r = qr.R();
  std::mt19937_64 rng(37);
  const Eigen::VectorXd x = Gaussian(n, 1, rng).col(0);
  const Eigen::VectorXd e = d.j * x - d.y;
  EXPECT_NEAR(ObjectiveFromR(r, x) / e.squaredNorm(), 1.0, 1e-13);
  EXPECT_EQ(qr.Objective(x), ObjectiveFromR(r, x));
  const Eigen::VectorXd grad = 2.0 * d.j.transpose() * e;
  EXPECT_LT((GradientFromR(r, x) - grad).norm(), 1e-12 * grad.norm());
  // At the known minimiser F = rho^2 up to the rounding of y (~eps |J| |x| in the
  // residual's norm, a relative 2 eps |J| |x| / rho = 4e-9 in F), which R resolves.
  EXPECT_NEAR(ObjectiveFromR(r, d.x) / (d.residual_norm * d.residual_norm), 1.0, 1e-8);

  const NormalEquationsFromQr ne = NormalEquationsFromR(r);
  const Eigen::MatrixXd h = d.j.transpose() * d.j;
  EXPECT_LE((ne.h - h).cwiseAbs().maxCoeff(), 1e-13 * h.cwiseAbs().maxCoeff());
  EXPECT_TRUE(BitwiseEqual(ne.h, ne.h.transpose()));
  const Eigen::VectorXd g = -(d.j.transpose() * d.y);
  EXPECT_LT((ne.g - g).norm(), 1e-13 * g.norm());
  EXPECT_NEAR(ne.syy / d.y.squaredNorm(), 1.0, 1e-13);
  EXPECT_THROW(ObjectiveFromR(r, Eigen::VectorXd::Zero(n + 1)), std::invalid_argument);
}

// --- Memory, scaling, contract. ---

TEST(StreamingQr, StorageDoesNotGrowWithTheRowCount) {
  // 100000 rows generated one at a time; the truth from long-double normal equations
  // (the design is Gaussian, cond ~1.03: the normal equations are accurate here).
  const int n = 18;
  const long long m = 100000;
  StreamingQr qr(n);
  const Eigen::Index storage = qr.StorageRows();
  using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  MatrixL h = MatrixL::Zero(n, n);
  VectorL jy = VectorL::Zero(n);
  long double yy = 0;
  std::mt19937_64 rng(41);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x_gen(n);
  for (int k = 0; k < n; ++k) x_gen[k] = normal(rng);
  Eigen::VectorXd row(n);
  for (long long i = 0; i < m; ++i) {
    for (int k = 0; k < n; ++k) row[k] = normal(rng);
    const double y = row.dot(x_gen) + 0.1 * normal(rng);
    qr.AddRow(row.data(), y);
    const VectorL rl = row.cast<long double>();
    h.noalias() += rl * rl.transpose();
    jy += rl * static_cast<long double>(y);
    yy += static_cast<long double>(y) * y;
  }
  EXPECT_EQ(qr.rows(), m);
  EXPECT_EQ(qr.StorageRows(), storage);
  EXPECT_EQ(qr.R().rows(), n + 1);
  EXPECT_EQ(qr.R().cols(), n + 1);
  const VectorL want = h.llt().solve(jy);
  const QrSolution s = qr.Solve(1e-10);
  EXPECT_LT(RelativeError(s.x, want.cast<double>()), 1e-12);
  // min F = |y|^2 - (J^T y)^T x: ~1e3 of ~1e7, fine in long double.
  const double f_min = static_cast<double>(yy - jy.dot(want));
  EXPECT_NEAR(s.residual_sum_of_squares / f_min, 1.0, 1e-10);
}

TEST(StreamingQr, EquilibrationMakesBadlyScaledColumnsHarmless) {
  // A well-conditioned design (cond 2) with column 0 multiplied by 1e6 (and x_0 divided
  // by 1e6, so J x is unchanged): the column scaling alone makes cond_2(J) ~1e6.
  const Eigen::Index m = 2000, n = 18;
  KnownDesign d = MakeKnownDesign(m, n, 2.0, 1e-3, 43);
  std::mt19937_64 rng(47);
  std::uniform_real_distribution<double> magnitude(0.5, 1.5);
  for (Eigen::Index k = 0; k < n; ++k) d.x[k] = (k % 2 ? -1 : 1) * magnitude(rng);  // no near-zero component
  d.y = d.j * d.x + d.r;
  d.j.col(0) *= 1e6;
  d.x[0] /= 1e6;
  const StreamingQr qr = FactorWhole(d.j, d.y);

  const QrSolution s = qr.Solve(1e-7);
  EXPECT_EQ(s.rank, n);
  EXPECT_LE(s.condition_number, std::sqrt(static_cast<double>(n)) * 2.0);
  // Exact componentwise, x_0 ~1e-6 included: the error is eps-relative in D x.
  for (Eigen::Index k = 0; k < n; ++k) EXPECT_NEAR(s.x[k] / d.x[k], 1.0, 1e-13) << "x_" << k;

  // Without equilibration the units decide: cond ~1e6, and a tolerance of 1e-5 keeps
  // only the big column's direction, where the equilibrated solve keeps all.
  const QrSolution plain = qr.Solve(1e-5, ColumnScaling::kNone);
  EXPECT_GT(plain.condition_number, 1e5);
  EXPECT_EQ(plain.rank, 1);
  EXPECT_EQ(qr.Solve(1e-5).rank, n);
}

TEST(StreamingQr, NonFiniteRowIsReportedBySolve) {
  const int n = 3;
  StreamingQr qr(n);
  const double good[] = {1.0, 2.0, 3.0}, bad[] = {1.0, std::numeric_limits<double>::quiet_NaN(), 0.0};
  for (int i = 0; i < 10; ++i) qr.AddRow(good, 1.0);
  qr.AddRow(bad, 1.0);
  EXPECT_THROW(qr.Solve(1e-7), std::domain_error);
  EXPECT_THROW(qr.Solve(1.0), std::invalid_argument);
  EXPECT_THROW(StreamingQr(0), std::invalid_argument);
  EXPECT_THROW(qr.AddRows(Eigen::MatrixXd::Zero(2, n), Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(qr.Merge(StreamingQr(n + 1)), std::invalid_argument);
}

}  // namespace
}  // namespace gradcomp
