// A prior from an earlier calibration (calibrate and analyze: --prior FILE, Python's
// prior=): its coefficients file as a Gaussian prior (estimators/prior.hpp), checked
// against the model and the array, and the noise sigma that weighs it.
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "estimators/prior.hpp"
#include "experiments/usecase/request.hpp"

namespace gradcomp {

// For a gradiometer model the file's positions_m must be `array_positions_m` (named
// by array_what, e.g. "--array a.toml"). InputError naming the file and key.
GaussianPrior LoadPrior(const std::string& path, const CalibrationModel& model, const std::string& array_what,
                        const std::array<Vec3, 4>& array_positions_m, const OptionNames& names);
// The data's noise sigma (nT) that weighs a prior: the one given when given, else the
// prior calibration's own (its uncertainty.sigma_nT: the same sensors). InputError when
// that is not positive. *source receives where it came from.
double PriorSigma(const GaussianPrior& prior, std::optional<double> sigma, std::string* source,
                  const OptionNames& names);

// A request's prior (none when it names no file), checked against the model and the
// array before the recording is read, with the sigma that weighs it and where that came
// from. InputError for a model without a gradiometer (it writes no uncertainty).
struct PriorInput {
  std::optional<GaussianPrior> prior;
  double sigma_nT = std::nan("");
  std::string sigma_source;
};
PriorInput ReadPrior(const ModelRequest& q, const CalibrationModel& model, const Gradiometer& grad);

}  // namespace gradcomp
