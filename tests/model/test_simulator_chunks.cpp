// A simulation made chunk by chunk (SimulateChunked, GenerateTrajectory over ranges,
// SimulatedCsvWriter) is the one made whole: the same poses, samples and bytes to the
// last bit, whatever the chunk size, and the file reads back to the samples exactly.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "model/gradiometer.hpp"
#include "model/io/recording_csv.hpp"
#include "model/rng.hpp"
#include "model/simulator.hpp"
#include "model/trajectory.hpp"
#include "model/vehicle.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::TempDir;

template <typename M>
bool SameBitsChunks(const M& a, const M& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

bool SamePose(const Pose& a, const Pose& b) {
  return std::memcmp(&a.t_s, &b.t_s, sizeof(double)) == 0 && SameBitsChunks(a.position_m, b.position_m) &&
         SameBitsChunks(a.body_to_ned, b.body_to_ned) && a.attitude.roll_deg == b.attitude.roll_deg &&
         a.attitude.pitch_deg == b.attitude.pitch_deg && a.attitude.yaw_deg == b.attitude.yaw_deg;
}

bool SameSample(const SimulatedSample& a, const SimulatedSample& b) {
  for (int i = 0; i < 4; ++i)
    if (!SameBitsChunks(a.b_nT[i], b.b_nT[i])) return false;
  return SamePose(a.pose, b.pose) && SameBitsChunks(a.gref, b.gref) && SameBitsChunks(a.gtrue, b.gtrue);
}

Scenario NoisyScenario(TrajectoryKind kind) {
  Scenario sc;
  sc.positions_m = Gradiometer::Trirectangular(1.0).positions_m();
  sc.vehicle = Lv2013Vehicle();
  sc.background = EarthField::Constant(50000.0, 60.0, -5.0);
  sc.targets.push_back(Dipole{Vec3(0, 0, 30), Vec3(2e4, 1e4, 5e4)});
  sc.trajectory.kind = kind;
  sc.trajectory.spread_m = 4.0;
  sc.noise.sigma_nT = 0.3;
  return sc;
}

TEST(SimulatorChunks, TrajectoryOverConsecutiveRangesIsTheWholeTrajectory) {
  for (TrajectoryKind kind :
       {TrajectoryKind::kRandomAttitude, TrajectoryKind::kManeuver, TrajectoryKind::kSurvey, TrajectoryKind::kSmooth}) {
    SCOPED_TRACE(ToString(kind));
    TrajectoryConfig cfg;
    cfg.kind = kind;
    cfg.spread_m = 3.0;
    Rng whole_rng(17), part_rng(17);
    const std::vector<Pose> whole = GenerateTrajectory(cfg, 101, whole_rng);
    std::vector<Pose> parts;
    for (const auto& [first, n] : {std::pair<std::size_t, std::size_t>{0, 1}, {1, 40}, {41, 60}}) {
      const std::vector<Pose> p = GenerateTrajectory(cfg, first, n, part_rng);
      ASSERT_EQ(p.size(), n);
      parts.insert(parts.end(), p.begin(), p.end());
    }
    ASSERT_EQ(parts.size(), whole.size());
    for (std::size_t s = 0; s < whole.size(); ++s) EXPECT_TRUE(SamePose(whole[s], parts[s])) << "pose " << s;
    // Times run on from the range's first index.
    EXPECT_DOUBLE_EQ(parts[41].t_s, 41 / cfg.rate_hz);
  }
}

TEST(SimulatorChunks, ChunkedSamplesAreTheWholeSimulationForAnyChunkSize) {
  for (TrajectoryKind kind : {TrajectoryKind::kRandomAttitude, TrajectoryKind::kSurvey}) {
    const Scenario sc = NoisyScenario(kind);
    const std::vector<SimulatedSample> whole = Simulate(sc, 300, 9);
    for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{128}, std::size_t{1000}}) {
      SCOPED_TRACE(std::string(ToString(kind)) + " chunk " + std::to_string(chunk));
      std::size_t next = 0;
      bool same = true;
      SimulateChunked(sc, whole.size(), 9, chunk, [&](std::size_t first, std::vector<SimulatedSample>& part) {
        EXPECT_EQ(first, next);
        EXPECT_EQ(part.size(), std::min(chunk, whole.size() - first));
        for (std::size_t i = 0; i < part.size(); ++i) same = same && SameSample(part[i], whole[first + i]);
        next = first + part.size();
      });
      EXPECT_EQ(next, whole.size());
      EXPECT_TRUE(same);
      // A consumer that takes each chunk (swapping in a vector of other contents and
      // size, as simulate does) gets the same samples.
      std::vector<SimulatedSample> taken(3);
      next = 0;
      SimulateChunked(sc, whole.size(), 9, chunk, [&](std::size_t first, std::vector<SimulatedSample>& part) {
        taken.swap(part);
        EXPECT_EQ(taken.size(), std::min(chunk, whole.size() - first));
        for (std::size_t i = 0; i < taken.size(); ++i) same = same && SameSample(taken[i], whole[first + i]);
        next = first + taken.size();
      });
      EXPECT_EQ(next, whole.size());
      EXPECT_TRUE(same);
    }
  }
}

