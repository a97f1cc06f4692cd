#include "experiments/run/localisation_metric.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "model/array_geometry.hpp"
#include "model/gradiometer.hpp"
#include "model/localisation.hpp"

namespace gradcomp {

void LocalisationMetricOptions::Validate() const {
  if (window < 1) throw InputError(fmt::format("localisation window: expected at least 1, got {}", window));
}

namespace {

// The closed form needs the whole tensor: every component measured or inferred.
bool SeesWholeTensor(const std::vector<Vec3>& positions_m) {
  ArrayOptions o;
  o.layout = ArrayLayout::kPositions;
  o.positions_m = positions_m;
  return ArrayGeometry::Build(o).Observability().unobservable_combinations.empty();
}

// The samples in consecutive windows of `window` (the last one shorter).
std::vector<std::vector<DipoleFitSample>> Windows(const std::vector<DipoleFitSample>& samples, std::size_t window) {
  std::vector<std::vector<DipoleFitSample>> out;
  for (std::size_t first = 0; first < samples.size(); first += window)
    out.emplace_back(samples.begin() + static_cast<std::ptrdiff_t>(first),
                     samples.begin() + static_cast<std::ptrdiff_t>(std::min(samples.size(), first + window)));
  return out;
}

double MedianWithFailures(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The error (m) of the fit over each window of opt.window consecutive samples, +inf where
// not located. Started from the closed form where the array sees the whole tensor, else
// (and where it locates nothing) below the window (the fit's grid start then searches).
std::vector<double> WindowErrors(const std::vector<DipoleFitSample>& samples, const std::vector<Vec3>& positions_m,
                                 const Dipole& target, const LocalisationMetricOptions& opt) {
  const bool closed_form = SeesWholeTensor(positions_m);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> err;
  for (const std::vector<DipoleFitSample>& win : Windows(samples, opt.window)) {
    Vec3 p0, m0;
    if (!closed_form || !ClosedFormStart(win, positions_m, {}, &p0, &m0))
      p0 = win.front().origin_m + Vec3(0, 0, 10), m0.setZero();
    DipoleFitOptions fo;
    fo.data = opt.data;
    const DipoleFitResult r = FitDipole(win, positions_m, p0, m0, fo);
    err.push_back(r.converged && r.position_m.allFinite() ? (r.position_m - target.position_m).norm() : inf);
  }
  return err;
}

// One test sample as the fit sees it, in the world frame of the simulated poses.
DipoleFitSample FitSample(const SimulatedSample& smp, const Scenario& sc, const Gradiometer& grad,
                          const Coefficients* c) {
  DipoleFitSample f;
  const std::array<Vec3, 4> b = c ? CompensateReadings(smp.b_nT, *c) : smp.b_nT;
  f.b_nT.assign(b.begin(), b.end());
  f.background_nT = smp.pose.body_to_ned.transpose() * sc.background.Ned_nT();
  f.body_to_frame = smp.pose.body_to_ned;
  f.origin_m = smp.pose.position_m + smp.pose.body_to_ned * grad.Centroid_m();
  return f;
}

// Errors (m) per window, +inf where not located.
std::vector<double> Errors(const std::vector<SimulatedSample>& test, const Scenario& sc, const Coefficients* c,
                           const LocalisationMetricOptions& opt) {
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  std::vector<DipoleFitSample> fit;
  for (const SimulatedSample& smp : test) fit.push_back(FitSample(smp, sc, grad, c));
  if (opt.window > 1)
    return WindowErrors(fit, std::vector<Vec3>(sc.positions_m.begin(), sc.positions_m.end()), sc.targets.front(), opt);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> err;
  for (const DipoleFitSample& f : fit) {
    const std::array<Vec3, 4> b = {f.b_nT[0], f.b_nT[1], f.b_nT[2], f.b_nT[3]};
    const PointFix fix = LocateEuler(grad.DifferenceTensor(b), CentroidField(b) - f.background_nT);
    err.push_back(IsLocated(fix.status) ? (f.origin_m + f.body_to_frame * fix.position_m - sc.targets.front().position_m).norm()
                                        : inf);
  }
  return err;
}

double LocatedFraction(const std::vector<double>& e) {
  if (e.empty()) return 0.0;
  return static_cast<double>(std::count_if(e.begin(), e.end(), [](double x) { return std::isfinite(x); })) /
         static_cast<double>(e.size());
}

}  // namespace

LocalisationError MedianLocalisationError(const std::vector<SimulatedSample>& test, const Scenario& sc,
                                          const Coefficients* c, const LocalisationMetricOptions& opt) {
  opt.Validate();
  LocalisationError e;
  if (sc.targets.empty() || test.empty()) return e;
  const std::vector<double> err = Errors(test, sc, c, opt);
  e.windows = err.size();
  e.median_m = MedianWithFailures(err);
  e.located = LocatedFraction(err);
  return e;
}

double LocalisationCrlb(const std::vector<SimulatedSample>& test, const Scenario& sc,
                        const LocalisationMetricOptions& opt) {
  opt.Validate();
  if (sc.targets.empty() || test.empty() || opt.window == 1) return std::numeric_limits<double>::quiet_NaN();
  const Coefficients truth = TrueCoefficients(sc.vehicle);
  const Gradiometer grad = Gradiometer::FromPositions(sc.positions_m);
  std::vector<DipoleFitSample> fit;
  for (const SimulatedSample& smp : test) fit.push_back(FitSample(smp, sc, grad, &truth));
  return WindowLocalisationCrlb(fit, std::vector<Vec3>(sc.positions_m.begin(), sc.positions_m.end()),
                                sc.targets.front(), sc.noise.sigma_nT, opt);
}

LocalisationError WindowLocalisationError(const std::vector<DipoleFitSample>& samples,
                                          const std::vector<Vec3>& positions_m, const Dipole& target,
                                          const LocalisationMetricOptions& opt) {
  opt.Validate();
  if (opt.window < 2) throw InputError("localisation window: the window fit needs at least 2 samples");
  LocalisationError e;
  if (samples.empty()) return e;
  const std::vector<double> err = WindowErrors(samples, positions_m, target, opt);
  e.windows = err.size();
  e.median_m = MedianWithFailures(err);
  e.located = LocatedFraction(err);
  return e;
}

double WindowLocalisationCrlb(const std::vector<DipoleFitSample>& samples, const std::vector<Vec3>& positions_m,
                              const Dipole& target, double sigma_nT, const LocalisationMetricOptions& opt) {
  opt.Validate();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (samples.empty() || opt.window == 1) return nan;
  if (sigma_nT == 0) return 0.0;
  DipoleFitOptions fo;
  fo.data = opt.data;
  fo.sigma_nT = sigma_nT;
  fo.grid_start = false;  // started at the truth
  std::vector<double> bound;
  for (const std::vector<DipoleFitSample>& win : Windows(samples, opt.window)) {
    const DipoleFitResult r = FitDipole(win, positions_m, target.position_m, target.moment_Am2, fo);
    if (r.converged) bound.push_back(std::sqrt(r.covariance.topLeftCorner<3, 3>().trace()));
  }
  return bound.empty() ? nan : MedianWithFailures(bound);
}

LocalisationMetrics EvaluateLocalisation(const std::vector<SimulatedSample>& test, const Scenario& sc,
                                         const Coefficients& c, const LocalisationMetricOptions& opt) {
  const LocalisationError before = MedianLocalisationError(test, sc, nullptr, opt);
  const LocalisationError after = MedianLocalisationError(test, sc, &c, opt);
  LocalisationMetrics m;
  m.windows = before.windows;
  m.before_m = before.median_m;
  m.after_m = after.median_m;
  m.located_before = before.located;
  m.located_after = after.located;
  return m;
}

}  // namespace gradcomp
