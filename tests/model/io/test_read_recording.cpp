// ReadRecording: the one entry every command reads a recording through, for recording
// CSVs and for flight-data files through a mapping, against what import writes.
#include <gtest/gtest.h>

#include "model/io/flight_import.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::TempDir;

const std::string kMat = std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/test_data_TL.mat";

// A .mat file through magnav-tl is the recording import would have written, to the bit
// (import writes shortest round-trip numbers).
TEST(ReadRecording, MappedFileEqualsTheImportedCsv) {
  ReadOptions one;
  one.min_sensors = 1;
  one.keep_lines = true;
  const Recording direct = ReadRecording(kMat, one, "magnav-tl");
  TempDir dir;
  const ImportedTable t = ApplyColumnMap(ReadFlightFile(kMat), LoadColumnMap("magnav-tl"));
  WriteImportedCsv(dir.File("tl.csv"), t, "");
  const Recording csv = ReadRecordingCsv(dir.File("tl.csv"), one);
  ASSERT_EQ(direct.rows, 1000u);
  ASSERT_EQ(direct.rows, csv.rows);
  EXPECT_EQ(direct.sensors, 1);
  for (std::size_t r = 0; r < direct.rows; ++r)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(direct.b_nT[12 * r + static_cast<std::size_t>(k)], csv.b_nT[12 * r + static_cast<std::size_t>(k)]);
  EXPECT_EQ(direct.t_s, csv.t_s);
  EXPECT_EQ(direct.f_nT, csv.f_nT);
  EXPECT_TRUE(direct.has_t && direct.has_f);
  // Kept lines are import's: the header and the rows as the CSV holds them.
  EXPECT_EQ(direct.header_line, csv.header_line);
  EXPECT_EQ(direct.lines, csv.lines);
}

// Without a mapping a MATLAB file rarely uses gradcomp's names: the message says how to
// name them; a four-sensor command refuses a one-sensor mapping.
TEST(ReadRecording, SaysWhatMappingIsMissing) {
  std::string msg = test::InputErrorMessage([] { ReadRecording(kMat, {}, ""); });
  EXPECT_TRUE(Contains(msg, "--map")) << msg;
  msg = test::InputErrorMessage([] { ReadRecording(kMat, {}, "magnav-tl"); });
  EXPECT_TRUE(Contains(msg, "needs b1..b4")) << msg;
  EXPECT_TRUE(Contains(msg, "magnav-tl")) << msg;
}

// A recording CSV without a known extension is still a recording CSV.
TEST(ReadRecording, UnknownExtensionIsReadAsCsv) {
  TempDir dir;
  test::WriteFile(dir.File("rec.dat"), "t,b1x,b1y,b1z,f_nT\n0,1,2,3,50000\n0.1,1,2,3,50001\n");
  ReadOptions one;
  one.min_sensors = 1;
  const Recording r = ReadRecording(dir.File("rec.dat"), one);
  EXPECT_EQ(r.rows, 2u);
  EXPECT_EQ(r.f_nT[1], 50001.0);
}

}  // namespace
}  // namespace gradcomp
