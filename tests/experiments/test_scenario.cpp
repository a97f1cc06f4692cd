// Scenario / experiment file loader: valid files parse to what they say, every bad
// input is an InputError naming the dotted key (and the file and line when known).
#include <gtest/gtest.h>

#include <string>
#include <toml++/toml.h>

#include "experiments/config/config.hpp"
#include "experiments/config/toml_reader.hpp"
#include "experiments/results/run_dir.hpp"
#include "model/vehicle.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

const char* kBase = R"(name = "unit"
seed = 42
repetitions = 3

[array]
layout = "trirectangular"
baseline_m = 0.5

[vehicle]
preset = "lv2013"

[background]
intensity_nT = 51000.0
inclination_deg = 55.0
declination_deg = 3.0

[[target]]
position_m = [1.0, 2.0, 15.0]
moment_Am2 = [2000.0, 1000.0, 3000.0]

[trajectory]
kind = "random_attitude"
center_m = [0.0, 0.0, 0.0]
spread_m = 2.0

[noise]
sigma_nT = 0.25

[calibration]
mode = ["constraint", "reference"]
samples = 40
test_samples = 60
bounds = "paper"
)";

ExperimentConfig Parse(const std::string& text) {
  toml::table t;
  try {
    t = toml::parse(std::string_view(text), std::string_view("unit.toml"));
  } catch (const toml::parse_error& e) {
    ADD_FAILURE() << "the test's TOML does not parse: " << e.description() << "\n" << text;
    throw;
  }
  return ParseExperiment(t, "unit.toml");
}

// kBase with `from` replaced by `to` (from must occur).
std::string With(const std::string& from, const std::string& to, std::string text = kBase) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) {
    ADD_FAILURE() << "'" << from << "' not in the base file";
    return text;
  }
  return text.replace(pos, from.size(), to);
}

std::string ErrorOf(const std::string& text) {
  return InputErrorMessage([&] { Parse(text); });
}

void ExpectAll(const std::string& msg, std::initializer_list<const char*> parts) {
  for (const char* p : parts) EXPECT_TRUE(Contains(msg, p)) << "'" << p << "' not in: " << msg;
}

TEST(Scenario, BaseFileParsesToItsValues) {
  const ExperimentConfig c = Parse(kBase);
  EXPECT_EQ(c.file, "unit.toml");
  EXPECT_EQ(c.name, "unit");
  EXPECT_EQ(c.seed, 42u);
  EXPECT_EQ(c.repetitions, 3);
  const auto& p = c.scenario.positions_m;
  EXPECT_EQ(p[0], Vec3::Zero());
  EXPECT_EQ(p[1], Vec3(0.5, 0, 0));
  EXPECT_EQ(p[2], Vec3(0, 0.5, 0));
  EXPECT_EQ(p[3], Vec3(0, 0, 0.5));
  const Vehicle lv = Lv2013Vehicle();
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c.scenario.vehicle.K[i], lv.K[i]);
    EXPECT_EQ(c.scenario.vehicle.Bh_nT[i], lv.Bh_nT[i]);
  }
  EXPECT_EQ(c.scenario.induced_driver, InducedDriver::kReferenceTotal);
  EXPECT_EQ(c.scenario.background.intensity_nT, 51000.0);
  EXPECT_EQ(c.scenario.background.inclination_deg, 55.0);
  EXPECT_EQ(c.scenario.background.declination_deg, 3.0);
  ASSERT_EQ(c.scenario.targets.size(), 1u);
  EXPECT_EQ(c.scenario.targets[0].position_m, Vec3(1, 2, 15));
  EXPECT_EQ(c.scenario.targets[0].moment_Am2, Vec3(2000, 1000, 3000));
  EXPECT_EQ(c.scenario.trajectory.kind, TrajectoryKind::kRandomAttitude);
  EXPECT_EQ(c.scenario.trajectory.spread_m, 2.0);
  EXPECT_EQ(c.scenario.noise.sigma_nT, 0.25);
  EXPECT_FALSE(c.scenario.noise.bias_nT.has_value());
  EXPECT_EQ(c.calibration.modes, (std::vector<TrialMode>{TrialMode{Mode::kConstraint}, TrialMode{Mode::kReference}}));
  EXPECT_EQ(c.calibration.samples, 40);
  EXPECT_EQ(c.calibration.test_samples, 60);
  EXPECT_EQ(c.calibration.bounds, BoundsChoice::kPaper);
  EXPECT_EQ(c.TotalSamples(), 100u);
}

