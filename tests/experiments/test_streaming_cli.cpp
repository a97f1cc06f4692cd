// Recordings of any length through the commands: calibrate reads a recording chunk by
// chunk (CSV or HDF5) and gives the coefficients of the whole-file path; a bad row in
// the last chunk names its line and leaves no output; HDF5 recordings from simulate
// work in every command.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "estimators/lls.hpp"
#include "estimators/problem.hpp"
#include "experiments/config/config.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "model/compensation.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::TempDir;

using test::kLv2013;

// The coefficients file without its "source" line (the recording's name).
std::string WithoutSource(const std::string& text) {
  std::string out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(pos, nl - pos);
    if (line.find("\"source\"") == std::string::npos && line.find("\"solve_time_s\"") == std::string::npos)
      out += line + "\n";
    pos = nl + 1;
  }
  return out;
}

TEST(StreamingCli, CalibrateFromHdf5WritesTheCoefficientsOfTheCsv) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 400 --out rec.csv").status, 0);
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 400 --format hdf5 --out rec.hdf").status, 0);
  EXPECT_TRUE(HasHdf5Signature(dir.File("rec.hdf")));  // --format, whatever the name
  for (const char* mode : {"constraint", "reference"})
    for (const char* est : {"lls", "gls"}) {
      SCOPED_TRACE(std::string(mode) + " " + est);
      const std::string common = std::string(" --array ") + Quote(kLv2013) + " --mode " + mode + " --estimator " + est +
                                 " --first 13 --samples 350";
      std::filesystem::remove(dir.File("a.json"));
      std::filesystem::remove(dir.File("b.json"));
      ASSERT_EQ(RunCli(cwd, "calibrate rec.csv --out a.json" + common).status, 0);
      ASSERT_EQ(RunCli(cwd, "calibrate rec.hdf --out b.json" + common).status, 0);
      const std::string a = test::ReadFile(dir.File("a.json")), b = test::ReadFile(dir.File("b.json"));
      EXPECT_EQ(WithoutSource(a), WithoutSource(b));
      // The in-memory path (the recording read whole) gives the same coefficients.
      const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
      const Gradiometer grad = LoadArray(kLv2013);
      const CalibrationProblem p(rec, grad, ModeFromString(mode), 13, 350);
      if (std::string(est) == "lls") {
        const Theta theta = CalibrationProblem::FromInternal(SolveLeastSquaresMinNorm(p).x);
        const CoefficientsFile c = ReadCoefficients(dir.File("b.json"));
        EXPECT_EQ(c.coefficients.ToTheta(), theta);
        EXPECT_EQ(c.samples, 350);
        EXPECT_EQ(c.first, 13);
      }
    }
}

TEST(StreamingCli, BadRowInTheLastChunkNamesItsLineAndLeavesNoOutput) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  // Two chunks of rows (65536 per chunk) and a bad row near the end.
  std::string text = "# comment\nb1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n";
  const std::size_t rows = 70000, bad = 69990;
  for (std::size_t r = 0; r < rows; ++r)
    text += r == bad ? "1,2,3,4,5,oops,7,8,9,1,2,3\n" : std::to_string(r % 97) + ",2,3,4,5,6,7,8,9,1,2,3\n";
  test::WriteFile(dir.File("big.csv"), text);
  const test::CliResult r = RunCli(cwd, "calibrate big.csv --array " + Quote(kLv2013) +
                                            " --mode constraint --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "big.csv: line " + std::to_string(bad + 3) + ", column 6 (b2z)")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("c.json")));
  EXPECT_EQ(dir.Entries().size(), 1u);  // big.csv only: no temporary file left either
}

TEST(StreamingCli, SamplesBeyondTheRecordingAreRefusedAfterReading) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 50 --out rec.h5").status, 0);
  const test::CliResult r = RunCli(cwd, "calibrate rec.h5 --array " + Quote(kLv2013) +
                                            " --mode constraint --estimator lls --first 10 --samples 41 --out c.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--samples 41: expected 1 to 40 rows")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("c.json")));
}

TEST(StreamingCli, Hdf5RecordingWorksInCompensateAnalyzeAndImport) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 60 --out rec.h5").status, 0);
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 60 --out rec.csv").status, 0);
  const std::string cal = " --array " + Quote(kLv2013) + " --mode constraint --estimator lls";
  ASSERT_EQ(RunCli(cwd, "calibrate rec.h5 --out c.json" + cal).status, 0);
  // compensate: the same output from either file (the HDF5 input's lines in shortest form).
  ASSERT_EQ(RunCli(cwd, "compensate rec.h5 --coeffs c.json --out comp_h5.csv").status, 0);
  ASSERT_EQ(RunCli(cwd, "compensate rec.csv --coeffs c.json --out comp_csv.csv").status, 0);
  const Recording a = ReadRecordingCsv(dir.File("comp_h5.csv")), b = ReadRecordingCsv(dir.File("comp_csv.csv"));
  EXPECT_EQ(a.rows, 60u);
  EXPECT_EQ(a.b_nT, b.b_nT);
  EXPECT_EQ(test::ReadFile(dir.File("comp_h5.csv")), test::ReadFile(dir.File("comp_csv.csv")));
  std::string out_h5, out_csv;
  ASSERT_EQ(RunCli(cwd, "analyze rec.h5 --array " + Quote(kLv2013) + " --mode constraint", &out_h5).status, 0);
  ASSERT_EQ(RunCli(cwd, "analyze rec.csv --array " + Quote(kLv2013) + " --mode constraint", &out_csv).status, 0);
  ASSERT_EQ(out_h5.substr(0, 7), "rec.h5:");  // the report names its file, then is the same
  EXPECT_EQ(out_h5.substr(6), out_csv.substr(7));
  // import: a CSV recording into HDF5 (by the .h5 name) and back.
  ASSERT_EQ(RunCli(cwd, "import rec.csv --out imported.h5").status, 0);
  EXPECT_TRUE(HasHdf5Signature(dir.File("imported.h5")));
  const Recording back = ReadRecording(dir.File("imported.h5"));
  EXPECT_EQ(back.b_nT, ReadRecordingCsv(dir.File("rec.csv")).b_nT);
}

