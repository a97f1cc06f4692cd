// The data path: from bytes to a calibration.
//   DataPath/read_only_pass/b/rows:R        sum of every double of the b1x..b4z buffer
//                                           (96 bytes per sample): the bandwidth reference
//   DataPath/read_only_pass/b_gref/rows:R   the same over b and gref (168 bytes per sample)
//   DataPath/read_only_pass_all_cores/...   the same two passes, the buffers split over
//                                           every core
//   DataPath/lls/constraint/rows:R          CalibrationProblem (the O(m) pass, its blocks
//                                           on every core) + lls, on the same in-memory
//                                           buffer (reads b: 96 B/sample)
//   DataPath/lls/reference/rows:R           the same in reference mode (reads b and gref)
//   DataPath/csv_parse/rows:N               ParseRecordingCsv on text in memory
//   DataPath/csv_read/rows:N                ReadRecordingCsv of a file (page cache warm)
//   DataPath/csv_read_lls/rows:N            ReadRecordingCsv + CalibrationProblem + lls:
//                                           the whole-file path
//   DataPath/stream_csv_lls/rows:N          RecordingStream + StreamStatistics (chunks of
//                                           64 Ki rows on every core) + lls: what
//                                           `gradcomp calibrate --estimator lls` does
//   DataPath/hdf5_read/rows:N               ReadRecordingChunked of the same rows as an
//                                           HDF5 recording (bytes: its 8 B per value read)
//   DataPath/stream_hdf5_lls/rows:N         calibrate's path from that HDF5 recording
//   DataPath/import_wide_header/columns:C   import's reader opening a flight CSV of C
//                                           columns and 3 rows (the header's checks):
//                                           linear in C (Complexity oN)
// bytes_per_second counts the bytes each benchmark actually reads (the CSV text for
// the CSV benchmarks); items_per_second counts samples (rows).
#include <cstdio>
#include <fmt/format.h>
#include <fstream>
#include <iterator>
#include <vector>
#include <unistd.h>

#include "bench/bench_common.hpp"
#include "estimators/registry.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/io/import_stream.hpp"
#include "model/parallel.hpp"
#include "model/io/recording_stream.hpp"

namespace gradcomp::bench {

namespace {

std::size_t InMemoryRows() { return SmokeMode() ? 10000 : 1000000; }
std::size_t CsvRows() { return SmokeMode() ? 1000 : 200000; }

// Sum with 16 independent accumulators, so that the pass is limited by memory
// bandwidth rather than by the latency of a single floating-point add chain.
double SumAll(const double* p, std::size_t n) {
  double acc[16] = {};
  std::size_t i = 0;
  for (; i + 16 <= n; i += 16)
    for (int k = 0; k < 16; ++k) acc[k] += p[i + k];
  for (; i < n; ++i) acc[0] += p[i];
  double s = 0;
  for (double a : acc) s += a;
  return s;
}

// The pass on `threads` threads, each over its own contiguous share of the buffers.
void BM_ReadOnlyPass(benchmark::State& state, bool with_gref, int threads) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  const Recording& rec = RepeatedRecording(rows);
  const auto n = static_cast<std::size_t>(threads);
  std::vector<double> part(n);
  const auto share = [n](const std::vector<double>& v, std::size_t t) {
    const std::size_t b = v.size() * t / n, e = v.size() * (t + 1) / n;
    return SumAll(v.data() + b, e - b);
  };
  for (auto _ : state) {
    RunOnThreads(n, [&](std::size_t t) { part[t] = share(rec.b_nT, t) + (with_gref ? share(rec.gref, t) : 0.0); });
    benchmark::DoNotOptimize(part.data());
  }
  const std::size_t doubles_per_row = with_gref ? 21 : 12;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * rows * doubles_per_row * sizeof(double)));
}

