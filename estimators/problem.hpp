// The calibration problem: from a recording, an array and a mode, residuals that are
// linear in the 36 compensation coefficients theta (SPEC order).
//
// Structure (derived from seed eq. 17): D = M a with column j of M equal to
// k_(j+2)1 B1' + b_(j+2)1. Each entry M[r][j] is phi^T w_(rj) with phi = [B1'; 1]
// and w_(rj) = (k[r][3j..3j+2], b[r][j]): nine groups g = 3r + j of four unknowns.
// Every mode's residual is a fixed linear map C (n x 9) of M's entries:
//   constraint (seed eq. 19-20, n = 4): the asymmetry (12, 13, 23) and trace of G^,
//   reference  (n = 9): vec(G^ - G_ref), G_ref = gref_* or zero,
// so r_s = y_s - C X^T phi~_s, where X (4 x 9) holds the scaled unknowns, phi~ = phi
// scaled per component, and y_s is the same map applied to G_m (minus G_ref).
// The L2 objective F = sum_s |r_s|^2 = Syy - 2 <X, Y C> + <X, Phi X C^T C> depends on
// the data only through Phi = sum phi~ phi~^T (4x4), Y = sum phi~ y^T (4 x n) and Syy.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <vector>

#include "model/compensation.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"

namespace gradcomp {

// Calibration modes: the seed's constraints (eq. 19-21), a known reference tensor, the
// field's magnitude at each sensor, and the seed's tensor constraints on the corrected
// sensors' fields together with their magnitudes (issue 18: calibration without a
// reference tensor; only models of the sensors themselves have residuals in the last
// two, see estimators/sensor_model.hpp).
enum class Mode { kConstraint, kReference, kScalar, kIntegrated };
Mode ModeFromString(const std::string& s);  // throws InputError
const char* ToString(Mode m);
// The modes whose residuals only models of the sensors define (scalar, integrated).
inline bool SensorsMode(Mode m) { return m == Mode::kScalar || m == Mode::kIntegrated; }
// Residuals per sample of the seed's coefficients: 4 (constraint) or 9 (reference);
// the scalar and integrated modes have none of theirs (0).
inline int ResidualsPerSample(Mode m) { return m == Mode::kConstraint ? 4 : m == Mode::kReference ? 9 : 0; }

using Vector36 = Eigen::Matrix<double, kNumTheta, 1>;
using Matrix36 = Eigen::Matrix<double, kNumTheta, kNumTheta>;

// Internal scaling: k is ~1e-3 and b ~10 nT, so x = theta / scale is O(1).
inline constexpr double kScaleK = 1e-3;
inline constexpr double kScaleB_nT = 10.0;

// Box bounds on theta in physical units (k dimensionless, b in nT); +-inf allowed.
struct Bounds {
  Theta lower = Theta::Constant(-std::numeric_limits<double>::infinity());
  Theta upper = Theta::Constant(std::numeric_limits<double>::infinity());
  bool IsFinite() const { return lower.allFinite() && upper.allFinite(); }
  bool Contains(const Theta& t) const {
    return (t.array() >= lower.array()).all() && (t.array() <= upper.array()).all();
  }
  // SPEC --bounds paper: 0 <= k <= 0.01, 0 <= b <= 10 nT (seed eq. 21).
  static Bounds Paper();
  // Unbounded.
  static Bounds None() { return Bounds{}; }
  // The documented wide box used under --bounds none by estimators that need a box:
  // |k| <= 0.05, |b| <= 200 nT (about 30x the lv2013 coefficients).
  static Bounds WideBox();
  // SPEC names "paper" or "none"; throws InputError otherwise.
  static Bounds FromName(const std::string& name);
};

// Rows per block of the sufficient-statistics sums: each block of samples
// [first + k B, first + (k + 1) B) is summed on its own from zero, and the block sums
// are added in block order. A recording read whole and one read chunk by chunk on any
// number of threads (model/io/recording_stream.hpp, chunks aligned to `first`) so give
// the same statistics to the last bit; up to B samples it is one plain sum.
inline constexpr std::size_t kStatisticsBlockRows = 65536;

// The data of the L2 objective (see above), before the mode's functional is applied:
// Phi = sum phi~ phi~^T, Yfull = sum phi~ vec(G_m - G_ref)^T, S = sum vec vec^T.
struct ProblemStatistics {
  std::size_t samples = 0;
  Eigen::Matrix4d phi = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 9> yfull = Eigen::Matrix<double, 4, 9>::Zero();
  Eigen::Matrix<double, 9, 9> s_gg = Eigen::Matrix<double, 9, 9>::Zero();
  // this += other (the next block in order).
  void Add(const ProblemStatistics& other);
};

// One block: samples [first, first + count) of rec summed in order from zero, with
// G_ref = gref_* when use_gref (reference mode with a reference), else zero.
ProblemStatistics AccumulateBlock(const Recording& rec, const Mat3& a, bool use_gref, std::size_t first,
                                  std::size_t count);

// Samples [first, first + count) in blocks of block_rows (the last shorter), each
// block by AccumulateBlock, added in block order: what CalibrationProblem sums. The
// blocks are spread over `threads` threads (0: all; never more than the blocks), and
// the result is the same to the last bit on any number.
ProblemStatistics AccumulateStatistics(const Recording& rec, const Mat3& a, bool use_gref, std::size_t first,
                                       std::size_t count, std::size_t block_rows = kStatisticsBlockRows,
                                       int threads = 0);

// Rows [first, first + count) (count 0: to the last row) of a recording read chunk by
// chunk (chunks of block_rows aligned to `first`, on `threads` threads, 0: all):
// each chunk's rows summed by AccumulateBlock, the sums added in chunk order, so the
// result is AccumulateStatistics(whole recording, ..., block_rows) to the last bit on
// any thread count. *rows (if given) receives the recording's row count, which the
// caller checks the selection against (nothing is summed beyond the last row).
ProblemStatistics StreamStatistics(RecordingStream& stream, const Mat3& a, bool use_gref, std::size_t first,
                                   std::size_t count, int threads = 0, std::size_t block_rows = kStatisticsBlockRows,
                                   std::size_t* rows = nullptr);

class CalibrationProblem {
 public:
  // Samples [first, first + count) of rec. Reference mode without gref_* assumes a
  // zero reference tensor (a magnetically quiet area): see has_reference().
  // The problem keeps a pointer to rec for its per-sample path: rec must outlive it.
  CalibrationProblem(const Recording& rec, const Gradiometer& grad, Mode mode);
  CalibrationProblem(const Recording& rec, const Gradiometer& grad, Mode mode, std::size_t first,
                     std::size_t count);

