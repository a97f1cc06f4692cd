// The columns a command reads (ReadOptions::columns) and skipping bad rows
// (ReadOptions::skip_bad_rows), in the whole-file and the chunked readers.
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <iterator>
#include <string>

#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;

// Header t, b1x..b4z; row r reads t = r and b = r + 1 + column/100 (nT).
std::string Text(int rows) {
  std::string s = fmt::format("t,{}\n", fmt::join(RequiredColumns(), ","));
  for (int r = 0; r < rows; ++r) {
    fmt::format_to(std::back_inserter(s), "{}", r);
    for (int c = 0; c < 12; ++c) fmt::format_to(std::back_inserter(s), ",{}.{}", r + 1, c + 10);
    s.push_back('\n');
  }
  return s;
}

// Replaces field `field` (0-based) of data row `row` (0-based) of Text().
std::string WithField(std::string text, int row, int field, const std::string& value) {
  std::size_t pos = text.find('\n') + 1;
  for (int r = 0; r < row; ++r) pos = text.find('\n', pos) + 1;
  for (int f = 0; f < field; ++f) pos = text.find(',', pos) + 1;
  const std::size_t end = text.find_first_of(",\n", pos);
  return text.replace(pos, end - pos, value);
}

TEST(RecordingColumns, AColumnNotReadIsNotChecked) {
  const std::string text = WithField(Text(5), 2, 0, "nan");  // t of data row 3 (file line 4)
  try {
    ParseRecordingCsv(text, "r.csv");
    FAIL() << "nan in t accepted when t is read";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "r.csv: line 4, column 1 (t)")) << e.what();
  }
  ReadOptions opt;
  opt.columns = kAllColumnGroups & ~kColumnsTime;
  const Recording rec = ParseRecordingCsv(text, "r.csv", opt);
  EXPECT_EQ(rec.rows, 5u);
  EXPECT_FALSE(rec.has_t);
  EXPECT_TRUE(rec.t_s.empty());
  EXPECT_DOUBLE_EQ(rec.B(2, 0)[0], 3.10);  // the row's fields are all read
  // The field columns are always read.
  opt.columns = 0;
  EXPECT_THROW(ParseRecordingCsv(WithField(Text(5), 1, 4, "nan"), "r.csv", opt), InputError);
}

TEST(RecordingSkip, BadRowsAreLeftOutCountedAndNamed) {
  std::string text = WithField(Text(6), 1, 3, "abc");  // line 3: b1z not a number
  text = WithField(text, 4, 12, "1e20");                // line 6: b4z out of range
  ReadOptions opt;
  opt.skip_bad_rows = true;
  const Recording rec = ParseRecordingCsv(text, "r.csv", opt);
  ASSERT_EQ(rec.rows, 4u);
  EXPECT_EQ(rec.skipped_rows, 2u);
  ASSERT_EQ(rec.skipped.size(), 2u);
  EXPECT_TRUE(Contains(rec.skipped[0], "line 3, column 4 (b1z): expected a number, got 'abc'")) << rec.skipped[0];
  EXPECT_TRUE(Contains(rec.skipped[1], "line 6, column 13 (b4z)")) << rec.skipped[1];
  // The rows kept, in order: data rows 0, 2, 3, 5.
  const double t[] = {0, 2, 3, 5};
  for (std::size_t s = 0; s < 4; ++s) {
    EXPECT_DOUBLE_EQ(rec.t_s[s], t[s]);
    EXPECT_DOUBLE_EQ(rec.B(s, 0)[0], t[s] + 1.10);
  }
  // A short row is skipped too; without the option the first bad row is the error.
  const std::string short_row = text + "7,1,2\n";
  EXPECT_EQ(ParseRecordingCsv(short_row, "r.csv", opt).skipped_rows, 3u);
  EXPECT_THROW(ParseRecordingCsv(text, "r.csv"), InputError);
}

TEST(RecordingSkip, OnlyTheFirstMessagesAreKept) {
  std::string text = Text(30);
  for (int r = 0; r < 25; ++r) text = WithField(text, r, 1, "x");
  ReadOptions opt;
  opt.skip_bad_rows = true;
  const Recording rec = ParseRecordingCsv(text, "r.csv", opt);
  EXPECT_EQ(rec.rows, 5u);
  EXPECT_EQ(rec.skipped_rows, 25u);
  EXPECT_EQ(rec.skipped.size(), Recording::kSkippedListed);
}

TEST(RecordingSkip, ChunkedReaderSkipsTheSameRows) {
  // Small chunks on two threads: a chunk whose rows are all bad, and counts merged in
  // file order.
  test::TempDir dir;
  std::string text = Text(40);
  for (int r : {3, 8, 9, 10, 11, 30}) text = WithField(text, r, 2, "nan");
  test::WriteFile(dir.File("r.csv"), text);
  ReadOptions opt;
  opt.skip_bad_rows = true;
  const Recording whole = ParseRecordingCsv(text, dir.File("r.csv"), opt);
  RecordingStream stream(dir.File("r.csv"), opt);
  StreamOptions so;
  so.chunk_rows = 4;
  so.threads = 2;
  std::vector<std::size_t> kept(10, 0), skipped(10, 0);
  stream.ForEachChunk(so, [&](std::size_t chunk, std::size_t, const Recording& rows) {
    kept[chunk] = rows.rows;
    skipped[chunk] = rows.skipped_rows;
  });
  EXPECT_EQ(kept[2], 0u);  // data rows 8..11, all bad
  EXPECT_EQ(skipped[2], 4u);
  const Recording chunked = ReadRecordingChunked(dir.File("r.csv"), opt);
  EXPECT_EQ(whole.rows, 34u);
  EXPECT_EQ(chunked.rows, whole.rows);
  EXPECT_EQ(chunked.skipped_rows, 6u);
  EXPECT_EQ(chunked.skipped, whole.skipped);
  EXPECT_EQ(chunked.b_nT, whole.b_nT);
  EXPECT_EQ(chunked.t_s, whole.t_s);
}

}  // namespace
}  // namespace gradcomp
