// Reading a recording chunk by chunk: the rows, line numbers and errors of the
// whole-file reader, for any chunk size and thread count.
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <mutex>
#include <string>
#include <vector>

#include <sys/stat.h>

#include "model/io/atomic_file.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::TempDir;

// A recording CSV with a comment, a blank line after the header, blank lines every
// 17 rows and at the end, gref columns and one unknown column. Values are random
// 17-digit numbers, so any misplaced or re-rounded value shows.
std::string RecordingText(std::size_t rows, std::uint64_t seed) {
  Rng rng(seed);
  std::string t = "# a comment\nt,note";
  for (const auto& c : RequiredColumns()) t += "," + c;
  for (const char* s : kTensorSuffix) t += fmt::format(",gref_{}", s);
  t += "\n\n";
  for (std::size_t r = 0; r < rows; ++r) {
    t += fmt::format("{},{}", static_cast<double>(r) * 0.01, r);
    for (int c = 0; c < 12 + 9; ++c) t += fmt::format(",{:.17g}", rng.Uniform(-5e4, 5e4));
    t += "\n";
    if (r % 17 == 3) t += "  \n";
  }
  return t + "\n\n";
}

std::string Write(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.File(name);
  test::WriteFile(path, text);
  return path;
}

struct Collected {
  std::vector<double> b_nT, gref, t_s;
  std::vector<std::size_t> chunk_rows;
  std::size_t rows = 0;
};

Collected Stream(const std::string& path, std::size_t chunk_rows, std::size_t align, int threads) {
  RecordingStream stream(path);
  std::vector<Recording> parts;
  std::vector<std::size_t> firsts;
  std::mutex mu;
  StreamOptions so;
  so.chunk_rows = chunk_rows, so.align_row = align, so.threads = threads;
  const std::size_t rows = stream.ForEachChunk(so, [&](std::size_t chunk, std::size_t first_row, const Recording& r) {
    const std::lock_guard<std::mutex> lock(mu);
    if (parts.size() <= chunk) parts.resize(chunk + 1), firsts.resize(chunk + 1);
    parts[chunk] = r;
    firsts[chunk] = first_row;
  });
  Collected c;
  c.rows = rows;
  std::size_t expected_first = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    EXPECT_EQ(firsts[k], expected_first) << "chunk " << k;
    expected_first += parts[k].rows;
    c.chunk_rows.push_back(parts[k].rows);
    c.b_nT.insert(c.b_nT.end(), parts[k].b_nT.begin(), parts[k].b_nT.end());
    c.gref.insert(c.gref.end(), parts[k].gref.begin(), parts[k].gref.end());
    c.t_s.insert(c.t_s.end(), parts[k].t_s.begin(), parts[k].t_s.end());
  }
  EXPECT_EQ(expected_first, rows);
  return c;
}

bool SameBitsStream(const std::vector<double>& a, const std::vector<double>& b) {
  // memcmp may not be given the null data() of an empty vector.
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Streaming the file in chunks of `chunk` rows on `threads` threads throws an InputError
// whose message contains `expected`.
void ExpectStreamRefuses(const std::string& path, std::size_t chunk, int threads, const std::string& expected) {
  RecordingStream stream(path);
  StreamOptions so;
  so.chunk_rows = chunk, so.threads = threads;
  try {
    stream.ForEachChunk(so, [](std::size_t, std::size_t, const Recording&) {});
    ADD_FAILURE() << "stream accepted a bad row";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), expected)) << e.what();
  }
}

TEST(RecordingStream, RowsEqualTheWholeFileReaderForAnyChunkSizeAndThreadCount) {
  TempDir dir;
  const std::string path = Write(dir, "rec.csv", RecordingText(200, 5));
  const Recording whole = ReadRecordingCsv(path);
  ASSERT_EQ(whole.rows, 200u);
  for (const std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{64}, std::size_t{200}, std::size_t{1000}})
    for (const std::size_t align : {std::size_t{0}, std::size_t{5}})
      for (const int threads : {1, 2, 3}) {
        SCOPED_TRACE(fmt::format("chunk {} align {} threads {}", chunk, align, threads));
        const Collected c = Stream(path, chunk, align, threads);
        EXPECT_EQ(c.rows, 200u);
        EXPECT_TRUE(SameBitsStream(c.b_nT, whole.b_nT));
        EXPECT_TRUE(SameBitsStream(c.gref, whole.gref));
        EXPECT_TRUE(SameBitsStream(c.t_s, whole.t_s));
        // Boundaries on row 0 and on the rows = align (mod chunk): the first chunk
        // ends at `align` when that is a boundary, then every chunk is full but the last.
        const std::size_t first_len = align % chunk == 0 ? std::min<std::size_t>(chunk, 200) : align % chunk;
        ASSERT_FALSE(c.chunk_rows.empty());
        EXPECT_EQ(c.chunk_rows.front(), first_len);
        for (std::size_t k = 1; k + 1 < c.chunk_rows.size(); ++k) EXPECT_EQ(c.chunk_rows[k], chunk);
      }
}

