// Recording CSV: writer/reader round trip and every documented input error.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "model/io/recording_csv.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::RandomVec;
using test::TempDir;

// Samples with awkward values: no short decimal form, tiny, large, negative zero.
std::vector<SimulatedSample> AwkwardSamples(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<SimulatedSample> out(n);
  for (std::size_t s = 0; s < n; ++s) {
    auto& smp = out[s];
    smp.pose.t_s = static_cast<double>(s) / 3.0;
    smp.pose.attitude = Attitude{rng.Uniform(-180, 180), rng.Uniform(-90, 90), rng.Uniform(-180, 180)};
    for (auto& b : smp.b_nT) b = RandomVec(rng, 7e4);
    for (int i = 0; i < 9; ++i) {
      smp.gref(i / 3, i % 3) = rng.Normal() * std::pow(10.0, rng.Uniform(-8, 4));
      smp.gtrue(i / 3, i % 3) = rng.Normal() * std::pow(10.0, rng.Uniform(-8, 4));
    }
  }
  if (n > 0) {
    out[0].b_nT[0] = Vec3(0.1 + 0.2, 1.0 / 3.0, -0.0);
    out[0].b_nT[1] = Vec3(1e9, -1e9, std::nextafter(1.0, 2.0));
    out[0].gref(0, 0) = 1e-300;
    out[0].gtrue(2, 2) = -2.5e-17;
  }
  return out;
}

Recording RoundTrip(const TempDir& dir, const std::vector<SimulatedSample>& samples) {
  const std::string path = dir.File("rec.csv");
  WriteRecordingCsv(path, samples, "a comment line");
  return ReadRecordingCsv(path);
}

TEST(Recording, RoundTripIsExact) {
  TempDir dir;
  const auto samples = AwkwardSamples(40, 601);
  const Recording rec = RoundTrip(dir, samples);
  ASSERT_EQ(rec.rows, samples.size());
  EXPECT_TRUE(rec.has_t);
  EXPECT_TRUE(rec.has_attitude);
  EXPECT_TRUE(rec.has_gref);
  EXPECT_TRUE(rec.has_gtrue);
  EXPECT_EQ(rec.source, dir.File("rec.csv"));
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const auto& smp = samples[s];
    EXPECT_EQ(rec.t_s[s], smp.pose.t_s) << "row " << s;
    EXPECT_EQ(rec.attitude[3 * s + 0], smp.pose.attitude.roll_deg) << "row " << s;
    EXPECT_EQ(rec.attitude[3 * s + 1], smp.pose.attitude.pitch_deg) << "row " << s;
    EXPECT_EQ(rec.attitude[3 * s + 2], smp.pose.attitude.yaw_deg) << "row " << s;
    for (int i = 0; i < 4; ++i) EXPECT_EQ(rec.B(s, i), smp.b_nT[i]) << "row " << s << " sensor " << i + 1;
    EXPECT_EQ(rec.Gref(s), smp.gref) << "row " << s;
    EXPECT_EQ(rec.Gtrue(s), smp.gtrue) << "row " << s;
  }
  // Exact equality above compares -0.0 and 0.0 as equal; the sign survives too.
  EXPECT_TRUE(std::signbit(rec.B(0, 0).z()));
}

