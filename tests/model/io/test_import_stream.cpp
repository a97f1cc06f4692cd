// The chunked import (model/io/import_stream.hpp) on files of more rows than a chunk:
// the values written are those computed here from how the files were made, the
// messages name the exact line or row of a late bad row, and nothing is left behind.
#include <gtest/gtest.h>

#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <string>
#include <vector>

#include "model/io/column_map.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/io/import_stream.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

constexpr std::size_t kChunk = 7;  // rows per chunk: every file below spans several

// Imports `in` through `map` (empty: identity) into `out` in chunks of `chunk` rows.
ImportSummary RunChunkedImport(const std::string& in, const std::string& map, const std::string& out,
                               std::optional<double> line = std::nullopt, std::size_t chunk = kChunk) {
  FlightChunkReader reader(in, std::nullopt, {}, chunk);
  ImportOptions opt;
  opt.line = line;
  return ImportFlightChunks(reader, map.empty() ? IdentityMap(reader.header()) : LoadColumnMap(map), opt, out,
                            "test");
}

// What the whole path says for the same import.
std::string WholeError(const std::string& in, const std::string& map) {
  return InputErrorMessage([&] {
    const ColumnTable t = ReadFlightFile(in);
    (void)ApplyColumnMap(t, map.empty() ? IdentityMap(t) : LoadColumnMap(map));
  });
}

// A CSV of n rows under gradcomp's names: t = 0.5 i, b1 = (i, 2 i, -i), f_nT = 1000 + i.
std::string RampCsv(std::size_t n) {
  std::string s = "# made by the test\nt,b1x,b1y,b1z,f_nT\n";
  for (std::size_t i = 0; i < n; ++i)
    s += fmt::format("{},{},{},{},{}\n", 0.5 * double(i), double(i), 2.0 * double(i), -double(i), 1000.0 + double(i));
  return s;
}

TEST(ImportStream, CsvOfManyChunksGivesTheRowsValues) {
  TempDir dir;
  const std::size_t n = 5 * kChunk + 3;
  test::WriteFile(dir.File("in.csv"), RampCsv(n));
  const ImportSummary s = RunChunkedImport(dir.File("in.csv"), "", dir.File("out.csv"));
  EXPECT_EQ(s.rows, n);
  const ColumnTable back = ReadCsvTable(dir.File("out.csv"));
  ASSERT_EQ(back.names, (std::vector<std::string>{"t", "b1x", "b1y", "b1z", "f_nT"}));
  ASSERT_EQ(back.columns[0].size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = double(i);
    EXPECT_EQ(back.columns[0][i], 0.5 * x);
    EXPECT_EQ(back.columns[1][i], x);
    EXPECT_EQ(back.columns[2][i], 2 * x);
    EXPECT_EQ(back.columns[3][i], -x);
    EXPECT_EQ(back.columns[4][i], 1000 + x);
  }
  EXPECT_EQ(test::ReadFile(dir.File("out.csv")).substr(0, 30), "# test\nt,b1x,b1y,b1z,f_nT\n0,0,");
}

TEST(ImportStream, XyzLineUnitsAndAxesAcrossChunks) {
  // Two flight lines of 20 rows each, in uT; the sensor is mounted turned (body x =
  // -sensor y, body y = +sensor x, body z = sensor z); line 2 is imported.
  TempDir dir;
  std::string s = "/ comment\n/   LINE   TIME      X      Y      Z\n";
  for (int line = 1; line <= 2; ++line)
    for (int i = 0; i < 20; ++i)
      s += fmt::format("{:7} {:6} {:6} {:6} {:6}\n", line, 100 * line + i, 0.001 * (i + 1), 0.002 * (i + 1),
                       0.003 * (i + 1));
  test::WriteFile(dir.File("in.xyz"), s);
  test::WriteFile(dir.File("m.toml"),
                  "line_column = \"LINE\"\nfield_unit = \"uT\"\n[time]\ncolumn = \"TIME\"\n"
                  "[columns]\nb1x = \"X\"\nb1y = \"Y\"\nb1z = \"Z\"\n[axes]\nb1 = [\"-y\", \"+x\", \"+z\"]\n");
  const ImportSummary r = RunChunkedImport(dir.File("in.xyz"), dir.File("m.toml"), dir.File("out.csv"), 2.0);
  EXPECT_EQ(r.rows, 20u);
  const ColumnTable back = ReadCsvTable(dir.File("out.csv"));
  ASSERT_EQ(back.columns.size(), 4u);
  ASSERT_EQ(back.columns[0].size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    const double k = double(i + 1);
    EXPECT_EQ(back.columns[0][i], 200.0 + double(i));
    EXPECT_NEAR(back.columns[1][i], -2.0 * k, 1e-9);  // -sensor y, in nT
    EXPECT_NEAR(back.columns[2][i], 1.0 * k, 1e-9);
    EXPECT_NEAR(back.columns[3][i], 3.0 * k, 1e-9);
  }
  // A line the file lacks: the lines it has, as the whole path lists them.
  const std::string m = InputErrorMessage([&] { RunChunkedImport(dir.File("in.xyz"), dir.File("m.toml"), dir.File("o2.csv"), 3.0); });
  EXPECT_TRUE(Contains(m, "no rows with LINE = 3 (the file has lines 1, 2)")) << m;
}

