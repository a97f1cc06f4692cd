// The harness and the calibration use case are one core: a trial of a simulated
// experiment and `Calibrate` on the same rows (what `gradcomp calibrate` and the Python
// module call) reach the same objective and rank, for every registered gradiometer
// model in every mode it supports.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <toml++/toml.h>

#include "estimators/calibration_model.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/config/sweep.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/usecase/calibrate.hpp"
#include "model/simulator.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

// The harness's tiny experiment with one model and one mode, solved by lls.
toml::table Experiment(const CalibrationModel& model, Mode mode) {
  toml::table t = toml::parse(test::kTinyExperiment);
  toml::table& cal = *t["calibration"].as_table();
  cal.insert_or_assign("model", model.Name());
  cal.insert_or_assign("mode", ToString(mode));
  if (model.CarriesArray())  // the experiment's [array], as the model's settings
    cal.insert_or_assign("model_settings", toml::table{{"layout", "trirectangular"}, {"baseline_m", 1.0}});
  t.insert_or_assign("estimators", toml::table{{"names", toml::array{"lls"}}});
  return t;
}

struct ParityCase {
  const CalibrationModel* model;
  Mode mode;
};

std::vector<ParityCase> ParityCases() {
  std::vector<ParityCase> out;
  for (const CalibrationModel* m : Models())
    if (m->UsesGradiometer() || m->CarriesArray())
      for (Mode mode : {Mode::kConstraint, Mode::kReference, Mode::kScalar, Mode::kIntegrated})
        if (m->Supports(mode)) out.push_back({m, mode});
  return out;
}

TEST(HarnessParity, EveryGradiometerModelAndModeReachesTheSameOptimumAsCalibrate) {
  const std::vector<ParityCase> cases = ParityCases();
  ASSERT_GE(cases.size(), 6u);  // coefficients, physical, eddy, arrays: two modes each at least
  for (const ParityCase& c : cases) {
    SCOPED_TRACE(fmt::format("{} {}", c.model->Name(), ToString(c.mode)));
    SweepPoint pt;
    pt.config = ParseExperiment(Experiment(*c.model, c.mode), "parity.toml");
    const TrialOutput trial = RunTrial(pt, 0, BuildEstimatorSpecs(pt.config), 0);
    ASSERT_EQ(trial.rows.size(), 1u);
    const TrialRow& row = trial.rows[0];
    ASSERT_TRUE(IsUsable(row.status)) << row.message;

    // The same rows the trial calibrated on: its seed, its simulator, its first samples.
    const ExperimentConfig& cfg = pt.config;
    const Recording rec = ToRecording(
        Simulate(cfg.scenario, static_cast<std::size_t>(cfg.calibration.samples + cfg.calibration.test_samples),
                 TrialSeed(cfg.seed, 0, 0)),
        "parity");
    CalibrationRequest q;
    q.recording.in_memory = &rec;
    q.model = c.model->Name();
    if (c.model->CarriesArray()) {  // its array and mode are settings
      q.settings.Set("layout", "trirectangular");
      q.settings.Set("baseline_m", "1");
      q.settings.Set("mode", ToString(c.mode));
    } else {
      q.mode = ToString(c.mode);
      q.array.positions_m = cfg.scenario.positions_m;
    }
    q.samples = cfg.calibration.samples;
    if (!cfg.scenario.vehicle.scalar && (c.mode == Mode::kScalar || c.mode == Mode::kIntegrated))
      q.intensity_nT = cfg.scenario.background.intensity_nT;
    q.estimator = "lls";
    CollectingReporter reporter;
    const Calibration cal = Calibrate(q, reporter);
    ASSERT_TRUE(cal.usable) << cal.failure;
    EXPECT_EQ(cal.file.samples, cfg.calibration.samples);
    EXPECT_EQ(cal.file.rank, row.rank);
    // The same problem solved by the same estimator: the same objective, to rounding.
    EXPECT_NEAR(cal.file.objective, row.objective, 1e-12 * std::max(1.0, std::fabs(row.objective)));
    EXPECT_GT(row.objective, 0.0);
  }
}

}  // namespace
}  // namespace gradcomp
