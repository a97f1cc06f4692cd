// Arrays of N vector sensors (issue 19, 2 <= N <= 16, sensor 1 the reference): the
// geometry, the difference algorithm generalised from the seed's four sensors (eq. 3-5)
// and what each geometry can see of the gradient tensor.
//
// Notation. p_i the positions (m), r_i = p_i - p_1 the N - 1 baselines, R the
// (N - 1) x 3 baseline matrix with rows r_i^T (the seed's A for N = 4). G[j][c] =
// dB_j / dx_c (row j the field component, column c the derivative direction; seed eq. 1).
// In a linear field, B_i - B_1 = G r_i: for field component j the N - 1 differences
// d_j = R g_j, g_j = row j of G (seed eq. 3 is this for N = 4, j = x).
//
// What the baselines measure. R g_j fixes g_j only on the row space of R: with V_k the
// orthonormal basis (3 x k) of the directions the baselines span (k = 1 line, 2 plane,
// 3 volume), the data determine G V_k (3k numbers, the derivatives along the spanned
// directions) and nothing else. A component G[j][c] is *measured* when e_c lies in the
// span. A source-free field adds symmetry and zero trace (5 free numbers); a component
// is *inferred* when, not measured, it is determined by G V_k together with those, and
// *unobservable* otherwise. Worked out in docs/identifiability.md ("Arrays beyond the
// tetrahedron"); the code decides every case by a rank computation (Observability()):
//   - volume (k = 3): all nine measured;
//   - plane with normal z: the columns G[.][x], G[.][y] measured (6), G_xz = G_zx and
//     G_yz = G_zy inferred from symmetry, G_zz = -G_xx - G_yy from the trace: all nine;
//   - line along x: the column G[.][x] (G_xx, G_yx, G_zx) measured, G_xy, G_xz inferred
//     from symmetry; G_yy, G_zz, G_yz, G_zy unobservable (only G_yy + G_zz = -G_xx is
//     known: G_yy - G_zz and G_yz stay free).
//
// Two estimates of the tensor from one sample:
//   DifferenceTensor: the seed's difference algorithm with the pseudo-inverse of the
//     baseline matrix, G = [B21 ... BN1] (R^+)^T (seed eq. 5 for N = 4, where
//     (R^+)^T = (A^T)^-1 = a). Nine components; zero along unmeasured directions.
//   FitTensor: the five parameters of a symmetric traceless tensor fitted by generalised
//     least squares to all 3 (N - 1) differences, weighted by their noise covariance
//     (below). Everything measured or inferred; the unobservable part set to zero.
//
// Noise. Sensor i reads B_i + e_i, e_i white with sigma per axis, independent. The
// difference B_i1 carries e_i - e_1: the N - 1 differences of one field component have
// covariance sigma^2 W, W = I + 1 1^T (the shared reference sensor), and field components
// are independent: Cov(d) = sigma^2 (I_3 kron W) for d = [d_x; d_y; d_z].
//   DifferenceTensor: row j of G is R^+ d_j, so Cov(vec G) = sigma^2 (I_3 kron R^+ W R^+T);
//     for N = 4 this is today's sigma^2 (I_3 kron a^T (I + 1 1^T) a)
//     (estimators/uncertainty.hpp).
//   FitTensor: vec G = T theta (T: 9 x 5 orthonormal basis of symmetric traceless tensors),
//     d = H theta + noise with H = (I_3 kron R) T. GLS: theta = F^+ H^T Omega^-1 d,
//     F = H^T Omega^-1 H, Omega = I_3 kron W, so Cov(vec G) = sigma^2 T F^+ T^T: the
//     Cramer-Rao bound of the tensor (on what is observable). With W^-1 = I - 1 1^T / N
//     (Sherman-Morrison), R^T W^-1 R = S, the scatter matrix of the positions about their
//     centroid, and F = T^T (I_3 kron S) T: the reference sensor plays no special role.
//     For N = 4, S^-1 = a^T (I + 1 1^T) a, so Cov = T (T^T Sigma_4^-1 T)^-1 T^T with
//     Sigma_4 today's covariance: today's formula restricted to the symmetric traceless
//     tensors.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "model/common.hpp"

