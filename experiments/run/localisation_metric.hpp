// The localisation metric of a trial (issue 20): how well the target is located from
// the test samples before and after compensation, in metres.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "estimators/dipole_fit.hpp"
#include "model/compensation.hpp"
#include "model/simulator.hpp"

namespace gradcomp {

struct LocalisationMetricOptions {
  // 1: the closed form per sample with the scenario's true background (its error is
  // then the closed form's, sensor 1's own interference included); N > 1: the fit over
  // consecutive windows of N test samples in the world frame (the simulated poses).
  std::size_t window = 10;
  // For the fit: kDifferences (default) matches B_i - B_1 and so sees exactly what
  // compensation corrects; kFields also needs sensor 1's field to be clean.
  DipoleFitData data = DipoleFitData::kDifferences;
  void Validate() const;  // throws InputError
};

struct LocalisationMetrics {
  // Median over the windows (or samples) of |estimated - true| target position (m);
  // a window that is not located counts as +infinity. NaN without a target.
  double before_m = std::numeric_limits<double>::quiet_NaN();
  double after_m = std::numeric_limits<double>::quiet_NaN();
  double located_before = 0.0, located_after = 0.0;  // fraction located
  std::size_t windows = 0;
};

// The median error of one set of readings. The target is sc.targets[0] (the first,
// when there are several); `test` the test samples as Simulate returned them (poses
// and readings); `c` the calibration's coefficients (seed eq. 18 through
// CompensateReadings), nullptr for the uncompensated readings.
struct LocalisationError {
  double median_m = std::numeric_limits<double>::quiet_NaN();  // NaN without a target
  double located = 0.0;                                        // fraction located
  std::size_t windows = 0;
};
LocalisationError MedianLocalisationError(const std::vector<SimulatedSample>& test, const Scenario& sc,
                                          const Coefficients* c, const LocalisationMetricOptions& opt = {});

// The Cramer-Rao bound of the fit's position for the scenario's white noise: per
// window sqrt(trace) of the position block of sigma^2 (J^T J)^-1, J the fit's Jacobian
// at the position fitted to the readings compensated with the true coefficients (what
// a perfect calibration leaves: the target and the noise); the median over the
// windows. 0 for noise-free data, NaN without a target or for window 1 (the closed
// form is not a fit).
double LocalisationCrlb(const std::vector<SimulatedSample>& test, const Scenario& sc,
                        const LocalisationMetricOptions& opt = {});

// The same for any array (issue 19): fits over consecutive windows of opt.window >= 2
// samples, each sample as the fit sees it (readings compensated or not, its pose), of
// sensors at positions_m (body frame). The bound: the samples compensated with the true
// coefficients, white noise sigma_nT per axis.
LocalisationError WindowLocalisationError(const std::vector<DipoleFitSample>& samples,
                                          const std::vector<Vec3>& positions_m, const Dipole& target,
                                          const LocalisationMetricOptions& opt);
double WindowLocalisationCrlb(const std::vector<DipoleFitSample>& samples, const std::vector<Vec3>& positions_m,
                              const Dipole& target, double sigma_nT, const LocalisationMetricOptions& opt);

// Before (uncompensated) and after (compensated with c), together.
LocalisationMetrics EvaluateLocalisation(const std::vector<SimulatedSample>& test, const Scenario& sc,
                                         const Coefficients& c, const LocalisationMetricOptions& opt = {});

}  // namespace gradcomp
