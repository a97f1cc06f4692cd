// `gradcomp locate` and `gradcomp analyze` with N-sensor arrays (issue 19): recordings
// written here from the analytic dipole field at each sensor of a cube and a planar
// cross, the truth added as columns; and per-baseline interference k_i1 B_1' + b_i1
// added with known coefficients, which a coefficients file of model array-coefficients
// removes.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "model/array_geometry.hpp"
#include "model/dipole.hpp"
#include "model/rng.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::RunCli;
using test::RunCliBoth;

const Dipole kArrayTarget{Vec3(4.0, -6.0, 8.0), Vec3(2e4, 1e4, 3e4)};  // ~10.8 m from the origin
const Vec3 kArrayBackground_nT(20000.0, -1500.0, 43000.0);             // NED; the attitude is zero

ArrayGeometry LayoutPreset(ArrayLayout layout) {
  ArrayOptions o;
  o.layout = layout;
  o.baseline_m = 1.0;
  return ArrayGeometry::Build(o);
}

// Per-baseline coefficients in the theta order (array_identifiability.hpp): k_i1 (3 x 3,
// row-major) for i = 2..N, then b_i1; of the seed's size (k ~ 1e-3, b ~ 10 nT).
Eigen::VectorXd SomeBaselineCoefficients(int sensors, std::uint64_t seed) {
  Rng rng(seed);
  const int m = sensors - 1;
  Eigen::VectorXd theta(12 * m);
  for (int t = 0; t < 12 * m; ++t) theta[t] = (t < 9 * m ? 2e-3 : 20.0) * (rng.Uniform() - 0.5);
  return theta;
}

// The readings of an array moving past kArrayTarget: sensor i at vehicle + p_i (body = NED),
// plus, with theta, the interference of each difference (seed eq. 14 per baseline).
// Columns roll, pitch, yaw (zero), b1x..bNz, vehicle_* (the array origin, NED) and
// true_target_* (the target from the centroid).
void WriteArrayRecording(const std::string& path, const ArrayGeometry& g, const Eigen::VectorXd* theta) {
  const int n = g.sensors(), m = n - 1;
  std::ostringstream out;
  out.precision(17);
  out << "roll,pitch,yaw";
  for (int i = 1; i <= n; ++i) out << ",b" << i << "x,b" << i << "y,b" << i << "z";
  out << ",vehicle_n_m,vehicle_e_m,vehicle_d_m,true_target_x_m,true_target_y_m,true_target_z_m\n";
  for (int s = 0; s < 30; ++s) {
    const Vec3 vehicle(0.4 * s - 6.0, 0.1 * s, -0.05 * s);
    std::vector<Vec3> b(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i)
      b[static_cast<std::size_t>(i)] =
          kArrayBackground_nT + DipoleField_nT(kArrayTarget, vehicle + g.positions_m()[static_cast<std::size_t>(i)]);
    if (theta) {
      for (int j = 0; j < 3; ++j)
        for (int i = 1; i < n; ++i)
          b[static_cast<std::size_t>(i)][j] += theta->segment(3 * m * j + 3 * (i - 1), 3).dot(b[0]) +
                                               (*theta)[9 * m + m * j + i - 1];
    }
    out << "0,0,0";
    for (const Vec3& v : b) out << "," << v[0] << "," << v[1] << "," << v[2];
    const Vec3 t = kArrayTarget.position_m - vehicle - g.Centroid_m();
    out << "," << vehicle[0] << "," << vehicle[1] << "," << vehicle[2] << "," << t[0] << "," << t[1] << "," << t[2]
        << "\n";
  }
  test::WriteFile(path, out.str());
}

std::string ArrayAndBackgroundFile(const char* layout) {
  return fmt::format("[array]\nlayout = \"{}\"\nbaseline_m = 1.0\n\n[background]\nintensity_nT = {}\n"
                     "inclination_deg = {}\ndeclination_deg = {}\n",
                     layout, kArrayBackground_nT.norm(),
                     std::atan2(kArrayBackground_nT[2], kArrayBackground_nT.head<2>().norm()) * 180.0 / M_PI,
                     std::atan2(kArrayBackground_nT[1], kArrayBackground_nT[0]) * 180.0 / M_PI);
}

