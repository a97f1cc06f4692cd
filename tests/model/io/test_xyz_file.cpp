// SGL XYZ reader: the shipped sample of flight 1003, fixed-width fields, missing values.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "model/io/xyz_file.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

TEST(XyzFile, ReadsTheSglSample) {
  const ColumnTable t = ReadXyzFile(std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/Flt1003_sample.xyz");
  ASSERT_EQ(t.line_of_row.size(), 9u);
  EXPECT_EQ(t.line_of_row.front(), 4u);  // three comment lines above
  EXPECT_EQ(t.names.front(), "LINE");
  ASSERT_TRUE(t.Find("UNCOMPMAG1").has_value());
  ASSERT_TRUE(t.Find("FLUXD_Z").has_value());
  EXPECT_DOUBLE_EQ(t.columns[*t.Find("TIME")][0], 49820.00);
  EXPECT_DOUBLE_EQ(t.columns[*t.Find("UNCOMPMAG1")][0], 53620.756);
  EXPECT_DOUBLE_EQ(t.columns[*t.Find("LINE")][3], 1003.02);
  EXPECT_TRUE(std::isnan(t.columns[*t.Find("DRAPE")][0]));  // '*' in the file
  EXPECT_DOUBLE_EQ(t.columns[*t.Find("DRAPE")][3], 299.60);
}

TEST(XyzFile, EmptyFixedWidthFieldsAreMissing) {
  const std::string text =
      "/ comment\n"
      "/    A       B      C\n"
      "   1.5     2.0    3.0\n"
      "   2.5            4.0\n"
      "     *     7.0    8.0\n";
  const ColumnTable t = ParseXyz(text, "x.xyz");
  ASSERT_EQ(t.names.size(), 3u);
  EXPECT_EQ(t.columns[0][1], 2.5);
  EXPECT_TRUE(std::isnan(t.columns[1][1]));
  EXPECT_EQ(t.columns[2][1], 4.0);
  EXPECT_TRUE(std::isnan(t.columns[0][2]));
  EXPECT_EQ(t.line_of_row[2], 5u);
}

TEST(XyzFile, BadFieldsNameLineAndColumn) {
  const std::string bad = "/    A       B\n   1.5     2.0\n   2.5     x.y\n";
  const std::string msg = InputErrorMessage([&] { ParseXyz(bad, "f.xyz"); });
  EXPECT_TRUE(Contains(msg, "f.xyz: line 3, column 2 (B)")) << msg;
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseXyz("   1 2\n", "g.xyz"); }), "data before a header"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseXyz("/ A B\n", "h.xyz"); }), "no data lines"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseXyz("/    A    B\n    1    2      3 4\n", "i.xyz"); }),
                       "beyond the last column"));
}

}  // namespace
}  // namespace gradcomp