TEST(RecordingStream, HeaderHoldsColumnsCommentsAndNoRows) {
  TempDir dir;
  const std::string path = Write(dir, "rec.csv", RecordingText(3, 1));
  const RecordingStream stream(path);
  EXPECT_EQ(stream.header().rows, 0u);
  EXPECT_TRUE(stream.header().has_gref);
  EXPECT_TRUE(stream.header().has_t);
  EXPECT_FALSE(stream.header().has_gtrue);
  ASSERT_EQ(stream.header().comments.size(), 1u);
  EXPECT_EQ(stream.header().comments[0], "# a comment");
}

TEST(RecordingStream, BadRowInTheLastChunkNamesItsLineOnAnyThreadCount) {
  TempDir dir;
  std::string text = RecordingText(100, 2);
  // Replace the last data row's b2y by text; its line number counted independently.
  std::size_t end = text.find_last_not_of('\n');
  const std::size_t start = text.rfind('\n', end) + 1;
  std::string row = text.substr(start, end + 1 - start);
  std::size_t line_no = 1;
  for (std::size_t i = 0; i < start; ++i) line_no += text[i] == '\n';
  std::size_t comma = 0;
  for (int k = 0; k < 2 + 4; ++k) comma = row.find(',', comma) + 1;  // before b2y (column 7)
  row = row.substr(0, comma) + "x1" + row.substr(row.find(',', comma));
  text = text.substr(0, start) + row + text.substr(end + 1);
  const std::string path = Write(dir, "bad.csv", text);
  const std::string expected = fmt::format("line {}, column 7 (b2y): expected a number, got 'x1'", line_no);
  try {
    (void)ReadRecordingCsv(path);
    ADD_FAILURE() << "whole reader accepted a bad row";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), expected)) << e.what();
  }
  for (const int threads : {1, 2})
    for (const std::size_t chunk : {std::size_t{7}, std::size_t{30}}) {
      ExpectStreamRefuses(path, chunk, threads, expected);
    }
}

TEST(RecordingStream, FirstBadRowInFileOrderWinsAcrossThreads) {
  TempDir dir;
  std::string text = "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n";
  for (int r = 0; r < 40; ++r) text += r == 12 || r == 25 ? "1,2,3\n" : "1,2,3,4,5,6,7,8,9,10,11,12\n";
  const std::string path = Write(dir, "two.csv", text);
  RecordingStream stream(path);
  StreamOptions so;
  so.chunk_rows = 10, so.threads = 2;  // rows 12 and 25 in chunks 1 and 2, one group
  try {
    stream.ForEachChunk(so, [](std::size_t, std::size_t, const Recording&) {});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), "line 14: too few fields")) << e.what();
  }
}

// A file of several of the reader's reads (a regular file is read 1 MiB at a time):
// CRLF line ends, rows with up to 3999 trailing blanks, blank lines of up to 5000 spaces,
// a line longer than a read (an unknown column's value) and no line end after the last
// row, so that the reads end inside lines of every kind; the rows, lines and line numbers
// of the whole-file reader.
std::string LongLinesText(std::size_t rows, std::size_t bad_row, bool blank_lines = true) {
  Rng rng(9);
  std::string t = "# a comment\r\nt,note";
  for (const auto& c : RequiredColumns()) t += "," + c;
  t += "\r\n";
  for (std::size_t r = 0; r < rows; ++r) {
    t += fmt::format("{},{}", static_cast<double>(r) * 0.01, r == rows / 2 ? std::string(3 << 19, 'x') : "n");
    for (int c = 0; c < 12; ++c) t += r == bad_row && c == 11 ? ",x1" : fmt::format(",{:.17g}", rng.Uniform(-5e4, 5e4));
    t += std::string(r * 7919 % 4000, ' ');  // trailing blanks, most of the text: reads end inside them
    if (r + 1 == rows) break;
    t += "\r\n";
    if (blank_lines && r % 13 == 5) t += std::string(r % 5000, ' ') + "\r\n";
  }
  return t;
}

