// The HDF5 readers' contract: what the file's attributes say is read whichever way it
// is stored (a variable-length string, as h5py writes it) and checked (an array of
// N x 3 finite numbers that agrees with the array comment), and a damaged object is an
// InputError naming the file, never a column quietly left out. Files written here with
// the HDF5 C library, independently of the readers.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "model/io/flight_import.hpp"
#include "model/io/hdf5_file.hpp"
#include "model/io/hdf5_recording.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

// A recording's required columns, 8 rows each, through the library (no attributes);
// `latest`: object headers of the latest format (v2, with a signature and a checksum).
void WriteSensors(const std::string& path, bool latest = false) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (latest) H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  ASSERT_GE(f, 0);
  const hsize_t n = 8;
  const std::vector<double> v(n, 1.0);
  for (const std::string& c : RequiredColumns()) {
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t ds = H5Dcreate2(f, c.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(ds), H5Sclose(space);
  }
  H5Fclose(f), H5Pclose(fapl);
}

void AddVariableLengthString(const std::string& path, const char* name, const std::string& value) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  const char* p = value.c_str();
  EXPECT_GE(H5Awrite(attr, type, &p), 0);
  H5Aclose(attr), H5Sclose(space), H5Tclose(type), H5Fclose(f);
}

void AddNumbers(const std::string& path, const char* name, const std::vector<hsize_t>& dims,
                const std::vector<double>& v) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t attr = H5Acreate2(f, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  EXPECT_GE(H5Awrite(attr, H5T_NATIVE_DOUBLE, v.data()), 0);
  H5Aclose(attr), H5Sclose(space), H5Fclose(f);
}

const std::vector<double> kCross = {0, 0, 0, 0.5, 0, 0, 0, 0.5, 0, 0, 0, 0.5};

void ExpectCross(const Recording& r) {
  ASSERT_TRUE(r.has_array);
  ASSERT_EQ(r.array_positions_m.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(r.array_positions_m[i][k], kCross[3 * i + static_cast<std::size_t>(k)]);
}

TEST(Hdf5Strict, AVariableLengthCommentsAttributeCarriesItsArray) {
  TempDir dir;
  const std::string h5 = dir.File("h5py.h5");
  WriteSensors(h5);
  AddVariableLengthString(h5, "comments", "# from h5py\n# array positions_m = [[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]]");
  const Recording r = ReadRecording(h5);
  ExpectCross(r);
  // And a bad array in it is refused as in a CSV's comment.
  const std::string bad = dir.File("bad.h5");
  WriteSensors(bad);
  AddVariableLengthString(bad, "comments", "# array positions_m = [[0, 0, 0], [1, 0]]");
  const std::string msg = InputErrorMessage([&] { (void)ReadRecording(bad); });
  EXPECT_TRUE(Contains(msg, bad) && Contains(msg, "numbers instead of 3 per sensor")) << msg;
}

TEST(Hdf5Strict, TheArrayAttributeAloneIsTheArray) {
  TempDir dir;
  const std::string h5 = dir.File("attr.h5");
  WriteSensors(h5);
  AddNumbers(h5, "array_positions_m", {4, 3}, kCross);
  ExpectCross(ReadRecording(h5));
}

TEST(Hdf5Strict, AnArrayAttributeThatIsNotNByThreeFiniteNumbersIsRefused) {
  TempDir dir;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const struct {
    const char* name;
    std::vector<hsize_t> dims;
    std::vector<double> v;
    const char* says;
  } cases[] = {
      {"nan", {4, 3}, {0, 0, 0, nan, 0, 0, 0, 1, 0, 0, 0, 1}, "sensor 2 has a value that is not a finite number"},
      {"shape", {6, 2}, std::vector<double>(12, 0.0), "shape 6 x 2"},
      {"one", {1, 3}, {0, 0, 0}, "shape 1 x 3"},
      {"flat", {12}, kCross, "shape 12"},
  };
  for (const auto& c : cases) {
    const std::string h5 = dir.File(std::string(c.name) + ".h5");
    WriteSensors(h5);
    AddNumbers(h5, "array_positions_m", c.dims, c.v);
    const std::string msg = InputErrorMessage([&] { (void)ReadRecording(h5); });
    EXPECT_TRUE(Contains(msg, h5) && Contains(msg, "array_positions_m") && Contains(msg, c.says)) << c.name << ": " << msg;
  }
}

TEST(Hdf5Strict, AnArrayAttributeAndCommentThatDisagreeAreRefused) {
  TempDir dir;
  const std::string h5 = dir.File("two.h5");
  WriteSensors(h5);
  AddVariableLengthString(h5, "comments", "# array positions_m = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]");
  AddNumbers(h5, "array_positions_m", {4, 3}, kCross);
  const std::string msg = InputErrorMessage([&] { (void)ReadRecording(h5); });
  EXPECT_TRUE(Contains(msg, "give different arrays")) << msg;
  // The same array in both: read.
  const std::string same = dir.File("same.h5");
  WriteSensors(same);
  AddVariableLengthString(same, "comments", "# array positions_m = [[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]]");
  AddNumbers(same, "array_positions_m", {4, 3}, kCross);
  ExpectCross(ReadRecording(same));
}

TEST(Hdf5Strict, ACommentsAttributeThatIsNotTextIsRefused) {
  TempDir dir;
  const std::string h5 = dir.File("numbers.h5");
  WriteSensors(h5);
  AddNumbers(h5, "comments", {2}, {1.0, 2.0});
  const std::string msg = InputErrorMessage([&] { (void)ReadRecording(h5); });
  EXPECT_TRUE(Contains(msg, "attribute 'comments': not a string")) << msg;
}

// The file's bytes with one byte changed inside the object header of the n-th dataset
// (v2 object headers begin with "OHDR" and end with a checksum; the first is the root
// group's).
void DamageObjectHeader(const std::string& path, int n) {
  std::string bytes = test::ReadFile(path);
  std::size_t at = std::string::npos;
  for (int k = 0; k <= n; ++k) {
    at = bytes.find("OHDR", at == std::string::npos ? 0 : at + 4);
    ASSERT_NE(at, std::string::npos) << "object header " << k;
  }
  bytes[at + 8] = static_cast<char>(bytes[at + 8] ^ 0x5A);
  test::WriteFile(path, bytes);
}

TEST(Hdf5Strict, ADamagedDatasetIsAnInputErrorNeverADroppedColumn) {
  TempDir dir;
  const std::string h5 = dir.File("damaged.h5");
  WriteSensors(h5, true);
  EXPECT_EQ(ReadRecording(h5).rows, 8u);  // intact: read
  DamageObjectHeader(h5, 2);                // the second dataset's header
  const std::string as_recording = InputErrorMessage([&] { (void)ReadRecording(h5); });
  EXPECT_TRUE(Contains(as_recording, h5) && Contains(as_recording, "damaged")) << as_recording;
  // The flight-file reader (import) alike, whole and by chunks.
  const std::string whole = InputErrorMessage([&] { (void)ReadHdf5File(h5); });
  EXPECT_TRUE(Contains(whole, h5) && Contains(whole, "damaged")) << whole;
  const std::string header = InputErrorMessage([&] { Hdf5FlightReader r(h5); });
  EXPECT_TRUE(Contains(header, h5) && Contains(header, "damaged")) << header;
}

}  // namespace
}  // namespace gradcomp
