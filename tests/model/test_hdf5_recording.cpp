// HDF5 recordings: written chunk by chunk, read back chunk by chunk, they give the
// recording the CSV gives, bit for bit; bad values and bad files are InputErrors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <hdf5.h>
#include <limits>
#include <string>
#include <vector>

#include "model/flight_import.hpp"
#include "model/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "model/recording_stream.hpp"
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
  sc.background = EarthField{50000.0, 60.0, -5.0};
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
  for (int i = 0; i < 4; ++i) EXPECT_EQ(a.array_positions_m[i], b.array_positions_m[i]);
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