// compensate streams a recording chunk by chunk: over two chunks, every input line
// and comment kept in order, G_m the difference tensor of the row's own b columns
// (seed eq. 17 with the array's a) and G^ seed eq. 18 with the file's coefficients, at
// the chunk boundary too; a bad row in the last chunk leaves no output.
TEST(StreamingCli, CompensateStreamsTwoChunksKeepingEveryLineAndABadLastRowLeavesNothing) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  ASSERT_EQ(RunCli(cwd, "simulate " + Quote(kLv2013) + " --samples 66000 --seed 5 --out rec.csv").status, 0);
  ASSERT_EQ(RunCli(cwd, "calibrate rec.csv --array " + Quote(kLv2013) +
                            " --mode reference --estimator lls --samples 500 --out c.json")
                .status,
            0);
  ASSERT_EQ(RunCli(cwd, "compensate rec.csv --coeffs c.json --out comp.csv").status, 0);
  const std::string in = test::ReadFile(dir.File("rec.csv")), out = test::ReadFile(dir.File("comp.csv"));
  std::vector<std::string> in_lines, out_lines;
  for (const auto& [text, lines] : {std::pair{&in, &in_lines}, std::pair{&out, &out_lines}}) {
    std::size_t pos = 0;
    while (pos < text->size()) {
      const std::size_t nl = text->find('\n', pos);
      lines->push_back(text->substr(pos, nl - pos));
      pos = nl + 1;
    }
  }
  ASSERT_EQ(out_lines.size(), in_lines.size());
  ASSERT_EQ(out_lines[0], in_lines[0]);  // the comments
  ASSERT_EQ(out_lines[1], in_lines[1]);
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));
  const Recording comp = ReadRecordingCsv(dir.File("comp.csv"));
  ASSERT_EQ(comp.rows, 66000u);
  const Gradiometer grad = LoadArray(kLv2013);
  const CoefficientsFile c = ReadCoefficients(dir.File("c.json"));
  const std::size_t header = 3;  // two comments and the header line
  for (std::size_t s : {std::size_t{0}, std::size_t{65535}, std::size_t{65536}, std::size_t{65999}}) {
    SCOPED_TRACE(s);
    const std::string& line = out_lines[header + s];
    ASSERT_EQ(line.substr(0, in_lines[header + s].size() + 1), in_lines[header + s] + ",");
    // The 18 added fields: gxx..gzz, then gm_xx..gm_zz.
    std::vector<double> added;
    std::size_t pos = in_lines[header + s].size() + 1;
    while (pos <= line.size()) {
      const std::size_t comma = std::min(line.find(',', pos), line.size());
      added.push_back(std::stod(line.substr(pos, comma - pos)));
      pos = comma + 1;
    }
    ASSERT_EQ(added.size(), 18u);
    Mat3 delta;
    for (int i = 0; i < 3; ++i) delta.col(i) = rec.B(s, i + 1) - rec.B(s, 0);
    const Mat3 gm = delta * grad.a();
    const Mat3 g = Compensate(gm, c.coefficients, rec.B(s, 0), grad.a());
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) {
        EXPECT_NEAR(added[static_cast<std::size_t>(9 + 3 * r + col)], gm(r, col), 1e-9 * (1 + std::abs(gm(r, col))));
        EXPECT_NEAR(added[static_cast<std::size_t>(3 * r + col)], g(r, col), 1e-9 * (1 + std::abs(g(r, col))));
      }
  }
  // A bad value in the last chunk, in a column compensate reads (b1x, the 5th; t is not
  // read): status 2, its line named, no output, no temporary file.
  std::string bad = in;
  std::size_t field = bad.rfind('\n', bad.size() - 2) + 1;
  for (int i = 0; i < 4; ++i) field = bad.find(',', field) + 1;
  bad.replace(field, bad.find(',', field) - field, "x");
  test::WriteFile(dir.File("bad.csv"), bad);
  const auto before = dir.Entries().size();
  const test::CliResult r = RunCli(cwd, "compensate bad.csv --coeffs c.json --out comp_bad.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "bad.csv: line " + std::to_string(header + 66000) + ", column 5 (b1x)")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("comp_bad.csv")));
  EXPECT_EQ(dir.Entries().size(), before);
}

}  // namespace
}  // namespace gradcomp