TEST(Scenario, Lv2013ExperimentFileIsTheSeedProtocol) {
  const ExperimentConfig c = LoadExperiment(std::string(GRADCOMP_SOURCE_DIR) + "/experiments/lv2013.toml");
  EXPECT_EQ(c.name, "lv2013");
  EXPECT_EQ(c.seed, 2013u);
  const Vehicle lv = Lv2013Vehicle();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c.scenario.vehicle.K[i], lv.K[i]);
  const Gradiometer tri = Gradiometer::Trirectangular(1.0);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c.scenario.positions_m[i], tri.positions_m()[i]);
  EXPECT_EQ(c.calibration.samples, 50);
  EXPECT_EQ(c.calibration.test_samples, 100);
  EXPECT_EQ(c.TotalSamples(), 150u);
  EXPECT_EQ(c.scenario.noise.sigma_nT, 0.0);
  ASSERT_EQ(c.scenario.targets.size(), 1u);
  // And it is an array file.
  const Gradiometer g = LoadArray(std::string(GRADCOMP_SOURCE_DIR) + "/experiments/lv2013.toml");
  for (int i = 0; i < 4; ++i) EXPECT_EQ(g.positions_m()[i], tri.positions_m()[i]);
}

TEST(Scenario, ExplicitPositionsKAndBh) {
  const std::string text = With("[vehicle]\npreset = \"lv2013\"\n", R"([vehicle]
K = [[[0.5, 0.02, 0.03], [0.02, 0.1, 0.005], [0.03, 0.005, 0.2]],
     [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]],
     [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]],
     [[0, 0, 1], [0, 0, 0], [1, 0, 0]]]
Bh_nT = [[1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]]
induced_driver = "earth"
)",
                                With("layout = \"trirectangular\"\nbaseline_m = 0.5\n",
                                     "positions_m = [[0.1, 0, 0], [1, 0.2, 0], [0, 1, 0.3], [0.2, 0.1, 1]]\n"));
  const ExperimentConfig c = Parse(text);
  EXPECT_EQ(c.scenario.positions_m[0], Vec3(0.1, 0, 0));
  EXPECT_EQ(c.scenario.positions_m[3], Vec3(0.2, 0.1, 1));
  EXPECT_EQ(c.scenario.vehicle.K[3](0, 2), 1.0);
  EXPECT_EQ(c.scenario.vehicle.K[1](1, 1), 0.5);
  EXPECT_EQ(c.scenario.vehicle.Bh_nT[2], Vec3(7, 8, 9));
  EXPECT_EQ(c.scenario.induced_driver, InducedDriver::kEarthOnly);
}

TEST(Scenario, OptionalTablesHaveDefaults) {
  const ExperimentConfig c = Parse(R"([array]
layout = "trirectangular"
baseline_m = 1.0
[vehicle]
preset = "lv2013"
)");
  EXPECT_TRUE(c.scenario.targets.empty());
  EXPECT_EQ(c.scenario.noise.sigma_nT, 0.0);
  EXPECT_GT(c.TotalSamples(), 0u);
  EXPECT_GT(c.repetitions, 0);
}

