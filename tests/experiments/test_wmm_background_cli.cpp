// A survey over a changing Earth's field: the simulator's [background] model = "wmm"
// places the vehicle on the globe and takes the World Magnetic Model's field there (the
// readings of a vehicle without interference have the magnitude `gradcomp field` gives
// at each row's lat, lon, height_km and date), and the scalar mode calibrates such a
// survey with the model's intensity per row (--wmm-intensity) as well as a quiet area
// of constant field with its constant, where one constant for the whole survey fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "cli_support.hpp"
#include "model/io/csv_table.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;

// A 60 km line due north at 60 deg N (smooth attitude changes for the scalar mode's
// excitation), noise 0.05 nT: the field's magnitude changes by about 116 nT along it.
const std::string kSurvey = test::ReadFile(test::kSourceDir + "/experiments/wmm_survey.toml");

std::vector<double> Column(const ColumnTable& t, const std::string& name) {
  const auto it = std::find(t.names.begin(), t.names.end(), name);
  EXPECT_NE(it, t.names.end()) << name;
  return it == t.names.end() ? std::vector<double>() : t.columns[static_cast<std::size_t>(it - t.names.begin())];
}

class WmmBackground : public ::testing::Test {
 protected:
  std::string Cwd() const { return dir.path().string(); }
  void Must(const std::string& args, std::string* out = nullptr) {
    const auto r = out ? test::RunCliBoth(Cwd(), args, out) : RunCli(Cwd(), args);
    ASSERT_EQ(r.status, 0) << args << "\n" << r.err;
  }
  // The mean ||G^ - G_ref||_2 compensate prints for a calibration of rec.
  double After(const std::string& rec, const std::string& coeffs) {
    std::string out;
    Must("compensate " + rec + " --coeffs " + coeffs + " --out c.csv", &out);
    const auto at = out.find("nT/m after");
    EXPECT_NE(at, std::string::npos) << out;
    return at == std::string::npos ? NAN : std::stod(out.substr(out.rfind("||_2 ", at) + 5));
  }
  test::TempDir dir;
};

// Without interference or noise, sensor 1 reads the background alone: its magnitude is
// the model's total intensity at the row's place and date, to the model's rounding.
TEST_F(WmmBackground, TheReadingsHaveTheModelsIntensityAlongTheTrack) {
  std::string exp = kSurvey;
  exp.replace(exp.find("preset = \"lv2013\""), 17,
              "K = [[[0,0,0],[0,0,0],[0,0,0]],[[0,0,0],[0,0,0],[0,0,0]],[[0,0,0],[0,0,0],[0,0,0]],"
              "[[0,0,0],[0,0,0],[0,0,0]]]\nBh_nT = [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]");
  exp.replace(exp.find("sigma_nT = 0.05"), 15, "sigma_nT = 0.0");
  test::WriteFile(dir.File("clean.toml"), exp);
  Must("simulate clean.toml --samples 600 --out rec.csv");
  Must("field rec.csv --out f.csv");
  const ColumnTable rec = ReadCsvTable(dir.File("rec.csv")), field = ReadCsvTable(dir.File("f.csv"));
  const auto bx = Column(rec, "b1x"), by = Column(rec, "b1y"), bz = Column(rec, "b1z"), f = Column(field, "f_nT");
  const auto lat = Column(rec, "lat"), t = Column(rec, "t");
  ASSERT_EQ(bx.size(), 600u);
  ASSERT_EQ(f.size(), 600u);
  for (std::size_t s = 0; s < 600; ++s)
    EXPECT_NEAR(std::sqrt(bx[s] * bx[s] + by[s] * by[s] + bz[s] * bz[s]), f[s], 1e-6 * f[s]) << s;
  // 200 m/s due north for 59.9 s: 11.98 km on the meridian, whose radius of curvature
  // at 60 deg N is 6,383.5 km (WGS-84) plus the 0.3 km height.
  EXPECT_NEAR(lat.back() - 60.0, 200.0 * t.back() / (6383.5e3 + 300.0) * 180.0 / M_PI, 1e-5);
  EXPECT_GT(f.back() - f.front(), 15.0);  // the field grows northwards
}

