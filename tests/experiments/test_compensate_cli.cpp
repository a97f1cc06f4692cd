// compensate and the array: a recording and a coefficients file know their array, a
// mismatch is refused, figures against gref_* are printed, comment lines are kept, and
// the coefficients file records its calibration rows.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "cli_support.hpp"
#include "experiments/config/config.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/hdf5_file.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::RunCliBoth;

using test::kLv;

// The '#' lines at the top of a CSV text.
std::vector<std::string> CommentLines(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line) && !line.empty() && line[0] == '#') out.push_back(line);
  return out;
}

class CompensateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(RunCli(Cwd(), "simulate " + kLv + " --out rec.csv").status, 0);
    // A 2 m array: the same layout at twice the baseline.
    test::WriteFile(dir.File("wide.toml"), "[array]\nlayout = \"trirectangular\"\nbaseline_m = 2.0\n");
  }
  std::string Cwd() const { return dir.path().string(); }
  test::TempDir dir;
};

TEST_F(CompensateCli, RecordingKnowsItsArray) {
  const ExperimentConfig cfg = LoadExperiment(test::kSourceDir + "/experiments/lv2013.toml");
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  ASSERT_TRUE(rec.has_array);
  EXPECT_EQ(ArrayDistance(*FourSensorArray(rec), cfg.scenario.positions_m), 0.0);
  ASSERT_EQ(rec.comments.size(), 2u);
  EXPECT_TRUE(Contains(rec.comments[1], "# array positions_m = [[0, 0, 0], [1, 0, 0]"));
}

