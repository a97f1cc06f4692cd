// `gradcomp arrays --experiment`: the arrays study end to end on a tiny file (the table
// and files it writes, the exact cases against what the model says on paper) and bad
// study files refused with exit 2, naming file and key, and nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli_support.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/flight_import.hpp"
#include "test_support.hpp"
#include "tiny_experiment.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::RunCliBoth;

using test::kTinyStudy;

// summary.csv as maps from column name to value, one per row.
std::vector<std::map<std::string, std::string>> ReadRows(const std::string& path) {
  std::istringstream in(test::ReadFile(path));
  std::string line;
  std::getline(in, line);
  // Quoted fields (a solver's message) may hold commas.
  const std::vector<std::string> names = SplitCsvLine(line, ',', path, 1);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> fields = SplitCsvLine(line, ',', path, rows.size() + 2);
    EXPECT_EQ(fields.size(), names.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t c = 0; c < fields.size() && c < names.size(); ++c) row[names[c]] = fields[c];
    rows.push_back(row);
  }
  return rows;
}

TEST(ArrayStudyCli, TinyStudyWritesItsTablesAndTheExactCasesAreExact) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("tiny.toml"), kTinyStudy);
  std::string out;
  ASSERT_EQ(RunCli(cwd, "arrays --experiment tiny.toml --out res --recordings recs", &out).status, 0) << out;
  // The calibration recordings, N-sensor files every reader takes with min_sensors = N.
  ReadOptions two;
  two.min_sensors = 2;
  const Recording pair = ReadRecording(dir.File("recs/axial_0nT.h5"), two);
  EXPECT_EQ(pair.sensors, 2);
  EXPECT_EQ(pair.rows, 60u);
  EXPECT_TRUE(pair.has_gref);
  EXPECT_EQ(ReadRecording(dir.File("recs/trirectangular_0nT.h5")).sensors, 4);
  EXPECT_TRUE(Contains(out, "| trirectangular | 4 |")) << out;
  EXPECT_TRUE(Contains(out, "| axial | 2 | Gxx Gyx Gzx | Gxy Gxz | constraint | 0 of 12 |")) << out;
  for (const char* f : {"summary.csv", "geometries.csv", "arrays.md"})
    EXPECT_TRUE(std::filesystem::exists(dir.File(std::string("res/") + f))) << f;
  const auto rows = ReadRows(dir.File("res/summary.csv"));
  ASSERT_EQ(rows.size(), 2u * 2u * 2u);  // geometries x modes x estimators
  for (const auto& r : rows) {
    const double achievable = std::stod(r.at("achievable_tensor_pct")), reached = std::stod(r.at("reached_tensor_pct"));
    if (r.at("mode") == "reference") {
      // Every coefficient identified, the model exact, no noise: all compensated.
      EXPECT_EQ(r.at("rank"), r.at("unknowns"));
      EXPECT_GT(reached, 99.9999) << r.at("geometry") << " " << r.at("estimator");
      EXPECT_NEAR(achievable, 100.0, 1e-6);
    } else if (r.at("geometry") == "axial") {
      EXPECT_EQ(r.at("status"), "no-equations");
      EXPECT_EQ(r.at("rank"), "0");
      EXPECT_NEAR(reached, 0.0, 1e-9);  // nothing estimated, nothing removed
    } else {
      // The seed's 16 of 36; lls is the minimum-norm estimate, the achievable one.
      EXPECT_EQ(r.at("rank"), "16");
      EXPECT_EQ(r.at("equations_per_sample"), "4");
      if (r.at("estimator") == "lls") {
        EXPECT_NEAR(reached, achievable, 1e-3);
      }
      EXPECT_LT(achievable, 99.0);  // the constraint mode cannot see everything
    }
  }
  EXPECT_TRUE(Contains(test::ReadFile(dir.File("res/geometries.csv")), "axial,2,1,Gxx Gyx Gzx,Gxy Gxz,Gyy - Gzz; Gyz + Gzy,"));
}

// The columns of a compensated CSV, by name.
std::map<std::string, std::vector<double>> ReadColumns(const std::string& path) {
  std::istringstream in(test::ReadFile(path));
  std::string line;
  do std::getline(in, line);
  while (!line.empty() && line[0] == '#');
  std::vector<std::string> names;
  std::stringstream h(line);
  for (std::string n; std::getline(h, n, ',');) names.push_back(n);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::stringstream l(line);
    std::size_t c = 0;
    for (std::string v; std::getline(l, v, ',');) cols[names.at(c++)].push_back(std::stod(v));
  }
  return cols;
}

