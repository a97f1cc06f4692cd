// gradcomp import on the shipped real flight data, end to end: the recording it
// writes reads back, and the Tolles-Lawson fit on it reproduces MagNav.jl's output.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/mat_file.hpp"
#include "model/recording.hpp"
#include "model/tolles_lawson.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::TempDir;


TEST(ImportCli, MagNavTlRecordingGivesThePeersCompensation) {
  TempDir dir;
  const auto r = RunCli(dir.path().string(), "import " + Quote(test::MagNavData("test_data_TL.mat")) + " --map magnav-tl --out rec.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string text = test::ReadFile(dir.File("rec.csv"));
  EXPECT_TRUE(Contains(text, "\nt,b1x,b1y,b1z,f_nT\n")) << text.substr(0, 200);
  ReadOptions o;
  o.min_sensors = 1;
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"), o);
  ASSERT_EQ(rec.rows, 1000u);
  ASSERT_TRUE(rec.has_f && rec.has_t);
  const ColumnTable peer = ReadMatFile(test::MagNavData("test_data_TL.mat"));
  auto col = [&](const char* n) {
    const auto& v = peer.columns[*peer.Find(n)];
    return Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
  };
  Eigen::VectorXd bx(1000), by(1000), bz(1000), f(1000);
  for (int i = 0; i < 1000; ++i) {
    bx[i] = rec.B(std::size_t(i), 0).x();
    by[i] = rec.B(std::size_t(i), 0).y();
    bz[i] = rec.B(std::size_t(i), 0).z();
    f[i] = rec.f_nT[std::size_t(i)];
  }
  EXPECT_EQ(bx, col("TL_data.flux_a_x"));  // written in round-trip form
  EXPECT_EQ(f, col("TL_data.mag_1_uc"));
  EXPECT_NEAR(rec.t_s[10], 1.0, 1e-9);
  TlFitOptions opt;
  opt.ridge = 1e-3;
  opt.fs_hz = 1.0 / (rec.t_s[1] - rec.t_s[0]);
  const Eigen::MatrixXd a = TlDesignMatrix(bx, by, bz, opt.design);
  const TlFit fit = FitTollesLawson(a, f, opt);
  const Eigen::VectorXd d = TlCompensate(f, a, fit.coef) - col("TL_data.mag_1_c");
  EXPECT_LT(std::sqrt((d.array() - d.mean()).square().sum() / 999.0), 0.1);
}

TEST(ImportCli, SglNeedsALineAndWritesAFourSensorRecording) {
  TempDir dir;
  const std::string cmd = "import " + Quote(test::MagNavData("Flt1003_sample.xyz")) + " --map sgl --out rec.csv";
  auto r = RunCli(dir.path().string(), cmd);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "gap in t")) << r.err;
  EXPECT_TRUE(Contains(r.err, "--line")) << r.err;
  EXPECT_TRUE(dir.Entries().empty());  // nothing half-written
  r = RunCli(dir.path().string(), cmd + " --line 1003.01");
  ASSERT_EQ(r.status, 0) << r.err;
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"));  // a four-sensor recording
  EXPECT_EQ(rec.rows, 3u);
  EXPECT_TRUE(rec.has_attitude && rec.has_t && rec.has_f);
  EXPECT_EQ(rec.f_nT[0], 53620.756);  // UNCOMPMAG1 of the first row
  EXPECT_EQ(rec.attitude[2], 130.74);  // AZIMUTH as yaw
}

TEST(ImportCli, EightSensorMappingWithUnitsAndAxes) {
  // An eight-sensor file of foreign column names: sensor k's axes read k, 10 k, 100 k
  // (nT), sensor 8 in uT and mounted turned: body x = -sensor y, body y = +sensor x.
  TempDir dir;
  std::string header = "TIME", row0 = "0", row1 = "0.1", map = "[time]\ncolumn = \"TIME\"\n[columns]\n";
  for (int k = 1; k <= 8; ++k)
    for (const char a : {'X', 'Y', 'Z'}) {
      const double scale = a == 'X' ? 1 : a == 'Y' ? 10 : 100;
      const double v = scale * k * (k == 8 ? 1e-3 : 1.0);
      header += fmt::format(",S{}{}", k, a);
      row0 += fmt::format(",{}", v);
      row1 += fmt::format(",{}", 2 * v);
      map += fmt::format("b{}{} = \"S{}{}\"\n", k, static_cast<char>(a - 'X' + 'x'), k, a);
    }
  map += "[units]\nS8X = \"uT\"\nS8Y = \"uT\"\nS8Z = \"uT\"\n[axes]\nb8 = [\"-y\", \"+x\", \"+z\"]\n";
  test::WriteFile(dir.File("eight.csv"), header + "\n" + row0 + "\n" + row1 + "\n");
  test::WriteFile(dir.File("eight.toml"), map);
  std::string out;
  auto r = RunCli(dir.path().string(), "import eight.csv --map eight.toml --out rec.csv", &out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(out, "b8x,b8y,b8z")) << out;
  ReadOptions eight;
  eight.min_sensors = 8;
  const Recording rec = ReadRecording(dir.File("rec.csv"), eight);
  ASSERT_EQ(rec.sensors, 8);
  ASSERT_EQ(rec.rows, 2u);
  EXPECT_EQ(rec.B(1, 2), Vec3(6, 60, 600));
  EXPECT_NEAR((rec.B(0, 7) - Vec3(-80, 8, 800)).norm(), 0.0, 1e-9);  // -sensor y, +sensor x, z
  EXPECT_NEAR((rec.B(1, 7) - Vec3(-160, 16, 1600)).norm(), 0.0, 1e-9);
  // The same through --map straight into a command's reader.
  const Recording direct = ReadRecording(dir.File("eight.csv"), eight, dir.File("eight.toml"));
  ASSERT_EQ(direct.sensors, 8);
  EXPECT_NEAR((direct.B(1, 7) - Vec3(-160, 16, 1600)).norm(), 0.0, 1e-9);
  // A sensor beyond the sixteenth is no quantity.
  test::WriteFile(dir.File("bad.toml"), "[columns]\nb17x = \"S1X\"\n");
  r = RunCli(dir.path().string(), "import eight.csv --map bad.toml --out bad.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "unknown gradcomp quantity 'b17x'")) << r.err;
}

TEST(ImportCli, PrintMapAndBadInput) {
  TempDir dir;
  std::string out;
  auto r = RunCli(dir.path().string(), "import --print-map sgl", &out);
  ASSERT_EQ(r.status, 0);
  EXPECT_EQ(out, test::ReadFile(test::kSourceDir + "/model/io/maps/sgl.toml"));
  r = RunCli(dir.path().string(), "import " + Quote(test::MagNavData("test_data_TL.mat")) + " --out rec.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--map magnav-tl|sgl")) << r.err;
  r = RunCli(dir.path().string(), "import " + Quote(test::MagNavData("test_data_TL.mat")) + " --map nosuch --out rec.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "neither a built-in mapping")) << r.err;
  test::WriteFile(dir.File("semi.csv"), "t;b1x,b1y;b1z\n0;1;2\n");
  r = RunCli(dir.path().string(), "import semi.csv --out rec.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--separator")) << r.err;
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"semi.csv"}));  // no output written
}