namespace gradcomp {

inline constexpr int kMinArraySensors = 2;
inline constexpr int kMaxArraySensors = 16;
// Largest condition number s_1 / s_k of the baseline matrix over the k directions the
// array is declared (or found) to span: beyond it the array is refused as degenerate.
inline constexpr double kMaxBaselineCondition = 1e6;
// Two sensors closer than this (m) coincide.
inline constexpr double kCoincidentSensors_m = 1e-6;
// Positions within this distance of the body origin (m), baselines at most this long.
inline constexpr double kMaxArrayExtent_m = 100.0;
// A position list with no declared dimension spans a direction when its singular value
// exceeds this fraction of the largest (exactly flat arrays, up to rounding).
inline constexpr double kFlatTolerance = 1e-9;

enum class ArrayLayout { kPositions, kTrirectangular, kCross, kCube, kAxial, kLine };

// The layout presets: one table for names, sensor counts and descriptions.
struct ArrayLayoutInfo {
  ArrayLayout layout;
  const char* name;
  int sensors;    // fixed sensor count, 0 when the options choose it
  int dimension;  // directions the baselines span, 0 when the positions decide
  const char* description;
};
const std::vector<ArrayLayoutInfo>& ArrayLayouts();
const ArrayLayoutInfo& LayoutInfo(ArrayLayout layout);
// SPEC name -> layout; throws InputError listing the names.
ArrayLayout ArrayLayoutFromString(const std::string& name);
// The axis of the axial and line presets by name: "x" 0, "y" 1, "z" 2; nullopt otherwise
// (the caller says where it was given).
std::optional<int> ArrayAxisFromString(const std::string& name);

struct ArrayOptions {
  ArrayLayout layout = ArrayLayout::kTrirectangular;
  double baseline_m = 1.0;  // presets: edge, arm span or spacing (0 < d <= 100 m)
  int sensors = 0;          // line: N (default 3); other presets: 0 or their count
  bool centre = false;      // cross: a fifth sensor at the centre (then sensor 1)
  int axis = 0;             // axial and line: 0 x, 1 y, 2 z
  std::vector<Vec3> positions_m;  // kPositions: N positions, sensor 1 first
  int dimension = 0;        // kPositions: 1, 2 or 3 declared; 0 inferred
  double max_condition = kMaxBaselineCondition;
  // Throws InputError naming the option and what was expected.
  void Validate() const;
};

enum class ComponentStatus { kMeasured, kInferred, kUnobservable };
const char* ToString(ComponentStatus s);

struct TensorObservability {
  int dimension = 0;  // k: directions the baselines span
  std::array<ComponentStatus, 9> status{};  // per component, Tensor9 order
  int measured_rank = 0;  // rank of the nine-component design (3 k)
  int fit_rank = 0;       // rank of the symmetric traceless design (of 5)
  // A basis of the symmetric traceless combinations the array cannot see, in reduced
  // row echelon form over the components ("Gyy - Gzz"); empty when it sees all five.
  std::vector<std::string> unobservable_combinations;
  std::vector<std::string> Components(ComponentStatus s) const;  // "Gxx", ...
  // "measures Gxx Gyx Gzx; infers Gxy Gxz from symmetry and zero trace; cannot see ...".
  std::string Describe() const;
};

// What a set of spanned directions (3 x k, orthonormal columns) can see, decided by
// rank computations (see the header comment) with a relative singular-value tolerance
// (a direction tilted out of the span by less than about rank_tol still counts).
TensorObservability ObservabilityOfDirections(const Eigen::MatrixXd& directions, double rank_tol = 1e-9);

// Orthonormal basis (Frobenius) of the symmetric traceless tensors, 9 x 5 in Tensor9
// order: (xy + yx)/sqrt2, (xz + zx)/sqrt2, (yz + zy)/sqrt2, (xx - yy)/sqrt2,
// (xx + yy - 2 zz)/sqrt6.
Eigen::Matrix<double, 9, 5> SymmetricTracelessBasis();

class ArrayGeometry {
 public:
  // Validates the options and the geometry; throws InputError (degenerate geometry:
  // with the condition number and what the geometry can still measure).
  static ArrayGeometry Build(const ArrayOptions& options);
  static ArrayGeometry FromPositions(const std::vector<Vec3>& positions_m, int dimension = 0,
                                     double max_condition = kMaxBaselineCondition);