TEST(Recording, RoundTripOfASimulation) {
  Scenario sc;
  sc.positions_m = {Vec3::Zero(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  sc.vehicle = Lv2013Vehicle();
  sc.targets = {Dipole{Vec3(0, 0, 15), Vec3(2000, 1000, 3000)}};
  sc.trajectory.spread_m = 4.0;
  sc.noise.sigma_nT = 0.3;
  const auto samples = Simulate(sc, 60, 77);
  TempDir dir;
  const Recording rec = RoundTrip(dir, samples);
  ASSERT_EQ(rec.rows, samples.size());
  for (std::size_t s = 0; s < samples.size(); ++s) {
    for (int i = 0; i < 4; ++i) EXPECT_EQ(rec.B(s, i), samples[s].b_nT[i]);
    EXPECT_EQ(rec.Gref(s), samples[s].gref);
    EXPECT_EQ(rec.Gtrue(s), samples[s].gtrue);
  }
}

TEST(Recording, WriterHeaderHasEverySpecColumn) {
  TempDir dir;
  const std::string path = dir.File("rec.csv");
  WriteRecordingCsv(path, AwkwardSamples(3, 602), "hello");
  const std::string text = test::ReadFile(path);
  EXPECT_EQ(text.rfind("# hello\n", 0), 0u) << text.substr(0, 40);
  const std::size_t start = text.find('\n') + 1;
  const std::string header = text.substr(start, text.find('\n', start) - start);
  std::string expected = "t,roll,pitch,yaw";
  for (int i = 1; i <= 4; ++i)
    for (const char* a : {"x", "y", "z"}) expected += std::string(",b") + std::to_string(i) + a;
  for (const char* g : {"gref_", "gtrue_"})
    for (const char* s : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"}) expected += std::string(",") + g + s;
  EXPECT_EQ(header, expected);
  // No temporary file is left next to the output.
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"rec.csv"});
}

TEST(Recording, OutputHasTheModeOfANewFile) {
  // Written through a mkstemp temporary (0600): the result must still be readable as
  // any file the user creates (0666 less the umask), not private to the owner.
  TempDir dir;
  const std::string path = dir.File("rec.csv");
  WriteRecordingCsv(path, AwkwardSamples(2, 605));
  EXPECT_EQ(test::FileMode(path), test::NewFileMode()) << std::oct << test::FileMode(path);
}

TEST(Recording, WriteIntoMissingDirectoryThrowsInputError) {
  TempDir dir;
  EXPECT_THROW(WriteRecordingCsv(dir.File("no/such/dir.csv"), AwkwardSamples(2, 603)), InputError);
}

// The 12 required columns, in SPEC order, as a header fragment.
std::string BHeader() {
  std::string h;
  for (const auto& c : RequiredColumns()) {
    if (!h.empty()) h += ',';
    h += c;
  }
  return h;
}

std::string BRow(double base) {
  std::string r;
  for (int i = 0; i < 12; ++i) {
    if (i > 0) r += ',';
    r += std::to_string(base + i);
  }
  return r;
}

TEST(Recording, RequiredColumnsAreSpecOrder) {
  EXPECT_EQ(BHeader(), "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z");
}

TEST(Recording, ColumnOrderIsFreeAndUnknownColumnsAreIgnored) {
  // Reverse order, unknown columns between, an unknown non-numeric value.
  std::string header = "note";
  for (int i = 11; i >= 0; --i) header += "," + RequiredColumns()[static_cast<std::size_t>(i)];
  header += ",extra,t";
  std::string text = header + "\n";
  for (int row = 0; row < 3; ++row) {
    text += "anything goes";
    for (int i = 11; i >= 0; --i) {
      text += ',';
      text += std::to_string(100 * row + i);
    }
    text += ",,";
    text += std::to_string(0.5 * row);
    text += '\n';
  }
  const Recording rec = ParseRecordingCsv(text, "mem.csv");
  ASSERT_EQ(rec.rows, 3u);
  EXPECT_TRUE(rec.has_t);
  EXPECT_FALSE(rec.has_gref);
  EXPECT_FALSE(rec.has_gtrue);
  EXPECT_FALSE(rec.has_attitude);
  for (std::size_t row = 0; row < 3; ++row) {
    for (int i = 0; i < 12; ++i) EXPECT_EQ(rec.Row(row)[i], 100.0 * static_cast<double>(row) + i);
    EXPECT_EQ(rec.t_s[row], 0.5 * static_cast<double>(row));
  }
}

TEST(Recording, AcceptsBomCrlfCommentsAndBlankLines) {
  const std::string text = "\xEF\xBB\xBF# produced by hand\r\n#another comment\r\n\r\n" + BHeader() +
                           "\r\n" + BRow(1) + "\r\n\r\n" + BRow(2) + "\r\n";
  const Recording rec = ParseRecordingCsv(text, "bom.csv");
  ASSERT_EQ(rec.rows, 2u);
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(rec.Row(0)[i], 1.0 + i);
    EXPECT_EQ(rec.Row(1)[i], 2.0 + i);
  }
  // No trailing newline, spaces around fields, a leading '+'.
  const std::string loose = " b1x , b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n +1.5 ,2,3,4,5,6,7,8,9,10,11,-1e-3";
  const Recording r2 = ParseRecordingCsv(loose, "loose.csv");
  ASSERT_EQ(r2.rows, 1u);
  EXPECT_EQ(r2.Row(0)[0], 1.5);
  EXPECT_EQ(r2.Row(0)[11], -1e-3);
}

