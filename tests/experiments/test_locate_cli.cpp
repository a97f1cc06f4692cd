// `gradcomp locate`, run as a user would, on simulated recordings with the truth added
// as columns (vehicle position, the target relative to the array centroid).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "model/gradiometer.hpp"
#include "model/io/recording_csv.hpp"
#include "model/simulator.hpp"
#include "cli_support.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::TempDir;

constexpr double kBaseline = 0.5;
const Dipole kTarget{Vec3(4.0, -6.0, 8.0), Vec3(2e4, 1e4, 3e4)};  // ~10.8 m from the origin

const Dipole kFarTarget{Vec3(10.0, -12.0, 18.0), Vec3(2e4, 1e4, 3e4)};  // ~23.8 m

Scenario MakeScenario(bool interference, const Dipole& target = kTarget) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(kBaseline).positions_m();
  if (interference) {
    sc.vehicle = Lv2013Vehicle();
  } else {
    for (int i = 0; i < 4; ++i) sc.vehicle.K[i].setZero(), sc.vehicle.Bh_nT[i].setZero();
  }
  sc.background = EarthField::Constant(50000, 60, -5);
  sc.targets = {target};
  sc.trajectory.kind = TrajectoryKind::kRandomAttitude;
  sc.trajectory.spread_m = 2.0;
  return sc;
}

const char* kFiles = R"(
[array]
layout = "trirectangular"
baseline_m = 0.5

[background]
intensity_nT = 50000.0
inclination_deg = 60.0
declination_deg = -5.0
)";

// simulate's recording plus vehicle_n_m.. (the array origin in NED) and true_target_*
// (the target relative to the array centroid, body frame).
void WriteRecordingWithTruth(const std::string& path, const std::vector<SimulatedSample>& samples, bool vehicle,
                             bool truth, const Dipole& target = kTarget) {
  WriteRecordingCsv(path, samples);
  std::istringstream in(test::ReadFile(path));
  const Vec3 c = Gradiometer::Trirectangular(kBaseline).Centroid_m();
  std::string line, out;
  std::size_t s = 0;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      if (vehicle) line += ",vehicle_n_m,vehicle_e_m,vehicle_d_m";
      if (truth) line += ",true_target_x_m,true_target_y_m,true_target_z_m";
      header = false;
    } else {
      const Pose& p = samples[s++].pose;
      const Vec3 t = p.body_to_ned.transpose() * (target.position_m - p.position_m - p.body_to_ned * c);
      std::ostringstream f;
      f.precision(17);
      if (vehicle) f << "," << p.position_m[0] << "," << p.position_m[1] << "," << p.position_m[2];
      if (truth) f << "," << t[0] << "," << t[1] << "," << t[2];
      line += f.str();
    }
    out += line + "\n";
  }
  test::WriteFile(path, out);
}

// Columns of a CSV (skipping '#' lines) by name.
std::map<std::string, std::vector<std::string>> ReadColumns(const std::string& path) {
  std::istringstream in(test::ReadFile(path));
  std::string line;
  std::vector<std::string> names;
  std::map<std::string, std::vector<std::string>> cols;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    if (names.empty()) {
      names = f;
      continue;
    }
    EXPECT_EQ(f.size(), names.size());
    for (std::size_t i = 0; i < f.size() && i < names.size(); ++i) cols[names[i]].push_back(f[i]);
  }
  return cols;
}

double MedianOf(const std::vector<std::string>& v) {
  std::vector<double> d;
  for (const auto& s : v) d.push_back(std::stod(s));
  std::sort(d.begin(), d.end());
  return d[d.size() / 2];
}