void BM_LlsInMemory(benchmark::State& state, Mode mode) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  const Recording& rec = RepeatedRecording(rows);
  const Gradiometer& grad = BenchGradiometer();
  auto lls = DefaultRegistry().Create("lls");
  const EstimatorOptions opt;
  EstimatorSummary sum;
  for (auto _ : state) {
    const CalibrationProblem p(rec, grad, mode);
    sum = lls->Solve(p, opt);
    benchmark::DoNotOptimize(sum.theta.data());
  }
  if (sum.status != SolveStatus::kConverged) return Fail(state, sum.BriefReport());
  const std::size_t doubles_per_row = mode == Mode::kReference && rec.has_gref ? 21 : 12;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * rows * doubles_per_row * sizeof(double)));
}

// The CSV text of CsvRows() rows, written once by WriteRecordingCsv to a temporary
// file (removed at exit) and read back into memory.
struct CsvFixture {
  std::string path, text;
  std::size_t rows = 0;
  CsvFixture() {
    rows = CsvRows();
    const char* tmp = std::getenv("TMPDIR");
    path = fmt::format("{}/gradcomp_bench_{}.csv", tmp && *tmp ? tmp : "/tmp", ::getpid());
    h5 = path.substr(0, path.size() - 4) + ".h5";
    const auto samples = RepeatedSamples(rows);
    WriteRecordingCsv(path, samples, "gradcomp_bench");
    WriteRecordingHdf5(h5, samples, "gradcomp_bench", nullptr);
    std::ifstream in(path, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ~CsvFixture() {
    std::remove(path.c_str());
    std::remove(h5.c_str());
  }
  std::string h5;
  CsvFixture(const CsvFixture&) = delete;
  CsvFixture& operator=(const CsvFixture&) = delete;
};

const CsvFixture& Csv() {
  static const CsvFixture f;
  return f;
}

void SetCsvCounters(benchmark::State& state, const CsvFixture& f) {
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * f.rows));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * f.text.size()));
  state.counters["bytes_per_row"] = static_cast<double>(f.text.size()) / static_cast<double>(f.rows);
}

void BM_CsvParse(benchmark::State& state) {
  const CsvFixture& f = Csv();
  for (auto _ : state) {
    const Recording rec = ParseRecordingCsv(f.text, f.path);
    benchmark::DoNotOptimize(rec.b_nT.data());
    if (rec.rows != f.rows) return Fail(state, "row count mismatch");
  }
  SetCsvCounters(state, f);
}

void BM_CsvRead(benchmark::State& state) {
  const CsvFixture& f = Csv();
  for (auto _ : state) {
    const Recording rec = ReadRecordingCsv(f.path);
    benchmark::DoNotOptimize(rec.b_nT.data());
    if (rec.rows != f.rows) return Fail(state, "row count mismatch");
  }
  SetCsvCounters(state, f);
}

void BM_CsvReadLls(benchmark::State& state) {
  const CsvFixture& f = Csv();
  auto lls = DefaultRegistry().Create("lls");
  const EstimatorOptions opt;
  for (auto _ : state) {
    const Recording rec = ReadRecordingCsv(f.path);
    const CalibrationProblem p(rec, BenchGradiometer(), Mode::kReference);
    const EstimatorSummary sum = lls->Solve(p, opt);
    benchmark::DoNotOptimize(sum.theta.data());
  }
  SetCsvCounters(state, f);
}

// calibrate's streaming path: statistics chunk by chunk, then lls.
void BM_StreamLls(benchmark::State& state, bool hdf5) {
  const CsvFixture& f = Csv();
  auto lls = DefaultRegistry().Create("lls");
  const EstimatorOptions opt;
  for (auto _ : state) {
    RecordingStream stream(hdf5 ? f.h5 : f.path);
    std::size_t rows = 0;
    const ProblemStatistics st =
        StreamStatistics(stream, BenchGradiometer().a(), stream.header().has_gref, 0, 0, 0, kStatisticsBlockRows, &rows);
    const CalibrationProblem p(st, BenchGradiometer(), Mode::kReference, stream.header().has_gref);
    const EstimatorSummary sum = lls->Solve(p, opt);
    benchmark::DoNotOptimize(sum.theta.data());
    if (rows != f.rows) return Fail(state, "row count mismatch");
  }
  if (hdf5) {
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * f.rows));
    state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * f.rows * 21 * sizeof(double)));
  } else {
    SetCsvCounters(state, f);
  }
}

