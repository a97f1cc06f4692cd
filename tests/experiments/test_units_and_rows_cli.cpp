// Recordings from elsewhere: fields in the wrong unit are named, columns a command does
// not read are not checked, and --skip-bad-rows leaves bad rows out and says which.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "model/recording.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::RunCliBoth;

using test::kLv;

// The lines of a text.
std::vector<std::string> Lines(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}
std::string Join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}
std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> f;
  std::istringstream in(line);
  for (std::string x; std::getline(in, x, ',');) f.push_back(x);
  return f;
}
std::string JoinFields(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

class UnitsAndRows : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(RunCli(Cwd(), "simulate " + kLv + " --out rec.csv").status, 0);
    lines_ = Lines(test::ReadFile(dir_.File("rec.csv")));
    while (!lines_[header_].empty() && lines_[header_][0] == '#') ++header_;
    names_ = Split(lines_[header_]);
  }
  std::string Cwd() const { return dir_.path().string(); }
  std::size_t Column(const std::string& name) const {
    for (std::size_t i = 0; i < names_.size(); ++i)
      if (names_[i] == name) return i;
    ADD_FAILURE() << name;
    return 0;
  }
  // The recording with data row r's field `name` set to `value`, written to `file`.
  void Write(const std::string& file, std::vector<std::string> lines) const { test::WriteFile(dir_.File(file), Join(lines)); }
  std::vector<std::string> WithField(std::vector<std::string> lines, std::size_t row, const std::string& name,
                                     const std::string& value) const {
    std::vector<std::string> f = Split(lines[header_ + 1 + row]);
    f[Column(name)] = value;
    lines[header_ + 1 + row] = JoinFields(f);
    return lines;
  }
  std::string Calibrate(const std::string& file, const std::string& extra = "") const {
    return "calibrate " + file + " --array " + kLv + " --mode constraint --estimator lls --out c_" + file + ".json " + extra;
  }

  test::TempDir dir_;
  std::vector<std::string> lines_, names_;
  std::size_t header_ = 0;
};

TEST_F(UnitsAndRows, MicroteslaRecordingIsNamed) {
  // Every field column divided by 1000: the numbers are uT, read as nT.
  std::vector<std::string> lines = lines_;
  for (std::size_t r = header_ + 1; r < lines.size(); ++r) {
    std::vector<std::string> f = Split(lines[r]);
    for (const auto& c : RequiredColumns()) f[Column(c)] = std::to_string(std::stod(f[Column(c)]) / 1000);
    lines[r] = JoinFields(f);
  }
  Write("ut.csv", lines);
  const test::CliResult r = RunCli(Cwd(), Calibrate("ut.csv"));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "gradcomp: warning: ut.csv: the RMS field of the first sensor of")) << r.err;
  EXPECT_TRUE(Contains(r.err, "looks like µT")) << r.err;
  // The same recording in nT: no word.
  const test::CliResult ok = RunCli(Cwd(), Calibrate("rec.csv"));
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_FALSE(Contains(ok.err, "warning")) << ok.err;
  // analyze says it too.
  EXPECT_TRUE(Contains(RunCli(Cwd(), "analyze ut.csv --array " + kLv + " --mode constraint").err, "looks like µT"));
}

TEST_F(UnitsAndRows, AColumnTheCommandDoesNotReadIsNotChecked) {
  Write("t_nan.csv", WithField(lines_, 5, "t", "nan"));
  EXPECT_EQ(RunCli(Cwd(), Calibrate("t_nan.csv")).status, 0);  // constraint mode reads b only
  Write("gtrue_nan.csv", WithField(lines_, 5, "gtrue_xx", "n/a"));
  EXPECT_EQ(RunCli(Cwd(), Calibrate("gtrue_nan.csv")).status, 0);
  // The reference mode reads gref_*: a bad gref is the error, with its line.
  Write("gref_nan.csv", WithField(lines_, 5, "gref_xx", "nan"));
  const test::CliResult r =
      RunCli(Cwd(), "calibrate gref_nan.csv --array " + kLv + " --mode reference --estimator lls --out g.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "gref_nan.csv: line " + std::to_string(header_ + 7))) << r.err;
}

TEST_F(UnitsAndRows, SkipBadRowsSaysHowManyAndWhich) {
  std::vector<std::string> bad = WithField(lines_, 3, "b2x", "abc");
  bad = WithField(bad, 40, "b4z", "1e99");
  Write("bad.csv", bad);
  const test::CliResult refused = RunCli(Cwd(), Calibrate("bad.csv"));
  EXPECT_EQ(refused.status, 2);
  EXPECT_TRUE(Contains(refused.err, "line " + std::to_string(header_ + 5))) << refused.err;
  std::string out;
  const test::CliResult r = RunCliBoth(Cwd(), Calibrate("bad.csv", "--skip-bad-rows"), &out);
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(r.err, "bad.csv: 2 bad row(s) skipped (--skip-bad-rows), 148 kept")) << r.err;
  EXPECT_TRUE(Contains(r.err, "line " + std::to_string(header_ + 5) + ", column")) << r.err;
  EXPECT_TRUE(Contains(out, "148 samples")) << out;
  // The coefficients of the kept rows equal those of a file without the bad rows.
  std::vector<std::string> kept = lines_;
  kept.erase(kept.begin() + static_cast<std::ptrdiff_t>(header_ + 1 + 40));
  kept.erase(kept.begin() + static_cast<std::ptrdiff_t>(header_ + 1 + 3));
  Write("kept.csv", kept);
  ASSERT_EQ(RunCli(Cwd(), Calibrate("kept.csv")).status, 0);
  const auto a = nlohmann::json::parse(test::ReadFile(dir_.File("c_bad.csv.json")));
  const auto b = nlohmann::json::parse(test::ReadFile(dir_.File("c_kept.csv.json")));
  EXPECT_EQ(a.at("k"), b.at("k"));
  EXPECT_EQ(a.at("b"), b.at("b"));
  EXPECT_EQ(a.at("samples"), 148);
  // compensate leaves them out of its output and says so.
  const test::CliResult c = RunCli(Cwd(), "compensate bad.csv --coeffs c_kept.csv.json --out comp.csv --skip-bad-rows");
  EXPECT_EQ(c.status, 0) << c.err;
  EXPECT_TRUE(Contains(c.err, "2 bad row(s) skipped")) << c.err;
  EXPECT_EQ(Lines(test::ReadFile(dir_.File("comp.csv"))).size(), lines_.size() - 2);
}

}  // namespace
}  // namespace gradcomp