// [localisation]: on by default; target_distance_m moves the first target along its
// direction (a scalar a sweep can vary), and needs a target to move.
TEST(Scenario, LocalisationTable) {
  EXPECT_TRUE(Parse(kBase).localisation.enabled);
  EXPECT_EQ(Parse(kBase).localisation.window, 10);
  const ExperimentConfig c =
      Parse(std::string(kBase) + "[localisation]\nwindow = 5\ntarget_distance_m = 30.0\nenabled = false\n");
  EXPECT_FALSE(c.localisation.enabled);
  EXPECT_EQ(c.localisation.window, 5);
  const Vec3 given(1.0, 2.0, 15.0);
  const Vec3& moved = c.scenario.targets.front().position_m;
  EXPECT_NEAR(moved.norm(), 30.0, 1e-12);
  EXPECT_NEAR((moved.normalized() - given.normalized()).norm(), 0.0, 1e-15);
  ExpectAll(ErrorOf(std::string(kBase) + "[localisation]\ntarget_distance_m = -1.0\n"),
            {"localisation.target_distance_m", "above 0"});
  ExpectAll(ErrorOf(std::string(kBase) + "[localisation]\nwindow = 0\n"), {"localisation.window"});
  ExpectAll(ErrorOf(std::string(kBase) + "[localisation]\nspan = 3\n"), {"localisation.span"});
  const std::string no_target = With("[[target]]\nposition_m = [1.0, 2.0, 15.0]\nmoment_Am2 = [2000.0, 1000.0, 3000.0]\n", "");
  ExpectAll(ErrorOf(no_target + "[localisation]\ntarget_distance_m = 20.0\n"),
            {"localisation.target_distance_m", "[[target]]"});
}

TEST(Scenario, UnknownKeysAreNamedWithTheirDottedPath) {
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigmaa = 0.25")), {"unit.toml", "unknown key", "noise.sigmaa"});
  ExpectAll(ErrorOf(With("repetitions = 3", "repetitions = 3\ncolour = \"red\"")), {"unknown key", "colour"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = 0.5\nbasline_m = 0.5")), {"array.basline_m"});
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "preset = \"lv2013\"\nmass_kg = 3")), {"vehicle.mass_kg"});
  ExpectAll(ErrorOf(With("declination_deg = 3.0", "declination_deg = 3.0\nvariation = 1")),
            {"background.variation"});
  ExpectAll(ErrorOf(With("moment_Am2 = [2000.0, 1000.0, 3000.0]", "moment_Am2 = [2000.0, 1000.0, 3000.0]\nmass = 1")),
            {"target[0].mass"});
  ExpectAll(ErrorOf(With("spread_m = 2.0", "spread_m = 2.0\nwobble = 1")), {"trajectory.wobble"});
  ExpectAll(ErrorOf(With("bounds = \"paper\"", "bounds = \"paper\"\nfolds = 3")), {"calibration.folds"});
  ExpectAll(ErrorOf(std::string(kBase) + "[unknown_table]\nx = 1\n"), {"unknown_table"});
}

TEST(Scenario, UnknownKeyReportsItsLine) {
  // "sigmaa" is on line 27 of the base file.
  const std::string text = With("sigma_nT = 0.25", "sigmaa = 0.25");
  int line = 1;
  for (char ch : text.substr(0, text.find("sigmaa"))) line += ch == '\n';
  ExpectAll(ErrorOf(text), {("unit.toml:" + std::to_string(line)).c_str()});
}

