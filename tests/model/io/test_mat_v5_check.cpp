// Structural check of Level 5 MAT files: files written by matio's own writer (uncompressed
// and zlib-compressed), cut at every byte, patched, byte-swapped to big-endian and built by
// hand, against the check's verdicts. Element boundaries are found here by walking the
// top-level tags, independently of the checker.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <matio.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <new>
#include <set>
#include <string>
#include <vector>

#include "model/common.hpp"
#include "model/io/mat_v5_check.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

constexpr std::size_t kHeader = 128;

std::uint32_t Le32(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = v << 8 | static_cast<unsigned char>(b[at + k]);
  return v;
}
void PutLe32(std::string& b, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = static_cast<char>(v >> (8 * k) & 0xFF);
}
std::size_t Pad8(std::size_t n) { return (n + 7) / 8 * 8; }

// The sample file: a 50x1 double column, an int16 row, a 2x3 matrix, a struct with a scalar
// and a column field, a char string.
void WriteSample(const std::string& path, matio_compression compression) {
  mat_t* m = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
  ASSERT_NE(m, nullptr);
  auto put = [&](matvar_t* v) {
    ASSERT_NE(v, nullptr);
    ASSERT_EQ(Mat_VarWrite(m, v, compression), 0);
    Mat_VarFree(v);
  };
  std::vector<double> col(50);
  for (std::size_t i = 0; i < col.size(); ++i) col[i] = 0.5 * static_cast<double>(i) - 3.0;
  size_t dcol[2] = {50, 1};
  put(Mat_VarCreate("col", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dcol, col.data(), 0));
  std::int16_t row[4] = {7, -8, 9, 10};
  size_t drow[2] = {1, 4};
  put(Mat_VarCreate("row_int", MAT_C_INT16, MAT_T_INT16, 2, drow, row, 0));
  double mat[6] = {1, 2, 3, 4, 5, 6};
  size_t dmat[2] = {2, 3};
  put(Mat_VarCreate("mat", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dmat, mat, 0));
  const char* fields[2] = {"fs", "y"};
  size_t d11[2] = {1, 1};
  matvar_t* s = Mat_VarCreateStruct("rec", 2, d11, fields, 2);
  double fs = 20.0;
  Mat_VarSetStructFieldByName(s, "fs", 0, Mat_VarCreate("fs", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d11, &fs, 0));
  double y[3] = {0.5, 0.25, 0.125};
  size_t dy[2] = {3, 1};
  Mat_VarSetStructFieldByName(s, "y", 0, Mat_VarCreate("y", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dy, y, 0));
  put(s);
  char text[] = "hello";
  size_t dtext[2] = {1, 5};
  put(Mat_VarCreate("label", MAT_C_CHAR, MAT_T_UINT8, 2, dtext, text, 0));
  Mat_Close(m);
}

// Offsets where a top-level element ends (and the first one starts), from the tags alone.
std::set<std::size_t> Boundaries(const std::string& b) {
  std::set<std::size_t> out{kHeader};
  for (std::size_t p = kHeader; p + 8 <= b.size();) {
    const std::uint32_t type = Le32(b, p), nbytes = Le32(b, p + 4);
    p += 8 + (type == 15 ? nbytes : Pad8(nbytes));  // miCOMPRESSED is not padded
    out.insert(p);
  }
  return out;
}

struct Samples {
  TempDir dir;
  std::string plain_path = dir.File("plain.mat"), zipped_path = dir.File("zipped.mat");
  std::string plain, zipped;
  Samples() {
    WriteSample(plain_path, MAT_COMPRESSION_NONE);
    WriteSample(zipped_path, MAT_COMPRESSION_ZLIB);
    plain = test::ReadFile(plain_path);
    zipped = test::ReadFile(zipped_path);
  }
};