  int sensors() const { return static_cast<int>(positions_m_.size()); }
  const std::vector<Vec3>& positions_m() const { return positions_m_; }
  const std::string& layout_name() const { return layout_name_; }
  int dimension() const { return dimension_; }
  // R: (N - 1) x 3, rows p_i - p_1 (m).
  const Eigen::MatrixXd& BaselineMatrix() const { return r_; }
  // Singular values of R (m), descending, padded with zeros to three.
  const Vec3& BaselineSingularValues() const { return singular_values_; }
  // s_1 / s_k over the spanned directions.
  double Condition() const { return condition_; }
  // V_k: 3 x k, orthonormal, the directions the baselines span.
  const Eigen::MatrixXd& Directions() const { return directions_; }
  const TensorObservability& Observability() const { return observability_; }
  Vec3 Centroid_m() const;
  // How far other sensor positions are from this array's baselines: the largest
  // |(q_i - q_1) - (p_i - p_1)| (m), infinity for another number of sensors. Coefficients
  // per baseline apply to arrays within a tolerance of this.
  double BaselineMismatch_m(const std::vector<Vec3>& positions_m) const;

  // Stacked differences d[(N - 1) j + i - 2] = B_i[j] - B_1[j] (nT); b_nT: N readings.
  Eigen::VectorXd Differences(const std::vector<Vec3>& b_nT) const;
  // The generalised difference algorithm (seed eq. 5): G = [B21 ... BN1] (R^+)^T.
  Mat3 DifferenceTensor(const std::vector<Vec3>& b_nT) const;
  // The symmetric traceless tensor fitted by GLS to the 3 (N - 1) differences.
  Mat3 FitTensor(const std::vector<Vec3>& b_nT) const;
  Mat3 FitTensorFromDifferences(const Eigen::VectorXd& d) const;

  // W = I + 1 1^T ((N - 1) square): covariance of one component's differences / sigma^2.
  Eigen::MatrixXd DifferenceNoise() const;
  // Omega = I_3 kron W (3 (N - 1) square): covariance of all the stacked differences
  // (Differences' order) / sigma^2.
  Eigen::MatrixXd StackedDifferenceNoise() const;
  // Cov(vec G) / sigma^2 of DifferenceTensor: I_3 kron R^+ W R^+T (9 x 9).
  Eigen::Matrix<double, 9, 9> DifferenceTensorCovariance() const;
  // Cov(vec G) / sigma^2 of FitTensor, T F^+ T^T: the tensor's Cramer-Rao bound (9 x 9).
  Eigen::Matrix<double, 9, 9> FitTensorCovariance() const;
  // H = (I_3 kron R) T: 3 (N - 1) x 5, the differences of a symmetric traceless tensor.
  const Eigen::MatrixXd& FitDesign() const { return h_; }

 private:
  std::vector<Vec3> positions_m_;
  std::string layout_name_ = "positions";
  int dimension_ = 0;
  Eigen::MatrixXd r_, r_pinv_, directions_, h_, fit_;  // fit_: 5 x 3 (N - 1)
  Eigen::Matrix<double, 5, 5> fit_info_pinv_;
  Vec3 singular_values_ = Vec3::Zero();
  double condition_ = 0.0;
  TensorObservability observability_;
};

}  // namespace gradcomp
