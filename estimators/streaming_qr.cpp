#include "estimators/streaming_qr.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace gradcomp {

namespace {

// Factors the stacked rows z (at least k = z.cols() rows) in place by Householder QR and
// leaves its k x k upper triangle in the top rows, zero below the diagonal. The rows
// below k are left holding Householder vectors: the caller discards them.
void TriangulateInPlace(Eigen::Ref<Eigen::MatrixXd> z) {
  const Eigen::Index k = z.cols();
  // In place: no copy of the (k + b) x k stack, only the k Householder coefficients.
  const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(z);
  z.topRows(k).triangularView<Eigen::StrictlyLower>().setZero();
}

void CheckSquareFactor(const Eigen::MatrixXd& r, Eigen::Index x_size, const char* what) {
  if (r.rows() != r.cols() || r.cols() < 2 || x_size != r.cols() - 1)
    throw std::invalid_argument(std::string(what) + ": R must be (n+1) x (n+1) with n >= 1 and x of n entries; got " +
                                std::to_string(r.rows()) + " x " + std::to_string(r.cols()) + " and " +
                                std::to_string(x_size));
}

// R11 x + r12: the first n entries of R [x; 1] (the last is rho).
Eigen::VectorXd TopResidual(const Eigen::MatrixXd& r, const Eigen::VectorXd& x) {
  const Eigen::Index n = x.size();
  Eigen::VectorXd v = r.col(n).head(n);
  v.noalias() += r.topLeftCorner(n, n).triangularView<Eigen::Upper>() * x;
  return v;
}

}  // namespace

StreamingQr::StreamingQr(int n) : n_(n) {
  if (n < 1) throw std::invalid_argument("StreamingQr: needs at least one unknown, got " + std::to_string(n));
  const Eigen::Index k = n_ + 1;
  chunk_rows_ = std::max<Eigen::Index>(256, 4 * k);
  // A zero R is the factor of no rows: stacking rows under it and triangulating gives
  // their own R.
  work_ = Eigen::MatrixXd::Zero(k + chunk_rows_, k);
}

void StreamingQr::Flush() {
  if (buffered_ == 0) return;
  TriangulateInPlace(work_.topRows(cols() + buffered_));
  buffered_ = 0;
}

void StreamingQr::AddRows(const Eigen::Ref<const Eigen::MatrixXd>& j_block,
                          const Eigen::Ref<const Eigen::VectorXd>& y_block) {
  if (j_block.cols() != n_ || y_block.size() != j_block.rows())
    throw std::invalid_argument("StreamingQr::AddRows: expected rows x " + std::to_string(n_) +
                                " coefficients and as many targets; got " + std::to_string(j_block.rows()) + " x " +
                                std::to_string(j_block.cols()) + " and " + std::to_string(y_block.size()));
  const Eigen::Index k = cols(), m = j_block.rows();
  for (Eigen::Index pos = 0; pos < m;) {
    // Fill the buffer up to its end so that the chunk boundaries only depend on the
    // number of rows, not on how they were split into calls.
    const Eigen::Index take = std::min(m - pos, chunk_rows_ - buffered_);
    work_.block(k + buffered_, 0, take, n_) = j_block.middleRows(pos, take);
    work_.block(k + buffered_, n_, take, 1) = -y_block.segment(pos, take);
    buffered_ += take, pos += take;
    if (buffered_ == chunk_rows_) Flush();
  }
  rows_ += m;
}

void StreamingQr::AddRow(const double* j, double y) {
  const Eigen::Index row = cols() + buffered_;
  work_.row(row).head(n_) = Eigen::Map<const Eigen::RowVectorXd>(j, n_);
  work_(row, n_) = -y;
  ++rows_;
  if (++buffered_ == chunk_rows_) Flush();
}

void StreamingQr::AppendRidge(const Eigen::MatrixXd& t, double lambda) {
  if (t.cols() != n_)
    throw std::invalid_argument("StreamingQr::AppendRidge: T must have " + std::to_string(n_) + " columns, got " +
                                std::to_string(t.cols()));
  if (!(lambda >= 0) || !std::isfinite(lambda))
    throw std::invalid_argument("StreamingQr::AppendRidge: lambda must be finite and >= 0, got " +
                                std::to_string(lambda));
  // lambda |T x|^2 = |sqrt(lambda) T x - 0|^2: rows of the same least-squares problem.
  const Eigen::MatrixXd rows = std::sqrt(lambda) * t;
  AddRows(rows, Eigen::VectorXd::Zero(t.rows()));
}

void StreamingQr::Merge(const StreamingQr& other) {
  if (other.n_ != n_)
    throw std::invalid_argument("StreamingQr::Merge: " + std::to_string(n_) + " unknowns here, " +
                                std::to_string(other.n_) + " in the other factor");
  const Eigen::Index k = cols(), mine = k + buffered_, theirs = k + other.buffered_;
  // [R_this; buffer_this; R_other; buffer_other]: the QR of the stack is the factor of
  // all the rows, since each R stands for its rows up to an orthogonal factor. Built
  // before anything is written, so other may be *this.
  Eigen::MatrixXd stack(mine + theirs, k);
  stack.topRows(mine) = work_.topRows(mine);
  stack.bottomRows(theirs) = other.work_.topRows(theirs);
  TriangulateInPlace(stack);
  work_.topRows(k) = stack.topRows(k);
  buffered_ = 0;
  rows_ += other.rows_;
}