TEST(LocateCli, ClosedFormAndFitOnAnInterferenceFreeRecording) {
  TempDir dir;
  const std::string files = dir.File("array.toml"), rec = dir.File("rec.csv");
  test::WriteFile(files, kFiles);
  const auto samples = Simulate(MakeScenario(false), 40, 5);
  WriteRecordingWithTruth(rec, samples, true, true);

  // Closed form per sample, known background: error of order d/r (first order).
  const auto r1 = RunCli(dir.path().string(), "locate rec.csv --array array.toml --background array.toml --out loc.csv");
  ASSERT_TRUE(r1.exited && r1.status == 0) << r1.err;
  auto cols = ReadColumns(dir.File("loc.csv"));
  for (const char* k : {"target_x_m", "target_y_m", "target_z_m", "target_mx_Am2", "target_my_Am2", "target_mz_Am2",
                        "locate_status", "target_n_m", "target_e_m", "target_d_m", "target_error_m", "lambda1_nT_m",
                        "lambda2_nT_m", "lambda3_nT_m", "i1_nT2_m2", "i2_nT3_m3", "nss_nT_m", "gm_xx", "gm_zz"})
    EXPECT_EQ(cols[k].size(), samples.size()) << k;
  const double distance = kTarget.position_m.norm();
  const double median = MedianOf(cols["target_error_m"]);
  EXPECT_LT(median, 2.0 * kBaseline);  // 2 d/r relative
  EXPECT_GT(median, 1e-3);            // and not zero: the finite baseline
  for (const auto& s : cols["locate_status"]) EXPECT_TRUE(s == "ok" || s == "ok_rank2") << s;
  // The world-frame position agrees with the target's to the same error.
  std::vector<std::string> world_err;
  for (std::size_t s = 0; s < samples.size(); ++s) {
    const Vec3 w(std::stod(cols["target_n_m"][s]), std::stod(cols["target_e_m"][s]), std::stod(cols["target_d_m"][s]));
    world_err.push_back(std::to_string((w - kTarget.position_m).norm()));
    EXPECT_NEAR((w - kTarget.position_m).norm(), std::stod(cols["target_error_m"][s]), 1e-6);
  }
  EXPECT_LT(MedianOf(world_err), 2.0 * kBaseline);
  // NSS of a dipole: 3 c |m| / r^4 (to the finite-baseline error).
  const double nss = MedianOf(cols["nss_nT_m"]);
  EXPECT_NEAR(nss / (3.0 * 100.0 * kTarget.moment_Am2.norm() / std::pow(distance, 4)), 1.0, 0.2);

  // The fit over windows of 10 samples in the world frame: exact on noise-free data.
  const auto r2 = RunCli(dir.path().string(),
                         "locate rec.csv --array array.toml --background array.toml --window 10 --out fit.csv");
  ASSERT_TRUE(r2.exited && r2.status == 0) << r2.err;
  cols = ReadColumns(dir.File("fit.csv"));
  ASSERT_EQ(cols["target_error_m"].size(), samples.size());
  for (const auto& e : cols["target_error_m"]) EXPECT_LT(std::stod(e), 1e-5);
  for (const auto& s : cols["locate_status"]) EXPECT_EQ(s, "ok");
  EXPECT_EQ(cols["window"].back(), "4");
  for (const auto& m : cols["target_mz_Am2"]) EXPECT_TRUE(std::isfinite(std::stod(m)));
}

TEST(LocateCli, CompensationIsWhatMakesTheTargetLocatable) {
  // The seed's vehicle: its interference differences swamp the target's. A reference-
  // mode calibration on the same noise-free recording recovers the coefficients; the
  // fit on the differences (blind to sensor 1's own field, which no coefficient
  // removes) then locates the target, which it cannot without --coeffs.
  TempDir dir;
  test::WriteFile(dir.File("array.toml"), kFiles);
  const auto samples = Simulate(MakeScenario(true, kFarTarget), 60, 6);
  WriteRecordingWithTruth(dir.File("rec.csv"), samples, true, true, kFarTarget);
  const std::string cwd = dir.path().string();
  const auto cal = RunCli(cwd, "calibrate rec.csv --array array.toml --mode reference --estimator lls --bounds none "
                               "--out c.json");
  ASSERT_TRUE(cal.exited && cal.status == 0) << cal.err;
  const std::string common = "locate rec.csv --array array.toml --window 20 --fit-data differences ";
  const auto after = RunCli(cwd, common + "--coeffs c.json --out after.csv");
  ASSERT_TRUE(after.exited && after.status == 0) << after.err;
  const auto before = RunCli(cwd, common + "--out before.csv");
  ASSERT_TRUE(before.exited && before.status == 0) << before.err;
  auto a = ReadColumns(dir.File("after.csv")), b = ReadColumns(dir.File("before.csv"));
  EXPECT_EQ(a["gxx"].size(), samples.size());  // the compensated tensor
  EXPECT_EQ(b["gm_xx"].size(), samples.size());
  EXPECT_LT(MedianOf(a["target_error_m"]), 1e-3);
  // Uncompensated: off by metres or not located at all (NaN: count the good ones).
  std::size_t good = 0;
  for (const auto& e : b["target_error_m"]) good += std::stod(e) < 1.0 ? 1 : 0;
  EXPECT_EQ(good, 0u) << test::ReadFile(dir.File("before.csv")).substr(0, 2000);
}