// The checker's message for `path` (empty when it accepts the file).
std::string Verdict(const std::string& path) {
  try {
    CheckMatV5Structure(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}
// ... for `bytes` written to `path`. The old file is removed first: truncating a file that
// holds data makes ext4 flush it on close (auto_da_alloc), milliseconds each time.
std::string Verdict(const std::string& path, const std::string& bytes) {
  std::filesystem::remove(path);
  test::WriteFile(path, bytes);
  return Verdict(path);
}

TEST(MatV5Check, AcceptsFilesWrittenByMatio) {
  Samples s;
  ASSERT_EQ(Boundaries(s.plain).size(), 6u);  // header end + five variables
  ASSERT_EQ(*Boundaries(s.plain).rbegin(), s.plain.size());
  ASSERT_EQ(*Boundaries(s.zipped).rbegin(), s.zipped.size());
  ASSERT_EQ(Le32(s.zipped, kHeader), 15u);  // really compressed
  EXPECT_NO_THROW(CheckMatV5Structure(s.plain_path));
  EXPECT_NO_THROW(CheckMatV5Structure(s.zipped_path));
#ifdef GRADCOMP_TEST_DATA_DIR
  // Files MATLAB itself wrote (MagNav.jl's test data, compressed structs of columns).
  EXPECT_NO_THROW(CheckMatV5Structure(std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/test_data_TL.mat"));
  EXPECT_NO_THROW(CheckMatV5Structure(std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/test_data_params.mat"));
#endif
}

TEST(MatV5Check, LeavesV73FilesToHdf5) {
  TempDir dir;
  const std::string path = dir.File("v73.mat");
  mat_t* m = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT73);
  if (m == nullptr) GTEST_SKIP() << "matio was built without v7.3 (HDF5) support";
  double x[3] = {1, 2, 3};
  size_t d[2] = {3, 1};
  matvar_t* v = Mat_VarCreate("x", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d, x, 0);
  Mat_VarWrite(m, v, MAT_COMPRESSION_NONE);
  Mat_VarFree(v);
  Mat_Close(m);
  ASSERT_EQ(test::ReadFile(path).substr(512, 4), "\x89HDF");
  EXPECT_NO_THROW(CheckMatV5Structure(path));
}

TEST(MatV5Check, RefusesEveryCutInsideTheHeaderOrAnElementAndAcceptsCutsBetweenElements) {
  Samples s;
  const auto start = std::chrono::steady_clock::now();
  for (const std::string* file : {&s.plain, &s.zipped}) {
    const std::set<std::size_t> boundaries = Boundaries(*file);
    // The file written once, then cut shorter and shorter (shrinking a file is cheap).
    const std::string path = s.dir.File("cut.mat");
    test::WriteFile(path, *file);
    int refused = 0;
    for (std::size_t n = file->size(); n-- > 0;) {
      ASSERT_EQ(::truncate(path.c_str(), static_cast<off_t>(n)), 0);
      const std::string msg = Verdict(path);
      if (boundaries.count(n)) {
        EXPECT_EQ(msg, "") << "cut at element boundary " << n;
        continue;
      }
      ++refused;
      ASSERT_EQ(msg.rfind(path + ": ", 0), 0u) << "cut at " << n << ": '" << msg << "'";
      if (n < kHeader)
        EXPECT_TRUE(Contains(msg, "truncated inside its 128-byte header")) << msg;
      else
        EXPECT_TRUE(Contains(msg, ": variable ")) << msg;
    }
    EXPECT_EQ(refused, static_cast<int>(file->size() - (boundaries.size() - 1)));  // all but the boundaries below size
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0);
  // The message names the variable and the sizes.
  const std::set<std::size_t> b = Boundaries(s.plain);
  const std::size_t second = *std::next(b.begin());  // where variable 2 (row_int) starts
  EXPECT_EQ(Verdict(s.dir.File("cut.mat"), s.plain.substr(0, second + 60)),
            fmt::format("{}: variable 2 ('row_int') at byte {}: declares {} bytes but the file ends at byte {} "
                        "(truncated or damaged)",
                        s.dir.File("cut.mat"), second, Le32(s.plain, second + 4), second + 60));
}

long PeakRssKiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// Peak RSS misses an allocation that is never touched (calloc of fresh pages), so the
// check also runs in a child process whose address space may grow by 256 MiB at most,
// where 2^31 doubles (16 GiB) cannot be allocated. Exit 0: refused with `needle`; 2: out
// of memory; 1: anything else.
[[noreturn, maybe_unused]] void CheckWithinAddressSpaceLimit(const std::string& path, const std::string& needle) {
  std::ifstream statm("/proc/self/statm");
  unsigned long vm_pages = 0;
  statm >> vm_pages;
  const rlim_t limit = vm_pages * static_cast<rlim_t>(::sysconf(_SC_PAGESIZE)) + (rlim_t{256} << 20);
  const rlimit lim{limit, limit};
  if (vm_pages == 0 || ::setrlimit(RLIMIT_AS, &lim) != 0) std::_Exit(1);
  try {
    CheckMatV5Structure(path);
  } catch (const InputError& e) {
    std::_Exit(Contains(e.what(), needle) ? 0 : 1);
  } catch (const std::bad_alloc&) {
    std::_Exit(2);
  }
  std::_Exit(1);
}
// Skipped under AddressSanitizer, which reserves terabytes of address space (the function
// above is then unused).
void ExpectRefusedWithinAddressSpaceLimit(const std::string& path, const std::string& needle) {
#if defined(__SANITIZE_ADDRESS__)
  (void)path;
  (void)needle;
#else
  EXPECT_EXIT(CheckWithinAddressSpaceLimit(path, needle), ::testing::ExitedWithCode(0), "");
#endif
}

TEST(MatV5Check, HugeDimensionIsRefusedWithoutAllocatingIt) {
  Samples s;
  // Variable 1: tag (8), array flags (16), dimensions tag (8), then rows and columns.
  const std::size_t rows_at = kHeader + 8 + 16 + 8;
  ASSERT_EQ(Le32(s.plain, rows_at), 50u);
  std::string patched = s.plain;
  PutLe32(patched, rows_at, 2147483647u);
  const long rss_before = PeakRssKiB();
  const auto start = std::chrono::steady_clock::now();
  const std::string msg = Verdict(s.plain_path, patched);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(Contains(msg, "variable 1 ('col') at byte 128: dimensions 2147483647x1 need at least 2147483647 bytes"))
      << msg;
  EXPECT_LT(seconds, 0.5);
  EXPECT_LT(PeakRssKiB() - rss_before, 50 * 1024);
  ExpectRefusedWithinAddressSpaceLimit(s.plain_path, "dimensions 2147483647x1 need at least");
  PutLe32(patched, rows_at + 4, 2147483647u);  // 2^31-1 squared: still counted exactly
  EXPECT_TRUE(Contains(Verdict(s.plain_path, patched), "2147483647x2147483647 need at least 4611686014132420609 bytes"))
      << Verdict(s.plain_path, patched);
  // Data that do not match the dimensions exactly: row_int declared 1x3, holding 4 int16.
  std::string row = s.plain;
  const std::size_t second = *std::next(Boundaries(s.plain).begin());
  ASSERT_EQ(Le32(row, second + 8 + 16 + 8 + 4), 4u);
  PutLe32(row, second + 8 + 16 + 8 + 4, 3);
  EXPECT_TRUE(Contains(Verdict(s.plain_path, row), "real part at byte")) << Verdict(s.plain_path, row);
  EXPECT_TRUE(Contains(Verdict(s.plain_path, row), "holds 8 bytes, dimensions 1x3 of 2-byte values need 6"));
}

// The zlib stream of the compressed element whose tag is at `at` in `file`, inflated.
std::string Inflate(const std::string& file, std::size_t at) {
  std::string out(1 << 20, '\0');
  uLongf out_len = out.size();
  EXPECT_EQ(uncompress(reinterpret_cast<Bytef*>(out.data()), &out_len,
                       reinterpret_cast<const Bytef*>(file.data() + at + 8), Le32(file, at + 4)),
            Z_OK);
  out.resize(out_len);
  return out;
}
// `file` with the compressed element at `at` replaced by `inner`, deflated again.
std::string Replace(const std::string& file, std::size_t at, const std::string& inner) {
  std::string z(compressBound(inner.size()), '\0');
  uLongf z_len = z.size();
  EXPECT_EQ(
      compress(reinterpret_cast<Bytef*>(z.data()), &z_len, reinterpret_cast<const Bytef*>(inner.data()), inner.size()),
      Z_OK);
  z.resize(z_len);
  std::string tag(8, '\0');
  PutLe32(tag, 0, 15);
  PutLe32(tag, 4, static_cast<std::uint32_t>(z.size()));
  return file.substr(0, at) + tag + z + file.substr(at + 8 + Le32(file, at + 4));
}

TEST(MatV5Check, ChecksInsideCompressedVariablesWithoutInflatingThemWhole) {
  Samples s;
  std::string inner = Inflate(s.zipped, kHeader);
  ASSERT_EQ(Le32(inner, 0), 14u);  // an miMATRIX
  ASSERT_EQ(Le32(inner, 8 + 16 + 8), 50u);
  EXPECT_EQ(Verdict(s.zipped_path, Replace(s.zipped, kHeader, inner)), "");  // re-deflating alone changes nothing
  PutLe32(inner, 8 + 16 + 8, 2147483647u);
  const long rss_before = PeakRssKiB();
  std::string msg = Verdict(s.zipped_path, Replace(s.zipped, kHeader, inner));
  EXPECT_TRUE(Contains(msg, "variable 1 ('col') at byte 128: dimensions 2147483647x1 need at least")) << msg;
  EXPECT_LT(PeakRssKiB() - rss_before, 50 * 1024);
  ExpectRefusedWithinAddressSpaceLimit(s.zipped_path, "dimensions 2147483647x1 need at least");
  // A stream that ends inside the data its element declares (the column cut short, its
  // sizes kept).
  inner = Inflate(s.zipped, kHeader);
  inner.resize(inner.size() - 100);
  msg = Verdict(s.zipped_path, Replace(s.zipped, kHeader, inner));
  EXPECT_TRUE(Contains(msg, fmt::format("('col') at byte 128: compressed data ends after {} of {} bytes", inner.size(),
                                        inner.size() + 100)))
      << msg;
  // The char array (whose declared size matio overstates, see below) cut before its data.
  const std::size_t label_at = *std::prev(Boundaries(s.zipped).end(), 2);
  std::string label = Inflate(s.zipped, label_at);
  EXPECT_EQ(Verdict(s.zipped_path, Replace(s.zipped, label_at, label)), "");
  label.resize(label.size() - 16);  // without its real part (tag and 8 bytes)
  msg = Verdict(s.zipped_path, Replace(s.zipped, label_at, label));
  EXPECT_TRUE(Contains(msg, "variable 5 ('label')")) << msg;
  EXPECT_TRUE(Contains(msg, "compressed data ends after")) << msg;
  // Bytes after the element inside the stream.
  inner = Inflate(s.zipped, kHeader) + std::string(16, '\0');
  EXPECT_TRUE(Contains(Verdict(s.zipped_path, Replace(s.zipped, kHeader, inner)), "holds more than the"));
}

TEST(MatV5Check, RefusesDamagedOrMisdeclaredCompressedData) {
  Samples s;
  const std::uint32_t nbytes = Le32(s.zipped, kHeader + 4);
  const std::string prefix = s.zipped_path + ": variable 1";
  // A flipped byte in the middle of the stream: damaged, however it shows.
  std::string flipped = s.zipped;
  flipped[kHeader + 8 + nbytes / 2] ^= 0x5A;
  std::string msg = Verdict(s.zipped_path, flipped);
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << msg;
  // A flipped byte of the adler32 at the stream's end: the data inflate, the check fails.
  flipped = s.zipped;
  flipped[kHeader + 8 + nbytes - 2] ^= 0x01;
  msg = Verdict(s.zipped_path, flipped);
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << msg;
  EXPECT_TRUE(Contains(msg, "compressed data is damaged (zlib: incorrect data check)")) << msg;
  // nbytes larger than the file.
  std::string longer = s.zipped;
  PutLe32(longer, kHeader + 4, static_cast<std::uint32_t>(s.zipped.size()));
  msg = Verdict(s.zipped_path, longer);
  EXPECT_TRUE(Contains(msg, fmt::format("('col') at byte 128: declares {} bytes but the file ends at byte {}",
                                        s.zipped.size(), s.zipped.size())))
      << msg;
  // nbytes smaller than the stream: its end lies past the element.
  std::string shorter = s.zipped;
  PutLe32(shorter, kHeader + 4, nbytes - 4);
  msg = Verdict(s.zipped_path, shorter);
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << msg;
  EXPECT_TRUE(Contains(msg, "compressed data runs past its element")) << msg;
}

// matio 1.5.x writes a compressed char array with an miMATRIX byte count larger than its
// contents, and a struct or cell holding one larger by as much (tbeu/matio#251). Where the
// char array is the variable's last element, matio reads the file back whole and the check
// accepts it; where a field follows, matio loses that field, and the check must refuse the
// file. Stated as an equivalence, so that it holds for a matio with the bug fixed too.
TEST(MatV5Check, AgreesWithMatioOnItsCompressedCharArrays) {
  TempDir dir;
  auto write = [](const std::string& path, bool char_first) {
    mat_t* m = Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5);
    ASSERT_NE(m, nullptr);
    const char* fields[2] = {"type", "age"};
    size_t d11[2] = {1, 1}, dtext[2] = {1, 8};
    char text[] = "logiciel";
    double age = 30.0;
    matvar_t* s = Mat_VarCreateStruct("s", 2, d11, fields, 2);
    matvar_t* t = Mat_VarCreate("type", MAT_C_CHAR, MAT_T_UINT8, 2, dtext, text, 0);
    matvar_t* a = Mat_VarCreate("age", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d11, &age, 0);
    if (char_first) {
      Mat_VarSetStructFieldByName(s, "type", 0, t);
      Mat_VarSetStructFieldByName(s, "age", 0, a);
    } else {  // the char array as the struct's last field: fields named in the other order
      Mat_VarFree(s);
      const char* reversed[2] = {"age", "type"};
      s = Mat_VarCreateStruct("s", 2, d11, reversed, 2);
      Mat_VarSetStructFieldByName(s, "age", 0, a);
      Mat_VarSetStructFieldByName(s, "type", 0, t);
    }
    ASSERT_EQ(Mat_VarWrite(m, s, MAT_COMPRESSION_ZLIB), 0);
    Mat_VarFree(s);
    Mat_Close(m);
  };
  // Whether matio reads both fields back as written.
  auto matio_reads_whole = [](const std::string& path) {
    mat_t* m = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
    if (m == nullptr) return false;
    matvar_t* s = Mat_VarRead(m, "s");
    bool whole = false;
    if (s != nullptr) {
      const matvar_t* t = Mat_VarGetStructFieldByName(s, "type", 0);
      const matvar_t* a = Mat_VarGetStructFieldByName(s, "age", 0);
      whole = t != nullptr && t->data != nullptr && t->nbytes == 8 &&
              std::string(static_cast<const char*>(t->data), 8) == "logiciel" && a != nullptr && a->data != nullptr &&
              *static_cast<const double*>(a->data) == 30.0;
    }
    Mat_VarFree(s);
    Mat_Close(m);
    return whole;
  };
  const std::string last = dir.File("char_last.mat"), first = dir.File("char_first.mat");
  write(last, false);
  write(first, true);
  EXPECT_TRUE(matio_reads_whole(last));
  EXPECT_EQ(Verdict(last), "");
  const std::string msg = Verdict(first);
  EXPECT_EQ(msg.empty(), matio_reads_whole(first)) << msg;
  if (!msg.empty()) {
    EXPECT_TRUE(Contains(msg, first + ": variable 1 ('s') at byte 128: field 'type': ")) << msg;
  }
}

// Swaps the values of one element's data in place, each as wide as its type.
void SwapValues(std::string& b, std::size_t at, std::size_t nbytes, std::uint32_t type) {
  std::size_t width = 1;
  if (type == 3 || type == 4 || type == 17) width = 2;
  if (type == 5 || type == 6 || type == 7 || type == 18) width = 4;
  if (type == 9 || type == 12 || type == 13) width = 8;
  for (std::size_t p = at; p + width <= at + nbytes; p += width) std::reverse(b.begin() + p, b.begin() + p + width);
}
// The elements in [begin, end) of a little-endian file rewritten big-endian: every tag word,
// and every value by its type's width; miMATRIX contents are sub-elements, swapped in turn.
void SwapElements(std::string& b, std::size_t begin, std::size_t end) {
  for (std::size_t p = begin; p < end;) {
    const std::uint32_t w0 = Le32(b, p);
    std::reverse(b.begin() + p, b.begin() + p + 4);
    if (w0 >> 16 != 0) {  // small data element: count and type in one word, data in the next 4 bytes
      SwapValues(b, p + 4, w0 >> 16, w0 & 0xFFFF);
      p += 8;
      continue;
    }
    const std::uint32_t nbytes = Le32(b, p + 4);
    std::reverse(b.begin() + p + 4, b.begin() + p + 8);
    if (w0 == 14)
      SwapElements(b, p + 8, p + 8 + nbytes);
    else
      SwapValues(b, p + 8, nbytes, w0);
    p += 8 + Pad8(nbytes);
  }
}

TEST(MatV5Check, ChecksByteSwappedFilesInTheirOwnOrder) {
  Samples s;
  std::string big = s.plain;
  std::swap(big[124], big[125]);  // version 0x0100
  big[126] = 'M';
  big[127] = 'I';
  SwapElements(big, kHeader, big.size());
  const std::string path = s.dir.File("big.mat");
  test::WriteFile(path, big);
  // matio reads the swapped file back to the same values, so the swap is right.
  mat_t* m = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  ASSERT_NE(m, nullptr);
  matvar_t* col = Mat_VarRead(m, "col");
  ASSERT_NE(col, nullptr);
  ASSERT_EQ(col->dims[0], 50u);
  EXPECT_EQ(static_cast<const double*>(col->data)[49], 0.5 * 49 - 3.0);
  Mat_VarFree(col);
  matvar_t* rec = Mat_VarRead(m, "rec");
  ASSERT_NE(rec, nullptr);
  matvar_t* fs = Mat_VarGetStructFieldByName(rec, "fs", 0);
  ASSERT_NE(fs, nullptr);
  EXPECT_EQ(*static_cast<const double*>(fs->data), 20.0);
  Mat_VarFree(rec);
  Mat_Close(m);

  EXPECT_EQ(Verdict(path, big), "");
  EXPECT_TRUE(Contains(Verdict(path, big.substr(0, big.size() - 3)), "declares"))
      << Verdict(path, big.substr(0, big.size() - 3));
  std::string patched = big;
  const std::size_t rows_at = kHeader + 8 + 16 + 8;
  patched[rows_at] = '\x7F';
  patched[rows_at + 1] = patched[rows_at + 2] = patched[rows_at + 3] = '\xFF';
  EXPECT_TRUE(Contains(Verdict(path, patched), "dimensions 2147483647x1 need at least")) << Verdict(path, patched);
  // The same patch read little-endian would be 4294967167 (negative as int32): refused too.
  patched[126] = 'I';
  patched[127] = 'M';
  EXPECT_NE(Verdict(path, patched), "");
}

// A hand-built little-endian file: header, then `elements`.
std::string V5File(const std::string& elements) {
  std::string h(kHeader, ' ');
  h.replace(0, 19, "MATLAB 5.0 MAT-file");
  h.replace(116, 8, std::string(8, '\0'));
  h[124] = 0x00;  // version 0x0100, low byte first
  h[125] = 0x01;
  h[126] = 'I';
  h[127] = 'M';
  return h + elements;
}
std::string Element(std::uint32_t type, const std::string& data) {
  std::string tag(8, '\0');
  PutLe32(tag, 0, type);
  PutLe32(tag, 4, static_cast<std::uint32_t>(data.size()));
  return tag + data + std::string(Pad8(data.size()) - data.size(), '\0');
}
// An miMATRIX of class `cls` named `name` whose data sub-elements are `body`.
std::string Array(std::uint32_t cls, const std::string& name, const std::string& body,
                  const std::vector<std::uint32_t>& dims = {1, 1}) {
  std::string flags(8, '\0'), dim_bytes(4 * dims.size(), '\0');
  PutLe32(flags, 0, cls);
  for (std::size_t k = 0; k < dims.size(); ++k) PutLe32(dim_bytes, 4 * k, dims[k]);
  return Element(14, Element(6, flags) + Element(5, dim_bytes) + Element(1, name) + body);
}
// `depth` 1x1 cells inside each other around a double scalar.
std::string NestedCells(int depth) {
  std::string a = Array(6, "", Element(9, std::string(8, '\0')));
  for (int k = 0; k < depth; ++k) a = Array(1, k + 1 == depth ? "c" : "", a);
  return a;
}

TEST(MatV5Check, BoundsNestingDepthAndRefusesWhatIsNotAMatFile) {
  TempDir dir;
  const std::string path = dir.File("h.mat");
  EXPECT_EQ(Verdict(path, V5File(NestedCells(10))), "");
  mat_t* m = Mat_Open(path.c_str(), MAT_ACC_RDONLY);  // matio agrees the hand-built file is one
  ASSERT_NE(m, nullptr);
  matvar_t* c = Mat_VarRead(m, "c");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->class_type, MAT_C_CELL);
  Mat_VarFree(c);
  Mat_Close(m);
  EXPECT_TRUE(Contains(Verdict(path, V5File(NestedCells(100))), "arrays nested more than 64 deep"));
  // A struct whose field is a 0-byte miMATRIX (a field never set) is valid.
  std::string len(4, '\0');
  PutLe32(len, 0, 8);
  const std::string field = Element(14, "");
  EXPECT_EQ(
      Verdict(path, V5File(Array(2, "s", Element(5, len) + Element(1, std::string("a\0\0\0\0\0\0\0", 8)) + field))),
      "");
  // ... but a struct missing its field is not.
  EXPECT_TRUE(
      Contains(Verdict(path, V5File(Array(2, "s", Element(5, len) + Element(1, std::string("a\0\0\0\0\0\0\0", 8))))),
               "variable 1 ('s') at byte 128: 1x1 struct with 1 fields needs at least 8 bytes"));
  // Dimensions whose product overflows 64 bits.
  const std::string overflow = Verdict(path, V5File(Array(6, "x", Element(9, ""), {65536, 65536, 65536, 65536, 2})));
  EXPECT_TRUE(Contains(overflow, "variable 1 ('x') at byte 128: dimensions 65536x65536x65536x65536x2 overflow 64 bits"))
      << overflow;
  // Not a MAT file; a version neither Level 5 nor v7.3; nothing to open.
  EXPECT_EQ(Verdict(path, std::string(200, 'x')),
            path + ": not a MATLAB v5 .mat file (no endian indicator 'IM' at bytes 126-127)");
  std::string v = V5File("");
  v[125] = 0x03;
  EXPECT_TRUE(Contains(Verdict(path, v), "header version 0x0300"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] { CheckMatV5Structure(dir.File("missing.mat")); }),
                       dir.File("missing.mat") + ": cannot open"));
}

}  // namespace
}  // namespace gradcomp