TEST(ImportStream, LateBadRowNamesItsLineAndLeavesNoOutput) {
  TempDir dir;
  std::string s = RampCsv(6 * kChunk);
  // Line 2 + 40 (the comment, the header, then rows): an unreadable number.
  const std::size_t at = s.find(fmt::format("\n{},", 0.5 * 39)) + 1;
  s.replace(s.find(',', at) + 1, 2, "x9");
  test::WriteFile(dir.File("in.csv"), s);
  for (const char* out : {"out.csv", "out.h5"}) {
    const std::string m = InputErrorMessage([&] { RunChunkedImport(dir.File("in.csv"), "", dir.File(out)); });
    EXPECT_TRUE(Contains(m, dir.File("in.csv") + ": line 42, column 2 (b1x): expected a number, got 'x9'")) << m;
    EXPECT_EQ(dir.Entries(), std::vector<std::string>{"in.csv"});
  }
}

TEST(ImportStream, LateMissingValueAndGapAreTheWholePathsMessages) {
  TempDir dir;
  std::string s = RampCsv(6 * kChunk);
  s.replace(s.find(fmt::format("\n{},{},{},", 0.5 * 37, 37.0, 74.0)) + 1, fmt::format("{},{},{},", 18.5, 37.0, 74.0).size(),
            "18.5,37,,");  // b1y missing on line 2 + 38
  test::WriteFile(dir.File("holes.csv"), s);
  const std::string m = InputErrorMessage([&] { RunChunkedImport(dir.File("holes.csv"), "", dir.File("out.csv")); });
  EXPECT_TRUE(Contains(m, "holes.csv: line 40, column b1y (b1y): missing value")) << m;
  EXPECT_EQ(m, WholeError(dir.File("holes.csv"), ""));
  // A gap late in t: reported at its line, with the median step of all rows.
  std::string g = "t,b1x,b1y,b1z\n";
  for (int i = 0; i < 40; ++i) g += fmt::format("{},1,2,3\n", i < 33 ? 0.25 * i : 0.25 * i + 1.0);
  test::WriteFile(dir.File("gap.csv"), g);
  const std::string gm = InputErrorMessage([&] { RunChunkedImport(dir.File("gap.csv"), "", dir.File("out.csv")); });
  EXPECT_TRUE(Contains(gm, "gap.csv: line 35: gap in t: 9.25 s after 8 s, where samples are 0.25 s apart")) << gm;
  EXPECT_EQ(gm, WholeError(dir.File("gap.csv"), ""));
  // Two errors: the whole path checks t over all rows before the values, so a late
  // t that goes back wins over an early missing value.
  std::string two = "t,b1x,b1y,b1z\n0,1,,3\n";
  for (int i = 1; i < 30; ++i) two += fmt::format("{},1,2,3\n", i == 25 ? 3.0 : double(i));
  test::WriteFile(dir.File("two.csv"), two);
  const std::string tm = InputErrorMessage([&] { RunChunkedImport(dir.File("two.csv"), "", dir.File("out.csv")); });
  EXPECT_TRUE(Contains(tm, "two.csv: line 27: t = 3 s does not increase after 24 s")) << tm;
  EXPECT_EQ(tm, WholeError(dir.File("two.csv"), ""));
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"gap.csv", "holes.csv", "two.csv"}));
}