TEST(ArrayStudyCli, CalibrateAndCompensateAnEightSensorRecording) {
  // The study's cube recording (0.1 nT) through calibrate and compensate with model
  // array-coefficients: the compensated fitted tensor against the truth gtrue_* (the
  // analytic tensor at the centroid), and the constraint mode's rank.
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  std::string study = kTinyStudy;
  study.replace(study.find("noise_nT = [0.0]"), 16, "noise_nT = [0.1]");
  study.replace(study.find("layout = \"trirectangular\""), 25, "layout = \"cube\"");
  study += "[[target]]\nposition_m = [0.0, 0.0, 20.0]\nmoment_Am2 = [20000.0, 10000.0, 50000.0]\n";
  test::WriteFile(dir.File("cube.toml"), study);
  ASSERT_EQ(RunCli(cwd, "arrays --experiment cube.toml --out res --recordings recs").status, 0);
  std::string out;
  ASSERT_EQ(RunCli(cwd, "calibrate recs/cube_0.1nT.h5 --model array-coefficients --set layout=cube --set mode=reference "
                        "--estimator lls --out ref.json", &out).status, 0) << out;
  EXPECT_TRUE(Contains(out, "rank 84 of 84")) << out;
  ASSERT_EQ(RunCli(cwd, "compensate recs/cube_0.1nT.h5 --coeffs ref.json --out comp.csv", &out).status, 0) << out;
  const auto cols = ReadColumns(dir.File("comp.csv"));
  ASSERT_EQ(cols.at("b8z").size(), 60u);
  double after = 0, before = 0;
  for (const char* c : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"})
    for (std::size_t r = 0; r < 60; ++r) {
      const double truth = cols.at(std::string("gtrue_") + c)[r];
      after += std::pow(cols.at(std::string("g") + c)[r] - truth, 2);
      before += std::pow(cols.at(std::string("gm_") + c)[r] - truth, 2);
    }
  EXPECT_LT(std::sqrt(after / before), 0.02) << after << " " << before;
  // Constraint mode: 16 equations per sample (12 redundancy, 4 symmetry and trace) x 4.
  ASSERT_EQ(RunCli(cwd, "calibrate recs/cube_0.1nT.h5 --model array-coefficients --set layout=cube --estimator lls "
                        "--out con.json", &out).status, 0) << out;
  EXPECT_TRUE(Contains(out, "rank 64 of 84")) << out;
  // A recording with fewer sensors than the model's array, or an unknown layout: refused.
  auto r = RunCliBoth(cwd, "calibrate recs/axial_0.1nT.h5 --model array-coefficients --set layout=cube --estimator lls "
                           "--out x.json", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "missing column(s) b3x")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.json")));
  r = RunCliBoth(cwd, "calibrate recs/cube_0.1nT.h5 --model array-coefficients --set layout=hexagon --estimator lls "
                      "--out x.json", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "layout")) << r.err;
  r = RunCliBoth(cwd, "calibrate recs/cube_0.1nT.h5 --model array-coefficients --set layout=cube --mode reference "
                      "--estimator lls --out x.json", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--set mode=constraint|reference")) << r.err;
}

// The seed's experiment cut to one repetition, lls and ceres, no bounds, 1 nT of noise,
// with model `model` (and its settings).
std::string SeedExperimentWith(const std::string& model_lines) {
  std::string exp = test::ReadFile(std::string(GRADCOMP_SOURCE_DIR) + "/experiments/lv2013.toml");
  exp = exp.substr(0, exp.find("[estimators]")) + "[estimators]\nnames = [\"lls\", \"ceres\"]\n";
  exp.replace(exp.find("repetitions = 20"), 16, "repetitions = 1");
  exp.replace(exp.find("sigma_nT = 0.0"), 14, "sigma_nT = 1.0");
  exp.replace(exp.find("bounds = \"paper\"\n"), 17, "bounds = \"none\"\n" + model_lines);
  return exp;
}

TEST(ArrayStudyCli, HarnessRunsArrayCoefficientsOnTheSeedsVehicle) {
  // On the seed's four-sensor array the per-baseline coefficients are the seed's 36 (the
  // model's TrueParameters): the harness runs the model in each trial's mode, and what
  // each mode identifies is what it identifies of the coefficients model (the same
  // equations, whitened: the same row space), so rank and achievable compensation agree.
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("arr.toml"),
                  SeedExperimentWith("model = \"array-coefficients\"\n[calibration.model_settings]\n"
                                     "layout = \"trirectangular\"\nbaseline_m = 1.0\n"));
  test::WriteFile(dir.File("coef.toml"), SeedExperimentWith(""));
  std::string out;
  ASSERT_EQ(RunCli(cwd, "run arr.toml --out arr --quiet", &out).status, 0) << out;
  ASSERT_EQ(RunCli(cwd, "run coef.toml --out coef --quiet", &out).status, 0) << out;
  const auto arr = ReadRows(dir.File("arr/trials.csv")), coef = ReadRows(dir.File("coef/trials.csv"));
  ASSERT_EQ(arr.size(), 4u);  // 2 modes x 2 estimators
  ASSERT_EQ(coef.size(), arr.size());
  for (std::size_t i = 0; i < arr.size(); ++i) {
    const auto& a = arr[i];
    const auto& c = coef[i];
    ASSERT_EQ(a.at("mode"), c.at("mode"));
    EXPECT_EQ(a.at("status"), "converged") << a.at("message");
    EXPECT_EQ(a.at("rank"), a.at("mode") == "constraint" ? "16" : "36");
    EXPECT_EQ(a.at("rank"), c.at("rank"));
    EXPECT_NEAR(std::stod(a.at("achievable_comp_percent")), std::stod(c.at("achievable_comp_percent")), 1e-6);
    // The same estimate as well: every residual has the regressors [B_1', 1] (seed eq.
    // 14), I kron Phi, and least squares with the same regressors in every equation is
    // the same under any weighting of the equations (Zellner 1962); in the constraint
    // mode the weighting acts on L, whose row space it keeps.
    EXPECT_NEAR(std::stod(a.at("comp_percent")), std::stod(c.at("comp_percent")), a.at("estimator") == "lls" ? 1e-8 : 1e-5)
        << a.at("mode") << " " << a.at("estimator");
    EXPECT_GT(std::stod(a.at("comp_percent")), a.at("mode") == "reference" ? 90.0 : 30.0);
    EXPECT_TRUE(std::isfinite(std::stod(a.at("loc_after_m")))) << a.at("estimator");
  }
  // Refused, naming the key: another array, other baselines, a mode of no baseline.
  for (const auto& [lines, says] : std::vector<std::pair<std::string, std::string>>{
           {"model = \"array-coefficients\"\n[calibration.model_settings]\nlayout = \"cube\"\n",
            "the experiment simulates the four-sensor vehicle"},
           {"model = \"array-coefficients\"\n[calibration.model_settings]\nbaseline_m = 0.5\n",
            "set its layout and baseline_m to the experiment's array"},
           {"model = \"array-coefficients\"\n[calibration.model_settings]\nmode = \"reference\"\n",
            "the trials' modes come from calibration.mode"}}) {
    test::WriteFile(dir.File("bad.toml"), SeedExperimentWith(lines));
    const auto r = RunCliBoth(cwd, "run bad.toml --out bad --dry-run", &out);
    EXPECT_EQ(r.status, 2) << lines;
    EXPECT_TRUE(Contains(r.err, says)) << r.err;
  }
  std::string scalar = SeedExperimentWith("model = \"array-coefficients\"\n");
  const std::string modes = "mode = [\"constraint\", \"reference\"]";
  scalar.replace(scalar.find(modes), modes.size(), "mode = [\"scalar\"]");
  test::WriteFile(dir.File("bad.toml"), scalar);
  const auto r = RunCliBoth(cwd, "run bad.toml --out bad --dry-run", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "\"constraint\" or \"reference\" for model 'array-coefficients'")) << r.err;
}

