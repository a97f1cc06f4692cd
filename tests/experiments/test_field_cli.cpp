// gradcomp field: the World Magnetic Model at a point and along a file of positions,
// checked against the model's official test values (WMM2025 report table, printed to
// 0.1 nT and 0.01 deg), and its refusals.
#include <gtest/gtest.h>

#include <filesystem>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::RunCli;
using test::TempDir;

// Two rows of the official table: 2025.0 and 2027.5 at 0 km, latitude 0, longitude 120.
struct Official {
  double date, x_nT, y_nT, z_nT, f_nT, inclination_deg, declination_deg, fdot_nT_yr;
};
constexpr Official kAt2025{2025.0, 39677.8, -109.6, -10580.2, 41064.3, -14.93, -0.16, -11.2};
constexpr Official kAt2027{2027.5, 39701.6, -167.4, -10381.8, 41036.9, -14.65, -0.24, -10.7};
constexpr double kHalf_nT = 0.05 * 1.001, kHalf_deg = 0.005 * 1.001;

TEST(FieldCli, APointMatchesTheOfficialTestValues) {
  TempDir dir;
  for (const Official& o : {kAt2025, kAt2027}) {
    std::string out;
    const auto r = RunCli(dir.path().string(), fmt::format("field --lat 0 --lon 120 --height-km 0 --date {} --json", o.date), &out);
    ASSERT_EQ(r.status, 0) << out;
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_EQ(j["model"], "WMM-2025");
    EXPECT_NEAR(j["x_nT"].get<double>(), o.x_nT, kHalf_nT);
    EXPECT_NEAR(j["y_nT"].get<double>(), o.y_nT, kHalf_nT);
    EXPECT_NEAR(j["z_nT"].get<double>(), o.z_nT, kHalf_nT);
    EXPECT_NEAR(j["f_nT"].get<double>(), o.f_nT, kHalf_nT);
    EXPECT_NEAR(j["inclination_deg"].get<double>(), o.inclination_deg, kHalf_deg);
    EXPECT_NEAR(j["declination_deg"].get<double>(), o.declination_deg, kHalf_deg);
    EXPECT_NEAR(j["fdot_nT_yr"].get<double>(), o.fdot_nT_yr, kHalf_nT);
  }
  // The text form names each element with its rate.
  std::string text;
  ASSERT_EQ(RunCli(dir.path().string(), "field --lat 0 --lon 120 --height-km 0 --date 2025", &text).status, 0);
  EXPECT_NE(text.find("total intensity"), std::string::npos) << text;
  EXPECT_NE(text.find("41064."), std::string::npos) << text;  // 41064.3 printed to 0.001 nT
}

// The positions' CSV: the positions as used, then the elements; the file's columns
// where it has them, the options for the rest.
TEST(FieldCli, AFileOfPositionsGetsAColumnPerElement) {
  TempDir dir;
  test::WriteFile(dir.File("pos.csv"), "note,lat,lon,date\nfirst,0,120,2025.0\nsecond,0,120,2027.5\n");
  std::string out;
  auto r = RunCli(dir.path().string(), "field pos.csv --height-km 0", &out);
  ASSERT_EQ(r.status, 0) << out;
  std::istringstream lines(out);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("lat,lon,height_km,date,x_nT,y_nT,z_nT,h_nT,f_nT,inclination_deg,declination_deg,", 0), 0u)
      << header;
  for (const Official& o : {kAt2025, kAt2027}) {
    std::string row;
    ASSERT_TRUE(std::getline(lines, row));
    std::vector<double> v;
    std::istringstream fields(row);
    for (std::string f; std::getline(fields, f, ',');) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 18u) << row;
    EXPECT_EQ(v[3], o.date);
    EXPECT_NEAR(v[4], o.x_nT, kHalf_nT);
    EXPECT_NEAR(v[8], o.f_nT, kHalf_nT);
  }
  // --out writes the same CSV, atomically.
  r = RunCli(dir.path().string(), "field pos.csv --height-km 0 --out field.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(test::ReadFile(dir.File("field.csv")), out);
}

TEST(FieldCli, BadInputIsNamedAndWritesNothing) {
  TempDir dir;
  const auto refused = [&](const std::string& args, const std::string& expected) {
    const auto r = RunCli(dir.path().string(), args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << args << "\n" << r.err;
  };
  refused("field --lat 0 --lon 120 --height-km 0", "missing: --date");
  refused("field --lat 91 --lon 0 --height-km 0 --date 2026", "--lat 91");
  refused("field --lat 0 --lon 0 --height-km 0 --date 2031", "2031");
  test::WriteFile(dir.File("nolon.csv"), "lat,date\n0,2026\n");
  refused("field nolon.csv --height-km 0", "no column 'lon'");
  test::WriteFile(dir.File("nan.csv"), "lat,lon\n0,120\n0,nan\n");
  refused("field nan.csv --height-km 0 --date 2026", "line 3, column 'lon'");
  test::WriteFile(dir.File("both.csv"), "lat,lon,date\n0,120,2026\n");
  refused("field both.csv --height-km 0 --date 2026", "say it once");
  test::WriteFile(dir.File("far.csv"), "lat,lon\n0,120\n95,120\n");
  refused("field far.csv --height-km 0 --date 2026 --out far.out", "line 3");
  EXPECT_FALSE(std::filesystem::exists(dir.File("far.out")));
  // The output never replaces the positions.
  const std::string before = test::ReadFile(dir.File("both.csv"));
  refused("field both.csv --height-km 0 --out both.csv", "would replace an input");
  EXPECT_EQ(test::ReadFile(dir.File("both.csv")), before);
}

}  // namespace
}  // namespace gradcomp
