// `gradcomp simulate`, run as a user would: the binary, a scenario file, an output path.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "model/compensation.hpp"
#include "model/gradiometer.hpp"
#include "model/io/recording_csv.hpp"
#include "model/vehicle.hpp"
#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::TempDir;

using test::kLv2013;
using test::Quote;
using test::RunCli;

std::vector<std::string> SplitLine(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// Header columns and the number of data rows of a CSV (skipping '#' lines).
void HeaderAndRows(const std::string& text, std::vector<std::string>* header, std::size_t* rows) {
  *rows = 0;
  header->clear();
  std::size_t pos = 0;
  bool have_header = false;
  while (pos < text.size()) {
    auto nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (line.empty()) continue;
    if (!have_header) {
      if (line[0] == '#') continue;
      *header = SplitLine(line);
      have_header = true;
    } else {
      EXPECT_EQ(SplitLine(line).size(), header->size()) << line;
      ++*rows;
    }
  }
}

std::vector<std::string> SpecColumns() {
  std::vector<std::string> c = {"t", "roll", "pitch", "yaw"};
  for (int i = 1; i <= 4; ++i)
    for (const char* a : {"x", "y", "z"}) c.push_back(std::string("b") + std::to_string(i) + a);
  for (const char* g : {"gref_", "gtrue_"})
    for (const char* s : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"}) c.push_back(std::string(g) + s);
  return c;
}

TEST(SimulateCli, Lv2013WritesAllSpecColumnsAnd150Rows) {
  TempDir dir;
  const auto r = RunCli(dir.path().string(), "simulate " + Quote(kLv2013) + " --out rec.csv");
  ASSERT_TRUE(r.exited);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"rec.csv"});
  EXPECT_EQ(test::FileMode(dir.File("rec.csv")), test::NewFileMode());
  const std::string text = test::ReadFile(dir.File("rec.csv"));
  std::vector<std::string> header;
  std::size_t rows = 0;
  HeaderAndRows(text, &header, &rows);
  EXPECT_EQ(rows, 150u);
  const std::set<std::string> have(header.begin(), header.end());
  EXPECT_EQ(have.size(), header.size()) << "duplicated columns";
  for (const auto& c : SpecColumns()) EXPECT_TRUE(have.count(c)) << "missing column " << c;

  // The file is readable by the project's reader, and it is physics: noise-free lv2013
  // data satisfy G_m - G_ref = D(k, b) with the eq. 14 coefficients of the eq. 22 vehicle.
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  ASSERT_EQ(rec.rows, 150u);
  ASSERT_TRUE(rec.has_gref && rec.has_gtrue && rec.has_t && rec.has_attitude);
  const Gradiometer grad = Gradiometer::Trirectangular(1.0);
  const Coefficients truth = TrueCoefficients(Lv2013Vehicle());
  for (std::size_t s = 0; s < rec.rows; ++s) {
    std::array<Vec3, 4> b;
    for (int i = 0; i < 4; ++i) b[i] = rec.B(s, i);
    const Mat3 d = InterferenceTensor(truth, b[0], grad.a());
    EXPECT_LT(test::RelErr(Mat3(grad.DifferenceTensor(b) - rec.Gref(s)), d), 1e-9) << "row " << s;
    // gref approximates gtrue to first order in baseline / distance: a 1 m baseline at
    // >= ~7 m from the target (spread 4 m, target 15 m deep) errs by ~15% at most.
    const Mat3 g = rec.Gref(s);
    EXPECT_LT(std::fabs(g.trace()), 0.3 * g.norm()) << "row " << s;
    EXPECT_LT(test::RelErr(g, rec.Gtrue(s)), 0.3) << "row " << s;
    EXPECT_LE(std::fabs(rec.Gtrue(s).trace()), 1e-12 * rec.Gtrue(s).norm()) << "row " << s;
  }
}

TEST(SimulateCli, SameSeedIsByteIdenticalDifferentSeedDiffers) {
  TempDir dir;
  const std::string base = "simulate " + Quote(kLv2013);
  ASSERT_EQ(RunCli(dir.path().string(), base + " --out a.csv").status, 0);
  ASSERT_EQ(RunCli(dir.path().string(), base + " --out b.csv").status, 0);
  ASSERT_EQ(RunCli(dir.path().string(), base + " --out c.csv --seed 2014").status, 0);
  ASSERT_EQ(RunCli(dir.path().string(), base + " --out d.csv --seed 2013").status, 0);  // the file's seed
  const std::string a = test::ReadFile(dir.File("a.csv"));
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, test::ReadFile(dir.File("b.csv")));
  const std::string c = test::ReadFile(dir.File("c.csv"));
  EXPECT_NE(a, c);
  // Only the comment line may mention the seed; the data must differ too.
  EXPECT_NE(a.substr(a.find('\n')), c.substr(c.find('\n')));
  EXPECT_EQ(a, test::ReadFile(dir.File("d.csv")));
}

