// Estimator speed against the number of calibration samples m.
//
// Estimator/<name>/<mode>/m:<m>: one full calibration per iteration, as `gradcomp
// calibrate` does it after reading: the O(m) pass that builds the CalibrationProblem,
// then Solve() with the default EstimatorOptions (paper bounds, default iteration,
// evaluation and time budgets, seed 1). The complexity fit in m (_BigO, _RMS) comes
// from Complexity(oN). Counters: F (objective), gap_lls = F / F(lls) - 1 on the same
// samples, solver_iterations and evaluations of the last solve; the label is its status.
//
// GA/seed_settings/<mode>/m:50: the seed's GA (its default settings and generation
// limit) on the seed's 50 calibration samples, a different seed per iteration;
// gap_lls and F are averages over the seeds. lls is unbounded while the GA searches
// the paper box, so gap_box = F / F(ipopt) - 1 compares with the optimum in the box.
#include <cmath>
#include <fmt/format.h>
#include <memory>
#include <string>

#include "bench/bench_common.hpp"
#include "estimators/lls.hpp"
#include "estimators/registry.hpp"

namespace gradcomp::bench {

namespace {

EstimatorOptions BenchOptions() {
  EstimatorOptions o;
  if (SmokeMode()) o.time_budget_s = 0.02;
  return o;
}

double LlsObjective(const CalibrationProblem& p) {
  return std::max(0.0, p.ObjectiveInternal(SolveLeastSquaresMinNorm(p).x));
}

bool Usable(SolveStatus s) { return s != SolveStatus::kFailed && s != SolveStatus::kNumericalFailure; }

void BM_Estimator(benchmark::State& state, const std::string& name, Mode mode) {
  const auto m = static_cast<std::size_t>(state.range(0));
  const Recording& rec = BlockRecording();
  const Gradiometer& grad = BenchGradiometer();
  try {
    auto est = DefaultRegistry().Create(name);
    const EstimatorOptions opt = BenchOptions();
    const double f_lls = LlsObjective(CalibrationProblem(rec, grad, mode, 0, m));
    EstimatorSummary sum;
    for (auto _ : state) {
      const CalibrationProblem p(rec, grad, mode, 0, m);
      sum = est->Solve(p, opt);
      benchmark::DoNotOptimize(sum.theta.data());
    }
    if (!Usable(sum.status)) return Fail(state, fmt::format("{}: {}", name, sum.BriefReport()));
    state.SetComplexityN(static_cast<std::int64_t>(m));
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * m));
    state.counters["F"] = sum.objective;
    state.counters["F_lls"] = f_lls;
    state.counters["gap_lls"] = f_lls > 0 ? sum.objective / f_lls - 1.0 : std::nan("");
    state.counters["solver_iterations"] = static_cast<double>(sum.iterations);
    state.counters["evaluations"] = static_cast<double>(sum.evaluations);
    state.SetLabel(ToString(sum.status));
  } catch (const std::exception& e) {
    Fail(state, fmt::format("{}: {}", name, e.what()));
  }
}

void BM_GaSeedSettings(benchmark::State& state, Mode mode) {
  const auto m = static_cast<std::size_t>(state.range(0));
  const Recording& rec = BlockRecording();
  const CalibrationProblem p(rec, BenchGradiometer(), mode, 0, m);
  const double f_lls = LlsObjective(p);
  auto ga = DefaultRegistry().Create("ga");
  EstimatorOptions opt = BenchOptions();
  // The optimum within the same (paper) bounds, for scale: lls is unbounded.
  const EstimatorSummary box = DefaultRegistry().Create("ipopt")->Solve(p, EstimatorOptions{});
  double sum_f = 0, sum_gen = 0;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    opt.seed = ++seed;
    const EstimatorSummary s = ga->Solve(p, opt);
    if (!Usable(s.status)) {
      Fail(state, s.BriefReport());
      break;
    }
    sum_f += s.objective;
    sum_gen += static_cast<double>(s.iterations);
  }
  const double runs = static_cast<double>(seed);
  state.counters["F"] = sum_f / runs;
  state.counters["F_lls"] = f_lls;
  state.counters["gap_lls"] = f_lls > 0 ? sum_f / runs / f_lls - 1.0 : std::nan("");
  state.counters["F_box"] = box.objective;
  state.counters["gap_box"] = box.objective > 0 ? sum_f / runs / box.objective - 1.0 : std::nan("");
  state.counters["generations"] = sum_gen / runs;
  state.counters["seeds"] = runs;
}

}  // namespace

void RegisterEstimatorBenchmarks() {
  const std::vector<std::int64_t> sizes =
      SmokeMode() ? std::vector<std::int64_t>{50, 500} : std::vector<std::int64_t>{50, 500, 5000, 50000};
  for (const auto& info : DefaultRegistry().List()) {
    for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
      const std::string bname = fmt::format("Estimator/{}/{}", info.name, ToString(mode));
      auto* b = benchmark::RegisterBenchmark(bname.c_str(), [name = info.name, mode](benchmark::State& st) {
        BM_Estimator(st, name, mode);
      });
      b->ArgName("m")->Unit(benchmark::kMillisecond)->UseRealTime()->Complexity(benchmark::oN);
      for (auto m : sizes) b->Arg(m);
      // A slow solve runs once per size; fast ones repeat for 0.1 s.
      ApplyRunSettings(b, 0.1);
    }
  }
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const std::string bname = fmt::format("GA/seed_settings/{}", ToString(mode));
    auto* b = benchmark::RegisterBenchmark(bname.c_str(), [mode](benchmark::State& st) { BM_GaSeedSettings(st, mode); });
    b->ArgName("m")->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();
    ApplyRunSettings(b, 2.0);
  }
}

}  // namespace gradcomp::bench
