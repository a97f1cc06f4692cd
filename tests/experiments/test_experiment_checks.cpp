// What an experiment file is checked for beyond its syntax: physical values (warned
// when implausible, refused when impossible), trajectory knobs of another kind, the
// memory a run needs, and the effective experiment the manifest records.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "cli_support.hpp"
#include "experiments/config/config.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/run/memory_plan.hpp"
#include "experiments/run/runner.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

using test::Contains;

ExperimentConfig Parse(const std::string& text) { return ParseExperiment(toml::parse(text), "unit.toml"); }

// kTinyExperiment with `from` replaced by `to` (once).
std::string Tiny(const std::string& from = "", const std::string& to = "") {
  std::string t = test::kTinyExperiment;
  if (!from.empty()) {
    const std::size_t p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    if (p != std::string::npos) t.replace(p, from.size(), to);
  }
  return t;
}

TEST(ExperimentChecks, ImplausibleValuesWarnWithTheirLine) {
  EXPECT_TRUE(Parse(Tiny()).warnings.empty());
  const ExperimentConfig c = Parse(Tiny("[trajectory]", "[background]\nintensity_nT = 48\n\n[trajectory]"));
  ASSERT_EQ(c.warnings.size(), 1u);
  EXPECT_TRUE(Contains(c.warnings[0], "unit.toml:18: background.intensity_nT")) << c.warnings[0];
  EXPECT_TRUE(Contains(c.warnings[0], "looks like µT")) << c.warnings[0];
  const ExperimentConfig n = Parse(Tiny("sigma_nT = 0.5", "sigma_nT = 500"));
  ASSERT_EQ(n.warnings.size(), 1u);
  EXPECT_TRUE(Contains(n.warnings[0], "noise.sigma_nT: a sensor noise sigma of 500 nT")) << n.warnings[0];
  const ExperimentConfig b = Parse(Tiny("baseline_m = 1.0", "baseline_m = 0.01"));
  ASSERT_EQ(b.warnings.size(), 1u);
  EXPECT_TRUE(Contains(b.warnings[0], "array.baseline_m")) << b.warnings[0];
}

TEST(ExperimentChecks, ImpossibleValuesAreRefused) {
  const std::string k = "K = [[[100,0,0],[0,100,0],[0,0,100]], [[0.5,0,0],[0,0.1,0],[0,0,0.2]], "
                        "[[0.5,0,0],[0,0.1,0],[0,0,0.2]], [[0.5,0,0],[0,0.1,0],[0,0,0.2]]]\n"
                        "Bh_nT = [[4000,2500,1800],[4005,2497,1803],[4003,2492,1800],[4000,2502,1806]]";
  try {
    Parse(Tiny("preset = \"lv2013\"", k));
    FAIL() << "K = 100 accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "vehicle.K: an induced coefficient K_ij of 100")) << e.what();
    EXPECT_TRUE(Contains(e.what(), "not possible")) << e.what();
  }
  // K = 5 is possible, not plausible: a warning.
  std::string k5 = k;
  k5.replace(k5.find("[[[100,0,0],[0,100,0],[0,0,100]]"), 32, "[[[5,0,0],[0,0.1,0],[0,0,0.2]]");
  EXPECT_EQ(Parse(Tiny("preset = \"lv2013\"", k5)).warnings.size(), 1u);
}

// The World Magnetic Model as background and a drifting hard iron: read as written, and
// each key that cannot hold refused naming it.
TEST(ExperimentChecks, AModelBackgroundAndADriftingHardIronAreCheckedKeyByKey) {
  const std::string wmm = "[background]\nmodel = \"wmm\"\nlatitude_deg = 60.0\nlongitude_deg = 5.0\ndate = 2026.5\n";
  const ExperimentConfig c = Parse(Tiny("[trajectory]", wmm + "\n[trajectory]"));
  ASSERT_TRUE(c.scenario.background.wmm.has_value());
  EXPECT_EQ(c.scenario.background.wmm->origin.latitude_deg, 60.0);
  EXPECT_GT(c.scenario.background.intensity_nT, 4e4);  // the model's at the origin
  const std::string drift = "[hard_iron_drift]\nstep_s = 3.0\nstep_nT = [[0,0,0],[1,2,3],[0,0,0],[0,0,0]]\n";
  const ExperimentConfig d = Parse(Tiny("[trajectory]", drift + "\n[trajectory]"));
  ASSERT_TRUE(d.scenario.vehicle.hard_iron_drift.has_value());
  EXPECT_EQ(d.scenario.vehicle.hard_iron_drift->At(1, 3.0), Vec3(1, 2, 3));
  const struct {
    std::string from, to, says;
  } kBad[] = {
      {"[trajectory]", wmm + "intensity_nT = 5e4\n[trajectory]", "background.intensity_nT"},
      {"[trajectory]", "[background]\nmodel = \"wmm\"\nlatitude_deg = 60.0\nlongitude_deg = 5.0\n[trajectory]",
       "background.date"},
      {"[trajectory]", "[background]\nmodel = \"igrf\"\n[trajectory]", "background.model"},
      {"[trajectory]", "[background]\nlatitude_deg = 60.0\n[trajectory]", "unless model = \"wmm\""},
      {"[trajectory]", "[background]\nmodel = \"wmm\"\nlatitude_deg = 60.0\nlongitude_deg = 5.0\ndate = 2040.0\n"
                       "[trajectory]", "outside the World Magnetic Model"},
      {"[trajectory]", "[hard_iron_drift]\nstep_nT = [[0,0,0],[1,2,3],[0,0,0],[0,0,0]]\n[trajectory]",
       "hard_iron_drift.step_nT"},
      {"[trajectory]", "[hard_iron_drift]\nstep_s = 1.0\n[trajectory]", "hard_iron_drift.step_s"},
  };
  for (const auto& b : kBad) {
    try {
      Parse(Tiny(b.from, b.to));
      ADD_FAILURE() << b.to << " accepted";
    } catch (const InputError& e) {
      EXPECT_TRUE(Contains(e.what(), b.says)) << b.to << ": " << e.what();
    }
  }
}

