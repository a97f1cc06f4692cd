// Column mappings: the built-in ones on the shipped real files, units, axes, and every
// refusal naming file, column and row.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <cmath>
#include <string>

#include "model/io/column_map.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/flight_import.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

std::string Data(const char* f) { return std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/" + f; }

const std::vector<double>& Col(const ImportedTable& t, const std::string& n) {
  for (std::size_t i = 0; i < t.names.size(); ++i)
    if (t.names[i] == n) return t.columns[i];
  throw std::runtime_error("no column " + n);
}

TEST(ColumnMap, BuiltinMapsAreTheShippedFiles) {
  for (const auto& name : BuiltinMapNames()) {
    const std::string file = std::string(GRADCOMP_SOURCE_DIR) + "/model/io/maps/" + name + ".toml";
    EXPECT_EQ(std::string(BuiltinMapText(name)), test::ReadFile(file)) << name;
    EXPECT_NO_THROW(ParseColumnMap(BuiltinMapText(name), name));
    EXPECT_NO_THROW(LoadColumnMap(file));  // usable as a copied file too
  }
  EXPECT_EQ(BuiltinMapNames(), (std::vector<std::string>{"magnav-tl", "sgl"}));
}

TEST(ColumnMap, MagNavTlGivesTimeFromFsTheFluxgateAndTheScalar) {
  const ColumnTable src = ReadFlightFile(Data("test_data_TL.mat"));
  const ImportedTable t = ApplyColumnMap(src, LoadColumnMap("magnav-tl"));
  EXPECT_EQ(t.names, (std::vector<std::string>{"t", "b1x", "b1y", "b1z", "f_nT"}));
  ASSERT_EQ(t.rows, 1000u);
  EXPECT_EQ(t.sensors, 1);
  const double fs = src.scalars.at("TL_data.fs");
  EXPECT_DOUBLE_EQ(Col(t, "t")[999], 999 / fs);
  EXPECT_EQ(Col(t, "b1x")[0], -38915.713);
  EXPECT_EQ(Col(t, "b1z")[2], src.columns[*src.Find("TL_data.flux_a_z")][2]);
  EXPECT_EQ(Col(t, "f_nT")[0], 50518.445);
}

TEST(ColumnMap, SglNeedsOneLineAndMapsFourFluxgates) {
  const ColumnTable src = ReadFlightFile(Data("Flt1003_sample.xyz"));
  const std::string gap = InputErrorMessage([&] { ApplyColumnMap(src, LoadColumnMap("sgl")); });
  EXPECT_TRUE(Contains(gap, "Flt1003_sample.xyz: line 7: gap in t")) << gap;
  EXPECT_TRUE(Contains(gap, "--line")) << gap;
  ImportOptions o;
  o.line = 1003.02;
  const ImportedTable t = ApplyColumnMap(src, LoadColumnMap("sgl"), o);
  ASSERT_EQ(t.rows, 3u);
  EXPECT_EQ(t.sensors, 4);
  EXPECT_EQ(t.names.front(), "t");
  EXPECT_EQ(t.names[1], "roll");
  EXPECT_EQ(t.names.back(), "f_nT");
  EXPECT_EQ(Col(t, "t")[0], 50713.00);
  EXPECT_EQ(Col(t, "f_nT")[0], src.columns[*src.Find("UNCOMPMAG1")][3]);
  EXPECT_EQ(Col(t, "b2x")[1], src.columns[*src.Find("FLUXB_X")][4]);
  EXPECT_EQ(Col(t, "b4z")[2], src.columns[*src.Find("FLUXD_Z")][5]);
  EXPECT_EQ(Col(t, "yaw")[0], 125.58);
  o.line = 1003.5;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ApplyColumnMap(src, LoadColumnMap("sgl"), o); }),
                       "the file has lines 1003.01, 1003.02, 1003.03"));
}

TEST(ColumnMap, UnitsAndAxesAreApplied) {
  const ColumnTable src = ParseCsvTable("time,X,Y,Z,F\n0,10,20,30,50\n0.5,11,21,31,51\n", "u.csv");
  const ColumnMap m = ParseColumnMap(R"(
field_unit = "uT"
[time]
column = "time"
[columns]
b1x = "X"
b1y = "Y"
b1z = "Z"
f_nT = "F"
[units]
F = "G"
[axes]
b1 = ["-y", "+z", "+x"]
)",
                                     "m.toml");
  const ImportedTable t = ApplyColumnMap(src, m);
  EXPECT_EQ(Col(t, "b1x")[0], -20e3);  // body x = -(sensor y), uT -> nT
  EXPECT_EQ(Col(t, "b1y")[0], 30e3);
  EXPECT_EQ(Col(t, "b1z")[1], 11e3);
  EXPECT_EQ(Col(t, "f_nT")[0], 50e5);  // gauss
  EXPECT_EQ(Col(t, "t")[1], 0.5);
}

