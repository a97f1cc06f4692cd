#include "experiments/run/metrics.hpp"

#include <cmath>
#include <limits>

namespace gradcomp {

double CompPercent(const std::vector<double>& before, const std::vector<double>& after) {
  double sb = 0, sa = 0;
  for (double v : before) sb += v;
  for (double v : after) sa += v;
  if (before.empty() || !(sb > 0)) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (1.0 - sa / sb);
}

CompensationMetrics EvaluateCompensation(const Recording& test, const Gradiometer& grad,
                                         const Coefficients& c, std::size_t keep_each) {
  return EvaluateCompensation(
      test, grad, [&](std::size_t, const Mat3& gm, const Vec3& b1) { return Compensate(gm, c, b1, grad.a()); },
      keep_each);  // seed eq. 18
}

CompensationMetrics EvaluateCompensation(const Recording& test, const Gradiometer& grad,
                                         const CompensationOfRow& compensate, std::size_t keep_each) {
  return CompensationMetricsOf(
      test.rows,
      [&](std::size_t s) {
        std::array<Vec3, 4> b;
        for (int i = 0; i < 4; ++i) b[i] = test.B(s, i);
        SampleTensors t;
        t.measured = grad.DifferenceTensor(b);
        t.compensated = compensate(s, t.measured, b[0]);
        t.reference = test.has_gref ? test.Gref(s) : Mat3::Zero();
        if (test.has_gtrue) t.truth = test.Gtrue(s);
        return t;
      },
      keep_each);
}

CompensationMetrics CompensationMetricsOf(std::size_t n, const std::function<SampleTensors(std::size_t)>& tensors,
                                          std::size_t keep_each) {
  CompensationMetrics m;
  std::vector<double> before(n), after(n), before_f(n), after_f(n);
  double after_true = 0;
  bool has_truth = n > 0;
  for (std::size_t s = 0; s < n; ++s) {
    const SampleTensors t = tensors(s);
    before[s] = SpectralNorm(t.measured - t.reference);
    after[s] = SpectralNorm(t.compensated - t.reference);
    before_f[s] = (t.measured - t.reference).norm();  // Frobenius
    after_f[s] = (t.compensated - t.reference).norm();
    if (t.truth) after_true += SpectralNorm(t.compensated - *t.truth);
    else has_truth = false;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  m.comp_percent = CompPercent(before, after);
  m.comp_frobenius_percent = CompPercent(before_f, after_f);
  double sb = 0, sa = 0;
  for (std::size_t s = 0; s < n; ++s) sb += before[s], sa += after[s];
  m.before_nT_m = n ? sb / static_cast<double>(n) : nan;
  m.after_nT_m = n ? sa / static_cast<double>(n) : nan;
  m.after_true_nT_m = has_truth ? after_true / static_cast<double>(n) : nan;
  const std::size_t keep = std::min(keep_each, n);
  m.before_each.assign(before.begin(), before.begin() + static_cast<std::ptrdiff_t>(keep));
  m.after_each.assign(after.begin(), after.begin() + static_cast<std::ptrdiff_t>(keep));
  return m;
}

double ThetaError(const Theta& estimate, const Theta& truth) {
  const Vector36 x = CalibrationProblem::ToInternal(truth);
  const Vector36 e = CalibrationProblem::ToInternal(estimate) - x;
  return x.norm() > 0 ? e.norm() / x.norm() : e.norm();
}

double ThetaErrorIdentifiable(const Identifiability& id, const Theta& estimate, const Theta& truth) {
  return ThetaError(ProjectTheta(id, estimate), ProjectTheta(id, truth));
}

}  // namespace gradcomp
