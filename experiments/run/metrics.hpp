// Metrics of one calibration (SPEC "Results"): compensation on the test set and the
// error of the coefficients, overall and on the identifiable subspace.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "estimators/problem.hpp"
#include "estimators/uncertainty.hpp"
#include "model/compensation.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"

namespace gradcomp {

struct CompensationMetrics {
  double comp_percent = 0;     // 100 (1 - sum |G^ - Gref|_2 / sum |G_m - Gref|_2), spectral norm per sample
  double comp_frobenius_percent = 0;  // the same with the Frobenius norm per sample
  double before_nT_m = 0;      // mean |G_m - Gref|_2
  double after_nT_m = 0;       // mean |G^ - Gref|_2
  double after_true_nT_m = 0;  // mean |G^ - Gtrue|_2 (NaN without gtrue_*)
  std::vector<double> before_each, after_each;  // per test sample, |.|_2 vs Gref
};

// comp_percent from per-sample norms (the seed's Table 1 metric with spectral norms;
// comp_frobenius_percent with Frobenius norms); NaN when empty or when there is nothing
// to compensate.
double CompPercent(const std::vector<double>& before, const std::vector<double>& after);

// Compensates every row of `test` (seed eq. 18) and compares with its gref_* (zero
// when absent) and gtrue_*. keep_each: how many per-sample norms to keep.
CompensationMetrics EvaluateCompensation(const Recording& test, const Gradiometer& grad,
                                         const Coefficients& c, std::size_t keep_each = 0);
// The same for any compensation: G^ of test row s from its G_m and B1'.
using CompensationOfRow = std::function<Mat3(std::size_t s, const Mat3& gm, const Vec3& b1_nT)>;
CompensationMetrics EvaluateCompensation(const Recording& test, const Gradiometer& grad,
                                         const CompensationOfRow& compensate, std::size_t keep_each = 0);

// The metrics from each of n test samples' tensors: measured (G_m), compensated (G^),
// reference (what G_m would be without interference) and, when known, the true tensor.
struct SampleTensors {
  Mat3 measured, compensated, reference;
  std::optional<Mat3> truth;
};
CompensationMetrics CompensationMetricsOf(std::size_t n, const std::function<SampleTensors(std::size_t s)>& tensors,
                                          std::size_t keep_each = 0);

// |x^ - x| / |x| in the internal scaling of problem.hpp (k in 1e-3, b in 10 nT).
double ThetaError(const Theta& estimate, const Theta& truth);
// The same after projecting both on the identifiable subspace of the problem (the
// range of its Hessian, P_Phi X P_Q; see AnalyzeIdentifiability), i.e. ignoring what
// the data cannot see.
double ThetaErrorIdentifiable(const Identifiability& id, const Theta& estimate, const Theta& truth);

}  // namespace gradcomp