// Column `name` of a CSV (skipping '#' lines).
std::vector<std::string> CsvColumn(const std::string& path, const std::string& name) {
  std::istringstream in(test::ReadFile(path));
  std::string line;
  std::vector<std::string> names, out;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    if (names.empty()) {
      names = f;
      continue;
    }
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) return {};
    out.push_back(f.at(static_cast<std::size_t>(it - names.begin())));
  }
  return out;
}

double MedianValue(const std::vector<std::string>& v) {
  std::vector<double> d;
  for (const auto& s : v) d.push_back(std::stod(s));
  std::sort(d.begin(), d.end());
  return d.empty() ? std::nan("") : d[d.size() / 2];
}

TEST(LocateArrayCli, SymmetricArraysLocateToSecondOrderInTheBaseline) {
  // The cube and the planar cross (which measures the tensor's x and y columns and infers
  // the rest from symmetry and zero trace): the fitted tensor and the mean reading are
  // the centroid's to second order in d / r for an array symmetric about its centroid,
  // so the closed form p = 3 G^-1 B lands within r (d / r)^2 of the target, not the
  // first-order d of the trirectangular array (test_locate_cli.cpp).
  for (const auto& [layout, name] : {std::pair{ArrayLayout::kCube, "cube"}, std::pair{ArrayLayout::kCross, "cross"}}) {
    test::TempDir dir;
    const std::string cwd = dir.path().string();
    const ArrayGeometry g = LayoutPreset(layout);
    WriteArrayRecording(dir.File("rec.csv"), g, nullptr);
    test::WriteFile(dir.File("array.toml"), ArrayAndBackgroundFile(name));
    std::string out;
    ASSERT_EQ(RunCli(cwd, "locate rec.csv --array array.toml --background array.toml --out loc.csv", &out).status, 0)
        << name << out;
    EXPECT_TRUE(Contains(out, "30 samples, 30 located")) << out;
    const double r = kArrayTarget.position_m.norm();
    const double median = MedianValue(CsvColumn(dir.File("loc.csv"), "target_error_m"));
    EXPECT_LT(median, r * std::pow(1.0 / r, 2)) << name;  // 0.09 m at 10.8 m
    EXPECT_GT(median, 1e-6) << name;                      // and not zero: the finite baseline
    for (const auto& s : CsvColumn(dir.File("loc.csv"), "locate_status")) EXPECT_EQ(s, "ok") << name;
    // The fit over windows of 10 samples (world frame: the vehicle's positions): exact on
    // noise-free readings, from the fields and from the differences alike.
    for (const char* data : {"fields", "differences"}) {
      ASSERT_EQ(RunCli(cwd, fmt::format("locate rec.csv --array array.toml --background array.toml --window 10 "
                                        "--fit-data {} --out fit.csv",
                                        data),
                       &out)
                    .status,
                0)
          << name << out;
      const auto errors = CsvColumn(dir.File("fit.csv"), "target_error_m");
      ASSERT_EQ(errors.size(), 30u);
      for (const auto& e : errors) EXPECT_LT(std::stod(e), 1e-5) << name << " " << data;
      EXPECT_EQ(CsvColumn(dir.File("fit.csv"), "window").back(), "3");
    }
  }
}