TEST(Recording, KeepLinesAndSlice) {
  const std::string text = "# c\n" + BHeader() + ",label\n" + BRow(1) + ",a\n" + BRow(2) + ",b\n" + BRow(3) + ",c\n";
  ReadOptions opt;
  opt.keep_lines = true;
  const Recording rec = ParseRecordingCsv(text, "k.csv", opt);
  ASSERT_EQ(rec.rows, 3u);
  EXPECT_EQ(rec.header_line, BHeader() + ",label");
  ASSERT_EQ(rec.lines.size(), 3u);
  EXPECT_EQ(rec.lines[1], BRow(2) + ",b");
  const Recording part = rec.Slice(1, 2);
  ASSERT_EQ(part.rows, 2u);
  EXPECT_EQ(part.Row(0)[0], 2.0);
  EXPECT_EQ(part.Row(1)[11], 14.0);
  EXPECT_EQ(part.lines[1], BRow(3) + ",c");
  EXPECT_EQ(part.header_line, rec.header_line);
}

TEST(Recording, SliceKeepsTruthColumns) {
  TempDir dir;
  const auto samples = AwkwardSamples(10, 604);
  const Recording rec = RoundTrip(dir, samples).Slice(4, 3);
  ASSERT_EQ(rec.rows, 3u);
  EXPECT_TRUE(rec.has_gref);
  for (std::size_t s = 0; s < 3; ++s) {
    EXPECT_EQ(rec.Gref(s), samples[s + 4].gref);
    EXPECT_EQ(rec.Gtrue(s), samples[s + 4].gtrue);
    EXPECT_EQ(rec.t_s[s], samples[s + 4].pose.t_s);
    EXPECT_EQ(rec.attitude[3 * s + 2], samples[s + 4].pose.attitude.yaw_deg);
  }
}

// ---- errors ----------------------------------------------------------------------

std::string ParseError(const std::string& text) {
  return InputErrorMessage([&] { ParseRecordingCsv(text, "bad.csv"); });
}

void ExpectAll(const std::string& msg, std::initializer_list<const char*> parts) {
  for (const char* p : parts) EXPECT_TRUE(Contains(msg, p)) << "'" << p << "' not in: " << msg;
}

TEST(RecordingErrors, MissingRequiredColumnIsNamed) {
  const std::string header = "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b4x,b4y,b4z";  // no b3z
  const std::string msg = ParseError(header + "\n1,2,3,4,5,6,7,8,9,10,11\n");
  ExpectAll(msg, {"bad.csv", "line 1", "b3z", "missing"});
}

TEST(RecordingErrors, DuplicatedHeaderName) {
  const std::string msg = ParseError("# comment\n" + BHeader() + ",b2y\n" + BRow(0) + ",1\n");
  ExpectAll(msg, {"bad.csv", "line 2", "b2y", "twice"});
}

TEST(RecordingErrors, EmptyHeaderName) {
  ExpectAll(ParseError(BHeader() + ",,t\n" + BRow(0) + ",1,2\n"), {"line 1", "column 13", "empty"});
}

TEST(RecordingErrors, NonNumericField) {
  std::string bad = BRow(0);
  bad.replace(bad.find("4.000000"), 8, "abc");  // column 5: b2y
  const std::string msg = ParseError(BHeader() + "\n" + BRow(0) + "\n" + bad + "\n");
  ExpectAll(msg, {"bad.csv", "line 3", "column 5", "b2y", "abc", "number"});
  // Trailing garbage and an empty field are not numbers either.
  ExpectAll(ParseError(BHeader() + "\n1,2,3,4,5,6,7,8,9,10,11,12x\n"), {"line 2", "column 12", "b4z"});
  ExpectAll(ParseError(BHeader() + "\n1,2,3,4,,6,7,8,9,10,11,12\n"), {"line 2", "column 5", "b2y"});
}

TEST(RecordingErrors, NanAndInfAreRejected) {
  for (const char* v : {"nan", "NaN", "inf", "-inf", "Infinity", "1e400"}) {
    const std::string msg = ParseError(BHeader() + "\n1,2,3,4,5,6,7," + std::string(v) + ",9,10,11,12\n");
    ExpectAll(msg, {"line 2", "column 8", "b3y", "finite"});
  }
  // Also in an optional numeric column.
  ExpectAll(ParseError("t," + BHeader() + "\nnan," + BRow(0) + "\n"), {"line 2", "column 1", "(t)"});
}