TEST(ImportCli, FileOfMoreRowsThanAChunkStreamsAndALateBadRowLeavesNothing) {
  // 70000 rows: more than one chunk of 65536. t = i / 100, b1 = (i, -i, 2 i).
  TempDir dir;
  const std::size_t n = 70000;
  std::string text = "t,b1x,b1y,b1z\n";
  for (std::size_t i = 0; i < n; ++i) {
    const double x = double(i);
    text += fmt::format("{},{},{},{}\n", x / 100, x, -x, 2 * x);
  }
  test::WriteFile(dir.File("in.csv"), text);
  auto r = RunCli(dir.path().string(), "import in.csv --out rec.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  ReadOptions o;
  o.min_sensors = 1;
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"), o);
  ASSERT_EQ(rec.rows, n);
  for (std::size_t i = 0; i < n; i += 997) {
    const double x = double(i);
    EXPECT_EQ(rec.t_s[i], x / 100);
    EXPECT_EQ(rec.B(i, 0), Vec3(x, -x, 2 * x));
  }
  EXPECT_EQ(rec.B(n - 1, 0), Vec3(double(n - 1), -double(n - 1), 2 * double(n - 1)));
  // Row 69000 (line 69002, in the second chunk) unreadable: exit 2, nothing written.
  const std::string row = fmt::format("\n{},{},", 690.0, 69000.0);
  text.replace(text.find(row) + row.size(), 1, "?");
  test::WriteFile(dir.File("bad.csv"), text);
  r = RunCli(dir.path().string(), "import bad.csv --out bad.csv.out.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "bad.csv: line 69002, column 3 (b1y): expected a number, got '?69000'")) << r.err;
  r = RunCli(dir.path().string(), "import bad.csv --out bad.h5");
  EXPECT_EQ(r.status, 2);
  // The same file under other names, mapped: the bad row of a mapped column is
  // reported, in its chunk.
  text.replace(0, text.find('\n'), "t,X,Y,Z");
  test::WriteFile(dir.File("named.csv"), text);
  test::WriteFile(dir.File("xyz.toml"), "[time]\ncolumn = \"t\"\n[columns]\nb1x = \"X\"\nb1y = \"Y\"\nb1z = \"Z\"\n");
  r = RunCli(dir.path().string(), "import named.csv --map xyz.toml --out named.out.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "named.csv: line 69002, column 3 (Y): expected a number")) << r.err;
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"bad.csv", "in.csv", "named.csv", "rec.csv", "xyz.toml"}));
}

// A text column the mapping does not use (a note, a segment label) is no error; the
// same text in a mapped column is, naming its line and column.
TEST(ImportCli, TextInAColumnTheMappingDoesNotUseIsNoError) {
  TempDir dir;
  test::WriteFile(dir.File("flight.csv"), "time,note,X,Y,Z\n0,seg1,1,2,3\n0.1,seg1,4,5,6\n0.2,seg2,7,8,9\n");
  test::WriteFile(dir.File("map.toml"), "[time]\ncolumn = \"time\"\n[columns]\nb1x = \"X\"\nb1y = \"Y\"\nb1z = \"Z\"\n");
  auto r = RunCli(dir.path().string(), "import flight.csv --map map.toml --out rec.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const Recording rec = ReadRecordingCsv(dir.File("rec.csv"), [] {
    ReadOptions o;
    o.min_sensors = 1;
    return o;
  }());
  ASSERT_EQ(rec.rows, 3u);
  EXPECT_EQ(rec.B(2, 0), Vec3(7, 8, 9));
  test::WriteFile(dir.File("text.toml"), "[time]\ncolumn = \"time\"\n[columns]\nb1x = \"note\"\nb1y = \"Y\"\nb1z = \"Z\"\n");
  r = RunCli(dir.path().string(), "import flight.csv --map text.toml --out text.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "flight.csv: line 2, column 2 (note): expected a number, got 'seg1'")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("text.csv")));
}

}  // namespace
}  // namespace gradcomp
