// The prior's weight against this recording's data and its attachment to a problem
// (estimators/prior.hpp). Apart from prior.cpp because the weight needs the residuals'
// noise (model_uncertainty.hpp), which the prior term itself does not: a problem with
// a prior links without the uncertainty code.
#include <cmath>
#include <fmt/format.h>
#include <memory>

#include "estimators/calibration_model.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/prior.hpp"
#include "model/common.hpp"

namespace gradcomp {

double PriorWeight(const ModelProblem& p, double sigma_nT, const Eigen::VectorXd& x) {
  const double count = static_cast<double>(p.samples()) * p.residuals_per_sample();
  const double v = count > 0 ? ResidualNoiseTrace(p, x) / count : 1.0;
  return sigma_nT * sigma_nT * v;
}

void AttachPrior(ModelProblem& p, const GaussianPrior& prior, double sigma_nT) {
  CheckPrior(prior, p.model());
  if (!(sigma_nT > 0) || !std::isfinite(sigma_nT))
    throw InputError(fmt::format("{}: a prior needs the data's noise sigma > 0 nT to weigh it against the data, "
                                 "got {:g}",
                                 prior.source, sigma_nT));
  const Eigen::VectorXd x0 = p.model().ToInternal(prior.mean);
  p.SetPrior(std::make_shared<const PriorTerm>(p.model(), prior, PriorWeight(p, sigma_nT, x0)));
}

}  // namespace gradcomp
