// Online compensation (`gradcomp compensate --online`, the Python module's
// compensate(..., online=...)): a prior calibration's coefficients follow the vehicle
// row by row, as on board. Row s is compensated with the coefficients known before it
// (seed eq. 18 with the current estimate), then its residuals in the calibration's mode
// update the estimate (estimators/online_least_squares.hpp): recursive least squares
// with a forgetting factor, or a Kalman filter whose permanent (nT) terms drift as a
// random walk at a stated rate. The prior is the calibration's estimate and covariance
// (its file's uncertainty: calibrate with a noise sigma), the residuals whitened by the
// mode's noise covariance at that sigma, so that the filter's covariance is the
// parameters'. Per-row affine models of the gradiometer (coefficients, eddy); a model
// that fits filtered rows of the whole recording (tolles-lawson, array-coefficients)
// has no row-by-row form here.
#pragma once

#include <string>
#include <vector>

#include "estimators/online_least_squares.hpp"
#include "experiments/usecase/compensate.hpp"

namespace gradcomp {

struct OnlineSettings {
  OnlineKind kind = OnlineKind::kRecursiveLeastSquares;
  double forgetting = 1.0;           // rls: lambda in (0, 1]
  double drift_nT_per_sqrt_s = 0.0;  // kalman: each nT parameter's random walk, std after 1 s
  // Checks the values (InputError naming `forgetting_option`, `drift_option`).
  void Check(const std::string& forgetting_option, const std::string& drift_option) const;
  std::string Describe() const;  // "rls, forgetting 0.99" / "kalman, drift 0.5 nT/sqrt(s)"
};

// Every row of rec compensated online: TensorColumns() and, per parameter of the
// model, drift_<name> (its current value minus the prior's, the model's units) after
// the row's update. The Kalman filter's time step is the t column's (a recording
// without t: one second per row). InputError naming the calibration for a model
// without a row-by-row form, a file without the covariance, a recording without the
// mode's columns (gref_* in the reference mode).
AppendedColumns CompensateOnline(const Compensator& calibration, const Recording& rec, const OnlineSettings& online);

}  // namespace gradcomp