TEST(LocateArrayCli, ArrayCoefficientsRemoveKnownPerBaselineInterference) {
  test::TempDir dir;
  const std::string cwd = dir.path().string();
  const ArrayGeometry g = LayoutPreset(ArrayLayout::kCube);
  const Eigen::VectorXd theta = SomeBaselineCoefficients(8, 7);
  WriteArrayRecording(dir.File("clean.csv"), g, nullptr);
  WriteArrayRecording(dir.File("rec.csv"), g, &theta);
  test::WriteFile(dir.File("array.toml"), ArrayAndBackgroundFile("cube"));
  CoefficientsFile c;
  c.model = "array-coefficients";
  c.model_settings = {{"layout", "cube"}};
  c.parameters = theta;
  c.estimator = "given";
  WriteCoefficients(dir.File("truth.json"), c);
  std::string out;
  const std::string common = " --array array.toml --background array.toml";
  ASSERT_EQ(RunCli(cwd, "locate clean.csv" + common + " --out clean_loc.csv", &out).status, 0) << out;
  ASSERT_EQ(RunCli(cwd, "locate rec.csv" + common + " --coeffs truth.json --out comp_loc.csv", &out).status, 0) << out;
  ASSERT_EQ(RunCli(cwd, "locate rec.csv" + common + " --out raw_loc.csv", &out).status, 0) << out;
  // Compensated with the true coefficients: the interference-free tensor and fix.
  const auto clean = CsvColumn(dir.File("clean_loc.csv"), "gm_xy"), comp = CsvColumn(dir.File("comp_loc.csv"), "gxy");
  ASSERT_EQ(clean.size(), 30u);
  ASSERT_EQ(comp.size(), 30u);
  for (std::size_t s = 0; s < 30; ++s) EXPECT_NEAR(std::stod(comp[s]), std::stod(clean[s]), 1e-9) << s;
  const double clean_m = MedianValue(CsvColumn(dir.File("clean_loc.csv"), "target_error_m"));
  EXPECT_NEAR(MedianValue(CsvColumn(dir.File("comp_loc.csv"), "target_error_m")), clean_m, 1e-6);
  // Uncompensated, k B_1 (up to 50 nT/m) against the target's hundreds of nT/m: an
  // error ten times the finite baseline's at least (0.9 m against 0.03 m).
  EXPECT_GT(MedianValue(CsvColumn(dir.File("raw_loc.csv"), "target_error_m")), 10.0 * clean_m);

  // Refused, exit 2 and nothing written: coefficients of another array, an array that
  // cannot see the whole tensor.
  test::WriteFile(dir.File("cross.toml"), ArrayAndBackgroundFile("cross"));
  auto r = RunCliBoth(cwd, "locate rec.csv --array cross.toml --coeffs truth.json --out x.csv", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "array mismatch")) << r.err;
  test::WriteFile(dir.File("axial.toml"), ArrayAndBackgroundFile("axial"));
  r = RunCliBoth(cwd, "locate rec.csv --array axial.toml --out x.csv", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "cannot see Gyy Gyz Gzy Gzz")) << r.err;
  // The window fit of the compensated readings: the clean recording's fit, exactly.
  ASSERT_EQ(RunCli(cwd, "locate rec.csv" + common + " --coeffs truth.json --window 10 --out comp_fit.csv", &out).status,
            0)
      << out;
  for (const auto& e : CsvColumn(dir.File("comp_fit.csv"), "target_error_m")) EXPECT_LT(std::stod(e), 1e-5);
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.csv")));

  // analyze reads the eight sensors with the model's settings: the constraint mode's
  // 16 equations per sample (12 redundancy, 4 symmetry and trace) leave 64 of 84.
  ASSERT_EQ(RunCli(cwd, "analyze rec.csv --model array-coefficients --set layout=cube", &out).status, 0) << out;
  EXPECT_TRUE(Contains(out, "rank 64 of 84")) << out;
  EXPECT_TRUE(Contains(out, "model array-coefficients (layout=cube,")) << out;
  r = RunCliBoth(cwd, "analyze rec.csv --model array-coefficients --set layout=cube --mode constraint", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--set mode=constraint|reference")) << r.err;
  r = RunCliBoth(cwd, "analyze rec.csv --mode constraint", &out);
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--array is required")) << r.err;
}

}  // namespace
}  // namespace gradcomp