TEST(RecordingStream, LinesAcrossTheReadsOfTheFileAreReadWhole) {
  TempDir dir;
  const std::size_t rows = 1500;
  const std::string text = LongLinesText(rows, rows);
  ASSERT_GT(text.size(), std::size_t{3} << 20);
  const std::string path = Write(dir, "long.csv", text);
  ReadOptions keep;
  keep.keep_lines = true;
  const Recording whole = ReadRecordingCsv(path, keep);
  ASSERT_EQ(whole.rows, rows);
  const Recording chunked = ReadRecordingChunked(path, keep);
  EXPECT_EQ(chunked.rows, rows);
  EXPECT_TRUE(SameBitsStream(chunked.b_nT, whole.b_nT));
  EXPECT_TRUE(SameBitsStream(chunked.t_s, whole.t_s));
  EXPECT_TRUE(chunked.lines == whole.lines);
  for (const std::size_t chunk : {std::size_t{400}, std::size_t{1499}})
    for (const int threads : {1, 3}) {
      SCOPED_TRACE(fmt::format("chunk {} threads {}", chunk, threads));
      const Collected c = Stream(path, chunk, 0, threads);
      EXPECT_EQ(c.rows, rows);
      EXPECT_TRUE(SameBitsStream(c.b_nT, whole.b_nT));
      EXPECT_TRUE(SameBitsStream(c.t_s, whole.t_s));
    }
  // A bad value in the last row: its line, counted here, named by both readers (with
  // blank lines and without: the reader counts the lines of chunks without blank ones
  // by their rows).
  for (const bool blank_lines : {true, false}) {
    const std::string bad = LongLinesText(rows, rows - 1, blank_lines);
    const std::string bad_path = Write(dir, "bad_long.csv", bad);
    std::size_t line_no = 1;
    const std::size_t last_line_end = bad.rfind('\n');
    for (std::size_t i = 0; i < last_line_end; ++i) line_no += bad[i] == '\n';
    ++line_no;
    const std::string expected = fmt::format("line {}, column 14 (b4z): expected a number, got 'x1 ", line_no);
    try {
      (void)ReadRecordingCsv(bad_path);
      ADD_FAILURE() << "whole reader accepted a bad row";
    } catch (const InputError& e) {
      EXPECT_TRUE(Contains(e.what(), expected)) << e.what();
    }
    for (const std::size_t chunk : {std::size_t{400}, rows})
      for (const int threads : {1, 2}) {
        ExpectStreamRefuses(bad_path, chunk, threads, expected);
      }
  }
}

TEST(RecordingStream, NoDataRowsIsAnInputError) {
  TempDir dir;
  const std::string path = Write(dir, "empty.csv", "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n\n \n");
  RecordingStream stream(path);
  EXPECT_THROW(stream.ForEachChunk({}, [](std::size_t, std::size_t, const Recording&) {}), InputError);
}

// A pipe is not looked into: its first bytes, once read, are gone for the reader after
// (a look at its format took a whole header); the commands read it whole, once
// (tests/python/test_pipes.py runs them through pipes). Nothing here opens the pipe:
// an open for reading would wait for a writer that never comes.
TEST(RecordingStream, APipeIsNotLookedIntoNorStreamed) {
  TempDir dir;
  const std::string file = Write(dir, "r.csv", RecordingText(5, 3));
  const std::string fifo = dir.File("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  EXPECT_TRUE(IsRegularFile(file));
  EXPECT_FALSE(IsRegularFile(fifo));
  EXPECT_FALSE(IsRegularFile(dir.File("missing.csv")));
  EXPECT_FALSE(IsRegularFile(dir.path().string()));
  EXPECT_FALSE(HasHdf5Signature(fifo));
  EXPECT_TRUE(IsStreamableRecording(file));
  EXPECT_FALSE(IsStreamableRecording(fifo));  // read whole, once
  try {
    (void)DetectFlightFormat(fifo);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_TRUE(Contains(e.what(), fifo + ": not a regular file")) << e.what();
    EXPECT_TRUE(Contains(e.what(), "--format csv|xyz")) << e.what();
  }
}

}  // namespace
}  // namespace gradcomp