TEST(ArrayStudyCli, SimulateWritesTheRecordingTheStudyCalibratesOn) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("tiny.toml"), kTinyStudy);
  ASSERT_EQ(RunCli(cwd, "arrays --experiment tiny.toml --out res --recordings recs").status, 0);
  std::string out;
  ASSERT_EQ(RunCli(cwd, "simulate tiny.toml --geometry axial --out axial.csv", &out).status, 0) << out;
  EXPECT_TRUE(Contains(out, "60 samples of the axial array (2 sensors, b1x..b2z), noise sigma 0 nT, seed 3")) << out;
  EXPECT_TRUE(Contains(out, "--set layout=axial --set baseline_m=1")) << out;
  ASSERT_EQ(RunCli(cwd, "simulate tiny.toml --geometry 1 --samples 20 --out tri.h5", &out).status, 0) << out;
  // The same rows as the study's own recordings, bit for bit, from the CSV and the HDF5.
  ReadOptions two;
  two.min_sensors = 2;
  const Recording study_axial = ReadRecording(dir.File("recs/axial_0nT.h5"), two);
  const Recording axial = ReadRecording(dir.File("axial.csv"), two);
  EXPECT_EQ(axial.sensors, 2);
  // Every reading (rows padded to four sensors with NaN: compared per sensor).
  const auto same_readings = [](const Recording& a, const Recording& b, std::size_t rows) {
    for (std::size_t s = 0; s < rows; ++s)
      for (int i = 0; i < a.sensors; ++i)
        if (a.B(s, i) != b.B(s, i)) return false;
    return a.sensors == b.sensors;
  };
  ASSERT_EQ(axial.rows, study_axial.rows);
  EXPECT_TRUE(same_readings(axial, study_axial, axial.rows));
  EXPECT_EQ(axial.gref, study_axial.gref);
  EXPECT_EQ(axial.gtrue, study_axial.gtrue);
  EXPECT_EQ(axial.attitude, study_axial.attitude);
  const Recording study_tri = ReadRecording(dir.File("recs/trirectangular_0nT.h5"));
  const Recording tri = ReadRecording(dir.File("tri.h5"));
  ASSERT_EQ(tri.rows, 20u);
  EXPECT_TRUE(same_readings(tri, study_tri, 20));
  // The reference mode is exact on it (no target, a uniform field): the calibration
  // recovers all 12 coefficients of the pair.
  ASSERT_EQ(RunCli(cwd, "calibrate axial.csv --model array-coefficients --set layout=axial --set mode=reference "
                        "--estimator lls --out axial.json", &out).status, 0) << out;
  EXPECT_TRUE(Contains(out, "rank 12 of 12")) << out;
  // Which geometry and noise must be said when the study lists several; an experiment
  // file takes neither option.
  auto r = RunCliBoth(cwd, "simulate tiny.toml --out x.csv", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "pick one with --geometry N or NAME (1 trirectangular, 2 axial)")) << r.err;
  r = RunCliBoth(cwd, "simulate tiny.toml --geometry cube --out x.csv", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--geometry cube: none of the 2 geometries")) << r.err;
  r = RunCliBoth(cwd, "simulate tiny.toml --geometry 2 --noise-nT -1 --out x.csv", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--noise-nT")) << r.err;
  r = RunCliBoth(cwd, "simulate " + std::string(GRADCOMP_SOURCE_DIR) + "/experiments/lv2013.toml --geometry 2 --out x.csv",
                 &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--geometry is for an arrays study file")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.csv")));
}

