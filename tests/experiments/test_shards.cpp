// gradcomp run --shard I/N and gradcomp merge: the plan covers every trial once and
// balances planned cost; merged shards equal a single-process run; merge refuses
// what cannot be one run, naming the problem, and writes nothing then.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <numeric>
#include <set>

#include "cli_support.hpp"
#include "sqlite_support.hpp"
#include "experiments/tiny_experiment.hpp"
#include "estimators/registry.hpp"
#include "experiments/config/estimator_specs.hpp"
#include "experiments/results/shard.hpp"
#include "experiments/run/shard_plan.hpp"
#include "experiments/run/trial.hpp"
#include "experiments/config/sweep.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::TempDir;
using test::WithoutTiming;

// The harness tests' tiny experiment with three estimators.
const std::string kExperiment = std::string(test::kTinyExperiment) + R"(
[estimators]
names = ["lls", "ga", "ceres"]
[estimators.ga]
generations = 40
)";

const char* kSweep = R"(
[sweep]
"noise.sigma_nT" = [0.0, 1.0]
)";

std::vector<long long> Loads(const std::vector<long long>& cost, const std::vector<int>& shard, int n) {
  std::vector<long long> load(static_cast<std::size_t>(n), 0);
  for (std::size_t i = 0; i < cost.size(); ++i) load[static_cast<std::size_t>(shard[i])] += cost[i];
  return load;
}

TEST(ShardPlan, ParseAcceptsOnlyIOverN) {
  const ShardSpec s = ParseShard("3/8");
  EXPECT_EQ(s.index, 3);
  EXPECT_EQ(s.count, 8);
  EXPECT_EQ(s.Text(), "3/8");
  for (const char* bad : {"0/4", "5/4", "1/0", "a/4", "1/b", "2", "/4", "1/", "-1/4", "1/4/2", " 1/4", "9999999999/1"})
    EXPECT_THROW(ParseShard(bad), InputError) << bad;
}

TEST(ShardPlan, KnownInstanceIsSplitEvenly) {
  // 7+5 = 4+3+2+2+1 = 12: LPT finds the perfect split of this instance.
  const std::vector<long long> cost = {2, 7, 1, 5, 3, 4, 2};
  const auto shard = AssignShards(cost, 2);
  const auto load = Loads(cost, shard, 2);
  EXPECT_EQ(load[0], 12);
  EXPECT_EQ(load[1], 12);
}

TEST(ShardPlan, BalancesCostNotCount) {
  // One trial as costly as ten others: alone on its shard, the ten on the other.
  std::vector<long long> cost(11, 1);
  cost[4] = 10;
  const auto shard = AssignShards(cost, 2);
  const auto load = Loads(cost, shard, 2);
  EXPECT_EQ(load[0], 10);
  EXPECT_EQ(load[1], 10);
  EXPECT_EQ(std::count(shard.begin(), shard.end(), shard[4]), 1);
}

TEST(ShardPlan, EveryTrialOnceAndGreedyBoundHolds) {
  Rng rng(42);
  for (int n = 1; n <= 9; ++n) {
    std::vector<long long> cost(200);
    for (auto& c : cost) c = 1 + static_cast<long long>(rng.Uniform() * 1000.0);
    const auto shard = AssignShards(cost, n);
    ASSERT_EQ(shard.size(), cost.size());
    for (int s : shard) ASSERT_TRUE(s >= 0 && s < n);
    const auto load = Loads(cost, shard, n);
    const long long total = std::accumulate(cost.begin(), cost.end(), 0LL);
    EXPECT_EQ(std::accumulate(load.begin(), load.end(), 0LL), total);
    // Greedy list scheduling: no shard exceeds the mean load by more than one trial.
    const long long biggest = *std::max_element(cost.begin(), cost.end());
    for (long long l : load) EXPECT_LE(static_cast<double>(l), static_cast<double>(total) / n + biggest) << n;
    // Equal costs: counts differ by at most one.
    const auto equal = AssignShards(std::vector<long long>(23, 5), n);
    std::vector<int> count(static_cast<std::size_t>(n), 0);
    for (int s : equal) ++count[static_cast<std::size_t>(s)];
    EXPECT_LE(*std::max_element(count.begin(), count.end()) - *std::min_element(count.begin(), count.end()), 1);
  }
  EXPECT_THROW(AssignShards({1, 2}, 0), std::invalid_argument);
}

