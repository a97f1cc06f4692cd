// Model kernels, per sample, on data that stays in cache (4096 samples):
//   Kernel/simulate            gradcomp::Simulate (trajectory, fields, interference, noise)
//   Kernel/difference_tensor   Gradiometer::DifferenceTensor (seed eq. 5)
//   Kernel/compensate          Compensate (seed eq. 17-18) from precomputed G_m and B1'
//   Kernel/compensate_readings the full path of `gradcomp compensate` per row: the four
//                              readings -> G_m (eq. 5) -> G^ (eq. 18)
//   Kernel/sample_residuals    CalibrationProblem::SampleResidualsInternal with Jacobian
//                              (the per-sample path ceres uses)
//   Kernel/online_update/p:P  one row of online least squares (compensate --online):
//                              P parameters, 9 residuals (the reference mode's),
//                              O(P^2) per row: 36 the coefficients, 63 eddy
// and the objective from the sufficient statistics at several m (it must not grow):
//   Objective/value/m:M, Objective/value_and_gradient/m:M
#include <fmt/format.h>

#include "bench/bench_common.hpp"
#include "estimators/calibration_model.hpp"
#include "estimators/lls.hpp"
#include "estimators/online_least_squares.hpp"
#include "model/compensation.hpp"
#include "model/vehicle.hpp"

