// The pagmo2 side of the `cmaes` estimator (cmaes_pagmo.hpp): a shared module of its
// own, loaded by the estimator at its first solve.
#include "estimators/cmaes_pagmo.hpp"

#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/types.hpp>

#include <string>
#include <utility>

namespace {

// pagmo user-defined problem: the caller's F on the caller's box.
struct CallbackUdp {
  const GradcompCmaesRun* run = nullptr;
  pagmo::vector_double lb, ub;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return {run->objective(run->context, x.data())}; }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {lb, ub}; }
  std::string get_name() const { return "gradcomp calibration objective F"; }
};

}  // namespace

extern "C" __attribute__((visibility("default"))) void gradcomp_cmaes_run(GradcompCmaesRun* run) {
  const auto n = static_cast<std::size_t>(run->dimension);
  CallbackUdp udp;
  udp.run = run;
  udp.lb.assign(run->lower, run->lower + n);
  udp.ub.assign(run->upper, run->upper + n);
  const auto pop_size = static_cast<pagmo::population::size_type>(run->population);
  pagmo::population pop(pagmo::problem(udp), pop_size, run->population_seed);
  pop.set_x(0, pagmo::vector_double(run->start, run->start + n));
  pagmo::cmaes algo(/*gen=*/1u, -1, -1, -1, -1, run->sigma0, run->ftol, run->xtol, /*memory=*/true,
                    /*force_bounds=*/true, run->algorithm_seed);
  const auto fevals = [&pop] { return pop.get_problem().get_fevals(); };
  long long gen = 0;
  for (;;) {
    if (gen >= run->generations) {
      run->stop = GradcompCmaesRun::kGenerations;
      break;
    }
    if (fevals() + pop_size > run->max_evaluations) {
      run->stop = GradcompCmaesRun::kEvaluations;
      break;
    }
    if (run->deadline_passed(run->context)) {
      run->stop = GradcompCmaesRun::kDeadline;
      break;
    }
    const auto before = fevals();
    pop = algo.evolve(std::move(pop));
    if (fevals() == before) {  // pagmo returned before evaluating: a tolerance was met
      run->stop = GradcompCmaesRun::kTolerance;
      break;
    }
    ++gen;
  }
  const auto& f = pop.get_f();
  run->spread = f.empty() ? 0.0 : f[pop.best_idx()][0] - f[pop.worst_idx()][0];
  const pagmo::vector_double best = pop.champion_x();
  for (std::size_t i = 0; i < n; ++i) run->best[i] = best[i];
  run->best_f = pop.champion_f()[0];
  run->generations_run = gen;
  run->evaluations = fevals();
}