TEST(ShardPlan, GaPlanCountsTheEvaluationsTheGaSpends) {
  // The GA's planned cost is its evaluation budget, N + generations x round(gap N)
  // (seed: N 30, gap 0.9), which is what a solve that reaches the limit reports.
  auto ga = DefaultRegistry().Create("ga");
  EstimatorOptions o;
  o.settings.Set("generations", "60");
  const double per_eval = ga->PlannedSeconds(50, o) / (30 + 60 * 27);
  o.settings.Set("generations", "600");
  EXPECT_NEAR(ga->PlannedSeconds(50, o) / per_eval, 30 + 600 * 27, 1e-6);
  o.bounds = Bounds::WideBox();
  o.settings.Set("generations", "60");
  const Scenario sc = ParseExperiment(toml::parse(kExperiment), "e.toml").scenario;
  const Recording rec = ToRecording(Simulate(sc, 50, 3), "plan");
  const CalibrationProblem p(rec, Gradiometer::FromPositions(sc.positions_m), Mode::kReference);
  const EstimatorSummary sum = ga->Solve(p, o);
  ASSERT_EQ(sum.status, SolveStatus::kMaxIterations) << sum.message;
  EXPECT_NEAR(ga->PlannedSeconds(50, o) / per_eval, static_cast<double>(sum.evaluations), 1e-6);
}

TEST(ShardPlan, TrialCostGrowsWithSamplesAndBudgetsAndIsCappedByTheTimeBudget) {
  const ExperimentConfig cfg = ParseExperiment(toml::parse(kExperiment), "e.toml");
  const auto specs = BuildEstimatorSpecs(cfg);
  ExperimentConfig more = cfg;
  more.calibration.samples = 2000;
  EXPECT_GT(PlannedTrialMicros(more, specs), 2 * PlannedTrialMicros(cfg, specs));  // ceres is per sample
  auto bigger = specs;
  bigger[1].options.settings.Set("generations", "40000");  // the GA, 1000x the generations
  EXPECT_GT(PlannedTrialMicros(cfg, bigger), 100 * PlannedTrialMicros(cfg, specs) / 10);
  bigger[1].options.time_budget_s = 0.01;
  EXPECT_LT(PlannedTrialMicros(cfg, bigger), PlannedTrialMicros(cfg, specs) + 2 * 10000);
}

TEST(ShardPlan, ShardsOfASweepPartitionItsTrials) {
  const std::string text = kExperiment + R"(
[sweep]
"calibration.samples" = [20, 5000]
"noise.sigma_nT" = [0.0, 1.0, 2.0]
)";
  const ExperimentConfig cfg = ParseExperiment(toml::parse(text), "e.toml");
  const auto points = ExpandSweep(cfg);
  std::vector<std::vector<EstimatorSpec>> specs;
  for (const auto& p : points) specs.push_back(BuildEstimatorSpecs(p.config));
  const auto all = ShardTrials(points, specs, cfg.repetitions, ShardSpec{});
  ASSERT_EQ(all.size(), 6u * 3u);
  for (int n = 1; n <= 7; ++n) {
    std::multiset<std::pair<long long, long long>> seen;
    for (int i = 1; i <= n; ++i) {
      const auto mine = ShardTrials(points, specs, cfg.repetitions, ShardSpec{i, n});
      EXPECT_TRUE(std::is_sorted(mine.begin(), mine.end()));
      seen.insert(mine.begin(), mine.end());
    }
    const std::vector<std::pair<long long, long long>> merged(seen.begin(), seen.end());
    EXPECT_EQ(merged, all) << n;
  }
  // The 5000-sample points cost more (ceres is per sample): with 2 shards, one shard
  // takes fewer trials than the other, yet the planned loads are within one trial.
  const auto first = ShardTrials(points, specs, cfg.repetitions, ShardSpec{1, 2});
  long long load[2] = {0, 0};
  for (int i = 1; i <= 2; ++i)
    for (const auto& [p, r] : ShardTrials(points, specs, cfg.repetitions, ShardSpec{i, 2}))
      load[i - 1] += PlannedTrialMicros(points[static_cast<std::size_t>(p)].config, specs[static_cast<std::size_t>(p)]);
  const long long big = PlannedTrialMicros(points[3].config, specs[3]);
  EXPECT_LE(std::abs(load[0] - load[1]), big);
  EXPECT_NE(first.size(), all.size() / 2) << "balanced by count, not by cost";
}