TEST(ColumnMap, IdentityTakesGradcompNames) {
  const ColumnTable src = ParseCsvTable("b1x;b1y;b1z;t;other\n1;2;3;0;9\n4;5;6;1;9\n", "id.csv");
  const ImportedTable t = ApplyColumnMap(src, IdentityMap(src));
  EXPECT_EQ(t.names, (std::vector<std::string>{"t", "b1x", "b1y", "b1z"}));
}

TEST(ColumnMap, BadInputNamesFileColumnAndRow) {
  const ColumnTable src = ParseCsvTable("time,X,Y,Z\n0,1,2,3\n1,1,,3\n2,1,2,3\n", "holes.csv");
  const std::string base = "[time]\ncolumn = \"time\"\n[columns]\nb1x = \"X\"\nb1y = \"Y\"\nb1z = \"Z\"\n";
  std::string m = InputErrorMessage([&] { ApplyColumnMap(src, ParseColumnMap(base, "m.toml")); });
  EXPECT_TRUE(Contains(m, "holes.csv: line 3, column Y (b1y): missing value")) << m;
  m = InputErrorMessage([&] { ApplyColumnMap(src, ParseColumnMap(base + "f_nT = \"F\"\n", "m.toml")); });
  EXPECT_TRUE(Contains(m, "names column 'F' for f_nT")) << m;
  EXPECT_TRUE(Contains(m, "it has time, X, Y, Z")) << m;
  m = InputErrorMessage([&] { ParseColumnMap(base + "[units]\nX = \"mT\"\n", "u.toml"); });
  EXPECT_TRUE(Contains(m, "u.toml: units.\"X\": unknown unit 'mT' for b1x")) << m;
  m = InputErrorMessage([&] { ParseColumnMap("field_unit = \"gauss\"\n", "f.toml"); });
  EXPECT_TRUE(Contains(m, "f.toml:1: field_unit: unknown unit 'gauss'")) << m;
  m = InputErrorMessage([&] { ParseColumnMap("[columns]\nb17x = \"X\"\n", "q.toml"); });
  EXPECT_TRUE(Contains(m, "q.toml:2: columns.b17x: unknown gradcomp quantity")) << m;
  for (const char* sensor : {"b17", "b0", "b05", "b1a", "b"}) {
    m = InputErrorMessage([&] { ParseColumnMap(fmt::format("[axes]\n{} = [\"+x\", \"+y\", \"+z\"]\n", sensor), "a.toml"); });
    EXPECT_TRUE(Contains(m, "expected a sensor b1..b16")) << sensor << ": " << m;
  }
  m = InputErrorMessage([&] { ParseColumnMap("[axes]\nb1 = [\"+x\", \"+x\", \"+z\"]\n", "a.toml"); });
  EXPECT_TRUE(Contains(m, "each axis once")) << m;
  m = InputErrorMessage([&] { ParseColumnMap("colums = 1\n", "k.toml"); });
  EXPECT_TRUE(Contains(m, "k.toml:1: colums: unknown key")) << m;
  // Time that goes back.
  const ColumnTable back = ParseCsvTable("time,X,Y,Z\n0,1,2,3\n1,1,2,3\n0.5,1,2,3\n", "back.csv");
  m = InputErrorMessage([&] { ApplyColumnMap(back, ParseColumnMap(base, "m.toml")); });
  EXPECT_TRUE(Contains(m, "back.csv: line 4: t = 0.5 s does not increase")) << m;
  // A matrix where a column was expected.
  const ColumnTable mat = ReadFlightFile(Data("test_data_TL.mat"));
  m = InputErrorMessage([&] {
    ApplyColumnMap(mat, ParseColumnMap("[columns]\nb1x = \"TL_data.A_a\"\nb1y = \"TL_data.flux_a_y\"\n"
                                       "b1z = \"TL_data.flux_a_z\"\n",
                                       "w.toml"));
  });
  EXPECT_TRUE(Contains(m, "'TL_data.A_a' is a 1000x18 matrix, not a column")) << m;
  m = InputErrorMessage([&] {
    ApplyColumnMap(mat, ParseColumnMap("[columns]\nb1x = \"TL_data.mag_1_uc_f_t\"\nb1y = \"TL_data.flux_a_y\"\n"
                                       "b1z = \"TL_data.flux_a_z\"\n",
                                       "l.toml"));
  });
  EXPECT_TRUE(Contains(m, "has 1000 rows but 'TL_data.mag_1_uc_f_t' has 960")) << m;
  m = InputErrorMessage([&] { ApplyColumnMap(src, ParseColumnMap("[columns]\nb1x = \"X\"\n", "i.toml")); });
  EXPECT_TRUE(Contains(m, "sensor b1 is incomplete")) << m;
}

}  // namespace
}  // namespace gradcomp