TEST(ExperimentChecks, TrajectoryKnobOfAnotherKindIsAnError) {
  try {
    Parse(Tiny("spread_m = 4.0", "spread_m = 4.0\nline_length_m = 50"));
    FAIL() << "a survey knob accepted for random_attitude";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "trajectory.line_length_m: does not apply to kind = \"random_attitude\" (only to "
                                   "survey)"))
        << e.what();
  }
  // A sweep of the kind may set the knobs of every kind it visits.
  const std::string swept = Tiny("spread_m = 4.0", "spread_m = 4.0\nline_length_m = 50") +
                            "\n[sweep]\n\"trajectory.kind\" = [\"random_attitude\", \"survey\"]\n";
  const ExperimentConfig c = Parse(swept);
  EXPECT_EQ(ExpandSweep(c).size(), 2u);
  EXPECT_DOUBLE_EQ(ExpandSweep(c)[1].config.scenario.trajectory.line_length_m, 50);
  // ... but not those of a kind it never visits.
  EXPECT_THROW(Parse(Tiny("spread_m = 4.0", "spread_m = 4.0\nmax_rate_deg_s = 5") +
                     "\n[sweep]\n\"trajectory.kind\" = [\"random_attitude\", \"survey\"]\n"),
               InputError);
}

TEST(ExperimentChecks, MemoryEstimateFollowsTheDataStructures) {
  // Per trial: every sample simulated and recorded (34 columns), the test rows again,
  // a 3x3 tensor per calibration sample; ceres adds its residual blocks: the largest
  // mode (reference, 9 residuals x 37) twice, plus 200 bytes.
  ExperimentConfig c = Parse(Tiny());
  const double sample = sizeof(SimulatedSample) + 34 * 8.0;
  const double base = (20 + 10) * sample + 10 * sample + 20 * 72.0;
  EXPECT_DOUBLE_EQ(TrialBytes(c, {{"lls", {}}}), base);
  EXPECT_DOUBLE_EQ(TrialBytes(c, {{"lls", {}}, {"ceres", {}}}), base + 20 * (2.0 * 9 * 37 * 8 + 200));
  c.calibration.samples *= 10;
  EXPECT_GT(TrialBytes(c, {{"lls", {}}}), 5 * base);
}

TEST(ExperimentChecks, ARunThatCannotFitIsRefusedUpFront) {
  test::TempDir dir;
  test::WriteFile(dir.File("big.toml"), Tiny("samples = 20", "samples = 100000000") + "\n[estimators]\nnames = [\"lls\"]\n");
  const double need = 1e8 * (sizeof(SimulatedSample) + 34 * 8.0 + 72);
  if (need < MachineMemoryBytes()) GTEST_SKIP() << "this machine holds " << MachineMemoryBytes() << " bytes";
  std::string out;
  const test::CliResult dry = test::RunCliBoth(dir.path().string(), "run big.toml --dry-run", &out);
  EXPECT_EQ(dry.status, 2);
  EXPECT_TRUE(Contains(out, "memory: about 7")) << out;  // 7x GB per trial
  EXPECT_TRUE(Contains(dry.err, "the run needs about")) << dry.err;
  EXPECT_TRUE(Contains(dry.err, "reduce calibration.samples")) << dry.err;
  const test::CliResult run = test::RunCli(dir.path().string(), "run big.toml --quiet");
  EXPECT_EQ(run.status, 2) << run.err;
  EXPECT_TRUE(Contains(run.err, "more than this machine's")) << run.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("results")));  // nothing written
}

