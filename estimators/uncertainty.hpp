// Identifiability, noise and the Cramer-Rao bound of the calibration problem.
//
// Noise model: white Gaussian sensor noise, sigma per axis per sensor. Through the
// difference algorithm (seed eq. 5) the noise of G_m is correlated: every column of
// [B21 B31 B41] contains -e_1 of the shared reference sensor, so for each field
// component r, Cov(G[r][:]) = sigma^2 a^T (I + 1 1^T) a, and rows are independent:
// Cov(vec G) = sigma^2 (I_3 kron S), S = a^T (I + 1 1^T) a. A mode's residual is the
// linear map L of vec G, so Cov(y_s) = sigma^2 Sigma, Sigma = L (I_3 kron S) L^T.
// The noise of B1' inside phi (errors in variables) enters D only through k ~ 1e-3 and
// is neglected here (a relative effect of ~1e-6 on the variances).
//
// With phi treated as known, the model y_s = C X^T phi_s + e_s has the same regressor
// phi_s in every equation, so (Kruskal's theorem on seemingly unrelated regressions)
// generalised and ordinary least squares give the same estimate: gls equals lls, and
// both attain the bound below. The Fisher information is (Q~ kron Phi) / sigma^2 with
// Q~ = C^T Sigma^-1 C, so the bound on the identifiable subspace is
// sigma^2 (Q~^+ kron Phi^+).
#pragma once

#include <string>
#include <vector>

#include "estimators/lls.hpp"
#include "estimators/problem.hpp"

namespace gradcomp {

// Sigma (n x n, top-left of 9 x 9) per unit sigma^2.
Eigen::Matrix<double, 9, 9> ResidualNoiseCovariance(Mode mode, const Mat3& a);

struct Identifiability {
  double rank_tol = 0;  // relative tolerance on the singular values of the design
  int rank = 0, rank_phi = 0, rank_q = 0;
  std::vector<double> singular_values;  // of the scaled design J (36), descending
  double condition = 0;                  // largest / smallest nonzero singular value
  Eigen::Vector4d phi_eigenvalues;       // Phi, ascending
  Eigen::Matrix<double, 9, 1> q_eigenvalues;  // Q, ascending
  Eigen::Matrix4d projector_phi;              // onto range(Phi)
  Eigen::Matrix<double, 9, 9> projector_q;    // onto range(Q)
  std::vector<std::string> unobservable;      // in the seed's terms
};
Identifiability AnalyzeIdentifiability(const CalibrationProblem& p, double rank_tol = 1e-7);

// Projection of theta on the identifiable subspace (orthogonal in the internal scaling).
Theta ProjectTheta(const Identifiability& id, const Theta& theta);

struct CramerRao {
  double sigma_nT = 0;
  Matrix36 covariance_internal;  // sigma^2 (Q~^+ kron Phi^+), x[4 g + p] order
  Matrix36 covariance_theta;     // the same in theta's SPEC order and physical units
  double mse_internal = 0;       // trace: bound on E |P (x^ - x)|^2
};
CramerRao CramerRaoBound(const CalibrationProblem& p, double sigma_nT, double rank_tol = 1e-7);

// The model error's bias of lls (and gls, which equals it) in internal coordinates. The
// linear model takes the data of a sample to be y_s = C X^T phi~_s + noise; the external
// field's difference tensor G_ext,s (the reference tensor, gref_* of a simulated
// recording) adds e_s = L vec(G_ext,s), L the mode's functional, unless the mode removes
// it: the reference mode subtracts G_ref (e = 0), the constraint mode assumes G_ext
// symmetric and traceless, which a finite baseline breaks. So y = A x + e + noise, and the
// minimum-norm estimate pinv(A) y has the bias pinv(A) e = Phi^+ (Y_e C) Q^+ with
// Y_e = sum phi~_s e_s^T (lls.hpp), in the identifiable subspace. Its squared norm adds to
// the bound: E |P (x^ - x)|^2 = trace(CRLB) + |bias|^2. g_ext: one tensor per sample of p
// (nT/m). Zero in reference mode.
Vector36 ModelErrorBias(const CalibrationProblem& p, const std::vector<Mat3>& g_ext, double rank_tol = 1e-7);
// The same from the sum phi_gext = sum phi~_s vec(G_ext,s)^T (4 x 9, vec as Flatten) over
// the samples of p: Y_e = phi_gext L^T, as the statistics map Y_full (problem.hpp), so a
// recording read chunk by chunk needs only that sum.
Vector36 ModelErrorBias(const CalibrationProblem& p, const Eigen::Matrix<double, 4, 9>& phi_gext,
                        double rank_tol = 1e-7);

// Generalised least squares with the covariance above (minimum norm when
// rank-deficient). Equal to lls up to rounding; see the header comment.
LlsSolution SolveGeneralisedLeastSquares(const CalibrationProblem& p, double rank_tol = 1e-7);

// Sigma estimated from the whitened residuals of theta: sum r^T Sigma^-1 r / (m n - rank).
double EstimateSigma(const CalibrationProblem& p, const Theta& theta, int rank);

// Predicted mean squared Frobenius residual |G^ - G_ref|_F^2 on a sample with phi~ =
// phi, from estimation noise only (the bound propagated through eq. 17), in (nT/m)^2.
double PredictedCompensationMse(const CalibrationProblem& p, const CramerRao& crlb, const Eigen::Vector4d& phi);
// Its sum over samples whose phi~ have the Gram matrix gram = sum phi~ phi~^T (p.Gram()
// for the samples of p): the mean squared residual is quadratic in phi~, so the sum is
// tr(P^T P M), M(g, h) = sum_{q,r} gram(q, r) CRLB(4 g + q, 4 h + r).
double PredictedCompensationMseSum(const CalibrationProblem& p, const CramerRao& crlb, const Eigen::Matrix4d& gram);

}  // namespace gradcomp
