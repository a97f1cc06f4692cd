// The results layer: the column table round-trips through SQLite, trials.csv follows
// it, and the usable trials (IsUsable) are the ones the summary and the table average.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/config/estimator_specs.hpp"
#include "experiments/results/results_db.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/tiny_experiment.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::TempDir;

// The usable-trial decision (README "Results"): a solve that stopped at a tolerance or
// at any of its limits, the time budget included, is usable; a failure is not.
TEST(Usable, TimeBudgetIsUsableFailuresAreNot) {
  EXPECT_TRUE(IsUsable(SolveStatus::kConverged));
  EXPECT_TRUE(IsUsable(SolveStatus::kMaxIterations));
  EXPECT_TRUE(IsUsable(SolveStatus::kMaxEvaluations));
  EXPECT_TRUE(IsUsable(SolveStatus::kTimeBudget));
  EXPECT_FALSE(IsUsable(SolveStatus::kNumericalFailure));
  EXPECT_FALSE(IsUsable(SolveStatus::kFailed));
  EstimatorSummary s;
  s.status = SolveStatus::kTimeBudget;
  EXPECT_TRUE(s.IsUsable());
  s.theta[3] = NAN;
  EXPECT_FALSE(s.IsUsable());
  for (SolveStatus v : {SolveStatus::kConverged, SolveStatus::kTimeBudget, SolveStatus::kFailed})
    EXPECT_EQ(SolveStatusFromString(ToString(v)), v);
  EXPECT_THROW(SolveStatusFromString("ok"), InputError);
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') out.push_back(cur), cur.clear();
    else cur += c;
  }
  out.push_back(cur);
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TrialRow Row(int estimator_order, SolveStatus status, double comp, double crlb) {
  TrialRow r;
  r.estimator_order = estimator_order;
  r.mode = TrialMode{Mode::kReference};
  r.estimator = "est";
  r.seed = "42";
  r.status = status;
  r.message = "m, \"quoted\"";
  r.samples = 20;
  r.iterations = 3 + estimator_order;
  r.evaluations = 7;
  r.rank = 36;
  r.solve_s = 0.5 * (estimator_order + 1);
  r.objective = 2.0;
  r.comp_percent = comp;
  r.comp_frobenius_percent = comp - 1;
  r.before_nT_m = 10, r.after_nT_m = 5, r.after_true_nT_m = 4;
  r.theta_err = 0.1, r.theta_err_identifiable = 0.05;
  r.crlb_theta = crlb;
  r.bias_theta = 0.02;
  r.efficiency = 0.9;
  r.achievable_comp_percent = 99;
  r.loc_before_m = 12.5, r.loc_after_m = 0.25, r.loc_crlb_m = 0.01;
  return r;
}

// A run database written by hand: one point, one mode, one estimator, four repetitions.
class RunDirectory : public ::testing::Test {
 protected:
  void SetUp() override {
    ResultsDb db(dir.File("results.sqlite"));
    db.SetMeta(meta::kName, "hand");
    db.SetMeta(meta::kTrialsTotal, "4");
    db.SetPoints({{0, {"noise.sigma_nT"}, {"0.5"}}});
    // Four repetitions of one (point, mode, estimator): two usable (one stopped by its
    // time budget), a failure and a numerical failure with NaN metrics.
    const std::vector<TrialRow> rows = {Row(0, SolveStatus::kConverged, 10, 0.01),
                                        Row(0, SolveStatus::kTimeBudget, 30, 0.03),
                                        Row(0, SolveStatus::kFailed, NAN, 0.05),
                                        Row(0, SolveStatus::kNumericalFailure, NAN, 0.07)};
    for (long long rep = 0; rep < 4; ++rep) {
      TrialRow r = rows[static_cast<std::size_t>(rep)];
      r.repetition = rep;
      if (rep == 0) r.theta_err_identifiable = 0.1;  // so the ratio of means differs from the mean of ratios
      db.CommitTrial(0, rep, {r}, {});
    }
    db.SetMeta(meta::kExperiment, "name = \"hand\"");
  }
  TempDir dir;
};

TEST_F(RunDirectory, EveryColumnRoundTripsThroughTheDatabase) {
  ResultsDb db(dir.File("results.sqlite"));
  const auto trials = db.Trials();
  ASSERT_EQ(trials.size(), 4u);
  const TrialRow want = [] {
    TrialRow r = Row(0, SolveStatus::kTimeBudget, 30, 0.03);
    r.repetition = 1;
    return r;
  }();
  const TrialRow& got = trials[1];
  for (const auto& c : TrialColumns()) EXPECT_EQ(ColumnText(c, got), ColumnText(c, want)) << c.name;
  EXPECT_EQ(got.status, SolveStatus::kTimeBudget);
  EXPECT_EQ(got.mode, TrialMode{Mode::kReference});
  EXPECT_TRUE(std::isnan(trials[2].comp_percent));  // NaN stored as NULL, read back as NaN
}