TEST_F(CompensateCli, CoefficientsRecordTheirRowsAndCompensationReportsAgainstGref) {
  std::string out;
  ASSERT_EQ(RunCli(Cwd(),
                   "calibrate rec.csv --array " + kLv +
                       " --mode reference --estimator lls --first 10 --samples 50 --out c.json",
                   &out)
                .status,
            0);
  const CoefficientsFile c = ReadCoefficients(dir.File("c.json"));
  EXPECT_EQ(c.first, 10);
  EXPECT_EQ(c.samples, 50);

  const auto r = RunCliBoth(Cwd(), "compensate rec.csv --coeffs c.json --array " + kLv + " --out comp.csv", &out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(Contains(r.err, "worse")) << r.err;
  // Noise-free lv2013: the true coefficients remove the interference up to rounding,
  // so "after" is orders of magnitude below "before".
  double before = 0, after = 0;
  const auto at = out.find("before, mean");
  ASSERT_NE(at, std::string::npos) << out;
  ASSERT_EQ(std::sscanf(out.c_str() + out.find("||G_m - G_ref||_2"), "||G_m - G_ref||_2 %lf", &before), 1) << out;
  ASSERT_EQ(std::sscanf(out.c_str() + out.find("||G^ - G_ref||_2"), "||G^ - G_ref||_2 %lf", &after), 1) << out;
  EXPECT_GT(before, 1.0);
  EXPECT_LT(after, 1e-3 * before);
  // Every comment line of the recording is kept, in order, before the header.
  EXPECT_EQ(CommentLines(test::ReadFile(dir.File("comp.csv"))), CommentLines(test::ReadFile(dir.File("rec.csv"))));

  // Coefficients far from the vehicle's: compensation makes it worse, and says so.
  nlohmann::json j = nlohmann::json::parse(test::ReadFile(dir.File("c.json")));
  for (auto& row : j["k"])
    for (auto& v : row) v = 0.05;
  test::WriteFile(dir.File("bad.json"), j.dump());
  const auto w = RunCliBoth(Cwd(), "compensate rec.csv --coeffs bad.json --out bad.csv", &out);
  EXPECT_EQ(w.status, 0) << w.err;
  EXPECT_TRUE(Contains(w.err, "gradcomp: warning: compensation made rec.csv worse")) << w.err;
}

TEST_F(CompensateCli, ArrayMismatchIsRefusedNamingBoth) {
  ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --array " + kLv + " --mode reference --estimator lls --out c.json").status,
            0);
  // --array of another array than the coefficients'.
  auto r = RunCli(Cwd(), "compensate rec.csv --coeffs c.json --array wide.toml --out comp.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "gradcomp: error: array mismatch: --array wide.toml")) << r.err;
  EXPECT_TRUE(Contains(r.err, "--coeffs c.json")) << r.err;
  EXPECT_TRUE(Contains(r.err, "[2, 0, 0]")) << r.err;
  // A recording whose comment names another array.
  std::string text = test::ReadFile(dir.File("rec.csv"));
  const std::string from = "[1, 0, 0], [0, 1, 0], [0, 0, 1]]", to = "[2, 0, 0], [0, 2, 0], [0, 0, 2]]";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), to);
  test::WriteFile(dir.File("wide.csv"), text);
  r = RunCli(Cwd(), "compensate wide.csv --coeffs c.json --out comp.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "the recording wide.csv ('# array positions_m' comment)")) << r.err;
  EXPECT_TRUE(Contains(r.err, "--coeffs c.json")) << r.err;
  // calibrate refuses an --array other than the recording's.
  r = RunCli(Cwd(), "calibrate rec.csv --array wide.toml --mode reference --estimator lls --out d.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "array mismatch: --array wide.toml")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("comp.csv")));
  EXPECT_FALSE(std::filesystem::exists(dir.File("d.json")));
  // An array comment of another number of sensors is an array mismatch; a malformed one
  // is bad input naming the line.
  text = test::ReadFile(dir.File("rec.csv"));
  text.replace(text.find(from), from.size(), "[1, 0, 0]]");
  test::WriteFile(dir.File("short.csv"), text);
  r = RunCli(Cwd(), "compensate short.csv --coeffs c.json --out comp.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "('# array positions_m' comment) has 2 sensors")) << r.err;
  text.replace(text.find("[1, 0, 0]]"), 10, "[1, 0]]");
  test::WriteFile(dir.File("short.csv"), text);
  r = RunCli(Cwd(), "compensate short.csv --coeffs c.json --out comp.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "short.csv: line 2")) << r.err;
  EXPECT_TRUE(Contains(r.err, "5 numbers instead of 3 per sensor")) << r.err;
}

// An HDF5 --out: the input's columns as read, then the 18 tensor columns with the
// values the CSV output prints (shortest round trip: the same doubles), and the
// reference-mode compensation of a noise-free recording is its gref_* (the truth of the
// simulation) to rounding; a model with its own columns refuses it.
TEST_F(CompensateCli, Hdf5OutputHoldsTheRecordingAndTheTensors) {
  ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --array " + kLv + " --mode reference --estimator lls --out c.json").status,
            0);
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs c.json --out comp.csv").status, 0);
  std::string out;
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs c.json --out comp.h5", &out).status, 0);
  EXPECT_TRUE(Contains(out, "wrote comp.h5")) << out;
  const Recording in = ReadRecordingCsv(dir.File("rec.csv"));
  const Recording csv = ReadRecordingCsv(dir.File("comp.csv"), [] {
    ReadOptions o;
    o.keep_lines = true;
    return o;
  }());
  const Hdf5RecordingFile h5(dir.File("comp.h5"));
  ASSERT_EQ(h5.rows(), in.rows);
  const std::vector<std::string>& names = h5.names();
  ASSERT_GE(names.size(), 18u);
  EXPECT_EQ(names[names.size() - 18], "gxx");
  EXPECT_EQ(names.back(), "gm_zz");
  const auto column = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    EXPECT_NE(it, names.end()) << name;
    std::vector<double> v(h5.rows());
    if (it != names.end()) h5.Read(static_cast<std::size_t>(it - names.begin()), 0, v.size(), v.data());
    return v;
  };
  const std::vector<double> b2y = column("b2y");
  for (std::size_t s = 0; s < in.rows; ++s) EXPECT_EQ(b2y[s], in.B(s, 1)[1]);
  // The CSV's added fields: the last 18 of each line.
  const auto fields = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    return f;
  };
  const std::vector<std::string> header = fields(csv.header_line);
  const std::size_t gxx_at = header.size() - 18;
  ASSERT_EQ(header[gxx_at], "gxx");
  for (std::size_t k = 0; k < 18; ++k) {
    const std::vector<double> v = column(header[gxx_at + k]);
    for (std::size_t s = 0; s < csv.rows; ++s) {
      const std::vector<std::string> f = fields(csv.lines[s]);
      ASSERT_EQ(f.size(), header.size());
      EXPECT_EQ(v[s], std::stod(f[gxx_at + k])) << header[gxx_at + k] << " row " << s;
    }
  }
  const std::vector<double> gxy = column("gxy"), gref_xy = column("gref_xy");
  for (std::size_t s = 0; s < in.rows; ++s) EXPECT_NEAR(gxy[s], gref_xy[s], 1e-6) << s;
  ASSERT_EQ(RunCli(Cwd(), "calibrate rec.csv --model array-coefficients --estimator lls --out ac.json").status, 0);
  // A model with rows of its own writes HDF5 too: the recording's columns, then its own,
  // the same doubles as its CSV.
  ASSERT_EQ(RunCli(Cwd(), "compensate rec.csv --coeffs ac.json --out ac.csv").status, 0);
  const auto ac = RunCli(Cwd(), "compensate rec.csv --coeffs ac.json --out ac.h5");
  ASSERT_EQ(ac.status, 0) << ac.err;
  const ColumnTable ac_csv = ReadCsvTable(dir.File("ac.csv"));
  const ColumnTable ac_h5 = ReadHdf5File(dir.File("ac.h5"));
  std::size_t shared = 0;
  for (std::size_t c = 0; c < ac_csv.names.size(); ++c) {
    const auto in_h5 = ac_h5.Find(ac_csv.names[c]);
    if (!in_h5) continue;
    ++shared;
    EXPECT_EQ(ac_h5.columns[*in_h5], ac_csv.columns[c]) << ac_csv.names[c];
  }
  EXPECT_GE(shared, 12u + 18u) << "the sensors and the appended tensors";
}

}  // namespace
}  // namespace gradcomp
