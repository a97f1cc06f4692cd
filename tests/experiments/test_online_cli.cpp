// compensate --online against what its recursion must give: from a calibration of the
// first rows, recursive least squares without forgetting over the remaining rows is the
// batch calibration of all of them; after a known step in one sensor's permanent field
// (a hard iron that moved), the drift columns of the permanent terms reach the step
// with forgetting and with the Kalman filter, and without forgetting stop at the
// fraction of the information gathered after it.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "model/io/csv_table.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

// The 36 coefficients of a coefficients file in SPEC order (k's rows, then b's).
std::vector<double> ThetaOf(const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(test::ReadFile(path));
  std::vector<double> out;
  for (const auto& row : j.at("k"))
    for (double v : row) out.push_back(v);
  for (const auto& row : j.at("b"))
    for (double v : row) out.push_back(v);
  return out;
}

// The value of column `name` on the last row of a compensated CSV.
double Last(const ColumnTable& t, const std::string& name) {
  const auto it = std::find(t.names.begin(), t.names.end(), name);
  EXPECT_NE(it, t.names.end()) << name;
  if (it == t.names.end()) return NAN;
  return t.columns[static_cast<std::size_t>(it - t.names.begin())].back();
}

// The recording's data lines (after its '#' comments and header): their text, so that
// a test can cut or change rows.
struct CsvText {
  std::vector<std::string> head;  // comments and header
  std::vector<std::string> rows;
};
CsvText SplitCsv(const std::string& text) {
  std::istringstream in(text);
  CsvText out;
  std::string line;
  bool header_seen = false;
  while (std::getline(in, line)) {
    if (!header_seen) {
      out.head.push_back(line);
      header_seen = line.empty() || line[0] != '#';
    } else {
      out.rows.push_back(line);
    }
  }
  return out;
}
std::string JoinCsv(const std::vector<std::string>& head, const std::vector<std::string>& rows) {
  std::string out;
  for (const auto& l : head) out += l, out.push_back('\n');
  for (const auto& l : rows) out += l, out.push_back('\n');
  return out;
}

class OnlineCli : public ::testing::Test {
 protected:
  // 400 rows of the seed's scenario with noise of 0.5 nT, and a calibration of the
  // first 100 (reference mode, lls, its covariance at sigma 0.5).
  void SetUp() override {
    std::string exp = test::ReadFile(test::kLv2013);
    exp.replace(exp.find("sigma_nT = 0.0"), 14, "sigma_nT = 0.5");
    test::WriteFile(dir.File("lv.toml"), exp);
    Must("simulate lv.toml --samples 400 --out rec.csv");
    Must("calibrate rec.csv --array lv.toml --mode reference --estimator lls --samples 100 --sigma 0.5 --out c100.json");
  }
  void Must(const std::string& args) {
    const auto r = RunCli(Cwd(), args);
    ASSERT_EQ(r.status, 0) << args << "\n" << r.err;
  }
  std::string Cwd() const { return dir.path().string(); }
  test::TempDir dir;
};

// Forgetting 1 from the first 100 rows' calibration over rows 100..399 is the batch
// least-squares calibration of all 400 rows (the prior is those rows' exact posterior:
// the same information and estimate), to 1e-9.
TEST_F(OnlineCli, WithoutForgettingContinuesTheBatchCalibration) {
  Must("calibrate rec.csv --array lv.toml --mode reference --estimator lls --samples 400 --sigma 0.5 --out c400.json");
  const CsvText csv = SplitCsv(test::ReadFile(dir.File("rec.csv")));
  test::WriteFile(dir.File("rest.csv"), JoinCsv(csv.head, {csv.rows.begin() + 100, csv.rows.end()}));
  std::string out;
  const auto r = test::RunCliBoth(Cwd(), "compensate rest.csv --coeffs c100.json --online rls --out on.csv", &out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(out, "online: rls, forgetting 1")) << out;
  const ColumnTable t = ReadCsvTable(dir.File("on.csv"));
  ASSERT_EQ(t.columns.front().size(), 300u);
  const std::vector<double> prior = ThetaOf(dir.File("c100.json")), batch = ThetaOf(dir.File("c400.json"));
  static const char* kNames[36] = {
      "k21_xx", "k21_xy", "k21_xz", "k31_xx", "k31_xy", "k31_xz", "k41_xx", "k41_xy", "k41_xz",
      "k21_yx", "k21_yy", "k21_yz", "k31_yx", "k31_yy", "k31_yz", "k41_yx", "k41_yy", "k41_yz",
      "k21_zx", "k21_zy", "k21_zz", "k31_zx", "k31_zy", "k31_zz", "k41_zx", "k41_zy", "k41_zz",
      "b21_x",  "b31_x",  "b41_x",  "b21_y",  "b31_y",  "b41_y",  "b21_z",  "b31_z",  "b41_z"};
  double diff = 0, norm = 0, moved = 0;
  for (int i = 0; i < 36; ++i) {
    const double online = prior[static_cast<std::size_t>(i)] + Last(t, std::string("drift_") + kNames[i]);
    diff += std::pow(online - batch[static_cast<std::size_t>(i)], 2);
    moved += std::pow(prior[static_cast<std::size_t>(i)] - batch[static_cast<std::size_t>(i)], 2);
    norm += std::pow(batch[static_cast<std::size_t>(i)], 2);
  }
  EXPECT_LT(std::sqrt(diff / norm), 1e-9);
  EXPECT_GT(std::sqrt(moved / norm), 1e-3);  // the 300 rows did move the estimate
}

