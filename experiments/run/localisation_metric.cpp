#include "experiments/run/localisation_metric.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "model/gradiometer.hpp"
#include "model/localisation.hpp"

namespace gradcomp {

void LocalisationMetricOptions::Validate() const {
  if (window < 1) throw InputError(fmt::format("localisation window: expected at least 1, got {}", window));
}

namespace {

double MedianWithFailures(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Errors (m) per window, +inf where not located.
std::vector<double> Errors(const std::vector<SimulatedSample>& test, const Scenario& sc, const Coefficients* c,
                           const LocalisationMetricOptions& opt) {
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  const Vec3 centroid = grad.Centroid_m();
  const Dipole& target = sc.targets.front();
  const Vec3 earth = sc.background.Ned_nT();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> err;
  for (std::size_t first = 0; first < test.size(); first += opt.window) {
    const std::size_t last = std::min(test.size(), first + opt.window);
    std::vector<DipoleFitSample> win;
    for (std::size_t s = first; s < last; ++s) {
      const SimulatedSample& smp = test[s];
      DipoleFitSample f;
      f.b_nT = c ? CompensateReadings(smp.b_nT, *c) : smp.b_nT;
      f.background_nT = smp.pose.body_to_ned.transpose() * earth;
      f.body_to_frame = smp.pose.body_to_ned;
      f.origin_m = smp.pose.position_m + smp.pose.body_to_ned * centroid;
      win.push_back(f);
    }
    if (opt.window == 1) {
      const DipoleFitSample& f = win.front();
      const PointFix fix = LocateEuler(grad.DifferenceTensor(f.b_nT), CentroidField(f.b_nT) - f.background_nT);
      err.push_back(IsLocated(fix.status)
                        ? (f.origin_m + f.body_to_frame * fix.position_m - target.position_m).norm()
                        : inf);
      continue;
    }
    Vec3 p0, m0;
    if (!ClosedFormStart(win, sc.positions_m, {}, &p0, &m0)) p0 = win.front().origin_m + Vec3(0, 0, 10), m0.setZero();
    DipoleFitOptions fo;
    fo.data = opt.data;
    const DipoleFitResult r = FitDipole(win, sc.positions_m, p0, m0, fo);
    err.push_back(r.converged && r.position_m.allFinite() ? (r.position_m - target.position_m).norm() : inf);
  }
  return err;
}

double LocatedFraction(const std::vector<double>& e) {
  if (e.empty()) return 0.0;
  return static_cast<double>(std::count_if(e.begin(), e.end(), [](double x) { return std::isfinite(x); })) /
         static_cast<double>(e.size());
}

}  // namespace

LocalisationMetrics EvaluateLocalisation(const std::vector<SimulatedSample>& test, const Scenario& sc,
                                         const Coefficients& c, const LocalisationMetricOptions& opt) {
  opt.Validate();
  LocalisationMetrics m;
  if (sc.targets.empty() || test.empty()) return m;
  const std::vector<double> before = Errors(test, sc, nullptr, opt), after = Errors(test, sc, &c, opt);
  m.windows = before.size();
  m.before_m = MedianWithFailures(before);
  m.after_m = MedianWithFailures(after);
  m.located_before = LocatedFraction(before);
  m.located_after = LocatedFraction(after);
  return m;
}

}  // namespace gradcomp