// Runs the N shards of e.toml into DIR/sI.
void RunShards(const TempDir& dir, int n, const std::string& prefix = "s") {
  for (int i = 1; i <= n; ++i) {
    const auto r = RunCli(dir.path().string(),
                          fmt::format("run e.toml --shard {}/{} --out {}{} --quiet", i, n, prefix, i));
    ASSERT_EQ(r.status, 0) << r.err;
  }
}

void Sql(const std::string& db_path, const std::string& sql) { test::ExecSql(db_path, sql); }

TEST(MergeCli, MergedShardsEqualASingleProcessRun) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), kExperiment + kSweep);
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "run e.toml --out single --quiet").status, 0);
  RunShards(dir, 4);  // 6 trials over 4 shards
  std::string table;
  const auto r = RunCli(cwd, "merge s3 s1 s4 s2 --out merged", &table);
  ASSERT_EQ(r.status, 0);
  const std::string single = WithoutTiming(test::ReadFile(dir.File("single/trials.csv")));
  EXPECT_EQ(std::count(single.begin(), single.end(), '\n'), 1 + 2 * 3 * 2 * 3);
  EXPECT_EQ(single, WithoutTiming(test::ReadFile(dir.File("merged/trials.csv"))));
  EXPECT_EQ(table, test::ReadFile(dir.File("merged/table.md")));
  EXPECT_TRUE(Contains(table, "6 of 6 trials")) << table;
  const std::string manifest = test::ReadFile(dir.File("merged/manifest.json"));
  EXPECT_TRUE(Contains(manifest, "\"merged_from\"")) << manifest;
  EXPECT_TRUE(Contains(manifest, "\"shard\": \"4/4\"")) << manifest;
  for (const char* f : {"summary.csv", "table.tex"}) EXPECT_TRUE(std::filesystem::exists(dir.File("merged/") + f));
  // The per-sample table (of the first trial) came along: same bars as the single run.
  EXPECT_TRUE(Contains(table, "Per-sample compensation, first trial")) << table;
  EXPECT_EQ(test::ReadFile(dir.File("single/table.md")).substr(table.find("### Per-sample")),
            table.substr(table.find("### Per-sample")));
  // Merging again replaces the earlier merge.
  EXPECT_EQ(RunCli(cwd, "merge s1 s2 s3 s4 --out merged --quiet").status, 0);
  EXPECT_EQ(single, WithoutTiming(test::ReadFile(dir.File("merged/trials.csv"))));
  // A shard is resumable like any run, and knows which shard it is.
  EXPECT_EQ(RunCli(cwd, "run e.toml --shard 2/4 --out s2 --resume --quiet").status, 0);
  const auto wrong = RunCli(cwd, "run e.toml --shard 3/4 --out s2 --resume --quiet");
  EXPECT_EQ(wrong.status, 2);
  EXPECT_TRUE(Contains(wrong.err, "holds shard 2/4, but this is shard 3/4")) << wrong.err;
  const auto unsharded = RunCli(cwd, "run e.toml --out s2 --resume --quiet");
  EXPECT_EQ(unsharded.status, 2);
  EXPECT_TRUE(Contains(unsharded.err, "holds shard 2/4, but this is an unsharded run")) << unsharded.err;
  const auto bad = RunCli(cwd, "run e.toml --shard 5/4 --quiet");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(Contains(bad.err, "--shard '5/4'")) << bad.err;
}