TEST(RecordingErrors, HugeValueIsOutOfRange) {
  const std::string msg = ParseError(BHeader() + "\n1,2,3,4,5,6,7,8,9,10,11,1e300\n");
  ExpectAll(msg, {"line 2", "column 12", "b4z", "range"});
  // Also in a tensor column.
  std::string header = BHeader(), row = BRow(0);
  for (const char* s : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"}) {
    header += std::string(",gref_") + s;
    row += std::string(s) == "yz" ? ",-1e300" : ",0";
  }
  ExpectAll(ParseError(header + "\n" + row + "\n"), {"line 2", "column 18", "gref_yz", "range"});
}

TEST(RecordingErrors, ShortAndLongRows) {
  ExpectAll(ParseError(BHeader() + "\n" + BRow(0) + "\n1,2,3\n"), {"bad.csv", "line 3", "too few", "12"});
  ExpectAll(ParseError(BHeader() + "\n" + BRow(0) + ",13\n"), {"bad.csv", "line 2", "too many", "12"});
}

TEST(RecordingErrors, EmptyFileAndHeaderOnly) {
  ExpectAll(ParseError(""), {"bad.csv", "empty"});
  ExpectAll(ParseError("# only a comment\n\n   \n"), {"bad.csv", "empty"});
  ExpectAll(ParseError("\xEF\xBB\xBF"), {"bad.csv", "empty"});
  ExpectAll(ParseError(BHeader() + "\n"), {"bad.csv", "no data rows"});
  ExpectAll(ParseError("# c\n" + BHeader() + "\n\n\n"), {"bad.csv", "no data rows", "line 2"});
}

TEST(RecordingErrors, IncompleteOptionalGroups) {
  ExpectAll(ParseError(BHeader() + ",gref_xx,gref_yy\n" + BRow(0) + ",1,2\n"),
            {"line 1", "incomplete", "gref", "gref_xy", "gref_zz"});
  std::string header = BHeader(), row = BRow(0);
  for (const char* s : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy"}) {  // no gtrue_zz
    header += std::string(",gtrue_") + s;
    row += ",0";
  }
  ExpectAll(ParseError(header + "\n" + row + "\n"), {"incomplete", "gtrue", "gtrue_zz"});
  ExpectAll(ParseError(BHeader() + ",roll,yaw\n" + BRow(0) + ",1,2\n"), {"incomplete", "pitch"});
}

TEST(RecordingErrors, LineNumbersCountCommentsAndBlankLines) {
  const std::string text = "# one\n# two\n\n" + BHeader() + "\n" + BRow(0) + "\n\n" + BRow(1) + "\n1,2,x,4,5,6,7,8,9,10,11,12\n";
  ExpectAll(ParseError(text), {"line 8", "column 3", "b1z"});
  // CRLF does not change the count.
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  ExpectAll(ParseError(crlf), {"line 8", "column 3", "b1z"});
}

TEST(RecordingErrors, MissingFileNamesThePath) {
  TempDir dir;
  const std::string path = dir.File("absent.csv");
  const std::string msg = InputErrorMessage([&] { ReadRecordingCsv(path); });
  EXPECT_TRUE(Contains(msg, path)) << msg;
}

TEST(RecordingErrors, ReadRecordingCsvReportsThePathAndLine) {
  TempDir dir;
  const std::string path = dir.File("bad.csv");
  test::WriteFile(path, BHeader() + "\n" + BRow(0) + "\n1,2\n");
  const std::string msg = InputErrorMessage([&] { ReadRecordingCsv(path); });
  ExpectAll(msg, {"line 3", "too few"});
  EXPECT_TRUE(Contains(msg, path)) << msg;
}

// A one-sensor recording (gradcomp import of a single fluxgate and a scalar
// magnetometer) for one-sensor models; four-sensor commands still refuse it.
TEST(Recording, OneSensorRecordingWithScalarMagnetometer) {
  const std::string text = "t,b1x,b1y,b1z,f_nT\n0,1,2,3,50000.5\n0.1,4,5,6,50001\n";
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ParseRecordingCsv(text, "one.csv"); }),
                       "missing required column(s) b2x"));
  ReadOptions o;
  o.min_sensors = 1;
  const Recording rec = ParseRecordingCsv(text, "one.csv", o);
  ASSERT_EQ(rec.rows, 2u);
  EXPECT_EQ(rec.sensors, 1);
  EXPECT_EQ(rec.B(1, 0), Vec3(4, 5, 6));
  EXPECT_TRUE(std::isnan(rec.B(0, 1).x()));  // absent sensors are NaN
  ASSERT_TRUE(rec.has_f);
  EXPECT_EQ(rec.f_nT[0], 50000.5);
  EXPECT_EQ(rec.Slice(1, 1).f_nT[0], 50001.0);
  // Sensors after a gap, or half present, are refused with the columns named.
  const std::string gap = "b1x,b1y,b1z,b3x,b3y,b3z\n1,2,3,4,5,6\n";
  std::string m = InputErrorMessage([&] { ParseRecordingCsv(gap, "gap.csv", o); });
  EXPECT_TRUE(Contains(m, "missing column(s) b2x, b2y, b2z")) << m;
  m = InputErrorMessage([&] { ParseRecordingCsv("b1x,b1y,b1z,b2x\n1,2,3,4\n", "half.csv", o); });
  EXPECT_TRUE(Contains(m, "missing column(s) b2y, b2z")) << m;
  m = InputErrorMessage([&] { ParseRecordingCsv("b1x,b1y,b1z,f_nT\n1,2,3,x\n", "f.csv", o); });
  EXPECT_TRUE(Contains(m, "f.csv: line 2, column 4 (f_nT): expected a number")) << m;
}