// A database written before a column existed (here: loc_before_m and
// comp_frobenius_percent dropped by hand) gains it when opened, empty (NaN), and keeps
// everything else.
TEST_F(RunDirectory, OlderDatabaseGainsNewColumnsAsNaN) {
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(dir.File("results.sqlite").c_str(), &raw), SQLITE_OK);
  for (const char* col : {"loc_before_m", "comp_frobenius_percent"})
    ASSERT_EQ(sqlite3_exec(raw, (std::string("ALTER TABLE trials DROP COLUMN ") + col).c_str(), nullptr, nullptr,
                           nullptr),
              SQLITE_OK);
  sqlite3_close(raw);
  ResultsDb db(dir.File("results.sqlite"));
  const auto trials = db.Trials();
  ASSERT_EQ(trials.size(), 4u);
  EXPECT_TRUE(std::isnan(trials[0].loc_before_m));
  EXPECT_TRUE(std::isnan(trials[0].comp_frobenius_percent));
  EXPECT_EQ(trials[0].loc_after_m, 0.25);
  EXPECT_EQ(trials[0].comp_percent, 10);
}

TEST_F(RunDirectory, TrialsCsvHasTheColumnTableWithTheSweepKeysAfterPoint) {
  WriteRunOutputs(dir.path().string());
  const auto lines = Lines(test::ReadFile(dir.File("trials.csv")));
  ASSERT_EQ(lines.size(), 5u);
  std::vector<std::string> want = {"point", "noise.sigma_nT"};
  for (const auto& c : TrialColumns())
    if (c.in_csv && std::string(c.name) != "point") want.push_back(c.name);
  const auto header = Split(lines[0]);
  EXPECT_EQ(header, want);
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  // Statuses by their canonical names, the usable flag beside them.
  const std::vector<std::string> statuses = {"converged", "time_budget", "failed", "numerical_failure"};
  const std::vector<std::string> usable = {"1", "1", "0", "0"};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto f = Split(lines[i + 1]);
    EXPECT_EQ(f[col("status")], statuses[i]);
    EXPECT_EQ(f[col("usable")], usable[i]);
    EXPECT_EQ(f[col("mode")], "reference");
    EXPECT_EQ(f[col("noise.sigma_nT")], "0.5");
  }
}

TEST_F(RunDirectory, SummaryAndTableAverageTheUsableTrials) {
  WriteRunOutputs(dir.path().string());
  const auto lines = Lines(test::ReadFile(dir.File("summary.csv")));
  ASSERT_EQ(lines.size(), 2u);
  const auto header = Split(lines[0]), values = Split(lines[1]);
  ASSERT_EQ(header.size(), values.size());
  const auto at = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return values[static_cast<std::size_t>(it - header.begin())];
  };
  EXPECT_EQ(at("trials"), "4");
  EXPECT_EQ(at("usable"), "2");
  // comp over the usable trials {10, 30}: mean 20, sample std sqrt(200), median 20.
  EXPECT_DOUBLE_EQ(std::stod(at("comp_percent_mean")), 20.0);
  EXPECT_NEAR(std::stod(at("comp_percent_std")), std::sqrt(200.0), 1e-12);
  // The bound and the time over all four trials.
  EXPECT_DOUBLE_EQ(std::stod(at("crlb_theta_mean")), (0.01 + 0.03 + 0.05 + 0.07) / 4);
  EXPECT_DOUBLE_EQ(std::stod(at("solve_s_mean")), 0.5);
  // Efficiency over the usable trials as the ratio of means: mean CRLB^2 (0.01^2, 0.03^2)
  // over the mean squared error (0.1^2, 0.05^2) = 5e-4 / 6.25e-3 = 0.08, not the mean of
  // the per-trial ratios (0.01 + 0.36) / 2 = 0.185; no averaged per-trial column.
  EXPECT_NEAR(std::stod(at("efficiency_ratio_of_means")), 0.08, 1e-12);
  EXPECT_EQ(std::find(header.begin(), header.end(), "efficiency_mean"), header.end());
  // With the model error's bias (0.02) added to the bound: (5e-4 + 4e-4) / 6.25e-3 = 0.144.
  EXPECT_NEAR(std::stod(at("efficiency_with_bias_ratio_of_means")), 0.144, 1e-12);
  // The table: the same mean and 2 of 4 usable ("ok").
  const std::string md = RunTable(dir.path().string(), TableFormat::kMarkdown);
  EXPECT_TRUE(Contains(md, "| reference | est | 20.0 ± 14.1 |")) << md;
  EXPECT_TRUE(Contains(md, "| 2/4 |")) << md;
  EXPECT_TRUE(Contains(md, "| 0.08 | 0.14 |")) << md;
}