TEST(MergeCli, MoreShardsThanTrialsLeavesSomeEmpty) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), kExperiment);  // 3 trials
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "run e.toml --out single --quiet").status, 0);
  RunShards(dir, 5);
  ASSERT_EQ(RunCli(cwd, "merge s1 s2 s3 s4 s5 --out merged --quiet").status, 0);
  EXPECT_EQ(WithoutTiming(test::ReadFile(dir.File("single/trials.csv"))),
            WithoutTiming(test::ReadFile(dir.File("merged/trials.csv"))));
}

// merge with args in a fresh copy of the four shards; expects exit 2, the message,
// and no merged database.
void ExpectRefused(const TempDir& dir, const std::string& args, const std::string& message) {
  const auto r = RunCli(dir.path().string(), "merge " + args + " --out m --quiet");
  EXPECT_EQ(r.status, 2) << args;
  EXPECT_TRUE(Contains(r.err, message)) << args << "\n" << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("m/results.sqlite"))) << args;
}

TEST(MergeCli, RefusesWhatIsNotOneCompleteSplit) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), kExperiment + kSweep);
  const std::string cwd = dir.path().string();
  RunShards(dir, 3);
  ASSERT_EQ(RunCli(cwd, "run e.toml --shard 1/3 --out dup1 --quiet").status, 0);
  ASSERT_EQ(RunCli(cwd, "run e.toml --shard 1/2 --out half1 --quiet").status, 0);
  ASSERT_EQ(RunCli(cwd, "run e.toml --out whole --quiet").status, 0);
  {
    std::string text = kExperiment + kSweep;
    text.replace(text.find("seed = 7"), 8, "seed = 8");
    test::WriteFile(dir.File("other.toml"), text);
  }
  ASSERT_EQ(RunCli(cwd, "run other.toml --shard 3/3 --out other3 --quiet").status, 0);

  ExpectRefused(dir, "s1 s2", "shard(s) missing: 3/3");
  ExpectRefused(dir, "s1 s2 s3 dup1", "shard 1/3 given 2 times: s1, dup1");
  ExpectRefused(dir, "s1 s2 s3 s2", "s2: given twice");
  ExpectRefused(dir, "s1 s2 other3", "other3: a shard of a different experiment than s1");
  ExpectRefused(dir, "s1 s2 s3 half1", "half1: shard 1/2 of a split into 2, but s1 is shard 1/3 of 3");
  ExpectRefused(dir, "s1 s2 s3 whole", "whole: holds a run without --shard");
  ExpectRefused(dir, "s1 s2 s3 nowhere", "nowhere: no run database (results.sqlite) here");

  // A shard made by another version.
  std::filesystem::copy(dir.File("s2"), dir.File("v2"));
  Sql(dir.File("v2/results.sqlite"), "UPDATE meta SET value = '0.0.1' WHERE key = 'version'");
  ExpectRefused(dir, "s1 v2 s3", "v2: made by gradcomp 0.0.1");
  // A shard that did not finish (a trial's done mark removed, as after SIGKILL).
  std::filesystem::copy(dir.File("s3"), dir.File("cut3"));
  Sql(dir.File("cut3/results.sqlite"), "DELETE FROM done WHERE rowid = (SELECT min(rowid) FROM done)");
  ExpectRefused(dir, "s1 s2 cut3", "cut3 (shard 3/3): 1 of 2 trials not done");
  ExpectRefused(dir, "s1 s2 cut3", "--shard 3/3 --out cut3 --resume");
  // The output holds a run that is not a merge: left alone.
  const auto onto = RunCli(cwd, "merge s1 s2 s3 --out whole --quiet");
  EXPECT_EQ(onto.status, 2);
  EXPECT_TRUE(Contains(onto.err, "whole: holds a run that is not a merge")) << onto.err;
  EXPECT_EQ(RunCli(cwd, "run e.toml --out whole --resume --quiet").status, 0);  // still intact
  // After all that, the complete split merges.
  EXPECT_EQ(RunCli(cwd, "merge s1 s2 s3 --out m --quiet").status, 0);
  EXPECT_EQ(WithoutTiming(test::ReadFile(dir.File("whole/trials.csv"))),
            WithoutTiming(test::ReadFile(dir.File("m/trials.csv"))));
}

}  // namespace
}  // namespace gradcomp