TEST(LocateCli, BadInputExitsTwoNamingWhatIsMissing) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("array.toml"), kFiles);
  const auto samples = Simulate(MakeScenario(false), 5, 7);
  WriteRecordingCsv(dir.File("rec.csv"), samples);

  // No b3z column.
  std::string text = test::ReadFile(dir.File("rec.csv"));
  const auto pos = text.find(",b3z");
  ASSERT_NE(pos, std::string::npos);
  test::WriteFile(dir.File("nob3z.csv"), text.substr(0, pos) + ",b3q" + text.substr(pos + 4));
  auto r = RunCli(cwd, "locate nob3z.csv --array array.toml --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "b3z")) << r.err;

  // --background without attitude columns.
  std::string plain = "b1x,b1y,b1z,b2x,b2y,b2z,b3x,b3y,b3z,b4x,b4y,b4z\n1,2,3,4,5,6,7,8,9,10,11,12\n";
  test::WriteFile(dir.File("plain.csv"), plain);
  r = RunCli(cwd, "locate plain.csv --array array.toml --background array.toml --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "roll, pitch, yaw")) << r.err;

  // Incomplete vehicle position.
  test::WriteFile(dir.File("veh.csv"), "vehicle_n_m,vehicle_e_m," + plain.substr(0, plain.find('\n')) +
                                           "\n0,0,1,2,3,4,5,6,7,8,9,10,11,12\n");
  r = RunCli(cwd, "locate veh.csv --array array.toml --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "vehicle_d_m")) << r.err;

  // Options.
  r = RunCli(cwd, "locate rec.csv --array array.toml --window 0 --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--window")) << r.err;
  r = RunCli(cwd, "locate rec.csv --array array.toml --fit-data tensor --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--fit-data")) << r.err;
  r = RunCli(cwd, "locate rec.csv --array array.toml --min-gradient -1 --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--min-gradient")) << r.err;
  r = RunCli(cwd, "locate rec.csv --array array.toml --sigma -2 --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "--sigma")) << r.err;
  // A [background] table without all its keys.
  test::WriteFile(dir.File("bg.toml"), "[background]\nintensity_nT = 50000.0\n");
  r = RunCli(cwd, "locate rec.csv --array array.toml --background bg.toml --out o.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "inclination_deg")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("o.csv")));

  // No target in range: a zero tensor gives a status, not a position.
  test::WriteFile(dir.File("quiet.csv"), plain.substr(0, plain.find('\n')) + "\n" +
                                             "1,2,3,1,2,3,1,2,3,1,2,3\n1,2,3,1,2,3,1,2,3,1,2,3\n");
  r = RunCli(cwd, "locate quiet.csv --array array.toml --out q.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  auto cols = ReadColumns(dir.File("q.csv"));
  for (const auto& s : cols["locate_status"]) EXPECT_EQ(s, "no_signal");
  for (const auto& x : cols["target_x_m"]) EXPECT_EQ(x, "nan");
}

// A recording longer than one chunk (65536 rows) is read chunk by chunk: the rows keep
// their numbers and their truth columns across the chunk boundary, the output equals
// that of the recording read whole (--skip-bad-rows reads it whole) byte for byte, and a
// bad row in the last chunk leaves no output.
TEST(LocateCli, StreamsARecordingOfManyChunks) {
  TempDir dir;
  const std::string cwd = dir.path().string();
  test::WriteFile(dir.File("array.toml"), kFiles);
  const std::size_t n = 70000;
  WriteRecordingWithTruth(dir.File("rec.csv"), Simulate(MakeScenario(false), n, 17), true, true);
  auto r = RunCli(cwd, "locate rec.csv --array array.toml --background array.toml --out streamed.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunCli(cwd, "locate rec.csv --array array.toml --background array.toml --skip-bad-rows --out whole.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(test::ReadFile(dir.File("streamed.csv")), test::ReadFile(dir.File("whole.csv")));
  auto cols = ReadColumns(dir.File("streamed.csv"));
  ASSERT_EQ(cols["row"].size(), n);
  for (std::size_t s = 0; s < n; s += 997) EXPECT_EQ(cols["row"][s], std::to_string(s + 1));
  EXPECT_EQ(cols["row"][65536], "65537");
  // Interference-free, the background given: the closed form's error is of order d/r in
  // the first chunk and the second alike, and each row's world-frame position (from its
  // vehicle columns) is as far from the target as its body-frame one from its truth
  // columns: both read with their own row.
  const auto median_error = [&](std::size_t from, std::size_t to) {
    return MedianOf(std::vector<std::string>(cols["target_error_m"].begin() + static_cast<std::ptrdiff_t>(from),
                                             cols["target_error_m"].begin() + static_cast<std::ptrdiff_t>(to)));
  };
  EXPECT_LT(median_error(0, 65536), 2.0 * kBaseline);
  EXPECT_LT(median_error(65536, n), 2.0 * kBaseline);
  for (std::size_t s = 65000; s < n; s += 13) {
    const Vec3 w(std::stod(cols["target_n_m"][s]), std::stod(cols["target_e_m"][s]), std::stod(cols["target_d_m"][s]));
    EXPECT_NEAR((w - kTarget.position_m).norm(), std::stod(cols["target_error_m"][s]), 1e-6) << s;
  }

  // A bad value in the last chunk: exit 2 naming its line, and no output.
  std::string text = test::ReadFile(dir.File("rec.csv"));
  const std::size_t last = text.rfind('\n', text.size() - 2);
  const std::size_t comma = text.find(',', last + 1);
  text.replace(comma + 1, text.find(',', comma + 1) - comma - 1, "x");
  test::WriteFile(dir.File("bad.csv"), text);
  const std::size_t lines = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
  r = RunCli(cwd, "locate bad.csv --array array.toml --out bad-out.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(Contains(r.err, "line " + std::to_string(lines))) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("bad-out.csv")));
}

}  // namespace
}  // namespace gradcomp