TEST(SimulatorChunks, CsvWrittenInChunksIsTheWholeFileAndReadsBackExactly) {
  TempDir dir;
  const Scenario sc = NoisyScenario(TrajectoryKind::kRandomAttitude);
  // 20000 rows: the writer formats pieces of 4096 rows on every thread at once, so the
  // rows read back in order, value for value, say the pieces were joined in order.
  const std::vector<SimulatedSample> samples = Simulate(sc, 20000, 4);
  WriteRecordingCsv(dir.File("whole.csv"), samples, "a comment", &sc.positions_m);
  {
    SimulatedCsvWriter w(dir.File("parts.csv"), false, "a comment", &sc.positions_m);
    for (std::size_t first = 0; first < samples.size(); first += 9999)
      w.Append(std::vector<SimulatedSample>(samples.begin() + static_cast<std::ptrdiff_t>(first),
                                            samples.begin() + static_cast<std::ptrdiff_t>(std::min(samples.size(), first + 9999))),
               first);
    w.Commit();
  }
  EXPECT_EQ(test::ReadFile(dir.File("parts.csv")), test::ReadFile(dir.File("whole.csv")));
  // Shortest round-trip numbers: every value reads back to its bits.
  const Recording rec = ReadRecordingCsv(dir.File("parts.csv"));
  ASSERT_EQ(rec.rows, samples.size());
  for (std::size_t s = 0; s < rec.rows; ++s) {
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(SameBitsChunks(Vec3(rec.B(s, i)), samples[s].b_nT[i])) << s;
    ASSERT_TRUE(SameBitsChunks(Mat3(rec.Gref(s)), samples[s].gref)) << s;
    ASSERT_EQ(rec.t_s[s], samples[s].pose.t_s);
  }
}

TEST(SimulatorChunks, UncommittedWriterLeavesNoFileAndBadSampleNamesItsIndex) {
  TempDir dir;
  const Scenario sc = NoisyScenario(TrajectoryKind::kRandomAttitude);
  std::vector<SimulatedSample> samples = Simulate(sc, 20, 4);
  samples[5].b_nT[1][2] = 2e9;  // beyond what a recording holds
  {
    SimulatedCsvWriter w(dir.File("out.csv"), false);
    w.Append(std::vector<SimulatedSample>(samples.begin(), samples.begin() + 3), 0);
    try {
      w.Append(std::vector<SimulatedSample>(samples.begin() + 3, samples.end()), 3);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_TRUE(test::Contains(e.what(), "sample 6: b2z")) << e.what();
    }
  }
  EXPECT_EQ(dir.Entries().size(), 0u);
}

}  // namespace
}  // namespace gradcomp