TEST(Scenario, WrongTypesNameTheKey) {
  ExpectAll(ErrorOf(With("seed = 42", "seed = \"forty-two\"")), {"seed", "integer"});
  ExpectAll(ErrorOf(With("seed = 42", "seed = 4.5")), {"seed", "integer"});
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = \"small\"")), {"noise.sigma_nT", "number"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = [0.5]")), {"array.baseline_m", "number"});
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "preset = 2013")), {"vehicle.preset", "string"});
  ExpectAll(ErrorOf(With("spread_m = 2.0", "spread_m = true")), {"trajectory.spread_m"});
  ExpectAll(ErrorOf(With("center_m = [0.0, 0.0, 0.0]", "center_m = [0.0, 0.0]")), {"trajectory.center_m", "3"});
  ExpectAll(ErrorOf(With("position_m = [1.0, 2.0, 15.0]", "position_m = [1.0, \"2\", 15.0]")),
            {"target[0].position_m"});
  ExpectAll(ErrorOf(With("samples = 40", "samples = \"40\"")), {"calibration.samples", "integer"});
  // A table key holding a value (top level, before any table header).
  ExpectAll(ErrorOf(With("repetitions = 3", "repetitions = 3\nvehicle = 3",
                         With("[vehicle]\npreset = \"lv2013\"\n", ""))),
            {"vehicle", "table"});
}

TEST(Scenario, MissingRequiredTables) {
  const std::string no_array = With("[array]\nlayout = \"trirectangular\"\nbaseline_m = 0.5\n", "");
  ExpectAll(ErrorOf(no_array), {"unit.toml", "missing", "[array]"});
  const std::string no_vehicle = With("[vehicle]\npreset = \"lv2013\"\n", "");
  ExpectAll(ErrorOf(no_vehicle), {"unit.toml", "missing", "[vehicle]"});
  // An empty [vehicle] names what it needs.
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "")), {"[vehicle]", "preset", "K", "Bh_nT"});
  // K without Bh_nT.
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "K = [[[1,0,0],[0,1,0],[0,0,1]]]")), {"[vehicle]", "Bh_nT"});
  // A target without its moment.
  ExpectAll(ErrorOf(With("moment_Am2 = [2000.0, 1000.0, 3000.0]", "")), {"target[0]", "moment_Am2"});
}

TEST(Scenario, ArrayNeedsExactlyOneGeometry) {
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = 0.5\npositions_m = [[0,0,0],[1,0,0],[0,1,0],[0,0,1]]")),
            {"[array]", "exactly one"});
  ExpectAll(ErrorOf(With("layout = \"trirectangular\"\nbaseline_m = 0.5\n", "")), {"[array]", "exactly one"});
  ExpectAll(ErrorOf(With("layout = \"trirectangular\"", "layout = \"regular\"")), {"array.layout", "trirectangular"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = 0.0")), {"array.baseline_m", "positive"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = -1")), {"array.baseline_m", "positive"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5\n", "")), {"array.baseline_m"});
  ExpectAll(ErrorOf(With("layout = \"trirectangular\"\nbaseline_m = 0.5\n",
                         "positions_m = [[0,0,0],[1,0,0],[0,1,0]]\n")),
            {"array.positions_m", "4"});
}

TEST(Scenario, CoplanarSensorPositions) {
  const std::string text = With("layout = \"trirectangular\"\nbaseline_m = 0.5\n",
                                "positions_m = [[0,0,0],[1,0,0],[0,1,0],[1,1,0]]\n");
  ExpectAll(ErrorOf(text), {"unit.toml", "[array]", "condition number"});
  const std::string nearly = With("layout = \"trirectangular\"\nbaseline_m = 0.5\n",
                                  "positions_m = [[0,0,0],[1,0,0],[0,1,0],[0.5,0.5,1e-9]]\n");
  ExpectAll(ErrorOf(nearly), {"[array]", "condition number"});
}

