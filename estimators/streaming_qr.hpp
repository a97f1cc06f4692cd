// Backward-stable streaming linear least squares: min_x |J x - y|^2 over a stream of
// rows, with memory independent of the row count.
//
// Why not the normal equations. Accumulating H = J^T J, g = -J^T y and solving H x = -g
// (lls.cpp, ModelProblem's dense statistics) squares the condition number: rounding H
// costs a relative error of eps in H, i.e. eps cond(J)^2 in x, and an eigenvalue of H
// below ~eps times the largest is noise, so directions with singular values below
// ~sqrt(eps) = 1.5e-8 times the largest are lost (or truncated by the rank tolerance).
// An orthogonal factorisation of J itself is backward stable: the computed R is the
// exact factor of J + dJ with |dJ| <= c eps |J|, so the relative forward error of x is
//   |x^ - x| / |x|  <~  c eps cond(J) + c eps cond(J)^2 |r| / (|J| |x|),
// the second term only as large as the problem's own sensitivity (r = J x - y at the
// optimum), and singular values are resolved down to ~eps times the largest.
//
// What is kept. The upper-triangular factor R ((n+1) x (n+1)) of the augmented design
//   Z = [J | -y]   (rows [j_s^T, -y_s]),   Z = Q R,   Z^T Z = R^T R,
// so that, for any x,
//   F(x) = |J x - y|^2 = |Z [x; 1]|^2 = |R [x; 1]|^2.
// With R = [R11 r12; 0 rho] (R11 n x n, r12 n x 1, rho a scalar) this is
//   F(x) = |R11 x + r12|^2 + rho^2,
// so the minimiser solves R11 x = -r12 and min F = rho^2 when R11 has full rank: the
// residual norm is carried exactly, without the rows.
//
// How R is updated (TSQR). Rows are copied into a chunk buffer of ChunkRows() rows; when
// it is full, [R; chunk] is factored by a Householder QR and its top triangle becomes
// the new R. Householder rather than Givens: both are orthogonal, so both are backward
// stable, but a Givens update of one row costs ~3 (n+1)^2 flops in n+1 dependent
// rotations, each computing a square root and a division before it can sweep its row,
// while a Householder QR of a chunk of b rows costs ~2 (n+1)^2 (b + (n+1)/1.5) flops in
// long unit-stride column sweeps that vectorise; with b >= 4 (n+1) refactoring R with
// every chunk costs at most a sixth more. (Measured for n = 18 and 36: row-by-row
// Givens 2 to 4 times slower per row than this.) The buffer adds b (n+1) doubles:
// memory stays O(n^2), never O(rows).
//
// Determinism. The chunk boundaries depend only on the number of rows added since the
// factor was last reset (construction or Merge), never on how the caller split them
// into AddRow / AddRows calls: the same rows in any split give the same R to the last
// bit. Reading the factor (R(), Solve, Objective) folds the buffered rows into a copy
// and leaves the state unchanged, so reading mid-stream does not change later results;
// the const methods modify nothing, so concurrent reads of one factor are safe.
//
// Parallel passes. Partition the rows into blocks whose boundaries do not depend on
// the thread count (as kStatisticsBlockRows does for the sufficient statistics),
// factor each block into its own StreamingQr (any thread may do any block), and merge
// the block factors in block order into one (a left fold: total.Merge(block[0]),
// total.Merge(block[1]), ...). The result then depends only on the rows and the block
// size, to the last bit, whatever the number of threads. A different partition or
// order gives a different R at rounding level (the same R up to row signs, and the
// same solution within the backward-error bound above).
//
// Finite rows. Rows must be finite; the caller checks (per-row checks would cost as
// much as the copy). A non-finite row poisons R for good: Solve then throws
// std::domain_error rather than return NaN.
#pragma once

#include <Eigen/Core>

namespace gradcomp {

// The result of StreamingQr::Solve.
struct QrSolution {
  // The minimiser: unique when rank == n; otherwise the minimiser of the truncated
  // problem with the smallest norm in the solve's coordinates (see ColumnScaling).
  Eigen::VectorXd x;
  // Number of singular values of the scaled R11 above rank_tol times the largest.
  int rank = 0;
  // 2-norm condition number sigma_max / sigma_min of the scaled design J D^-1 over all
  // n singular values, not truncated by the rank: infinite when the smallest is zero
  // (a zero or duplicated column, fewer rows than unknowns, no rows at all).
  double condition_number = 0;
  // F at x: min |J x - y|^2 of the truncated problem, rho^2 plus the part of r12
  // outside the kept singular subspace (exactly rho^2 at full rank). In y's units
  // squared.
  double residual_sum_of_squares = 0;
  // D (n): the column scales used, x_scaled = D x. The 2-norms of J's columns under
  // ColumnScaling::kEquilibrate (1 for a zero column, whose coefficient is then exactly
  // 0 and which costs one rank), all 1 under kNone.
  Eigen::VectorXd column_scales;
  // Singular values of R11 D^-1 (= those of J D^-1), descending.
  Eigen::VectorXd singular_values;
};

// The coordinates in which the solve decides the rank and takes the minimum norm.
enum class ColumnScaling {
  // D = diag(|J e_j|): every column of J D^-1 has unit norm. The rank then does not
  // depend on the units of the unknowns (van der Sluis: this D is within sqrt(n) of
  // the best diagonal scaling for the condition number), and a rank-deficient
  // problem's solution is the one of smallest |D x|: the minimum norm in the
  // equilibrated coordinates, NOT the smallest |x|.
  kEquilibrate,
  // D = I: the rank and the minimum norm in the caller's coordinates (lls's
  // minimum-norm solution in internal coordinates, for instance).
  kNone,
};

class StreamingQr {
 public:
  // n >= 1 unknowns (the columns of J); R is (n+1) x (n+1). std::invalid_argument for n < 1.
  explicit StreamingQr(int n);