void BM_Hdf5Read(benchmark::State& state) {
  const CsvFixture& f = Csv();
  std::size_t columns = 0;
  for (auto _ : state) {
    const Recording rec = ReadRecordingChunked(f.h5);
    benchmark::DoNotOptimize(rec.b_nT.data());
    if (rec.rows != f.rows) return Fail(state, "row count mismatch");
    columns = 4 + 12 + 9 + 9;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * f.rows));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * f.rows * columns * sizeof(double)));
}

void BM_ImportWideHeader(benchmark::State& state) {
  const auto columns = static_cast<std::size_t>(state.range(0));
  const char* tmp = std::getenv("TMPDIR");
  const std::string path = fmt::format("{}/gradcomp_bench_wide_{}.csv", tmp && *tmp ? tmp : "/tmp", ::getpid());
  {
    std::string text = "t,b1x,b1y,b1z";
    for (std::size_t c = 4; c < columns; ++c) text += fmt::format(",c{}", c);
    text += "\n";
    for (int r = 0; r < 3; ++r) {
      text += fmt::format("{}", 0.1 * r);
      for (std::size_t c = 1; c < columns; ++c) text += ",1";
      text += "\n";
    }
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return Fail(state, "cannot write the fixture");
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  for (auto _ : state) {
    FlightChunkReader reader(path, std::nullopt);
    benchmark::DoNotOptimize(reader.header().names.size());
    if (reader.header().names.size() != columns) {
      std::remove(path.c_str());
      return Fail(state, "column count mismatch");
    }
  }
  std::remove(path.c_str());
  state.SetComplexityN(static_cast<std::int64_t>(columns));
}

}  // namespace

void RegisterDataPathBenchmarks() {
  const auto rows = static_cast<std::int64_t>(InMemoryRows());
  const auto csv_rows = static_cast<std::int64_t>(CsvRows());
  // Interleaved so that each ratio is taken between neighbouring measurements.
  for (Mode mode : {Mode::kConstraint, Mode::kReference}) {
    const bool gref = mode == Mode::kReference;
    for (const int threads : {1, DefaultThreads()}) {
      const std::string pass =
          fmt::format("DataPath/read_only_pass{}/{}", threads == 1 ? "" : "_all_cores", gref ? "b_gref" : "b");
      ApplyRunSettings(benchmark::RegisterBenchmark(pass.c_str(), [gref, threads](benchmark::State& st) {
                         BM_ReadOnlyPass(st, gref, threads);
                       })->ArgName("rows")->Arg(rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                       0.5);
    }
    const std::string lls = fmt::format("DataPath/lls/{}", ToString(mode));
    ApplyRunSettings(benchmark::RegisterBenchmark(lls.c_str(), [mode](benchmark::State& st) {
                       BM_LlsInMemory(st, mode);
                     })->ArgName("rows")->Arg(rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                     0.5);
  }
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/csv_parse", BM_CsvParse)
                       ->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/csv_read", BM_CsvRead)
                       ->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/csv_read_lls", BM_CsvReadLls)
                       ->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/stream_csv_lls", [](benchmark::State& st) {
                     BM_StreamLls(st, false);
                   })->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/hdf5_read", BM_Hdf5Read)
                       ->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  ApplyRunSettings(benchmark::RegisterBenchmark("DataPath/stream_hdf5_lls", [](benchmark::State& st) {
                     BM_StreamLls(st, true);
                   })->ArgName("rows")->Arg(csv_rows)->Unit(benchmark::kMillisecond)->UseRealTime(),
                   1.0);
  auto* wide = benchmark::RegisterBenchmark("DataPath/import_wide_header", BM_ImportWideHeader)->ArgName("columns");
  for (const std::int64_t c : SmokeMode() ? std::vector<std::int64_t>{1000, 4000}
                                          : std::vector<std::int64_t>{10000, 100000, 1000000})
    wide->Arg(c);
  ApplyRunSettings(wide->Complexity(benchmark::oN)->Unit(benchmark::kMillisecond)->UseRealTime(), 0.5);
}

}  // namespace gradcomp::bench