namespace gradcomp::bench {

namespace {

constexpr std::size_t kKernelSamples = 4096;

std::size_t KernelSamples() { return std::min(kKernelSamples, BlockRecording().rows); }

void BM_Simulate(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const Scenario& sc = BenchScenario();
  std::uint64_t seed = 0;
  for (auto _ : state) {
    auto s = Simulate(sc, n, ++seed);
    benchmark::DoNotOptimize(s.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_DifferenceTensor(benchmark::State& state) {
  const auto& samples = BlockSamples();
  const std::size_t n = KernelSamples();
  const Gradiometer& grad = BenchGradiometer();
  std::vector<Mat3> out(n);
  for (auto _ : state) {
    for (std::size_t s = 0; s < n; ++s) out[s] = grad.DifferenceTensor(samples[s].b_nT);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_Compensate(benchmark::State& state) {
  const Recording& rec = BlockRecording();
  const std::size_t n = KernelSamples();
  const Gradiometer& grad = BenchGradiometer();
  const Coefficients c = TrueCoefficients(BenchScenario().vehicle);
  std::vector<Mat3> gm(n), out(n);
  std::vector<Vec3> b1(n);
  for (std::size_t s = 0; s < n; ++s) {
    gm[s] = grad.DifferenceTensor({rec.B(s, 0), rec.B(s, 1), rec.B(s, 2), rec.B(s, 3)});
    b1[s] = rec.B(s, 0);
  }
  const Mat3& a = grad.a();
  for (auto _ : state) {
    for (std::size_t s = 0; s < n; ++s) out[s] = Compensate(gm[s], c, b1[s], a);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_CompensateReadings(benchmark::State& state) {
  const Recording& rec = BlockRecording();
  const std::size_t n = KernelSamples();
  const Gradiometer& grad = BenchGradiometer();
  const Coefficients c = TrueCoefficients(BenchScenario().vehicle);
  std::vector<Mat3> out(n);
  const Mat3& a = grad.a();
  for (auto _ : state) {
    for (std::size_t s = 0; s < n; ++s) {
      const std::array<Vec3, 4> b = {rec.B(s, 0), rec.B(s, 1), rec.B(s, 2), rec.B(s, 3)};
      out[s] = Compensate(grad.DifferenceTensor(b), c, b[0], a);
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_SampleResiduals(benchmark::State& state, Mode mode) {
  const Recording& rec = BlockRecording();
  const std::size_t n = KernelSamples();
  const CalibrationProblem p(rec, BenchGradiometer(), mode, 0, n);
  const Vector36 x = SolveLeastSquaresMinNorm(p).x;
  double r[9], jac[9 * kNumTheta];
  double acc = 0;
  for (auto _ : state) {
    for (std::size_t s = 0; s < n; ++s) {
      p.SampleResidualsInternal(s, x.data(), r, jac);
      acc += r[0] + jac[0];
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}

void BM_Objective(benchmark::State& state, Mode mode, bool gradient) {
  const auto m = static_cast<std::size_t>(state.range(0));
  const Recording& rec = m <= BlockRecording().rows ? BlockRecording() : RepeatedRecording(m);
  const CalibrationProblem p(rec, BenchGradiometer(), mode, 0, m);
  Vector36 x = SolveLeastSquaresMinNorm(p).x;
  Vector36 g;
  double acc = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(x.data());
    acc += gradient ? p.ObjectiveAndGradientInternal(x.data(), g.data()) : p.ObjectiveInternal(x.data());
    benchmark::DoNotOptimize(acc);
    benchmark::ClobberMemory();
  }
  state.SetComplexityN(static_cast<std::int64_t>(m));
  state.SetItemsProcessed(state.iterations());
}

// The same objective through the model interface (ModelProblem, what every estimator
// calls since issue 13): coefficients (the fast path, must cost the same as above),
// physical (eq. 14 map + Jacobian, then the same statistics) and eddy (63 x 63 dense).
void BM_ModelObjective(benchmark::State& state, const CalibrationModel& model, Mode mode, bool gradient) {
  const auto m = static_cast<std::size_t>(state.range(0));
  const Recording& rec = m <= BlockRecording().rows ? BlockRecording() : RepeatedRecording(m);
  const ModelProblem p(model, rec, BenchGradiometer(), mode, 0, m);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(p.dimension(), 0.3);
  if (model.ParametersAreTheta()) x = SolveLeastSquaresMinNorm(p.linear()).x;
  Eigen::VectorXd g(p.dimension());
  double acc = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(x.data());
    acc += gradient ? p.ObjectiveAndGradient(x.data(), g.data()) : p.Objective(x.data());
    benchmark::DoNotOptimize(acc);
    benchmark::ClobberMemory();
  }
  state.SetComplexityN(static_cast<std::int64_t>(m));
  state.SetItemsProcessed(state.iterations());
}

// One update of the online estimator (rls, forgetting 0.99) with 9 residual rows, on
// a cycle of 64 precomputed rows so that the data stay in cache.
void BM_OnlineUpdate(benchmark::State& state) {
  const auto p = static_cast<Eigen::Index>(state.range(0));
  constexpr int kRows = 9, kCycle = 64;
  std::vector<Eigen::MatrixXd> a;
  std::vector<Eigen::VectorXd> y;
  for (int i = 0; i < kCycle; ++i) {
    a.push_back(Eigen::MatrixXd::Random(kRows, p));
    y.push_back(Eigen::VectorXd::Random(kRows));
  }
  OnlineOptions o;
  o.forgetting = 0.99;
  OnlineLeastSquares filter(Eigen::VectorXd::Zero(p), Eigen::MatrixXd::Identity(p, p), o);
  std::size_t i = 0;
  for (auto _ : state) {
    filter.Update(a[i], y[i]);
    benchmark::DoNotOptimize(filter.x().data());
    i = (i + 1) % kCycle;
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

void RegisterKernelBenchmarks() {
  const double t = 0.3;
  ApplyRunSettings(benchmark::RegisterBenchmark("Kernel/simulate", BM_Simulate)->Arg(1000), t);
  ApplyRunSettings(benchmark::RegisterBenchmark("Kernel/difference_tensor", BM_DifferenceTensor), t);
  ApplyRunSettings(benchmark::RegisterBenchmark("Kernel/compensate", BM_Compensate), t);
  ApplyRunSettings(benchmark::RegisterBenchmark("Kernel/compensate_readings", BM_CompensateReadings), t);
  ApplyRunSettings(
      benchmark::RegisterBenchmark("Kernel/online_update", BM_OnlineUpdate)->ArgName("p")->Arg(18)->Arg(36)->Arg(63), t);
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const std::string name = fmt::format("Kernel/sample_residuals/{}", ToString(mode));
    ApplyRunSettings(benchmark::RegisterBenchmark(name.c_str(), [mode](benchmark::State& st) {
                       BM_SampleResiduals(st, mode);
                     }),
                     t);
  }
  const std::vector<std::int64_t> sizes = SmokeMode() ? std::vector<std::int64_t>{50, 500, 10000}
                                                      : std::vector<std::int64_t>{50, 5000, 50000, 1000000};
  for (Mode mode : {Mode::kConstraint, Mode::kReference})
    for (bool gradient : {false, true}) {
      const std::string name =
          fmt::format("Objective/{}/{}", gradient ? "value_and_gradient" : "value", ToString(mode));
      auto* b = benchmark::RegisterBenchmark(name.c_str(), [mode, gradient](benchmark::State& st) {
        BM_Objective(st, mode, gradient);
      });
      b->ArgName("m")->Unit(benchmark::kNanosecond)->Complexity(benchmark::o1);
      for (auto m : sizes) b->Arg(m);
      ApplyRunSettings(b, 0.2);
    }
  // Through the model interface (the recording needs t: the bench recording has it).
  for (const CalibrationModel* model : Models()) {
    if (!model->UsesGradiometer()) continue;  // tolles-lawson: its own rows, no array or mode
    for (Mode mode : {Mode::kConstraint, Mode::kReference})
      for (bool gradient : {false, true}) {
        if (!model->Supports(mode)) continue;  // sensors: the scalar mode only (it needs f_nT)
        const std::string name = fmt::format("ModelObjective/{}/{}/{}", model->Name(),
                                             gradient ? "value_and_gradient" : "value", ToString(mode));
        auto* b = benchmark::RegisterBenchmark(name.c_str(), [model, mode, gradient](benchmark::State& st) {
          BM_ModelObjective(st, *model, mode, gradient);
        });
        b->ArgName("m")->Unit(benchmark::kNanosecond)->Complexity(benchmark::o1);
        b->Arg(50);
        if (!SmokeMode() && !model->NeedsRate()) b->Arg(50000);  // repeated rows repeat t
        ApplyRunSettings(b, 0.2);
      }
  }
}

}  // namespace gradcomp::bench
