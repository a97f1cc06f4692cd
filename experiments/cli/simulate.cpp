#include <fmt/format.h>
#include <algorithm>
#include <future>
#include <optional>

#include "experiments/cli/commands.hpp"
#include "experiments/config/config.hpp"
#include "experiments/results/output_guard.hpp"
#include "experiments/run/memory_plan.hpp"
#include "model/compensation.hpp"
#include "model/hdf5_recording.hpp"
#include "model/recording.hpp"

namespace gradcomp::cli {

namespace {
struct SimulateArgs {
  std::string scenario, out, format;
  std::optional<long long> samples;
  std::optional<std::string> seed;
  int deflate = 0;
};
}  // namespace

Runner AddSimulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sub = app.add_subcommand(
      "simulate", "Simulate a scenario (an experiment file) and write a Recording CSV with truth columns");
  sub->add_option("scenario", args->scenario, "Scenario/experiment TOML file")->required();
  sub->add_option("--out", args->out, "Recording to write (CSV, or HDF5 with --format hdf5 or a .h5 name)")->required();
  sub->add_option("--format", args->format,
                  "csv or hdf5 (one dataset per column; default: hdf5 for a .h5/.hdf5 --out, else csv)");
  sub->add_option("--deflate", args->deflate, "HDF5 only: deflate (gzip) level 0-9 (default 0: uncompressed)");
  sub->add_option("--samples", args->samples,
                  "Number of rows (default: calibration.samples + calibration.test_samples)");
  sub->add_option("--seed", args->seed, "Random seed, 0 to 2^64 - 1 (default: the file's seed)");
  return [sub, args]() -> int {
    if (!sub->parsed()) return -1;
    RefuseOverwrite({"--out", args->out}, {{"the scenario", args->scenario}});
    const ExperimentConfig cfg = LoadExperiment(args->scenario);
    for (const auto& w : cfg.warnings) fmt::print(stderr, "gradcomp: warning: {}\n", w);
    if (cfg.recording)
      throw InputError(fmt::format("{}: its data come from [recording] ({}): nothing to simulate", args->scenario,
                                   cfg.recording->file));
    std::size_t n = cfg.TotalSamples();
    if (args->samples) {
      if (*args->samples < 1 || *args->samples > 100000000)
        throw InputError(fmt::format("--samples: expected an integer from 1 to 1e8, got {}", *args->samples));
      n = static_cast<std::size_t>(*args->samples);
    }
    const std::uint64_t seed = args->seed ? ParseSeed(*args->seed, "--seed") : cfg.seed;
    const RecordingFormat format = OutputRecordingFormat(args->format, args->out);
    if (args->deflate < 0 || args->deflate > 9) throw InputError("--deflate: expected a level from 0 to 9");
    const std::string comment = fmt::format("gradcomp simulate {} (seed {}, {} samples)", cfg.name, seed, n);
    const bool scalar = cfg.scenario.vehicle.scalar.has_value();
    // Chunk by chunk: each chunk written and summed, so memory stays one chunk's.
    std::optional<SimulatedCsvWriter> csv;
    std::optional<Hdf5RecordingWriter> h5;
    Hdf5WriteOptions ho;
    ho.deflate_level = args->deflate;
    {
      // Said before anything is simulated: the file's size, and the memory the samples
      // take (refused beyond the machine's): two chunks at a time (one written while the
      // next is simulated), or the whole series with a scalar magnetometer (its eddy
      // terms need it).
      const double columns = 4 + 12 + 9 + 9 + (scalar ? 2 : 0);
      const double rows = static_cast<double>(n);
      const bool as_csv = format == RecordingFormat::kCsv;
      // CSV: a number in shortest round-trip form takes at most 24 characters and a
      // separator; HDF5: 8 bytes each, before compression.
      const double file_bytes = rows * columns * (as_csv ? 25.0 : 8.0);
      const double held_rows = scalar ? rows : std::min(rows, 2.0 * static_cast<double>(ho.chunk_rows));
      const double memory_bytes = held_rows * (static_cast<double>(sizeof(SimulatedSample)) + 8.0 * columns);
      std::string source;
      const double limit = MachineMemoryBytes(&source);
      if (limit > 0 && memory_bytes > limit)
        throw InputError(fmt::format("simulate: {} rows need about {} of memory (the whole series: the scalar "
                                     "magnetometer's eddy terms need it), more than this machine's {} ({}); simulate "
                                     "fewer rows (--samples) or several files with other seeds",
                                     n, BytesText(memory_bytes), BytesText(limit), source));
      if (n >= 1000000)
        fmt::print(stderr, "gradcomp simulate: {} rows x {} columns: the file will be {} {}, about {} of memory\n", n,
                   columns, as_csv || args->deflate > 0 ? "at most" : "about", BytesText(file_bytes),
                   BytesText(memory_bytes));
    }
    if (format == RecordingFormat::kHdf5)
      h5.emplace(args->out, SimulatedRecordingHeader(args->out, scalar, comment, &cfg.scenario.positions_m), ho);
    else
      csv.emplace(args->out, scalar, comment, &cfg.scenario.positions_m);

    // Summary: how strong the interference is against the target signal.
    const Gradiometer grad = Gradiometer::FromPositions(cfg.scenario.positions_m);
    double interference = 0, signal = 0, residual_truth = 0;
    // Each chunk is written and summed on a thread of its own while the next one is
    // simulated; chunks are handled one after the other, in order (the same file and
    // sums as one thread's).
    std::vector<SimulatedSample> pending;
    std::size_t pending_first = 0;
    std::future<void> writing;
    const auto write_chunk = [&](std::size_t first, const std::vector<SimulatedSample>& part) {
      if (h5) {
        CheckRecordable(args->out, part, first);
        h5->Append(ToRecording(part, args->out));
      } else {
        csv->Append(part, first);
      }
      for (const auto& s : part) {
        interference += SpectralNorm(grad.DifferenceTensor(s.b_nT) - s.gref);
        signal += SpectralNorm(s.gref);
        residual_truth += SpectralNorm(s.gref - s.gtrue);
      }
    };
    SimulateChunked(cfg.scenario, n, seed, ho.chunk_rows, [&](std::size_t first, const std::vector<SimulatedSample>& part) {
      if (writing.valid()) writing.get();  // the chunk before, written (its error, if any, thrown here)
      pending = part;
      pending_first = first;
      writing = std::async(std::launch::async, [&] { write_chunk(pending_first, pending); });
    });
    if (writing.valid()) writing.get();
    if (h5) h5->Commit();
    else csv->Commit();
    const double m = static_cast<double>(n);
    const Coefficients truth = TrueCoefficients(cfg.scenario.vehicle);
    if (args->samples)
      fmt::print("wrote {}: {} samples (--samples), seed {}\n", args->out, n, seed);
    else
      fmt::print("wrote {}: {} samples ({} calibration + {} test), seed {}\n", args->out, n,
                 cfg.calibration.samples, cfg.calibration.test_samples, seed);
    fmt::print("trajectory {}, {} target(s), noise sigma {} nT\n", ToString(cfg.scenario.trajectory.kind),
               cfg.scenario.targets.size(), cfg.scenario.noise.sigma_nT);
    fmt::print("mean ||G_m - G_ref||_2 (interference) {:.3f} nT/m\n", interference / m);
    fmt::print("mean ||G_ref||_2 (target signal)      {:.3f} nT/m\n", signal / m);
    fmt::print("mean ||G_ref - G_true||_2 (finite baseline) {:.3f} nT/m\n", residual_truth / m);
    fmt::print("true coefficients: |k|max {:.3g}, |b|max {:.3g} nT\n", truth.k.cwiseAbs().maxCoeff(),
               truth.b_nT.cwiseAbs().maxCoeff());
    return 0;
  };
}

}  // namespace gradcomp::cli