  // Appends the rows of [J_block | y_block]: J_block is column-major (rows x n; a
  // row-major matrix is accepted but copied to a column-major temporary first), y_block
  // has J_block.rows() entries. std::invalid_argument on a size mismatch.
  void AddRows(const Eigen::Ref<const Eigen::MatrixXd>& j_block, const Eigen::Ref<const Eigen::VectorXd>& y_block);
  // Appends one row: j points to n contiguous coefficients (a row of a row-major
  // Jacobian), y its target.
  void AddRow(const double* j, double y);

  // Appends rows sqrt(lambda) T with target 0 (T k x n), so that the solve minimises
  //   |J x - y|^2 + lambda |T x|^2,
  // the ridge (Tikhonov) objective: R then factors [J; sqrt(lambda) T] and F(x)
  // (Objective) includes the penalty. The rows count in rows(). std::invalid_argument
  // for a wrong column count or a lambda that is negative or not finite.
  void AppendRidge(const Eigen::MatrixXd& t, double lambda);

  // this := the factor of the rows of both (the QR of [R_this; R_other] with both
  // buffers folded in); other is unchanged (other may be *this: every row counted
  // twice). The chunk boundaries restart after a merge. std::invalid_argument when the
  // column counts differ. See "Parallel passes" above for the order that makes a
  // parallel reduction independent of the thread count.
  void Merge(const StreamingQr& other);

  int unknowns() const { return n_; }                   // n
  int cols() const { return n_ + 1; }                   // n + 1, the columns of [J | -y]
  long long rows() const { return rows_; }              // every row added (ridge rows too)
  // Rows of the chunk buffer: b = max(256, 4 (n+1)). The storage is (n+1 + b) x (n+1)
  // doubles, fixed at construction.
  Eigen::Index ChunkRows() const { return chunk_rows_; }
  Eigen::Index StorageRows() const { return work_.rows(); }

  // The (n+1) x (n+1) upper-triangular R of [J | -y] over every row added (zero rows at
  // the bottom while fewer than n+1 rows were added). Unique up to the signs of its
  // rows. Buffered rows are folded into a copy (O(b n^2) when the buffer is not empty).
  Eigen::MatrixXd R() const;

  // F(x) = |J x - y|^2 = |R [x; 1]|^2 (plus the ridge terms appended), x of n entries,
  // without the rows. Each entry of R [x; 1] is a sum whose terms cancel near the
  // optimum, but its rounding error is ~eps |R| |x|, so F is resolved to
  // ~eps |J| |x| sqrt(F), not to eps |y|^2 as Syy + 2 x^T g + x^T H x is. Folds the
  // buffer on every call: take R() once and use ObjectiveFromR for many points.
  double Objective(const Eigen::VectorXd& x) const;

  // The least-squares solution (see QrSolution). rank_tol in [0, 1): a singular value
  // sigma_i of R11 D^-1 counts when sigma_i > rank_tol * sigma_max (so 0 keeps every
  // nonzero one); the kept part is solved by the truncated SVD,
  //   x_scaled = V_r Sigma_r^-1 U_r^T (-r12),   x = D^-1 x_scaled,
  // the minimiser of the truncated problem of smallest |x_scaled| = |D x|. The same
  // rank_tol as lls's (a relative tolerance on singular values of the design), but on
  // the design's own singular values (resolved to ~eps) rather than the square roots
  // of the normal equations' eigenvalues (resolved to ~sqrt(eps)). Throws
  // std::invalid_argument for rank_tol outside [0, 1) and std::domain_error when R is
  // not finite (a non-finite row was added).
  QrSolution Solve(double rank_tol, ColumnScaling scaling = ColumnScaling::kEquilibrate) const;

 private:
  void Flush();
  int n_;
  Eigen::Index chunk_rows_;
  // Rows [0, n+1): R (strictly lower part zero); rows [n+1, n+1 + buffered_): the
  // buffered rows [j^T, -y].
  Eigen::MatrixXd work_;
  Eigen::Index buffered_ = 0;
  long long rows_ = 0;
};

// F(x) = |R [x; 1]|^2 for R the (n+1) x (n+1) factor of [J | -y] (StreamingQr::R()).
double ObjectiveFromR(const Eigen::MatrixXd& r, const Eigen::VectorXd& x);

// dF/dx = 2 J^T (J x - y) = 2 R11^T (R11 x + r12), without forming H = R11^T R11.
// Near the optimum both this and 2 (H x + g) cancel to an absolute error ~eps |H| |x|;
// this one adds no rounding of its own beyond R's backward error.
Eigen::VectorXd GradientFromR(const Eigen::MatrixXd& r, const Eigen::VectorXd& x);

// The normal equations that R stands for, in ModelProblem's convention
//   F(x) = syy + 2 x^T g + x^T H x:
// R^T R = [J^T J, -J^T y; -y^T J, y^T y], so H = J^T J (n x n, exactly symmetric),
// g = -J^T y and syy = |y|^2. For callers that still need the Gram matrix (the
// Hessian 2 H, the information matrix): the values carry the normal equations'
// rounding again, so solve with StreamingQr::Solve, not with these.
struct NormalEquationsFromQr {
  Eigen::MatrixXd h;
  Eigen::VectorXd g;
  double syy = 0;
};
NormalEquationsFromQr NormalEquationsFromR(const Eigen::MatrixXd& r);

}  // namespace gradcomp
