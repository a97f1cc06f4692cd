// gradcomp run: sweep expansion, reproducibility across runs and thread counts, and a
// run killed with SIGKILL then resumed.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "cli_support.hpp"
#include "experiments/tiny_experiment.hpp"
#include "experiments/config/sweep.hpp"
#include "test_support.hpp"

extern char** environ;

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::TempDir;
using test::WithoutTiming;

const char* const kBase = test::kTinyExperiment;

ExperimentConfig Parse(const std::string& extra) {
  return ParseExperiment(toml::parse(std::string(kBase) + extra), "tiny.toml");
}

TEST(Sweep, CartesianProductOverDottedKeys) {
  const auto cfg = Parse(R"(
[sweep]
"noise.sigma_nT" = [0.0, 1.0, 2.0]
"calibration.samples" = [10, 40]
"trajectory.spread_m" = [1.0]
)");
  const auto points = ExpandSweep(cfg);
  ASSERT_EQ(points.size(), 6u);
  // Keys sorted by name; the last varies fastest.
  EXPECT_EQ(points[0].keys, (std::vector<std::string>{"calibration.samples", "noise.sigma_nT", "trajectory.spread_m"}));
  EXPECT_EQ(points[1].config.scenario.noise.sigma_nT, 1.0);
  EXPECT_EQ(points[1].config.calibration.samples, 10);
  EXPECT_EQ(points[3].config.calibration.samples, 40);
  EXPECT_EQ(points[5].config.scenario.noise.sigma_nT, 2.0);
  for (const auto& p : points) EXPECT_EQ(p.config.scenario.trajectory.spread_m, 1.0);
  EXPECT_EQ(points[4].values, (std::vector<std::string>{"40", "1", "1"}));
  // No sweep: one point, the file as it is.
  EXPECT_EQ(ExpandSweep(Parse("")).size(), 1u);
}

TEST(Sweep, DottedKeysReachNestedTablesAndEstimatorOptions) {
  const auto cfg = Parse(R"(
[estimators]
names = ["ga"]
[sweep]
"estimators.ga.generations" = [10, 20]
"background.inclination_deg" = [30.0]
)");
  const auto points = ExpandSweep(cfg);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0].config.scenario.background.inclination_deg, 30.0);  // table created by the sweep
  EXPECT_EQ(points[1].config.estimators.options.at("ga")["generations"].value<long long>(), 20);
}

TEST(Sweep, UnknownKeyOrBadValuesNameTheKey) {
  auto msg = test::InputErrorMessage([] { ExpandSweep(Parse("[sweep]\n\"noise.sigmaa\" = [1.0]\n")); });
  EXPECT_TRUE(Contains(msg, "noise.sigmaa")) << msg;
  msg = test::InputErrorMessage([] { ExpandSweep(Parse("[sweep]\n\"noise.sigma_nT\" = [-1.0]\n")); });
  EXPECT_TRUE(Contains(msg, "sigma_nT")) << msg;
  msg = test::InputErrorMessage([] { ExpandSweep(Parse("[sweep]\n\"noise.sigma_nT\" = []\n")); });
  EXPECT_TRUE(Contains(msg, "non-empty")) << msg;
  msg = test::InputErrorMessage([] { ExpandSweep(Parse("[sweep]\n\"noise\" = [1]\n")); });
  EXPECT_TRUE(Contains(msg, "noise")) << msg;
}

TEST(RunCli, UnknownSweepKeyExitsTwoNamingIt) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + "[sweep]\n\"noise.sigmaa\" = [1.0]\n");
  const auto r = RunCli(dir.path().string(), "run e.toml --out out --quiet");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "noise.sigmaa")) << r.err;
}

const char* kEstimators = R"(
[estimators]
names = ["lls", "ga", "nlopt:GN_ESCH", "ceres"]
[estimators.ga]
generations = 100
[estimators."nlopt:GN_ESCH"]
max_evaluations = 3000
[sweep]
"noise.sigma_nT" = [0.0, 1.0]
)";

TEST(RunCli, SameResultsTwiceAndWithOneOrTwoThreads) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + kEstimators);
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "run e.toml --out a --threads 1 --quiet").status, 0);
  ASSERT_EQ(RunCli(cwd, "run e.toml --out b --threads 1 --quiet").status, 0);
  ASSERT_EQ(RunCli(cwd, "run e.toml --out c --threads 2 --quiet").status, 0);
  const std::string a = WithoutTiming(test::ReadFile(dir.File("a/trials.csv")));
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 2 * 3 * 2 * 4);  // header + points x reps x modes x estimators
  EXPECT_EQ(a, WithoutTiming(test::ReadFile(dir.File("b/trials.csv"))));
  EXPECT_EQ(a, WithoutTiming(test::ReadFile(dir.File("c/trials.csv"))));
  for (const char* f : {"summary.csv", "manifest.json", "table.md", "table.tex", "results.sqlite"})
    EXPECT_TRUE(std::filesystem::exists(dir.File(std::string("a/") + f))) << f;
  EXPECT_TRUE(Contains(test::ReadFile(dir.File("a/table.tex")), "\\toprule"));
  // A second run into the same directory without --resume refuses.
  const auto again = RunCli(cwd, "run e.toml --out a --quiet");
  EXPECT_EQ(again.status, 2);
  EXPECT_TRUE(Contains(again.err, "--resume")) << again.err;
  // table prints the stored table again.
  std::string md;
  ASSERT_EQ(RunCli(cwd, "table a --format markdown", &md).status, 0);
  EXPECT_EQ(md, test::ReadFile(dir.File("a/table.md")));
}

