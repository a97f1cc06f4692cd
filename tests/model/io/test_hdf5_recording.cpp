// HDF5 recordings: written chunk by chunk, read back chunk by chunk, they give the
// recording the CSV gives, bit for bit; bad values and bad files are InputErrors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <cstring>
#include <hdf5.h>
#include <limits>
#include <string>
#include <vector>

#include "model/io/flight_import.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"
#include "model/simulator.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::TempDir;

bool SameBitsHdf5(const std::vector<double>& a, const std::vector<double>& b) {
  // memcmp may not be given the null data() of an empty vector.
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

std::vector<SimulatedSample> Samples(std::size_t n, bool scalar) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField::Constant(50000.0, 60.0, -5.0);
  sc.trajectory.spread_m = 4.0;
  sc.noise.sigma_nT = 0.3;
  if (scalar) {
    Vehicle::ScalarMagnetometer m;
    m.design.terms = {TlTerm::kPermanent, TlTerm::kInduced5};
    m.design.bt_scale_nT = 40000.0;
    m.coefficients_nT = {3.0, -2.0, 1.0, 20.0, 7.0, 0.0, 0.0, -5.0};
    sc.vehicle.scalar = m;
  }
  return Simulate(sc, n, 3);
}

void ExpectSameRecording(const Recording& a, const Recording& b) {
  EXPECT_EQ(a.rows, b.rows);
  EXPECT_EQ(a.sensors, b.sensors);
  EXPECT_TRUE(SameBitsHdf5(a.b_nT, b.b_nT));
  EXPECT_TRUE(SameBitsHdf5(a.gref, b.gref));
  EXPECT_TRUE(SameBitsHdf5(a.gtrue, b.gtrue));
  EXPECT_TRUE(SameBitsHdf5(a.t_s, b.t_s));
  EXPECT_TRUE(SameBitsHdf5(a.attitude, b.attitude));
  EXPECT_TRUE(SameBitsHdf5(a.f_nT, b.f_nT));
  EXPECT_TRUE(SameBitsHdf5(a.fref_nT, b.fref_nT));
  EXPECT_EQ(a.has_f, b.has_f);
  EXPECT_EQ(a.comments, b.comments);
  EXPECT_EQ(a.has_array, b.has_array);
  EXPECT_EQ(a.array_positions_m, b.array_positions_m);
}

TEST(Hdf5Recording, RoundTripEqualsTheCsvBitForBit) {
  TempDir dir;
  for (const bool scalar : {false, true})
    for (const int deflate : {0, 1}) {
      SCOPED_TRACE(testing::Message() << "scalar " << scalar << " deflate " << deflate);
      const auto samples = Samples(50, scalar);
      const std::array<Vec3, 4> pos = Gradiometer::Trirectangular(1.0).positions_m();
      const std::string csv = dir.File("r.csv"), h5 = dir.File("r.h5");
      std::remove(csv.c_str());
      std::remove(h5.c_str());
      WriteRecordingCsv(csv, samples, "a comment", &pos);
      Hdf5WriteOptions ho;
      ho.chunk_rows = 7;  // chunks that do not divide the rows
      ho.deflate_level = deflate;
      WriteRecordingHdf5(h5, samples, "a comment", &pos, ho);
      EXPECT_TRUE(HasHdf5Signature(h5));
      EXPECT_EQ(test::FileMode(h5), test::NewFileMode());
      EXPECT_FALSE(HasHdf5Signature(csv));
      const Recording from_csv = ReadRecordingCsv(csv);
      ExpectSameRecording(ReadRecordingChunked(h5), from_csv);
      ExpectSameRecording(ReadRecording(h5), from_csv);  // what every command reads
      // Against the samples themselves (independent of both readers).
      const Recording r = ReadRecording(h5);
      for (std::size_t s = 0; s < samples.size(); ++s)
        for (int k = 0; k < 4; ++k) EXPECT_EQ(r.B(s, k), samples[s].b_nT[static_cast<std::size_t>(k)]);
      ASSERT_EQ(r.comments.size(), 2u);
      EXPECT_EQ(r.comments[0], "# a comment");
    }
}