TEST(Scenario, NonSymmetricK) {
  const std::string text = With("preset = \"lv2013\"", R"(K = [[[0.5, 0.02, 0.03], [0.02, 0.1, 0.005], [0.03, 0.005, 0.2]],
     [[0.5, 0.02, 0.03], [0.021, 0.1, 0.005], [0.03, 0.005, 0.2]],
     [[0.5, 0.02, 0.03], [0.02, 0.1, 0.005], [0.03, 0.005, 0.2]],
     [[0.5, 0.02, 0.03], [0.02, 0.1, 0.005], [0.03, 0.005, 0.2]]]
Bh_nT = [[1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12]])");
  ExpectAll(ErrorOf(text), {"unit.toml", "vehicle.K", "sensor 2", "symmetric"});
  // Wrong shapes.
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "K = [[[1,0,0],[0,1,0],[0,0,1]]]\nBh_nT = [[1,2,3],[1,2,3],[1,2,3],[1,2,3]]")),
            {"vehicle.K", "4"});
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "K = [[[1,0,0],[0,1,0],[0,0,1]], [[1,0,0],[0,1,0],[0,0,1]], "
                                                  "[[1,0,0],[0,1,0],[0,0,1]], [[1,0,0],[0,1,0],[0,0,1]]]\n"
                                                  "Bh_nT = [[1,2,3],[1,2,3],[1,2,3]]")),
            {"vehicle.Bh_nT", "4"});
  // A preset and explicit matrices together are ambiguous.
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "preset = \"lv2013\"\nBh_nT = [[1,2,3],[1,2,3],[1,2,3],[1,2,3]]")),
            {"vehicle.preset", "either"});
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "preset = \"lv2099\"")), {"vehicle.preset", "lv2099", "lv2013"});
  ExpectAll(ErrorOf(With("preset = \"lv2013\"", "preset = \"lv2013\"\ninduced_driver = \"magic\"")),
            {"vehicle.induced_driver"});
}

TEST(Scenario, NegativeSigma) {
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = -0.1")), {"unit.toml", "noise.sigma_nT", "non-negative"});
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = nan")), {"noise.sigma_nT"});
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = inf")), {"noise.sigma_nT"});
}

TEST(Scenario, SampleCountsMustBePositive) {
  ExpectAll(ErrorOf(With("samples = 40", "samples = 0")), {"unit.toml", "calibration.samples"});
  ExpectAll(ErrorOf(With("samples = 40", "samples = -5")), {"calibration.samples"});
  ExpectAll(ErrorOf(With("test_samples = 60", "test_samples = -1")), {"calibration.test_samples"});
  ExpectAll(ErrorOf(With("repetitions = 3", "repetitions = 0")), {"repetitions"});
  ExpectAll(ErrorOf(With("repetitions = 3", "repetitions = -2")), {"repetitions"});
  ExpectAll(ErrorOf(With("seed = 42", "seed = -1")), {"seed", "an integer from 0 to 2^64 - 1"});
}

TEST(Scenario, OtherRangeChecksNameTheKey) {
  ExpectAll(ErrorOf(With("inclination_deg = 55.0", "inclination_deg = 95.0")), {"background.inclination_deg"});
  ExpectAll(ErrorOf(With("intensity_nT = 51000.0", "intensity_nT = -1.0")), {"background.intensity_nT"});
  ExpectAll(ErrorOf(With("kind = \"random_attitude\"", "kind = \"spiral\"")), {"trajectory.kind", "spiral"});
  ExpectAll(ErrorOf(With("spread_m = 2.0", "spread_m = -2.0")), {"trajectory.spread_m"});
  ExpectAll(ErrorOf(With("spread_m = 2.0", "spread_m = 2.0\nrate_hz = 0")), {"trajectory.rate_hz"});
  ExpectAll(ErrorOf(With("spread_m = 2.0", "spread_m = 2.0\ncycles = 0")), {"trajectory.cycles"});
  ExpectAll(ErrorOf(With("mode = [\"constraint\", \"reference\"]", "mode = \"both\"")), {"calibration.mode"});
  ExpectAll(ErrorOf(With("mode = [\"constraint\", \"reference\"]", "mode = []")), {"calibration.mode"});
  ExpectAll(ErrorOf(With("bounds = \"paper\"", "bounds = \"tight\"")), {"calibration.bounds"});
  // Any text names an experiment; only its default directory needs a plain name.
  EXPECT_EQ(Parse(With("name = \"unit\"", "name = \"a/b\"")).name, "a/b");
  ExpectAll(InputErrorMessage([] { DefaultRunDir("a/b", ShardSpec{}); }), {"'a/b'", "--out DIR"});
  ExpectAll(InputErrorMessage([] { DefaultRunDir("..", ShardSpec{}); }), {"'..'", "--out DIR"});
  ExpectAll(ErrorOf(With("name = \"unit\"", "name = \"\"")), {"name"});
}