// Spreadsheet exports (issue: data from elsewhere): each dialect reads to the same
// numbers as the plain file, or is refused naming the dialect and the options.
TEST(RecordingDialects, SpreadsheetExportsReadLikeThePlainFile) {
  const std::string names = "t,b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z";
  const std::string plain = names + "\n0.5,1.25,2,3,4,5,6,7,8,9,10,11,12\n1.5,-1.5,2,3,4,5,6,7,8,9,10,11,12.75\n";
  const Recording ref = ParseRecordingCsv(plain, "plain.csv");
  auto same = [&](const std::string& text, const std::string& what) {
    const Recording r = ParseRecordingCsv(text, what);
    ASSERT_EQ(r.rows, ref.rows) << what;
    EXPECT_EQ(r.b_nT, ref.b_nT) << what;
    EXPECT_EQ(r.t_s, ref.t_s) << what;
  };
  auto replace = [](std::string s, char from, const std::string& to) {
    std::string o;
    for (char c : s) o += c == from ? to : std::string(1, c);
    return o;
  };
  same(replace(plain, ',', ";"), "semicolon.csv");
  same(replace(plain, ',', "\t"), "tab.csv");
  // Decimal commas with ';' (what a German spreadsheet writes), CRLF, trailing column.
  std::string excel = replace(replace(plain, ',', ";"), '.', ",");
  excel = replace(excel, '\n', ";\r\n");
  same(excel, "excel.csv");
  // Quoted header names and fields.
  std::string quoted = "\"t\"";
  for (const char* n : {"b1x", "b1y", "b1z", "b2x", "b2y", "b2z", "b3x", "b3y", "b3z", "b4x", "b4y", "b4z"})
    quoted += std::string(",\"") + n + "\"";
  quoted += "\n\"0.5\",1.25,2,3,4,5,6,7,8,9,10,11,12\n1.5,\"-1.5\",2,3,4,5,6,7,8,9,10,11,12.75\n";
  same(quoted, "quoted.csv");
  same(replace(plain, '\n', ",\n"), "trailing-comma.csv");
}

TEST(RecordingDialects, GuessesAreRefusedNamingTheOptions) {
  const std::string mixed = "t;b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n0;1,2,3,4,5,6,7,8,9,10,11,12\n";
  std::string m = InputErrorMessage([&] { ParseRecordingCsv(mixed, "mixed.csv"); });
  EXPECT_TRUE(Contains(m, "more than one kind of separator")) << m;
  EXPECT_TRUE(Contains(m, "gradcomp import mixed.csv --separator")) << m;
  const std::string thousands = "t;b1x;b1y;b1z;b2x;b2y;b2z;b3x;b3y;b3z;b4x;b4y;b4z\n0;1.234,5;2;3;4;5;6;7;8;9;10;11;12\n";
  m = InputErrorMessage([&] { ParseRecordingCsv(thousands, "th.csv"); });
  EXPECT_TRUE(Contains(m, "--decimal")) << m;
  // A line number after the normalisation is still the file's.
  const std::string bad = "# c\nt;b1x;b1y;b1z;b2x;b2y;b2z;b3x;b3y;b3z;b4x;b4y;b4z\n0;1;2;3;4;5;6;7;8;9;10;11;12\n0;x;2;3;4;5;6;7;8;9;10;11;12\n";
  m = InputErrorMessage([&] { ParseRecordingCsv(bad, "b.csv"); });
  EXPECT_TRUE(Contains(m, "b.csv: line 4, column 2 (b1x)")) << m;
}

}  // namespace
}  // namespace gradcomp
