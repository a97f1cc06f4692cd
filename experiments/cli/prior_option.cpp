// --prior FILE of calibrate and analyze (issue 18): the coefficients file of an earlier
// calibration as a Gaussian prior, checked against the model and the array.
#include <fmt/format.h>

#include <cmath>

#include "experiments/cli/commands.hpp"
#include "experiments/results/coefficients_io.hpp"

namespace gradcomp::cli {

GaussianPrior LoadPrior(const std::string& path, const CalibrationModel& model, const std::string& array_flag,
                        const std::array<Vec3, 4>& array_positions_m) {
  const CoefficientsFile c = ReadCoefficients(path);
  if (model.UsesGradiometer())
    RefuseArrayMismatch({"--prior " + path, c.positions_m}, {array_flag, array_positions_m});
  return PriorOf(c, model, path);
}

double PriorSigma(const GaussianPrior& prior, std::optional<double> sigma, std::string* source) {
  if (sigma) {
    if (!(*sigma > 0) || !std::isfinite(*sigma))
      throw InputError(fmt::format("--sigma {:g}: a prior ({}) is weighed against the data by their noise: expected "
                                   "a positive number of nT",
                                   *sigma, prior.source));
    if (source) *source = "given (--sigma)";
    return *sigma;
  }
  if (!(prior.sigma_nT > 0))
    throw InputError(fmt::format("{}: key \"uncertainty.sigma_nT\" is {:g}: the prior is weighed against the data by "
                                 "their noise sigma; give it with --sigma",
                                 prior.source, prior.sigma_nT));
  if (source) *source = fmt::format("the prior's ({}: uncertainty.sigma_nT)", prior.source);
  return prior.sigma_nT;
}

}  // namespace gradcomp::cli