TEST(Scenario, HugeValuesAreOutOfRangeNamingTheKey) {
  ExpectAll(ErrorOf(With("samples = 40", "samples = 10000000000")),
            {"calibration.samples", "from 1 to 100000000", "10000000000"});
  ExpectAll(ErrorOf(With("repetitions = 3", "repetitions = 3000000000000")), {"repetitions", "from 1 to"});
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = 1e308")), {"noise.sigma_nT", "at most 1e6"});
  ExpectAll(ErrorOf(With("sigma_nT = 0.25", "sigma_nT = 0.25\nbias_nT = [[0.0,0.0,0.0],[0.0,0.0,0.0],"
                                            "[0.0,0.0,0.0],[0.0,0.0,1e300]]")),
            {"noise.bias_nT", "1e6 nT"});
  ExpectAll(ErrorOf(With("baseline_m = 0.5", "baseline_m = 1e300")), {"array.baseline_m", "at most 100"});
  ExpectAll(ErrorOf(With("layout = \"trirectangular\"\nbaseline_m = 0.5",
                         "positions_m = [[0.0,0.0,0.0],[1e300,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]]")),
            {"array.positions_m", "100 m"});
  ExpectAll(ErrorOf(With("moment_Am2 = [2000.0, 1000.0, 3000.0]", "moment_Am2 = [1e300, 0.0, 0.0]")),
            {"target[0].moment_Am2", "1e12"});
  ExpectAll(ErrorOf(With("position_m = [1.0, 2.0, 15.0]", "position_m = [1.0, 2.0, -1e300]")),
            {"target[0].position_m", "1e6 m"});
}

TEST(Scenario, FilesOnDisk) {
  TempDir dir;
  const std::string good = dir.File("good.toml");
  test::WriteFile(good, kBase);
  EXPECT_EQ(LoadExperiment(good).name, "unit");
  EXPECT_EQ(LoadArray(good).positions_m()[1], Vec3(0.5, 0, 0));

  // Syntax errors name the file and line.
  const std::string broken = dir.File("broken.toml");
  test::WriteFile(broken, "name = \"x\"\nseed = = 3\n");
  ExpectAll(InputErrorMessage([&] { LoadExperiment(broken); }), {"broken.toml:2"});

  // A missing file is an InputError naming it.
  const std::string absent = dir.File("absent.toml");
  ExpectAll(InputErrorMessage([&] { LoadExperiment(absent); }), {"absent.toml"});

  // An array file needs [array].
  const std::string no_array = dir.File("no_array.toml");
  test::WriteFile(no_array, "[vehicle]\npreset = \"lv2013\"\n");
  ExpectAll(InputErrorMessage([&] { LoadArray(no_array); }), {"no_array.toml", "[array]"});

  // An array-only file.
  const std::string array_only = dir.File("array.toml");
  test::WriteFile(array_only, "[array]\npositions_m = [[0,0,0],[0.3,0,0],[0,0.3,0],[0,0,0.3]]\n");
  EXPECT_EQ(LoadArray(array_only).positions_m()[3], Vec3(0, 0, 0.3));
  const std::string coplanar = dir.File("coplanar.toml");
  test::WriteFile(coplanar, "[array]\npositions_m = [[0,0,0],[1,0,0],[0,1,0],[2,3,0]]\n");
  ExpectAll(InputErrorMessage([&] { LoadArray(coplanar); }), {"coplanar.toml", "condition number"});
}

}  // namespace
}  // namespace gradcomp
