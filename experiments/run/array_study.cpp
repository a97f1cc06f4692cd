#include "experiments/run/array_study.hpp"

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <limits>

#include "estimators/array_model.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "model/io/atomic_file.hpp"
#include "model/io/hdf5_recording.hpp"
#include "model/rng.hpp"

namespace gradcomp {

namespace {

constexpr double kBoundSigma_nT = 1.0;  // the bound is reported per 1 nT of sensor noise

struct Compensation {
  double differences_pct = 0, tensor_pct = 0;
};

// The validation samples' interference before compensation, d - d_clean, and its sums of
// squares in the differences and in the fitted tensor: what every estimate is compared with.
struct Validation {
  std::vector<Eigen::VectorXd> interference;
  std::vector<Vec3> b1_nT;
  double differences2 = 0, tensor2 = 0;
};

Validation ValidationOf(const ArrayGeometry& g, const std::vector<ArraySample>& samples) {
  Validation v;
  for (const ArraySample& s : samples) {
    v.interference.push_back(g.Differences(s.b_nT) - g.Differences(s.clean_nT));
    v.b1_nT.push_back(s.b_nT[0]);
    v.differences2 += v.interference.back().squaredNorm();
    v.tensor2 += g.FitTensorFromDifferences(v.interference.back()).squaredNorm();
  }
  return v;
}

// The header's metrics of coefficients theta over the validation samples.
Compensation CompensationOf(const ArrayGeometry& g, const Validation& v, const Eigen::VectorXd& theta) {
  double e2 = 0, t2 = 0;
  for (std::size_t s = 0; s < v.interference.size(); ++s) {
    const Eigen::VectorXd e = v.interference[s] - ArrayInterference(g.sensors(), theta, v.b1_nT[s]);
    e2 += e.squaredNorm();
    t2 += g.FitTensorFromDifferences(e).squaredNorm();
  }
  const auto pct = [](double left2, double before2) {
    return before2 > 0 ? 100.0 * (1.0 - std::sqrt(left2 / before2)) : std::numeric_limits<double>::quiet_NaN();
  };
  return {pct(e2, v.differences2), pct(t2, v.tensor2)};
}

// theta_true projected onto what the problem identifies (scaled coordinates).
Eigen::VectorXd Achievable(const ModelProblem& p, const Eigen::VectorXd& theta_true) {
  const Eigen::VectorXd x = p.ToInternal(theta_true);
  return p.FromInternal(AnalyzeModelIdentifiability(p, x).projector * x);
}

}  // namespace

ArrayScenario ArrayStudyScenario(const ArrayStudyConfig& cfg, const ArrayGeometry& geometry) {
  ArrayScenario sc;
  sc.positions_m = PlaceArray(geometry, cfg.array_centre_m);
  sc.vehicle = cfg.vehicle;
  sc.background = cfg.background;
  sc.targets = cfg.targets;
  sc.trajectory = cfg.trajectory;
  return sc;
}

Recording ArrayStudyRecording(const ArrayStudyConfig& cfg, const ArrayGeometry& geometry, std::size_t noise_index,
                              double sigma_nT, std::size_t rows, std::uint64_t seed) {
  ArrayScenario sc = ArrayStudyScenario(cfg, geometry);
  sc.sigma_nT = sigma_nT;
  const std::vector<ArraySample> samples = SimulateArray(sc, rows, DeriveSeed({seed, noise_index}));
  Recording rec = ToArrayRecording(samples, geometry, fmt::format("{} array, {} nT", geometry.layout_name(), sigma_nT));
  rec.comments.insert(rec.comments.begin(),
                      fmt::format("# arrays study {}: {} array, {} sensors, noise {:g} nT, seed {}", cfg.name,
                                  geometry.layout_name(), geometry.sensors(), sigma_nT, seed));
  return rec;
}

ArrayStudyResult RunArrayStudy(const ArrayStudyConfig& cfg, const std::function<void(const std::string&)>& progress,
                               const std::string& recordings_dir) {
  ArrayStudyResult out;
  const EstimatorRegistry& registry = DefaultRegistry();
  for (std::size_t gi = 0; gi < cfg.geometries.size(); ++gi) {
    const ArrayGeometry geometry = ArrayGeometry::Build(cfg.geometries[gi]);
    ArrayStudyGeometry summary;
    summary.name = geometry.layout_name();
    summary.sensors = geometry.sensors();
    summary.dimension = geometry.dimension();
    summary.observability = geometry.Observability();
    summary.tensor_noise_nT_m = kBoundSigma_nT * std::sqrt(geometry.FitTensorCovariance().trace());
    out.geometries.push_back(summary);

    ArrayScenario sc = ArrayStudyScenario(cfg, geometry);
    const Eigen::VectorXd theta_true = TrueArrayCoefficients(cfg.vehicle, sc.positions_m);
    const Validation validation =
        ValidationOf(geometry, SimulateArray(sc, cfg.validation_samples, DeriveSeed({cfg.seed, 1000})));
    for (std::size_t ni = 0; ni < cfg.noise_nT.size(); ++ni) {
      sc.sigma_nT = cfg.noise_nT[ni];
      const Recording rec = ArrayStudyRecording(cfg, geometry, ni, cfg.noise_nT[ni], cfg.samples, cfg.seed);
      if (!recordings_dir.empty()) {
        std::filesystem::create_directories(recordings_dir);
        WriteRecordingHdf5(
            (std::filesystem::path(recordings_dir) / fmt::format("{}_{:g}nT.h5", summary.name, sc.sigma_nT)).string(),
            rec);
      }
      std::vector<Vec3> b1(rec.rows);
      for (std::size_t s = 0; s < rec.rows; ++s) b1[s] = rec.B(s, 0);
      for (Mode mode : cfg.modes) {
        const ArrayModeAnalysis bound = AnalyzeArrayMode(geometry, mode, b1, kBoundSigma_nT);
        const ArrayCoefficientsModel model(geometry, mode);
        ArrayStudyRow base;
        base.geometry = summary.name;
        base.sensors = summary.sensors;
        base.mode = mode;
        base.noise_nT = sc.sigma_nT;
        base.rank = bound.rank;
        base.unknowns = bound.unknowns;
        base.equations_per_sample = bound.equations_per_sample;
        base.crlb_k_rms_1nT = bound.k_rms;
        base.crlb_b_rms_nT_1nT = bound.b_rms_nT;
        if (model.EquationsPerSample() == 0) {
          // Nothing to fit: every estimate is zero, which compensates nothing.
          const Compensation none = CompensationOf(geometry, validation, Eigen::VectorXd::Zero(bound.unknowns));
          for (const EstimatorSpec& spec : cfg.estimators) {
            ArrayStudyRow row = base;
            row.estimator = spec.name;
            row.status = "no-equations";
            row.achievable_differences_pct = row.reached_differences_pct = none.differences_pct;
            row.achievable_tensor_pct = row.reached_tensor_pct = none.tensor_pct;
            out.rows.push_back(row);
          }
          continue;
        }
        const ModelProblem problem(model, rec);
        const Compensation achievable = CompensationOf(geometry, validation, Achievable(problem, theta_true));
        for (std::size_t ei = 0; ei < cfg.estimators.size(); ++ei) {
          const EstimatorSpec& spec = cfg.estimators[ei];
          EstimatorOptions options = spec.options;
          options.seed = DeriveSeed({cfg.seed, gi, ni, static_cast<std::uint64_t>(mode), ei});
          const EstimatorSummary sum = registry.Create(spec.name)->Solve(problem, options);
          ArrayStudyRow row = base;
          row.estimator = spec.name;
          row.status = ToString(sum.status);
          row.achievable_differences_pct = achievable.differences_pct;
          row.achievable_tensor_pct = achievable.tensor_pct;
          if (sum.parameters.allFinite()) {
            const Compensation reached = CompensationOf(geometry, validation, sum.parameters);
            row.reached_differences_pct = reached.differences_pct;
            row.reached_tensor_pct = reached.tensor_pct;
          } else {
            row.reached_differences_pct = row.reached_tensor_pct = std::numeric_limits<double>::quiet_NaN();
          }
          out.rows.push_back(row);
          if (progress)
            progress(fmt::format("{} {} {:g} nT {}: rank {} of {}, tensor compensated {:.1f}% (achievable {:.1f}%)",
                                 row.geometry, ToString(mode), row.noise_nT, row.estimator, row.rank, row.unknowns,
                                 row.reached_tensor_pct, row.achievable_tensor_pct));
        }
      }
    }
  }
  return out;
}

namespace {

// One table of the study's case columns: header name and the value of a row.
struct Column {
  const char* name;
  std::string (*value)(const ArrayStudyRow&);
};
std::string Pct(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "nan"; }
std::string Sci(double v) { return fmt::format("{:.4g}", v); }
const Column kColumns[] = {
    {"geometry", [](const ArrayStudyRow& r) { return r.geometry; }},
    {"sensors", [](const ArrayStudyRow& r) { return std::to_string(r.sensors); }},
    {"mode", [](const ArrayStudyRow& r) { return std::string(ToString(r.mode)); }},
    {"noise_nT", [](const ArrayStudyRow& r) { return fmt::format("{:g}", r.noise_nT); }},
    {"estimator", [](const ArrayStudyRow& r) { return r.estimator; }},
    {"status", [](const ArrayStudyRow& r) { return r.status; }},
    {"rank", [](const ArrayStudyRow& r) { return std::to_string(r.rank); }},
    {"unknowns", [](const ArrayStudyRow& r) { return std::to_string(r.unknowns); }},
    {"equations_per_sample", [](const ArrayStudyRow& r) { return std::to_string(r.equations_per_sample); }},
    {"achievable_differences_pct", [](const ArrayStudyRow& r) { return Pct(r.achievable_differences_pct); }},
    {"reached_differences_pct", [](const ArrayStudyRow& r) { return Pct(r.reached_differences_pct); }},
    {"achievable_tensor_pct", [](const ArrayStudyRow& r) { return Pct(r.achievable_tensor_pct); }},
    {"reached_tensor_pct", [](const ArrayStudyRow& r) { return Pct(r.reached_tensor_pct); }},
    {"crlb_k_rms_1nT", [](const ArrayStudyRow& r) { return Sci(r.crlb_k_rms_1nT); }},
    {"crlb_b_rms_nT_1nT", [](const ArrayStudyRow& r) { return Sci(r.crlb_b_rms_nT_1nT); }},
};

std::string Join(const std::vector<std::string>& v, const char* empty, const char* sep = " ") {
  return v.empty() ? std::string(empty) : fmt::format("{}", fmt::join(v, sep));
}

}  // namespace

std::string ArrayStudyTable(const ArrayStudyConfig& cfg, const ArrayStudyResult& result) {
  double noise = 0;
  for (double s : cfg.noise_nT) noise = std::max(noise, s);
  std::string t = fmt::format("| array | N | measures | infers | mode | rank | achievable | ");
  for (const EstimatorSpec& e : cfg.estimators) t += fmt::format("{} at {:g} nT | ", e.name, noise);
  t += "bound on b (nT) | tensor noise (nT/m) |\n|---|---|---|---|---|---|---|";
  for (std::size_t i = 0; i < cfg.estimators.size(); ++i) t += "---|";
  t += "---|---|\n";
  for (const ArrayStudyGeometry& g : result.geometries)
    for (Mode mode : cfg.modes) {
      const ArrayStudyRow* first = nullptr;
      std::vector<const ArrayStudyRow*> reached;
      for (const ArrayStudyRow& r : result.rows)
        if (r.geometry == g.name && r.mode == mode && r.noise_nT == noise) {
          if (!first) first = &r;
          reached.push_back(&r);
        }
      if (!first) continue;
      const std::vector<std::string> measured = g.observability.Components(ComponentStatus::kMeasured);
      t += fmt::format("| {} | {} | {} | {} | {} | {} of {} | {:.1f}% | ", g.name, g.sensors,
                       measured.size() == 9 ? std::string("all nine") : Join(measured, "-"),
                       Join(g.observability.Components(ComponentStatus::kInferred), "-"), ToString(mode), first->rank,
                       first->unknowns, first->achievable_tensor_pct);
      for (const ArrayStudyRow* r : reached) t += fmt::format("{:.1f}% | ", r->reached_tensor_pct);
      t += first->equations_per_sample > 0 ? fmt::format("{:.3g} | ", first->crlb_b_rms_nT_1nT) : "- | ";
      t += fmt::format("{:.3g} |\n", g.tensor_noise_nT_m);
    }
  return t;
}

void WriteArrayStudy(const ArrayStudyConfig& cfg, const ArrayStudyResult& result, const std::string& out_dir) {
  std::string csv;
  for (const Column& c : kColumns) csv += fmt::format("{}{}", &c == kColumns ? "" : ",", c.name);
  csv += "\n";
  for (const ArrayStudyRow& r : result.rows) {
    for (const Column& c : kColumns) csv += fmt::format("{}{}", &c == kColumns ? "" : ",", c.value(r));
    csv += "\n";
  }
  std::string geo = "geometry,sensors,dimension,measured,inferred,unobservable,tensor_noise_nT_m_1nT\n";
  for (const ArrayStudyGeometry& g : result.geometries)
    geo += fmt::format("{},{},{},{},{},{},{:.4g}\n", g.name, g.sensors, g.dimension,
                       Join(g.observability.Components(ComponentStatus::kMeasured), ""),
                       Join(g.observability.Components(ComponentStatus::kInferred), ""),
                       Join(g.observability.unobservable_combinations, "", "; "), g.tensor_noise_nT_m);
  const std::string md = fmt::format("# {}: arrays study\n\nFrom `{}` (seed {}, {} calibration and {} validation samples "
                                     "per case). Tensor compensation in % of the interference in the fitted symmetric "
                                     "traceless tensor; rank of the mode out of the 12 (N - 1) unknowns; the bound on "
                                     "b (rms over the b_i1 the mode identifies) and the fitted tensor's noise (square "
                                     "root of the trace of its covariance) per 1 nT of sensor noise.\n\n{}",
                                     cfg.name, std::filesystem::path(cfg.file).filename().string(), cfg.seed,
                                     cfg.samples, cfg.validation_samples, ArrayStudyTable(cfg, result));
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path dir(out_dir);
  const std::string* contents[] = {&csv, &geo, &md};  // kArrayStudyFiles' order
  for (std::size_t i = 0; i < std::size(kArrayStudyFiles); ++i)
    WriteFileAtomically((dir / kArrayStudyFiles[i]).string(), *contents[i]);
}

}  // namespace gradcomp