TEST(ArrayStudyCli, BadStudyFilesExit2NamingTheKeyAndWriteNothing) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const std::string tiny = kTinyStudy;
  const auto expect_refused = [&](const std::string& text, const std::string& args, const std::string& needle) {
    test::WriteFile(dir.File("bad.toml"), text);
    std::string out;
    const auto r = RunCliBoth(cwd, args, &out);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, needle)) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.File("res"))) << args;
  };
  const std::string run = "arrays --experiment bad.toml --out res";
  std::string t = tiny;
  expect_refused(t.replace(t.find("layout = \"axial\""), 16, "layout = \"axial\"\nbaseline = 2"), run,
                 "bad.toml:10: unknown key 'geometry[1].baseline'");
  t = tiny;
  expect_refused(t.replace(t.find("[-2.5, 0.2, 0.3]"), 16, "[-0.2, -0.25, -0.25]"), run, "from sensor");
  t = tiny;
  expect_refused(t.replace(t.find("noise_nT = [0.0]"), 16, "noise_nT = [-1.0]"), run, "bad.toml:5: noise_nT");
  t = tiny;
  expect_refused(t.replace(t.find("names = [\"lls\", \"ceres\"]"), 24, "names = [\"lls\", \"simplex\"]"), run,
                 "unknown estimator 'simplex'");
  expect_refused(tiny, "arrays --experiment bad.toml", "--out DIR is required");
  expect_refused(tiny, "arrays --experiment bad.toml --out res --layout cube", "--layout: not with --experiment");
  t = tiny;
  expect_refused(t.replace(t.find("[[geometry]]\nlayout = \"trirectangular\""), 38,
                           "[[geometry]]\npositions_m = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]\ndimension = 3"),
                 run, "degenerate array geometry");
  // The study's own file is never an output.
  test::WriteFile(dir.File("arrays.md"), tiny);
  const auto r = RunCliBoth(cwd, "arrays --experiment arrays.md --out .", nullptr);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "the study file")) << r.err;
  EXPECT_EQ(test::ReadFile(dir.File("arrays.md")), tiny);
}

}  // namespace
}  // namespace gradcomp