// The table names every estimator setting the experiment gives, beside the setting's
// default (issue: the tour's `ga` rows come from a 20-generation cap): a reader of the
// table sees a search stopped early where its number appears. No settings, no line.
TEST_F(RunDirectory, TableNamesTheEstimatorSettingsTheExperimentGives) {
  const std::string bare = RunTable(dir.path().string(), TableFormat::kMarkdown);
  EXPECT_FALSE(Contains(bare, "Estimator settings")) << bare;
  {
    ResultsDb db(dir.File("results.sqlite"));
    db.SetMeta(meta::kExperiment,
               "name = \"hand\"\n[estimators]\nnames = [\"ga\", \"cmaes\"]\n"
               "[estimators.ga]\ngenerations = 20\ncoding = \"binary\"\n[estimators.cmaes]\nmax_iterations = 7\n");
  }
  const std::string md = RunTable(dir.path().string(), TableFormat::kMarkdown);
  EXPECT_TRUE(Contains(md, "ga generations = 20 (default: max_iterations, else 5000)")) << md;
  EXPECT_TRUE(Contains(md, "ga coding = binary (default: gray)")) << md;
  EXPECT_TRUE(Contains(md, "cmaes max_iterations = 7")) << md;
  // Under the heading, before the first sub-table.
  EXPECT_LT(md.find("Estimator settings"), md.find("| mode |")) << md;
  const std::string tex = RunTable(dir.path().string(), TableFormat::kLatex);
  EXPECT_TRUE(Contains(tex, "% Estimator settings the experiment gives")) << tex;
}

TEST(EstimatorSpecs, EverySettingIsCheckedWithoutSolving) {
  const auto parse = [](const std::string& names, const std::string& table) {
    return ParseExperiment(toml::parse(std::string(test::kTinyExperiment) + "[estimators]\nnames = [" + names +
                                       "]\n" + table),
                           "e.toml");
  };
  struct Case {
    std::string name, table, expect;
  };
  const std::vector<Case> bad = {
      {"\"lls\"", "[estimators.lls]\nrank_tol = 2.0\n", "rank_tol"},
      {"\"gls\"", "[estimators.gls]\nno_such = 1\n", "no_such"},
      {"\"ceres\"", "[estimators.ceres]\nloss = \"l1\"\n", "loss"},
      {"\"ceres\"", "[estimators.ceres]\nactive_set = \"maybe\"\n", "active_set"},
      {"\"ipopt\"", "[estimators.ipopt]\ntol = -1.0\n", "tol"},
      {"\"cmaes\"", "[estimators.cmaes]\nsigma0 = 2.0\n", "sigma0"},
      {"\"ga\"", "[estimators.ga]\ncoding = \"octal\"\n", "coding"},
      {"\"nlopt:LD_LBFGS\"", "[estimators.\"nlopt:LD_LBFGS\"]\npopulation = 10\n", "population"},
      {"\"nlopt:GN_ESCH\"", "[estimators.\"nlopt:GN_ESCH\"]\ntime_budget_s = -1.0\n", "time_budget_s"},
  };
  for (const auto& c : bad) {
    const std::string msg = test::InputErrorMessage([&] { BuildEstimatorSpecs(parse(c.name, c.table)); });
    EXPECT_TRUE(Contains(msg, "e.toml")) << msg;
    EXPECT_TRUE(Contains(msg, c.expect)) << c.name << ": " << msg;
  }
  // Valid settings pass, and the check solves nothing: an enormous evaluation budget
  // costs no time here.
  const auto t0 = std::chrono::steady_clock::now();
  const auto specs = BuildEstimatorSpecs(parse(
      "\"lls\", \"ceres\", \"ipopt\", \"cmaes\", \"ga\", \"nlopt:GN_ISRES\"",
      "[estimators.lls]\nrank_tol = 1e-6\n[estimators.ceres]\nloss = \"huber\"\nloss_scale = 2.0\n"
      "[estimators.ipopt]\nmu_strategy = \"adaptive\"\n[estimators.cmaes]\ngenerations = 100000000\n"
      "time_budget_s = 1000.0\n[estimators.ga]\ngenerations = 100000000\ntime_budget_s = 1000.0\n"
      "[estimators.\"nlopt:GN_ISRES\"]\npopulation = 20\nmax_evaluations = 2000000000\ntime_budget_s = 1000.0\n"));
  EXPECT_EQ(specs.size(), 6u);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

}  // namespace
}  // namespace gradcomp