// The same survey in the scalar mode: with the model's intensity per row it compensates
// as well (to 5 %) as the quiet area of constant field (the same trajectory, noise and
// vehicle, the background the survey's mean) does with its constant; the survey's mean
// as one constant leaves at least five times the error.
TEST_F(WmmBackground, TheScalarModeCalibratesASurveyWithTheModelsIntensity) {
  test::WriteFile(dir.File("survey.toml"), kSurvey);
  Must("simulate survey.toml --samples 3000 --out rec.csv");
  Must("field rec.csv --out f.csv");
  const std::vector<double> f = Column(ReadCsvTable(dir.File("f.csv")), "f_nT");
  ASSERT_EQ(f.size(), 3000u);
  double mean = 0;
  for (double v : f) mean += v / 3000.0;
  EXPECT_GT(*std::max_element(f.begin(), f.end()) - *std::min_element(f.begin(), f.end()), 100.0);
  const std::string calibrate = "calibrate rec.csv --array survey.toml --mode scalar --estimator lls ";
  Must(calibrate + "--wmm-intensity --out model.json");
  Must(calibrate + fmt::format("--intensity-nT {:.17g} --out constant.json", mean));
  // The quiet area: the field at the survey's origin, constant.
  std::string quiet = kSurvey;
  const auto from = quiet.find("model = \"wmm\""), to = quiet.find("[trajectory]");
  quiet.replace(from, to - from,
                fmt::format("intensity_nT = {:.17g}\ninclination_deg = 72.9\ndeclination_deg = 2.66\n", mean));
  test::WriteFile(dir.File("quiet.toml"), quiet);
  Must("simulate quiet.toml --samples 3000 --out quiet.csv");
  Must(fmt::format("calibrate quiet.csv --array quiet.toml --mode scalar --estimator lls --intensity-nT {:.17g} "
                   "--out quiet.json",
                   mean));
  const double with_model = After("rec.csv", "model.json"), with_constant = After("rec.csv", "constant.json");
  const double quiet_area = After("quiet.csv", "quiet.json");
  EXPECT_NEAR(with_model, quiet_area, 0.05 * quiet_area);
  EXPECT_GT(with_constant, 5.0 * with_model);
}

// A run over the model: its scalar-mode trials are given each row's intensity. The
// sensors' parameters are then recovered (identifiable theta error 1.8e-5); with the
// origin's constant instead (the 60 km line's field grows by 116 nT) the error is 0.65,
// though the tensor's compensation hides it (99.8 % either way: a scale the fit absorbs).
TEST_F(WmmBackground, ARunOverTheModelGivesTheScalarModeEachRowsIntensity) {
  std::string exp = kSurvey;
  exp += "[calibration]\nmode = [\"scalar\"]\nsamples = 2000\ntest_samples = 500\nbounds = \"none\"\n"
         "[estimators]\nnames = [\"lls\"]\n";
  test::WriteFile(dir.File("run.toml"), exp);
  Must("run run.toml --out run --quiet");
  const ColumnTable t = ReadCsvTable(dir.File("run/trials.csv"));
  const std::vector<double> comp = Column(t, "comp_percent");
  ASSERT_EQ(comp.size(), 1u);
  EXPECT_GT(comp[0], 99.5);
  const std::vector<double> theta_err = Column(t, "theta_err_identifiable");
  ASSERT_EQ(theta_err.size(), 1u);
  EXPECT_LT(theta_err[0], 1e-3);
}

TEST_F(WmmBackground, WhatItRefuses) {
  test::WriteFile(dir.File("survey.toml"), kSurvey);
  Must("simulate survey.toml --samples 200 --out rec.csv");
  const struct {
    std::string args, says;
  } kCases[] = {
      {"calibrate rec.csv --array survey.toml --mode constraint --estimator lls --wmm-intensity --out c.json",
       "applies to the scalar and integrated modes"},
      {"calibrate rec.csv --array survey.toml --mode scalar --estimator lls --wmm-intensity --intensity-nT 5e4 "
       "--out c.json",
       "give one magnitude"},
      {"analyze rec.csv --array survey.toml --mode constraint --wmm-intensity", "applies to the scalar and integrated"},
      {"simulate survey.toml --samples 20 --out rec.h5", "write a .csv"},
  };
  for (const auto& c : kCases) {
    const auto r = RunCli(Cwd(), c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, c.says)) << c.args << "\n" << r.err;
  }
  std::string no_date = kSurvey;
  no_date.erase(no_date.find("date = 2026.5"), 13);
  test::WriteFile(dir.File("no_date.toml"), no_date);
  const auto r = RunCli(Cwd(), "simulate no_date.toml --samples 20 --out x.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "date")) << r.err;
  std::string both = kSurvey;
  both.replace(both.find("model = \"wmm\""), 13, "model = \"wmm\"\nintensity_nT = 50000.0");
  test::WriteFile(dir.File("both.toml"), both);
  const auto b = RunCli(Cwd(), "simulate both.toml --samples 20 --out x.csv");
  EXPECT_EQ(b.status, 2) << b.err;
  EXPECT_TRUE(Contains(b.err, "the model gives the field")) << b.err;
}

}  // namespace
}  // namespace gradcomp