TEST(Hdf5Recording, KeptLinesAreTheValuesInShortestForm) {
  TempDir dir;
  const auto samples = Samples(5, false);
  const std::string h5 = dir.File("r.h5");
  WriteRecordingHdf5(h5, samples, "", nullptr);
  ReadOptions ro;
  ro.keep_lines = true;
  const Recording r = ReadRecording(h5, ro);
  ASSERT_EQ(r.lines.size(), 5u);
  EXPECT_EQ(r.header_line.substr(0, 20), "t,roll,pitch,yaw,b1x");
  const std::string& l = r.lines[2];
  const double t = std::stod(l.substr(0, l.find(',')));
  EXPECT_EQ(t, samples[2].pose.t_s);
}

void WriteColumns(const std::string& path, const std::vector<std::pair<std::string, std::vector<double>>>& cols) {
  std::vector<std::string> names;
  std::vector<std::vector<double>> values;
  for (const auto& [n, v] : cols) names.push_back(n), values.push_back(v);
  WriteHdf5Columns(path, names, values, {});
}

std::vector<std::pair<std::string, std::vector<double>>> Sensors(std::size_t rows) {
  std::vector<std::pair<std::string, std::vector<double>>> cols;
  for (const auto& c : RequiredColumns()) cols.push_back({c, std::vector<double>(rows, 1.0)});
  return cols;
}

TEST(Hdf5Recording, NonFiniteValueNamesRowAndColumn) {
  TempDir dir;
  auto cols = Sensors(20);
  cols[4].second[13] = std::numeric_limits<double>::quiet_NaN();  // b2y, row 14
  const std::string h5 = dir.File("nan.h5");
  WriteColumns(h5, cols);
  const std::string msg = test::InputErrorMessage([&] { (void)ReadRecording(h5); });
  EXPECT_TRUE(Contains(msg, "row 14, column b2y: expected a finite number")) << msg;
}

// A dataset of `type` written through the library (contiguous unless chunk_rows > 0).
void AddDataset(const std::string& path, const std::string& name, hid_t type, const std::vector<double>& v,
                hsize_t chunk_rows) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hsize_t n = v.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  if (chunk_rows > 0) H5Pset_chunk(dcpl, 1, &chunk_rows);
  const hid_t ds = H5Dcreate2(f, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  ASSERT_GE(ds, 0);
  EXPECT_GE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(f);
}

std::size_t ColumnIndex(const Hdf5RecordingFile& f, const std::string& name) {
  const auto it = std::find(f.names().begin(), f.names().end(), name);
  EXPECT_NE(it, f.names().end()) << name;
  return static_cast<std::size_t>(it - f.names().begin());
}

TEST(Hdf5Recording, ValuesStoredAsInMemoryAreReadDirectlyAndEqualWhatWasWritten) {
  // Columns in every layout: gradcomp's chunked doubles (direct), deflated (library),
  // contiguous doubles (direct), big-endian doubles and 32-bit integers (library,
  // converted). Any row range, across chunk boundaries, gives the values written.
  TempDir dir;
  const std::size_t rows = 1000;
  std::vector<double> ramp(rows), ints(rows);
  for (std::size_t r = 0; r < rows; ++r) ramp[r] = 0.1 * static_cast<double>(r) - 7.25, ints[r] = double(r) - 500;
  for (const int deflate : {0, 1}) {
    SCOPED_TRACE(testing::Message() << "deflate " << deflate);
    const std::string h5 = dir.File(fmt::format("layouts{}.h5", deflate));
    Hdf5WriteOptions ho;
    ho.chunk_rows = 64;  // 1000 rows: 15 full chunks and a partial one
    ho.deflate_level = deflate;
    WriteHdf5Columns(h5, {"b1x", "b1y"}, {ramp, ints}, {}, ho);
    AddDataset(h5, "contiguous", H5T_IEEE_F64LE, ramp, 0);
    AddDataset(h5, "big_endian", H5T_IEEE_F64BE, ramp, 100);
    AddDataset(h5, "int32", H5T_STD_I32LE, ints, 0);
    const Hdf5RecordingFile f(h5);
    EXPECT_EQ(f.ReadsDirectly(ColumnIndex(f, "b1x")), deflate == 0);
    EXPECT_EQ(f.ReadsDirectly(ColumnIndex(f, "b1y")), deflate == 0);
    EXPECT_TRUE(f.ReadsDirectly(ColumnIndex(f, "contiguous")));
    EXPECT_FALSE(f.ReadsDirectly(ColumnIndex(f, "big_endian")));
    EXPECT_FALSE(f.ReadsDirectly(ColumnIndex(f, "int32")));
    for (const auto& [name, truth] : {std::pair{"b1x", &ramp}, {"b1y", &ints}, {"contiguous", &ramp},
                                      {"big_endian", &ramp}, {"int32", &ints}}) {
      SCOPED_TRACE(name);
      const std::size_t c = ColumnIndex(f, name);
      for (const auto& [first, count] : {std::pair<std::size_t, std::size_t>{0, rows}, {63, 2}, {5, 300}, {960, 40},
                                         {999, 1}}) {
        std::vector<double> got(count, -1.0);
        f.Read(c, first, count, got.data());
        for (std::size_t r = 0; r < count; ++r) ASSERT_EQ(got[r], (*truth)[first + r]) << "row " << first + r;
      }
    }
  }
}