Eigen::MatrixXd StreamingQr::R() const {
  const Eigen::Index k = cols();
  if (buffered_ == 0) return work_.topRows(k);
  // The buffered rows are folded into a copy: the state (and so every later chunk
  // boundary) stays as it is.
  Eigen::MatrixXd stack = work_.topRows(k + buffered_);
  TriangulateInPlace(stack);
  return stack.topRows(k);
}

double StreamingQr::Objective(const Eigen::VectorXd& x) const { return ObjectiveFromR(R(), x); }

QrSolution StreamingQr::Solve(double rank_tol, ColumnScaling scaling) const {
  if (!(rank_tol >= 0 && rank_tol < 1))
    throw std::invalid_argument("StreamingQr::Solve: rank_tol must be in [0, 1), got " + std::to_string(rank_tol));
  const Eigen::MatrixXd r = R();
  if (!r.allFinite())
    throw std::domain_error("StreamingQr::Solve: the factor is not finite (a row with a NaN or infinite value was "
                            "added, or the data overflowed)");
  const Eigen::Index n = n_;
  const Eigen::MatrixXd r11 = r.topLeftCorner(n, n);
  const Eigen::VectorXd b = -r.col(n).head(n);  // R11 x = b at the full-rank optimum
  const double rho = r(n, n);

  QrSolution s;
  s.column_scales = Eigen::VectorXd::Ones(n);
  // Column j of J and of R (rows 0..j) have the same 2-norm: Q is orthogonal. A column
  // of norm below the smallest normal double is taken as zero: its reciprocal could
  // overflow, and it carries no information at any scale of the other columns.
  Eigen::Array<bool, Eigen::Dynamic, 1> zero_column(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double norm = r11.col(j).stableNorm();
    zero_column[j] = !(norm >= std::numeric_limits<double>::min());
    if (scaling == ColumnScaling::kEquilibrate && !zero_column[j]) s.column_scales[j] = norm;
  }
  // R11 D^-1 has the singular values of J D^-1. A zero column stays an exact zero
  // column: it gives one zero singular value, i.e. one rank lost.
  const Eigen::MatrixXd scaled = r11 * s.column_scales.cwiseInverse().asDiagonal();
  // Two-sided Jacobi: backward stable, and accurate for the small singular values of a
  // triangular factor; n is small (up to ~60), so its O(n^3) sweeps cost microseconds.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(scaled, Eigen::ComputeFullU | Eigen::ComputeFullV);
  s.singular_values = svd.singularValues();
  const double sigma_max = s.singular_values[0], sigma_min = s.singular_values[n - 1];
  s.condition_number = sigma_min > 0 ? sigma_max / sigma_min : std::numeric_limits<double>::infinity();
  s.rank = 0;
  while (s.rank < n && s.singular_values[s.rank] > rank_tol * sigma_max) ++s.rank;

  // In the basis of U: c = U^T b. The kept part is solved exactly; the rest of c is the
  // part of b the truncated R11 D^-1 cannot reach, which adds to the residual.
  const Eigen::VectorXd c = svd.matrixU().transpose() * b;
  const Eigen::Index kept = s.rank;
  const Eigen::VectorXd x_scaled =
      svd.matrixV().leftCols(kept) * (c.head(kept).array() / s.singular_values.head(kept).array()).matrix();
  s.x = x_scaled.cwiseQuotient(s.column_scales);
  // A zero column's coefficient is 0 in the minimum-norm solution (it multiplies
  // nothing): set exactly, so that it does not rest on how the SVD's rotations round
  // on an exactly zero column.
  for (Eigen::Index j = 0; j < n; ++j)
    if (zero_column[j]) s.x[j] = 0;
  s.residual_sum_of_squares = rho * rho + c.tail(n - kept).squaredNorm();
  return s;
}

double ObjectiveFromR(const Eigen::MatrixXd& r, const Eigen::VectorXd& x) {
  CheckSquareFactor(r, x.size(), "ObjectiveFromR");
  const double rho = r(x.size(), x.size());
  return TopResidual(r, x).squaredNorm() + rho * rho;
}

Eigen::VectorXd GradientFromR(const Eigen::MatrixXd& r, const Eigen::VectorXd& x) {
  CheckSquareFactor(r, x.size(), "GradientFromR");
  const Eigen::Index n = x.size();
  // F = |R11 x + r12|^2 + rho^2, so dF/dx = 2 R11^T (R11 x + r12).
  const Eigen::VectorXd twice = 2.0 * TopResidual(r, x);
  return r.topLeftCorner(n, n).triangularView<Eigen::Upper>().transpose() * twice;
}

NormalEquationsFromQr NormalEquationsFromR(const Eigen::MatrixXd& r) {
  CheckSquareFactor(r, r.cols() - 1, "NormalEquationsFromR");
  const Eigen::Index n = r.cols() - 1;
  const auto r11 = r.topLeftCorner(n, n).triangularView<Eigen::Upper>();
  NormalEquationsFromQr ne;
  // The lower triangle of R11^T R11, mirrored: H is symmetric to the last bit.
  Eigen::MatrixXd lower = Eigen::MatrixXd::Zero(n, n);
  lower.selfadjointView<Eigen::Lower>().rankUpdate(r.topLeftCorner(n, n).transpose());
  ne.h = lower.selfadjointView<Eigen::Lower>();
  // (R^T R)(j, n) = R11^T r12 (row n of R is zero left of rho) = J^T (-y).
  ne.g = r11.transpose() * r.col(n).head(n);
  ne.syy = r.col(n).squaredNorm();
  return ne;
}

}  // namespace gradcomp
