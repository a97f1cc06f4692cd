#include <fmt/format.h>
#include <algorithm>
#include <future>
#include <optional>

#include "experiments/cli/commands.hpp"
#include "experiments/config/array_study_config.hpp"
#include "experiments/config/config.hpp"
#include "experiments/run/array_study.hpp"
#include "experiments/run/hull_trial.hpp"
#include "experiments/run/memory_plan.hpp"
#include "model/compensation.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/recording.hpp"

namespace gradcomp::cli {

namespace {
struct SimulateArgs {
  std::string scenario, out, format, geometry;
  std::optional<long long> samples;
  std::optional<std::string> seed;
  std::optional<double> noise_nT;
  int deflate = 0;
};

// --samples of an N-sensor array: its samples are simulated whole, in memory (each
// carries every sensor's field).
std::size_t ArraySampleCount(long long samples) {
  if (samples < 1 || samples > 1000000)
    throw InputError(fmt::format("--samples: an N-sensor array is simulated in memory: expected an integer from 1 to "
                                 "1e6, got {}; simulate several files with other seeds",
                                 samples));
  return static_cast<std::size_t>(samples);
}

// Writes an N-sensor recording (CSV or HDF5 by --format/--out), says so, and prints the
// model settings that describe its array (a preset: the model takes no positions).
int WriteArrayRecording(const SimulateArgs& args, const Recording& rec, const ArrayGeometry& g, const ArrayOptions& o,
                        double sigma_nT, std::uint64_t seed) {
  if (args.deflate < 0 || args.deflate > 9) throw InputError("--deflate: expected a level from 0 to 9");
  const RecordingFormat format = OutputRecordingFormat(args.format, args.out);
  if (format == RecordingFormat::kHdf5) {
    Hdf5WriteOptions ho;
    ho.deflate_level = args.deflate;
    WriteRecordingHdf5(args.out, rec, ho);
  } else {
    WriteRecordingCsv(args.out, rec);
  }
  fmt::print("wrote {}: {} samples of the {} array ({} sensors, b1x..b{}z), noise sigma {:g} nT, seed {}\n", args.out,
             rec.rows, g.layout_name(), g.sensors(), g.sensors(), sigma_nT, seed);
  if (o.layout != ArrayLayout::kPositions) {
    std::string sets = fmt::format("--set layout={} --set baseline_m={:g}", LayoutInfo(o.layout).name, o.baseline_m);
    if (o.centre) sets += " --set centre=true";
    if (o.axis != 0) sets += fmt::format(" --set axis={}", "xyz"[o.axis]);
    if (o.sensors != 0) sets += fmt::format(" --set sensors={}", o.sensors);
    fmt::print("calibrate it with: gradcomp calibrate {} --model array-coefficients {} --set mode=constraint|reference "
               "--estimator lls --out COEFFS.json\n",
               args.out, sets);
  }
  return 0;
}

// An arrays study file (gradcomp arrays): one of its geometries at one noise level, the
// recording the study calibrates on (the same rows, bit for bit, for a listed noise
// level and the study's seed), N sensors.
int SimulateArrayStudy(const SimulateArgs& args) {
  const ArrayStudyConfig cfg = LoadArrayStudy(args.scenario);
  for (const auto& w : cfg.warnings) fmt::print(stderr, "gradcomp: warning: {}\n", w);
  std::vector<ArrayGeometry> geometries;
  std::vector<std::string> names;
  for (const ArrayOptions& o : cfg.geometries) {
    geometries.push_back(ArrayGeometry::Build(o));
    names.push_back(fmt::format("{} {}", names.size() + 1, geometries.back().layout_name()));
  }
  std::size_t gi = 0;
  if (args.geometry.empty()) {
    if (geometries.size() > 1)
      throw InputError(fmt::format("{}: an arrays study of {} geometries: pick one with --geometry N or NAME ({})",
                                   args.scenario, geometries.size(), fmt::join(names, ", ")));
  } else {
    std::size_t matches = 0;
    for (std::size_t i = 0; i < geometries.size(); ++i)
      if (args.geometry == std::to_string(i + 1) || args.geometry == geometries[i].layout_name()) gi = i, ++matches;
    if (matches != 1)
      throw InputError(fmt::format("--geometry {}: {} of the {} geometries of {}; expected a number or a name that "
                                   "picks one ({})",
                                   args.geometry, matches == 0 ? "none" : "more than one", geometries.size(),
                                   args.scenario, fmt::join(names, ", ")));
  }
  // The noise: a level of the study (its stream) or any other (the next stream).
  std::size_t ni = cfg.noise_nT.size();
  double sigma_nT = 0;
  if (args.noise_nT) {
    sigma_nT = *args.noise_nT;
    if (!(sigma_nT >= 0) || sigma_nT > 1e4)
      throw InputError(fmt::format("--noise-nT: expected a number of nT from 0 to 1e4, got {}", sigma_nT));
    for (std::size_t i = 0; i < cfg.noise_nT.size(); ++i)
      if (cfg.noise_nT[i] == sigma_nT) ni = i;
  } else if (cfg.noise_nT.size() == 1) {
    ni = 0;
    sigma_nT = cfg.noise_nT[0];
  } else {
    throw InputError(fmt::format("{}: noise_nT lists {} levels: pick one with --noise-nT (one of {})", args.scenario,
                                 cfg.noise_nT.size(), fmt::join(cfg.noise_nT, ", ")));
  }
  std::size_t n = cfg.samples;
  if (args.samples) n = ArraySampleCount(*args.samples);
  const std::uint64_t seed = args.seed ? ParseSeed(*args.seed, "--seed") : cfg.seed;
  const ArrayGeometry& g = geometries[gi];
  return WriteArrayRecording(args, ArrayStudyRecording(cfg, g, ni, sigma_nT, n, seed), g, cfg.geometries[gi], sigma_nT,
                             seed);
}

// An experiment file with [[source]] tables: its hull array's samples from the seed (the
// trial's stream only for a trial's seed: gradcomp run derives one per trial).
int SimulateHullExperiment(const SimulateArgs& args, const ExperimentConfig& cfg) {
  std::size_t n = cfg.TotalSamples();
  if (args.samples) n = ArraySampleCount(*args.samples);
  const std::uint64_t seed = args.seed ? ParseSeed(*args.seed, "--seed") : cfg.seed;
  const HullArrayConfig& h = *cfg.hull;
  Recording rec = ToArrayRecording(SimulateArray(HullScenario(cfg), n, seed), h.geometry, cfg.name);
  rec.comments.insert(rec.comments.begin(),
                      fmt::format("# gradcomp simulate {}: {} array, {} sensors on the hull of [[source]], noise {:g} "
                                  "nT, seed {}",
                                  cfg.name, h.geometry.layout_name(), h.geometry.sensors(),
                                  cfg.scenario.noise.sigma_nT, seed));
  return WriteArrayRecording(args, rec, h.geometry, h.options, cfg.scenario.noise.sigma_nT, seed);
}
// Said before anything is simulated: the file's size, and the memory the samples take
// (refused beyond the machine's): two chunks at a time (one written while the next is
// simulated), or the whole series with a scalar magnetometer (its eddy terms need it),
// and for CSV one chunk's text (formatted in pieces, written in order).
void CheckSimulationMemory(std::size_t n, bool scalar, RecordingFormat format, const Hdf5WriteOptions& ho) {
  const double columns = 4 + 12 + 9 + 9 + (scalar ? 2 : 0);
  const double rows = static_cast<double>(n);
  const bool as_csv = format == RecordingFormat::kCsv;
  // CSV: a number in shortest round-trip form takes at most 24 characters and a
  // separator; HDF5: 8 bytes each, before compression.
  const double file_bytes = rows * columns * (as_csv ? 25.0 : 8.0);
  const double held_rows = scalar ? rows : std::min(rows, 2.0 * static_cast<double>(ho.chunk_rows));
  const double text_bytes = as_csv ? std::min(rows, static_cast<double>(ho.chunk_rows)) * (columns * 25.0 + 1.0) : 0.0;
  const double memory_bytes = held_rows * (static_cast<double>(sizeof(SimulatedSample)) + 8.0 * columns) + text_bytes;
  std::string source;
  const double limit = MachineMemoryBytes(&source);
  if (limit > 0 && memory_bytes > limit)
    throw InputError(fmt::format("simulate: {} rows need about {} of memory (the whole series: the scalar "
                                 "magnetometer's eddy terms need it), more than this machine's {} ({}); simulate "
                                 "fewer rows (--samples) or several files with other seeds",
                                 n, BytesText(memory_bytes), BytesText(limit), source));
  if (n >= 1000000)
    fmt::print(stderr, "gradcomp simulate: {} rows x {} columns: the file will be {} {}, about {} of memory\n", n,
               columns, as_csv || ho.deflate_level > 0 ? "at most" : "about", BytesText(file_bytes),
               BytesText(memory_bytes));
}

// How strong the interference is against the target signal: sums over the rows of
// ||G_m - G_ref||_2, ||G_ref||_2 and ||G_ref - G_true||_2 (nT/m).
struct SimulationSums {
  double interference = 0, signal = 0, residual_truth = 0;
};

// The experiment's n rows simulated chunk by chunk into the file (memory one chunk's):
// each chunk is written on a thread of its own while this one sums it and simulates the
// next; chunks are handled one after the other, in order (the same file and sums as one
// thread's).
SimulationSums SimulateInto(const SimulateArgs& args, const ExperimentConfig& cfg, std::size_t n, std::uint64_t seed,
                            RecordingFormat format, const Hdf5WriteOptions& ho) {
  const std::string comment = fmt::format("gradcomp simulate {} (seed {}, {} samples)", cfg.name, seed, n);
  const bool scalar = cfg.scenario.vehicle.scalar.has_value();
  std::optional<SimulatedCsvWriter> csv;
  std::optional<Hdf5RecordingWriter> h5;
  const bool geographic = cfg.scenario.background.wmm.has_value();
  if (format == RecordingFormat::kHdf5 && geographic)
    throw InputError(fmt::format("{}: [background] model = \"wmm\" writes the vehicle's place (lat, lon, height_km, "
                                 "date) as CSV columns, which the HDF5 writer does not carry: write a .csv",
                                 args.out));
  if (format == RecordingFormat::kHdf5)
    h5.emplace(args.out, SimulatedRecordingHeader(args.out, scalar, comment, &cfg.scenario.positions_m), ho);
  else
    csv.emplace(args.out, scalar, comment, &cfg.scenario.positions_m, geographic);
  const Gradiometer grad = Gradiometer::FromPositions(cfg.scenario.positions_m);
  SimulationSums sums;
  std::vector<SimulatedSample> pending;
  std::size_t pending_first = 0;
  std::future<void> writing;
  const auto write_chunk = [&](std::size_t first, const std::vector<SimulatedSample>& part) {
    if (h5) {
      CheckRecordable(args.out, part, first);
      h5->Append(ToRecording(part, args.out));
    } else {
      csv->Append(part, first);
    }
  };
  SimulateChunked(cfg.scenario, n, seed, ho.chunk_rows, [&](std::size_t first, std::vector<SimulatedSample>& part) {
    if (writing.valid()) writing.get();  // the chunk before, written (its error, if any, thrown here)
    pending.swap(part);  // taken, not copied: the simulator refills the written chunk's vector
    pending_first = first;
    writing = std::async(std::launch::async, [&] { write_chunk(pending_first, pending); });
    for (const auto& s : pending) {  // read beside the writer, which only reads it too
      sums.interference += SpectralNorm(grad.DifferenceTensor(s.b_nT) - s.gref);
      sums.signal += SpectralNorm(s.gref);
      sums.residual_truth += SpectralNorm(s.gref - s.gtrue);
    }
  });
  if (writing.valid()) writing.get();
  if (h5) h5->Commit();
  else csv->Commit();
  return sums;
}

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
  sub->add_option("--geometry", args->geometry,
                  "An arrays study file (gradcomp arrays): which of its geometries, by number from 1 or by name "
                  "(cube, cross+centre, ...); the N-sensor recording the study calibrates on");
  sub->add_option("--noise-nT", args->noise_nT,
                  "An arrays study file: the sensor noise sigma (nT; default: the study's noise_nT when it lists one "
                  "level)");
  return [sub, args]() -> int {
    if (!sub->parsed()) return -1;
    if (IsArrayStudyFile(args->scenario)) return SimulateArrayStudy(*args);
    if (!args->geometry.empty() || args->noise_nT)
      throw InputError(fmt::format("{}: {} is for an arrays study file (with [[geometry]] tables); an experiment "
                                   "file simulates its own array",
                                   args->scenario, !args->geometry.empty() ? "--geometry" : "--noise-nT"));
    const ExperimentConfig cfg = LoadExperiment(args->scenario);
    for (const auto& w : cfg.warnings) fmt::print(stderr, "gradcomp: warning: {}\n", w);
    if (cfg.recording)
      throw InputError(fmt::format("{}: its data come from [recording] ({}): nothing to simulate", args->scenario,
                                   cfg.recording->file));
    if (cfg.hull) return SimulateHullExperiment(*args, cfg);
    std::size_t n = cfg.TotalSamples();
    if (args->samples) {
      if (*args->samples < 1 || *args->samples > 100000000)
        throw InputError(fmt::format("--samples: expected an integer from 1 to 1e8, got {}", *args->samples));
      n = static_cast<std::size_t>(*args->samples);
    }
    const std::uint64_t seed = args->seed ? ParseSeed(*args->seed, "--seed") : cfg.seed;
    const RecordingFormat format = OutputRecordingFormat(args->format, args->out);
    if (args->deflate < 0 || args->deflate > 9) throw InputError("--deflate: expected a level from 0 to 9");
    Hdf5WriteOptions ho;
    ho.deflate_level = args->deflate;
    ho.expected_rows = n;
    CheckSimulationMemory(n, cfg.scenario.vehicle.scalar.has_value(), format, ho);
    const SimulationSums sums = SimulateInto(*args, cfg, n, seed, format, ho);
    const double m = static_cast<double>(n);
    const Coefficients truth = TrueCoefficients(cfg.scenario.vehicle);
    if (args->samples)
      fmt::print("wrote {}: {} samples (--samples), seed {}\n", args->out, n, seed);
    else
      fmt::print("wrote {}: {} samples ({} calibration + {} test), seed {}\n", args->out, n,
                 cfg.calibration.samples, cfg.calibration.test_samples, seed);
    fmt::print("trajectory {}, {} target(s), noise sigma {} nT\n", ToString(cfg.scenario.trajectory.kind),
               cfg.scenario.targets.size(), cfg.scenario.noise.sigma_nT);
    fmt::print("mean ||G_m - G_ref||_2 (interference) {:.3f} nT/m\n", sums.interference / m);
    fmt::print("mean ||G_ref||_2 (target signal)      {:.3f} nT/m\n", sums.signal / m);
    fmt::print("mean ||G_ref - G_true||_2 (finite baseline) {:.3f} nT/m\n", sums.residual_truth / m);
    fmt::print("true coefficients: |k|max {:.3g}, |b|max {:.3g} nT\n", truth.k.cwiseAbs().maxCoeff(),
               truth.b_nT.cwiseAbs().maxCoeff());
    return 0;
  };
}

}  // namespace gradcomp::cli