TEST(ExperimentChecks, ManifestRecordsTheEffectiveExperiment) {
  test::TempDir dir;
  // No [estimators] table settings, no bounds, no rate: every default filled in.
  std::string text = Tiny("bounds = \"none\"\n", "");
  text += "\n[estimators]\nnames = [\"lls\", \"ga\"]\n[estimators.ga]\ngenerations = 5\n";
  test::WriteFile(dir.File("tiny.toml"), text);
  const test::CliResult r = test::RunCli(dir.path().string(), "run tiny.toml --quiet --threads 1");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto m = nlohmann::json::parse(test::ReadFile(dir.File("results/tiny/manifest.json")));
  const auto& e = m.at("effective_experiment");
  EXPECT_EQ(e.at("calibration").at("bounds"), "paper");  // the experiment file's default
  EXPECT_EQ(e.at("calibration").at("model"), "coefficients");
  EXPECT_EQ(e.at("calibration").at("samples"), 20);
  EXPECT_DOUBLE_EQ(e.at("trajectory").at("rate_hz").get<double>(), 10.0);
  EXPECT_FALSE(e.at("trajectory").contains("line_length_m"));  // not of this kind
  EXPECT_DOUBLE_EQ(e.at("background").at("intensity_nT").get<double>(), 50000.0);
  EXPECT_EQ(e.at("seed"), "7");
  ASSERT_EQ(e.at("estimators").size(), 2u);
  const auto& ga = e.at("estimators").at(1);
  EXPECT_EQ(ga.at("name"), "ga");
  EXPECT_EQ(ga.at("settings").at("generations"), "5");
  EXPECT_FALSE(ga.at("default_settings").contains("generations"));
  EXPECT_FALSE(ga.at("default_settings").empty());
  EXPECT_DOUBLE_EQ(ga.at("time_budget_s").get<double>(), 60.0);
}

// The data lines of a CSV text (without its header).
std::vector<std::string> DataLines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = text.find('\n') + 1;
  for (std::size_t end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    out.push_back(text.substr(start, end - start));
  return out;
}

TEST(ExperimentChecks, AFinishedStudyGrowsByRepetitionsAndNamesAnyOtherChange) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const std::string lls = "\n[estimators]\nnames = [\"lls\"]\n";
  test::WriteFile(dir.File("tiny.toml"), Tiny() + lls);
  ASSERT_EQ(test::RunCli(cwd, "run tiny.toml --quiet").status, 0);
  const std::vector<std::string> before = DataLines(test::ReadFile(dir.File("results/tiny/trials.csv")));
  ASSERT_EQ(before.size(), 6u);  // 3 repetitions x 2 modes
  // Another seed is another study: refused, naming the key.
  test::WriteFile(dir.File("tiny.toml"), Tiny("seed = 7", "seed = 8") + lls);
  const test::CliResult seed = test::RunCli(cwd, "run tiny.toml --quiet --resume");
  EXPECT_EQ(seed.status, 2);
  EXPECT_TRUE(Contains(seed.err, "seed changed since")) << seed.err;
  // Two more repetitions: the new trials only.
  test::WriteFile(dir.File("tiny.toml"), Tiny("repetitions = 3", "repetitions = 5") + lls);
  const test::CliResult grow = test::RunCli(cwd, "run tiny.toml --resume");
  ASSERT_EQ(grow.status, 0) << grow.err;
  EXPECT_TRUE(Contains(grow.err, "repetitions 3 -> 5")) << grow.err;
  const std::vector<std::string> after = DataLines(test::ReadFile(dir.File("results/tiny/trials.csv")));
  ASSERT_EQ(after.size(), 10u);
  // The first trials are those of the first run; a fresh run of 5 gives the same rows.
  test::WriteFile(dir.File("five.toml"), Tiny("repetitions = 3", "repetitions = 5") + lls);
  ASSERT_EQ(test::RunCli(cwd, "run five.toml --quiet --out fresh").status, 0);
  const std::vector<std::string> fresh = DataLines(test::ReadFile(dir.File("fresh/trials.csv")));
  ASSERT_EQ(fresh.size(), 10u);
  // Every field but solve_s, which differs run to run.
  const std::string header = test::ReadFile(dir.File("fresh/trials.csv")).substr(0, fresh.empty() ? 0 : 4096);
  const std::string head = header.substr(0, header.find('\n'));
  const auto solve_field = std::count(head.begin(), head.begin() + static_cast<std::ptrdiff_t>(head.find("solve_s")), ',');
  const auto without_time = [&](const std::string& line) {
    std::string out;
    std::size_t start = 0;
    for (long field = 0; start <= line.size(); ++field) {
      const std::size_t end = std::min(line.find(',', start), line.size());
      if (field != solve_field) out += line.substr(start, end - start) + ",";
      start = end + 1;
    }
    return out;
  };
  ASSERT_NE(head.find("solve_s"), std::string::npos);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(without_time(after[i]), without_time(fresh[i])) << i;
}

}  // namespace
}  // namespace gradcomp