TEST(SimulateCli, SamplesOptionSetsTheRowCount) {
  TempDir dir;
  const auto r = RunCli(dir.path().string(), "simulate " + Quote(kLv2013) + " --out seven.csv --samples 7");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(ReadRecordingCsv(dir.File("seven.csv")).rows, 7u);
  // The first 7 rows of the default run are the same samples (same seed).
  ASSERT_EQ(RunCli(dir.path().string(), "simulate " + Quote(kLv2013) + " --out all.csv").status, 0);
  const Recording all = ReadRecordingCsv(dir.File("all.csv"));
  const Recording seven = ReadRecordingCsv(dir.File("seven.csv"));
  for (std::size_t s = 0; s < 7; ++s)
    for (int i = 0; i < 4; ++i) EXPECT_EQ(seven.B(s, i), all.B(s, i));
}

TEST(SimulateCli, OutputOverwritesAnExistingFile) {
  TempDir dir;
  test::WriteFile(dir.File("rec.csv"), "old content\n");
  ASSERT_EQ(RunCli(dir.path().string(), "simulate " + Quote(kLv2013) + " --out rec.csv --samples 3").status, 0);
  EXPECT_EQ(ReadRecordingCsv(dir.File("rec.csv")).rows, 3u);
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"rec.csv"});
}

TEST(SimulateCli, BadScenarioExits2NamingTheKeyAndWritesNothing) {
  TempDir dir;
  std::string text = test::ReadFile(kLv2013);
  const auto pos = text.find("sigma_nT = 0.0");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 14, "sigmaa = 0.0");
  test::WriteFile(dir.File("bad.toml"), text);
  const auto r = RunCli(dir.path().string(), "simulate bad.toml --out rec.csv");
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "noise.sigmaa")) << r.err;
  EXPECT_TRUE(Contains(r.err, "bad.toml")) << r.err;
  // No output, no temporary file: only the scenario is in the directory.
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"bad.toml"});
}

TEST(SimulateCli, ScenarioWhoseReadingsOverflowARecordingExits2AndWritesNothing) {
  // Each value is in range, but a 1e12 A m^2 dipole 5 cm from the array gives fields
  // of ~1e18 nT, more than a recording holds (|x| <= 1e9): refused, not written.
  TempDir dir;
  std::string text = test::ReadFile(kLv2013);
  const auto pos = text.find("position_m = [0.0, 0.0, 30.0]");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 29, "position_m = [0.5, 0.5, 0.55]");
  const auto mom = text.find("moment_Am2 = [20000.0, 10000.0, 50000.0]");
  ASSERT_NE(mom, std::string::npos);
  text.replace(mom, 40, "moment_Am2 = [1e12, 1e12, 1e12]");
  test::WriteFile(dir.File("near.toml"), text);
  const auto r = RunCli(dir.path().string(), "simulate near.toml --out rec.csv");
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "rec.csv: sample ")) << r.err;
  EXPECT_TRUE(Contains(r.err, "beyond what a recording holds")) << r.err;
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"near.toml"});
}

TEST(SimulateCli, IntegerBeyond64BitsIsASyntaxErrorWithItsLine) {
  TempDir dir;
  std::string text = test::ReadFile(kLv2013);
  const auto pos = text.find("seed = 2013");
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, 11, "seed = 99999999999999999999");
  test::WriteFile(dir.File("big.toml"), text);
  const auto r = RunCli(dir.path().string(), "simulate big.toml --out rec.csv");
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "big.toml:")) << r.err;
  EXPECT_TRUE(Contains(r.err, "64 bits")) << r.err;
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"big.toml"});
}

TEST(SimulateCli, NonexistentScenarioExits2) {
  TempDir dir;
  const auto r = RunCli(dir.path().string(), "simulate no_such.toml --out rec.csv");
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "no_such.toml")) << r.err;
  EXPECT_TRUE(dir.Entries().empty());
}

TEST(SimulateCli, BadUsageExits2) {
  TempDir dir;
  const std::string lv = Quote(kLv2013);
  const std::vector<std::string> bad = {
      "simulate " + lv + " --out r.csv --samples 0",
      "simulate " + lv + " --out r.csv --samples -3",
      "simulate " + lv + " --out r.csv --samples many",
      "simulate " + lv + " --out r.csv --seed -1",
      "simulate " + lv,                        // no --out
      "simulate --out r.csv",                  // no scenario
      "simulate " + lv + " --out r.csv --bogus",
      "no-such-command",
      "",                                      // no subcommand
  };
  for (const std::string& args : bad) {
    const auto r = RunCli(dir.path().string(), args);
    EXPECT_TRUE(r.exited) << args;
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << args;
    EXPECT_TRUE(dir.Entries().empty()) << args;
  }
  // --samples names the option in its message.
  EXPECT_TRUE(Contains(RunCli(dir.path().string(), "simulate " + lv + " --out r.csv --samples 0").err, "--samples"));
}

TEST(SimulateCli, UnwritableOutputExits2) {
  TempDir dir;
  const auto r = RunCli(dir.path().string(), "simulate " + Quote(kLv2013) + " --out missing_dir/rec.csv");
  ASSERT_TRUE(r.exited);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "missing_dir/rec.csv")) << r.err;
  EXPECT_TRUE(dir.Entries().empty());
}

}  // namespace
}  // namespace gradcomp