  // From statistics summed elsewhere (a recording read chunk by chunk): only the
  // sufficient-statistics path; the per-sample functions throw std::logic_error
  // (has_samples() is false). has_reference: the sums used gref_*.
  CalibrationProblem(const ProblemStatistics& stats, const Gradiometer& grad, Mode mode, bool has_reference);

  // False for a problem built from statistics alone.
  bool has_samples() const { return rec_ != nullptr; }
  Mode mode() const { return mode_; }
  std::size_t samples() const { return samples_; }
  int residuals_per_sample() const { return n_; }
  bool has_reference() const { return has_reference_; }
  const Gradiometer& gradiometer() const { return grad_; }

  // Internal <-> physical coordinates. x[4 g + p] = X[p][g].
  static Vector36 ToInternal(const Theta& theta);
  static Theta FromInternal(const Vector36& x);
  static Vector36 Scale();  // theta = Scale() .* x, in theta's order
  // The theta (SPEC) index of internal entry i = 4 g + p.
  static int ThetaIndexOfInternal(int i);
  static Bounds ToInternal(const Bounds& b);

  // --- Sufficient-statistics path (O(36^2), independent of the sample count). ---
  double Objective(const Theta& theta) const { return ObjectiveInternal(ToInternal(theta)); }
  double ObjectiveInternal(const Vector36& x) const;
  double ObjectiveInternal(const double* x) const;
  // F and its gradient in internal coordinates.
  double ObjectiveAndGradientInternal(const double* x, double* grad) const;
  // The (constant) Hessian of F in internal coordinates: 2 Q kron Phi.
  const Matrix36& HessianInternal() const { return hessian_; }
  double ZeroObjective() const { return syy_; }  // F(0)

  const Eigen::Matrix4d& Gram() const { return phi_; }       // Phi
  const Eigen::Matrix<double, 9, 9>& Q() const { return q_; }  // C^T C
  const Eigen::Matrix<double, 4, 9>& YC() const { return yc_; }
  // Y = sum phi~ y^T (first n columns used) and Syy = sum y y^T (top-left n x n).
  const Eigen::Matrix<double, 4, 9>& Ymat() const { return y_; }
  const Eigen::Matrix<double, 9, 9>& SyyMat() const { return syy_mat_; }

  // --- Per-sample path. ---
  // Residuals r (n) of sample s at internal x; J (n x 36, row-major) if not null: dr/dx.
  void SampleResidualsInternal(std::size_t s, const double* x, double* r, double* jac) const;
  // The seed's f_i as written (eq. 20) or the reference residual, computed from the
  // compensated tensor of eq. 18 with the model's formulas: an independent check.
  double SampleObjectiveDirect(std::size_t s, const Theta& theta) const;

  // Measured quantities of sample s (0-based within the problem).
  Vec3 B1(std::size_t s) const { return Rec().B(first_ + s, 0); }
  Mat3 Gm(std::size_t s) const;
  Mat3 Gref(std::size_t s) const { return has_reference_ ? Rec().Gref(first_ + s) : Mat3::Zero(); }
  // Residual map C (first n rows of a 9 x 9 matrix) and y_s.
  const Eigen::Matrix<double, 9, 9>& C() const { return c_; }
  Eigen::Matrix<double, 9, 1> Y(std::size_t s) const;
  // phi~ of sample s.
  Eigen::Vector4d Phi(std::size_t s) const;

 private:
  const Recording& Rec() const;  // std::logic_error without samples
  void Accumulate();
  void Finish(const ProblemStatistics& stats);
  const Recording* rec_;
  std::size_t first_;
  Mode mode_;
  Gradiometer grad_;
  int n_;
  std::size_t samples_ = 0;
  bool has_reference_ = false;
  Eigen::Matrix<double, 9, 9> c_ = Eigen::Matrix<double, 9, 9>::Zero();  // first n_ rows used
  Eigen::Matrix4d phi_ = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 9> yc_ = Eigen::Matrix<double, 4, 9>::Zero();
  Eigen::Matrix<double, 4, 9> y_ = Eigen::Matrix<double, 4, 9>::Zero();
  Eigen::Matrix<double, 9, 9> syy_mat_ = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 9> q_ = Eigen::Matrix<double, 9, 9>::Zero();
  double syy_ = 0.0;
  Matrix36 hessian_;
};

// Residual map of a mode for an array: C (n x 9) taking the entries of M (index 3r+j)
// to the residual components. Rows beyond n are zero.
Eigen::Matrix<double, 9, 9> ResidualMap(Mode mode, const Mat3& a);
// y of one sample: the mode's functional of G_m (constraint) or vec(G_m - G_ref).
Eigen::Matrix<double, 9, 1> ModeFunctional(Mode mode, const Mat3& g);

}  // namespace gradcomp