// Sensor 2's permanent field steps by (40, -30, 20) nT at row 200 (its readings shift
// by that much; the reference tensor does not): b21 = B2h - B1h steps by the same, b31
// and b41 not. With forgetting 0.95 (a window of ~20 rows) and with the Kalman filter
// the drift of b21 reaches the step within 1 nT after 200 rows; without forgetting the
// estimate weighs the 200 rows after the step against the 300 before it (100 of them
// the prior's), so it moves 200 / 500 = 0.4 of the step. The offline compensation,
// with the calibration's fixed coefficients, is left with the step's error.
TEST_F(OnlineCli, TheDriftOfAMovedHardIronIsTrackedWithForgetting) {
  const double step[3] = {40.0, -30.0, 20.0};
  CsvText csv = SplitCsv(test::ReadFile(dir.File("rec.csv")));
  const std::vector<std::string> header = SplitCsvLine(csv.head.back(), ',', "rec.csv", 1);
  std::size_t col[3];
  for (int c = 0; c < 3; ++c)
    col[c] = static_cast<std::size_t>(std::find(header.begin(), header.end(), std::string("b2") + "xyz"[c]) -
                                      header.begin());
  for (std::size_t s = 200; s < csv.rows.size(); ++s) {
    std::vector<std::string> f = SplitCsvLine(csv.rows[s], ',', "rec.csv", s);
    for (int c = 0; c < 3; ++c) f[col[c]] = fmt::format("{:.17g}", std::stod(f[col[c]]) + step[c]);
    csv.rows[s] = fmt::format("{}", fmt::join(f, ","));
  }
  test::WriteFile(dir.File("step.csv"), JoinCsv(csv.head, csv.rows));
  const auto drift_of = [&](const std::string& options, double* after_nT_m) {
    std::string printed;
    const auto r = test::RunCliBoth(Cwd(), "compensate step.csv --coeffs c100.json --out s.csv " + options, &printed);
    EXPECT_EQ(r.status, 0) << options << "\n" << r.err;
    const auto at = printed.find("nT/m after");
    const auto from = printed.rfind("||_2 ", at);
    *after_nT_m = at == std::string::npos ? NAN : std::stod(printed.substr(from + 5));
    std::vector<double> out;
    if (options.empty()) return out;
    const ColumnTable t = ReadCsvTable(dir.File("s.csv"));
    for (const char* name : {"b21_x", "b21_y", "b21_z", "b31_x", "b31_y", "b31_z", "b41_x", "b41_y", "b41_z"})
      out.push_back(Last(t, std::string("drift_") + name));
    return out;
  };
  double offline = 0, rls1 = 0, rls95 = 0, kalman = 0;
  drift_of("", &offline);
  const auto d1 = drift_of("--online rls", &rls1);
  const auto d95 = drift_of("--online rls --forgetting 0.95", &rls95);
  const auto dk = drift_of("--online kalman --drift-rate 1", &kalman);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(d95[static_cast<std::size_t>(c)], step[c], 1.0) << c;
    EXPECT_NEAR(dk[static_cast<std::size_t>(c)], step[c], 1.0) << c;
    EXPECT_NEAR(d1[static_cast<std::size_t>(c)], 0.4 * step[c], 1.0) << c;
  }
  for (std::size_t i = 3; i < 9; ++i) {  // b31, b41: no step
    EXPECT_NEAR(d95[i], 0.0, 1.0) << i;
    EXPECT_NEAR(dk[i], 0.0, 1.0) << i;
  }
  // Mean ||G^ - G_ref||_2 over the recording: tracking beats the fixed coefficients.
  EXPECT_LT(rls95, 0.3 * offline);
  EXPECT_LT(kalman, 0.3 * offline);
  EXPECT_LT(rls1, offline);
}

// What --online refuses, exit 2 with the reason: options of the other estimator or
// without --online, a bad value, a calibration without its covariance, a model that
// fits filtered rows of the whole recording.
TEST_F(OnlineCli, RefusesWhatItCannotDo) {
  // The calibration without its uncertainty (as a file from before sigma was known).
  nlohmann::json plain_json = nlohmann::json::parse(test::ReadFile(dir.File("c100.json")));
  plain_json.erase("uncertainty");
  test::WriteFile(dir.File("plain.json"), plain_json.dump());
  const struct {
    std::string args, says;
  } kCases[] = {
      {"--forgetting 0.9", "--forgetting applies to --online only"},
      {"--online kalman --forgetting 0.9", "--forgetting applies to --online rls"},
      {"--online rls --drift-rate 1", "--drift-rate applies to --online kalman"},
      {"--online ekf", "--online 'ekf': expected rls or kalman"},
      {"--online rls --forgetting 1.5", "expected a forgetting factor in (0, 1]"},
      {"--online kalman --drift-rate -1", "expected a drift rate >= 0"},
  };
  for (const auto& c : kCases) {
    const auto r = RunCli(Cwd(), "compensate rec.csv --coeffs c100.json --out o.csv " + c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.says)) << c.args << "\n" << r.err;
  }
  const auto plain = RunCli(Cwd(), "compensate rec.csv --coeffs plain.json --out o.csv --online rls");
  EXPECT_EQ(plain.status, 2) << plain.err;
  EXPECT_TRUE(Contains(plain.err, "covariance")) << plain.err;
  // A Tolles-Lawson calibration (MagNav's flight): filtered rows of the whole recording.
  Must("import " + test::Quote(test::MagNavData("test_data_TL.mat")) + " --map magnav-tl --out tl.csv");
  Must("calibrate tl.csv --model tolles-lawson --estimator lls --out tl.json");
  const auto tl = RunCli(Cwd(), "compensate tl.csv --coeffs tl.json --out o.csv --online rls");
  EXPECT_EQ(tl.status, 2) << tl.err;
  EXPECT_TRUE(Contains(tl.err, "has no online form")) << tl.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("o.csv")));
}

}  // namespace
}  // namespace gradcomp