TEST(ImportStream, Hdf5FlightFileReadsOnlyTheMappedColumnsInHyperslabs) {
  TempDir dir;
  const std::size_t n = 4 * kChunk + 5;
  std::vector<double> t(n), x(n), y(n), z(n), unused(n + 9, 7.0);
  for (std::size_t i = 0; i < n; ++i) t[i] = 0.1 * double(i), x[i] = 3.0 * double(i), y[i] = -1.5, z[i] = double(i * i);
  // `unused` is longer than the others: a mapping that does not take it does not care.
  WriteHdf5Columns(dir.File("flight.h5"), {"tt", "fx", "fy", "fz", "unused"}, {t, x, y, z, unused}, {});
  test::WriteFile(dir.File("m.toml"), "[time]\ncolumn = \"tt\"\n[columns]\nb1x = \"fx\"\nb1y = \"fy\"\nb1z = \"fz\"\n");
  const ImportSummary s = RunChunkedImport(dir.File("flight.h5"), dir.File("m.toml"), dir.File("rec.h5"));
  EXPECT_EQ(s.rows, n);
  const Hdf5RecordingFile f(dir.File("rec.h5"));
  ASSERT_EQ(f.names(), (std::vector<std::string>{"t", "b1x", "b1y", "b1z"}));
  ASSERT_EQ(f.rows(), n);
  EXPECT_EQ(f.comments(), std::vector<std::string>{"# test"});
  const std::vector<const std::vector<double>*> want = {&t, &x, &y, &z};
  for (std::size_t c = 0; c < 4; ++c) {
    std::vector<double> got(n);
    f.Read(c, 0, n, got.data());
    EXPECT_EQ(got, *want[c]) << f.names()[c];
  }
  // A late missing value in an HDF5 file: its row, and no output.
  x[n - 2] = std::numeric_limits<double>::quiet_NaN();
  WriteHdf5Columns(dir.File("nan.h5"), {"tt", "fx", "fy", "fz"}, {t, x, y, z}, {});
  const std::string m = InputErrorMessage([&] { RunChunkedImport(dir.File("nan.h5"), dir.File("m.toml"), dir.File("bad.h5")); });
  EXPECT_TRUE(Contains(m, fmt::format("nan.h5: row {}, column fx (b1x): missing value", n - 1))) << m;
  EXPECT_EQ(m, WholeError(dir.File("nan.h5"), dir.File("m.toml")));
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"flight.h5", "m.toml", "nan.h5", "rec.h5"}));
}

TEST(ImportStream, IrregularClockOfManyDistinctStepsStillFindsTheGap) {
  // More distinct time steps (65599) than the chunked gap check tabulates: the median
  // is found by reading the times again, and the message is the whole path's.
  TempDir dir;
  const std::size_t n = 70000;
  std::vector<double> t(n), b(n);
  double now = 0;
  for (std::size_t i = 0; i < n; ++i) {
    t[i] = now;
    b[i] = double(i);
    now += 1.0 + 1e-7 * double(i % 65599);
  }
  WriteHdf5Columns(dir.File("clock.h5"), {"t", "b1x", "b1y", "b1z"}, {t, b, b, b}, {});
  EXPECT_EQ(RunChunkedImport(dir.File("clock.h5"), "", dir.File("out.h5"), std::nullopt, 4096).rows, n);
  const Hdf5RecordingFile f(dir.File("out.h5"));
  std::vector<double> got(n);
  f.Read(0, 0, n, got.data());
  EXPECT_EQ(got, t);
  f.Read(1, 0, n, got.data());
  EXPECT_EQ(got, b);
  // A gap of 5 s after row 69991 (1-based): 5 > 1.5 x the median step (about 1.003 s).
  for (std::size_t i = 69991; i < n; ++i) t[i] += 4.0;
  WriteHdf5Columns(dir.File("gap.h5"), {"t", "b1x", "b1y", "b1z"}, {t, b, b, b}, {});
  const std::string m = InputErrorMessage([&] { RunChunkedImport(dir.File("gap.h5"), "", dir.File("bad.csv"), std::nullopt, 4096); });
  EXPECT_TRUE(Contains(m, "gap.h5: row 69992: gap in t")) << m;
  EXPECT_EQ(m, WholeError(dir.File("gap.h5"), ""));
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"clock.h5", "gap.h5", "out.h5"}));
}

}  // namespace
}  // namespace gradcomp