TEST(Hdf5Recording, TruncatedFileIsAnInputError) {
  // Half a recording (a copy cut short): an InputError naming the file, from the
  // library's check of the file's end or from a direct read's short read, never a
  // crash or a short read taken as data.
  TempDir dir;
  const std::string h5 = dir.File("cut.h5");
  WriteRecordingHdf5(h5, Samples(2000, false), "", nullptr);
  const auto size = std::filesystem::file_size(h5);
  std::filesystem::resize_file(h5, size / 2);
  const std::string msg = test::InputErrorMessage([&] { (void)ReadRecordingChunked(h5); });
  EXPECT_TRUE(Contains(msg, h5)) << msg;
}

TEST(Hdf5Recording, OutOfRangeValueNamesRowAndColumnAndSkipsOnlyThatRow) {
  TempDir dir;
  auto cols = Sensors(20);
  cols[7].second[4] = 2e9;  // b3y, row 5: beyond |x| <= 1e9
  const std::string h5 = dir.File("range.h5");
  WriteColumns(h5, cols);
  const std::string msg = test::InputErrorMessage([&] { (void)ReadRecording(h5); });
  EXPECT_TRUE(Contains(msg, "row 5, column b3y: value 2000000000 is out of range")) << msg;
  ReadOptions ro;
  ro.skip_bad_rows = true;
  const Recording r = ReadRecordingChunked(h5, ro);
  EXPECT_EQ(r.rows, 19u);
  EXPECT_EQ(r.skipped_rows, 1u);
  for (std::size_t s = 0; s < r.rows; ++s) EXPECT_EQ(r.B(s, 2), Vec3(1.0, 1.0, 1.0));
}

TEST(Hdf5Recording, ColumnsOfDifferentLengthsAndMissingColumnsAreInputErrors) {
  TempDir dir;
  auto cols = Sensors(20);
  cols[2].second.resize(19);
  const std::string a = dir.File("len.h5");
  WriteColumns(a, cols);
  EXPECT_TRUE(Contains(test::InputErrorMessage([&] { (void)ReadRecordingChunked(a); }), "has 19 values"));
  auto few = Sensors(20);
  few.pop_back();  // no b4z
  const std::string b = dir.File("few.h5");
  WriteColumns(b, few);
  EXPECT_TRUE(Contains(test::InputErrorMessage([&] { (void)ReadRecordingChunked(b); }), "b4z"));
}

TEST(Hdf5Recording, FailedWriteLeavesNoFile) {
  TempDir dir;
  auto samples = Samples(3, false);
  samples[1].b_nT[2][0] = 2e9;  // beyond what a recording holds
  const std::string h5 = dir.File("bad.h5");
  EXPECT_THROW(WriteRecordingHdf5(h5, samples, "", nullptr), InputError);
  EXPECT_TRUE(dir.Entries().empty());
}

}  // namespace
}  // namespace gradcomp
