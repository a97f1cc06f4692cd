// The calibration's sufficient statistics from a recording read chunk by chunk: the
// same numbers to the last bit as from the recording read whole, on any thread count
// and for chunk sizes that do not divide the row count; and those numbers are the
// sums they claim to be (checked against a long double sum).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <fmt/format.h>
#include <string>

#include "estimators/problem.hpp"
#include "fixtures.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"
#include "model/io/recording_stream.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

template <typename M>
bool SameBitsStatistics(const M& a, const M& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

bool SameBitsStatistics(const ProblemStatistics& a, const ProblemStatistics& b) {
  return a.samples == b.samples && SameBitsStatistics(a.phi, b.phi) && SameBitsStatistics(a.yfull, b.yfull) && SameBitsStatistics(a.s_gg, b.s_gg);
}

struct Files {
  test::TempDir dir;
  std::string csv, h5;
  Gradiometer grad = Gradiometer::Trirectangular(1.0);
};

// 300 simulated rows (noise, a target) as CSV and as HDF5 (HDF5 chunks of 7 rows).
const Files& RecordingFiles() {
  static const std::unique_ptr<Files> f = [] {
    auto files = std::make_unique<Files>();
    Scenario sc;
    sc.positions_m = files->grad.positions_m();
    sc.vehicle = Lv2013Vehicle();
    sc.background = EarthField::Constant(50000.0, 60.0, -5.0);
    sc.targets.push_back(Dipole{Vec3(0, 0, 30), Vec3(2e4, 1e4, 5e4)});
    sc.trajectory.spread_m = 4.0;
    sc.noise.sigma_nT = 0.5;
    const auto samples = Simulate(sc, 300, 17);
    files->csv = files->dir.File("rec.csv");
    files->h5 = files->dir.File("rec.h5");
    WriteRecordingCsv(files->csv, samples, "test", &sc.positions_m);
    Hdf5WriteOptions ho;
    ho.chunk_rows = 7;
    WriteRecordingHdf5(files->h5, samples, "test", &sc.positions_m, ho);
    return files;
  }();
  return *f;
}

TEST(StreamingStatistics, ChunkedEqualsWholeFileToTheLastBitOnAnyThreadCount) {
  const Files& f = RecordingFiles();
  const Recording whole = ReadRecordingCsv(f.csv);
  ASSERT_EQ(whole.rows, 300u);
  for (const std::string& path : {f.csv, f.h5})
    for (const bool gref : {false, true})
      for (const std::size_t block : {std::size_t{7}, std::size_t{64}, std::size_t{300}, kStatisticsBlockRows})
        for (const auto& [first, count] : {std::pair<std::size_t, std::size_t>{0, 300}, {11, 250}, {5, 295}})
          for (const int threads : {1, 2}) {
            SCOPED_TRACE(fmt::format("{} gref {} block {} first {} count {} threads {}", path, gref, block, first,
                                     count, threads));
            RecordingStream stream(path);
            std::size_t rows = 0;
            const ProblemStatistics s =
                StreamStatistics(stream, f.grad.a(), gref, first, count == 300 - first ? 0 : count, threads, block,
                                 &rows);
            EXPECT_EQ(rows, 300u);
            EXPECT_TRUE(SameBitsStatistics(s, AccumulateStatistics(whole, f.grad.a(), gref, first, count, block)));
          }
}

TEST(StreamingStatistics, InMemoryBlocksOnAnyThreadCountAreTheBlockSumsInOrder) {
  // The definition: blocks of 7 rows from row 5, each summed from zero, added in order.
  const Files& f = RecordingFiles();
  const Recording whole = ReadRecordingCsv(f.csv);
  for (const bool gref : {false, true}) {
    ProblemStatistics in_order;
    for (std::size_t b = 5; b < 300; b += 7) in_order.Add(AccumulateBlock(whole, f.grad.a(), gref, b, std::min<std::size_t>(7, 300 - b)));
    for (const int threads : {1, 2, 3, 0}) {
      SCOPED_TRACE(fmt::format("gref {} threads {}", gref, threads));
      EXPECT_TRUE(SameBitsStatistics(AccumulateStatistics(whole, f.grad.a(), gref, 5, 295, 7, threads), in_order));
    }
  }
}

TEST(StreamingStatistics, ProblemFromStreamMatchesProblemFromRecording) {
  const Files& f = RecordingFiles();
  const Recording whole = ReadRecordingCsv(f.csv);
  for (const Mode mode : {Mode::kConstraint, Mode::kReference}) {
    RecordingStream stream(f.h5);
    const ProblemStatistics s = StreamStatistics(stream, f.grad.a(), mode == Mode::kReference, 20, 200, 2);
    const CalibrationProblem streamed(s, f.grad, mode, true);
    const CalibrationProblem in_memory(whole, f.grad, mode, 20, 200);
    EXPECT_EQ(streamed.samples(), 200u);
    EXPECT_FALSE(streamed.has_samples());
    EXPECT_TRUE(SameBitsStatistics(streamed.Gram(), in_memory.Gram()));
    EXPECT_TRUE(SameBitsStatistics(streamed.YC(), in_memory.YC()));
    EXPECT_TRUE(SameBitsStatistics(streamed.SyyMat(), in_memory.SyyMat()));
    EXPECT_THROW((void)streamed.Phi(0), std::logic_error);
  }
}

TEST(StreamingStatistics, BlockSumsAreTheSumsOverTheRows) {
  // Independent truth: Phi, Yfull and S summed in long double from the rows.
  const Files& f = RecordingFiles();
  const Recording rec = ReadRecordingCsv(f.csv);
  const Mat3& a = f.grad.a();
  const ProblemStatistics s = AccumulateStatistics(rec, a, true, 3, 290, 7);
  long double phi[4][4] = {}, y[4][9] = {}, gg[9][9] = {};
  for (std::size_t r = 3; r < 293; ++r) {
    const double* b = rec.Row(r);
    Mat3 delta;
    for (int i = 0; i < 3; ++i)
      for (int c = 0; c < 3; ++c) delta(c, i) = b[3 * (i + 1) + c] - b[c];
    const Mat3 g = delta * a - rec.Gref(r);
    const long double ph[4] = {b[0] * kScaleK, b[1] * kScaleK, b[2] * kScaleK, kScaleB_nT};
    long double v[9];
    for (int i = 0; i < 9; ++i) v[i] = g(i / 3, i % 3);
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) phi[i][j] += ph[i] * ph[j];
      for (int j = 0; j < 9; ++j) y[i][j] += ph[i] * v[j];
    }
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) gg[i][j] += v[i] * v[j];
  }
  EXPECT_EQ(s.samples, 290u);
  const auto near = [](double got, long double want, long double scale) {
    return std::fabs(static_cast<long double>(got) - want) <= 1e-13L * scale;
  };
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(near(s.phi(i, j), phi[i][j], phi[3][3])) << i << j;
    for (int j = 0; j < 9; ++j) EXPECT_TRUE(near(s.yfull(i, j), y[i][j], std::sqrt(phi[3][3] * gg[j][j]))) << i << j;
  }
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) EXPECT_TRUE(near(s.s_gg(i, j), gg[i][j], std::sqrt(gg[i][i] * gg[j][j]))) << i << j;
}

}  // namespace
}  // namespace gradcomp
