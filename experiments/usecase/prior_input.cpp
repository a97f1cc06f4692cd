#include "experiments/usecase/prior_input.hpp"

#include <fmt/format.h>

#include <cmath>

#include "experiments/results/coefficients_io.hpp"

namespace gradcomp {

GaussianPrior LoadPrior(const std::string& path, const CalibrationModel& model, const std::string& array_what,
                        const std::array<Vec3, 4>& array_positions_m, const OptionNames& names) {
  const CoefficientsFile c = ReadCoefficients(path);
  if (model.UsesGradiometer())
    RefuseArrayMismatch({OptionNames::Spell(names.prior, path), c.positions_m}, {array_what, array_positions_m});
  return PriorOf(c, model, path);
}

double PriorSigma(const GaussianPrior& prior, std::optional<double> sigma, std::string* source,
                  const OptionNames& names) {
  if (sigma) {
    if (!(*sigma > 0) || !std::isfinite(*sigma))
      throw InputError(fmt::format("{} {:g}: a prior ({}) is weighed against the data by their noise: expected "
                                   "a positive number of nT",
                                   names.sigma, *sigma, prior.source));
    if (source) *source = "given (" + names.sigma + ")";
    return *sigma;
  }
  if (!(prior.sigma_nT > 0))
    throw InputError(fmt::format("{}: key \"uncertainty.sigma_nT\" is {:g}: the prior is weighed against the data by "
                                 "their noise sigma; give it with {}",
                                 prior.source, prior.sigma_nT, names.sigma));
  if (source) *source = fmt::format("the prior's ({}: uncertainty.sigma_nT)", prior.source);
  return prior.sigma_nT;
}

PriorInput ReadPrior(const ModelRequest& q, const CalibrationModel& model, const Gradiometer& grad) {
  PriorInput p;
  if (q.prior.empty()) return p;
  if (!model.UsesGradiometer())
    throw InputError(fmt::format("{}: model '{}' takes no prior: it is fitted to its own rows alone (a prior is for "
                                 "the gradiometer's models)",
                                 OptionNames::Bare(q.names.prior), model.Name()));
  p.prior = LoadPrior(q.prior, model, q.array.What(q.names), grad.positions_m(), q.names);
  p.sigma_nT = PriorSigma(*p.prior, q.sigma_nT, &p.sigma_source, q.names);
  return p;
}

}  // namespace gradcomp