TEST(RunCli, EstimatorOutOfBudgetIsRecordedAndTheRunGoesOn) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + R"(
[estimators]
names = ["lls", "ga"]
[estimators.ga]
generations = 100000000
time_budget_s = 0.05
)");
  ASSERT_EQ(RunCli(dir.path().string(), "run e.toml --out out --quiet").status, 0);
  const std::string csv = test::ReadFile(dir.File("out/trials.csv"));
  EXPECT_TRUE(Contains(csv, ",ga,constraint,20,time_budget,")) << csv;
  EXPECT_TRUE(Contains(csv, ",lls,reference,20,converged,")) << csv;
}

TEST(RunCli, BadEstimatorSettingIsRejectedBeforeTheRun) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + "[estimators]\nnames = [\"ga\"]\n[estimators.ga]\npopulation = 1\n");
  const auto r = RunCli(dir.path().string(), "run e.toml --out out --quiet");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "population")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("out")));
}

long long DoneTrials(const std::string& db_path) {
  sqlite3* db = nullptr;
  long long n = 0;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 1000);
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM done", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      n = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return n;
}

const char* kSlow = R"(
[estimators]
names = ["lls", "ga"]
[estimators.ga]
generations = 4000
[sweep]
"noise.sigma_nT" = [0.0, 1.0, 2.0]
)";

// Starts `gradcomp run e.toml --out OUT --threads 1 --quiet` and returns its pid once
// at least `trials` trials are committed (or the run ended).
pid_t StartAndWait(const TempDir& dir, const std::string& out, long long trials, long long* done) {
  std::vector<std::string> args = {test::kExe, "run", dir.File("e.toml"), "--out", out, "--threads", "1", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, test::kExe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    *done = DoneTrials(out + "/results.sqlite");
    if (*done >= trials) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pid;
}

class Interrupted : public ::testing::TestWithParam<int> {};

TEST_P(Interrupted, RunResumesToTheSameTrials) {
  const int sig = GetParam();
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + kSlow);
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "run e.toml --out whole --threads 2 --quiet").status, 0);

  const std::string out = dir.File("cut");
  long long done = 0;
  const pid_t pid = StartAndWait(dir, out, 2, &done);
  ASSERT_GT(pid, 0);
  ASSERT_EQ(kill(pid, sig), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_GE(done, 2);
  const long long kept = DoneTrials(out + "/results.sqlite");
  EXPECT_GE(kept, done);
  EXPECT_LT(kept, 9) << "the run finished before it could be interrupted";
  if (sig == SIGKILL) {
    EXPECT_TRUE(WIFSIGNALED(status));
  } else {
    // A clean stop: exit status 128 + signal, the trials so far in trials.csv.
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
    const std::string csv = test::ReadFile(out + "/trials.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + kept * 2 * 2);
  }
  ASSERT_EQ(RunCli(cwd, "run e.toml --out cut --resume --threads 2 --quiet").status, 0);
  EXPECT_EQ(DoneTrials(out + "/results.sqlite"), 9);
  EXPECT_EQ(WithoutTiming(test::ReadFile(dir.File("whole/trials.csv"))),
            WithoutTiming(test::ReadFile(dir.File("cut/trials.csv"))));
}

INSTANTIATE_TEST_SUITE_P(Signals, Interrupted, ::testing::Values(SIGKILL, SIGINT, SIGTERM),
                         [](const auto& tp) { return "signal" + std::to_string(tp.param); });

TEST(RunCli, SecondRunOnTheSameDirectoryRefuses) {
  TempDir dir;
  test::WriteFile(dir.File("e.toml"), std::string(kBase) + kSlow);
  long long done = 0;
  const pid_t pid = StartAndWait(dir, dir.File("out"), 1, &done);
  ASSERT_GT(pid, 0);
  const auto second = RunCli(dir.path().string(), "run e.toml --out out --resume --quiet");
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_EQ(second.status, 2);
  EXPECT_TRUE(Contains(second.err, "another gradcomp process is using this output directory")) << second.err;
}

}  // namespace
}  // namespace gradcomp
