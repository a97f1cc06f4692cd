#include "experiments/run/analysis.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "experiments/run/metrics.hpp"

namespace gradcomp {

double AchievableCompPercent(const Recording& rec, const Gradiometer& grad, const Identifiability& id,
                             const Theta& truth) {
  return EvaluateCompensation(rec, grad, Coefficients::FromTheta(ProjectTheta(id, truth))).comp_percent;
}

namespace {

// Calls block(index, begin, count) for the parts of rows [row0, row0 + n) of a piece
// that lie in [first, end), split at the blocks of kStatisticsBlockRows from first;
// begin counts from the piece's first row.
template <class F>
void ForEachBlock(std::size_t first, std::size_t end, std::size_t row0, std::size_t n, F&& block) {
  const std::size_t b = std::max(first, row0), e = std::min(end, row0 + n);
  for (std::size_t at = b; at < e;) {
    const std::size_t index = (at - first) / kStatisticsBlockRows;
    const std::size_t stop = std::min(e, first + (index + 1) * kStatisticsBlockRows);
    block(index, at - row0, stop - at);
    at = stop;
  }
}

// Results per block, added in block order at the end.
template <class T>
class BlockParts {
 public:
  void Put(std::size_t index, T part) {
    const std::lock_guard<std::mutex> lock(mu_);
    parts_.emplace(index, std::move(part));
  }
  template <class F>
  void InOrder(F&& f) const {
    for (const auto& [index, part] : parts_) f(part);
  }

 private:
  std::mutex mu_;
  std::map<std::size_t, T> parts_;
};

AnalysisSums SumBlock(const Recording& rows, const Mat3& a, Mode mode, bool has_gref, bool has_attitude,
                      std::size_t begin, std::size_t count) {
  AnalysisSums s;
  s.mode = mode, s.has_gref = has_gref, s.has_attitude = has_attitude;
  s.stats = AccumulateBlock(rows, a, mode == Mode::kReference && has_gref, begin, count);
  if (has_gref && mode != Mode::kReference) {
    s.reference = AccumulateBlock(rows, a, true, begin, count);
    for (std::size_t r = begin; r < begin + count; ++r) {
      const double* b = rows.Row(r);
      const Eigen::Vector4d f(b[0] * kScaleK, b[1] * kScaleK, b[2] * kScaleK, kScaleB_nT);  // phi~ (problem.hpp)
      s.phi_gref.noalias() += f * Flatten(rows.Gref(r)).transpose();
    }
  }
  // Attitude excitation: how B1' turns in the body frame (the mean first, then the
  // spread about it).
  std::vector<Vec3> dirs(count);
  for (std::size_t r = 0; r < count; ++r) {
    const Vec3 b = rows.B(begin + r, 0);
    dirs[r] = b.norm() > 0 ? Vec3(b / b.norm()) : Vec3::Zero();
    s.direction_mean += dirs[r];
  }
  if (count > 0) s.direction_mean /= static_cast<double>(count);
  for (const Vec3& d : dirs) s.direction_m2 += (d - s.direction_mean) * (d - s.direction_mean).transpose();
  if (has_attitude)
    for (std::size_t r = begin; r < begin + count; ++r)
      for (int c = 0; c < 3; ++c) {
        s.attitude_lo[c] = std::min(s.attitude_lo[c], rows.attitude[3 * r + c]);
        s.attitude_hi[c] = std::max(s.attitude_hi[c], rows.attitude[3 * r + c]);
      }
  return s;
}

}  // namespace

void AnalysisSums::Add(const AnalysisSums& next) {
  const auto na = static_cast<double>(samples()), nb = static_cast<double>(next.samples());
  if (nb > 0) {  // the spreads of two sets combined about their joint mean (Chan et al.)
    const Eigen::Vector3d delta = next.direction_mean - direction_mean;
    direction_m2 += next.direction_m2 + delta * delta.transpose() * (na * nb / (na + nb));
    direction_mean += delta * (nb / (na + nb));
  }
  stats.Add(next.stats);
  reference.Add(next.reference);
  phi_gref += next.phi_gref;
  attitude_lo = attitude_lo.cwiseMin(next.attitude_lo);
  attitude_hi = attitude_hi.cwiseMax(next.attitude_hi);
}

RowPass InMemoryPass(const Recording& rec) {
  return [&rec](const std::function<void(std::size_t, const Recording&)>& consume) {
    consume(0, rec);
    return rec.rows;
  };
}

AnalysisSums SumForAnalysis(const RowPass& pass, const Gradiometer& grad, Mode mode, bool has_gref,
                            bool has_attitude, std::size_t first, std::size_t count, std::size_t* rows) {
  const std::size_t end = count > 0 ? first + count : std::numeric_limits<std::size_t>::max();
  BlockParts<AnalysisSums> parts;
  const std::size_t n = pass([&](std::size_t row0, const Recording& piece) {
    ForEachBlock(first, end, row0, piece.rows, [&](std::size_t index, std::size_t begin, std::size_t m) {
      parts.Put(index, SumBlock(piece, grad.a(), mode, has_gref, has_attitude, begin, m));
    });
  });
  if (rows) *rows = n;
  AnalysisSums total;
  total.mode = mode, total.has_gref = has_gref, total.has_attitude = has_attitude;
  parts.InOrder([&](const AnalysisSums& s) { total.Add(s); });
  return total;
}

AnalysisReport AnalyzeSums(const AnalysisSums& sums, const std::string& source, const RowPass& pass,
                           std::size_t first, const Gradiometer& grad, std::optional<double> sigma_nT,
                           double rank_tol) {
  const std::size_t n = sums.samples();
  if (n < 4) throw InputError(fmt::format("{}: {} sample(s); analysis needs at least 4", source, n));
  AnalysisReport r;
  r.source = source;
  r.mode = sums.mode;
  r.samples = n;
  const CalibrationProblem p(sums.stats, grad, sums.mode, sums.has_gref);
  r.id = AnalyzeIdentifiability(p, rank_tol);

  Eigen::SelfAdjointEigenSolver<Mat3> es(sums.direction_m2 / static_cast<double>(n));
  r.direction_spread = es.eigenvalues().reverse();
  r.has_attitude = sums.has_attitude;
  if (sums.has_attitude) r.attitude_range_deg = sums.attitude_hi - sums.attitude_lo;

  // Achievable compensation: the reference fit on this recording (the truth, when it
  // is noise-free and excited) projected on what this mode identifies, applied to the
  // same rows in a second pass (comp_percent: sums of spectral norms, block by block).
  if (sums.has_gref) {
    const CalibrationProblem ref =
        sums.mode == Mode::kReference ? p : CalibrationProblem(sums.reference, grad, Mode::kReference, true);
    const Theta best = CalibrationProblem::FromInternal(SolveLeastSquaresMinNorm(ref, rank_tol).x);
    const Coefficients c = Coefficients::FromTheta(ProjectTheta(r.id, best));
    BlockParts<std::pair<double, double>> parts;  // sum of |G_m - G_ref|_2, of |G^ - G_ref|_2
    pass([&](std::size_t row0, const Recording& piece) {
      ForEachBlock(first, first + n, row0, piece.rows, [&](std::size_t index, std::size_t begin, std::size_t m) {
        const CompensationMetrics cm = EvaluateCompensation(piece.Slice(begin, m), grad, c);
        parts.Put(index, {cm.before_nT_m * static_cast<double>(m), cm.after_nT_m * static_cast<double>(m)});
      });
    });
    double before = 0, after = 0;
    parts.InOrder([&](const std::pair<double, double>& s) { before += s.first, after += s.second; });
    r.achievable_comp_percent = before > 0 ? 100.0 * (1.0 - after / before) : std::numeric_limits<double>::quiet_NaN();
  }

  const LlsSolution fit = SolveLeastSquaresMinNorm(p, rank_tol);
  if (sigma_nT) {
    r.sigma_nT = *sigma_nT;
    r.sigma_source = "given";
  } else {
    r.sigma_nT = EstimateSigma(p, CalibrationProblem::FromInternal(fit.x), fit.rank);
    r.sigma_source = "estimated from the lls residuals (includes any model error)";
  }
  const CramerRao crlb = CramerRaoBound(p, std::isfinite(r.sigma_nT) ? r.sigma_nT : 0.0, rank_tol);
  r.crlb_rms_internal = std::sqrt(crlb.mse_internal);
  if (sums.has_gref) r.model_error_bias_internal = ModelErrorBias(p, sums.phi_gref, rank_tol).norm();
  r.predicted_residual_rms_nT_m = std::sqrt(PredictedCompensationMseSum(p, crlb, p.Gram()) / static_cast<double>(n));
  return r;
}

AnalysisReport Analyze(const Recording& rec, const Gradiometer& grad, Mode mode, std::optional<double> sigma_nT,
                       double rank_tol) {
  const RowPass pass = InMemoryPass(rec);
  const AnalysisSums sums = SumForAnalysis(pass, grad, mode, rec.has_gref, rec.has_attitude, 0, 0);
  return AnalyzeSums(sums, rec.source, pass, 0, grad, sigma_nT, rank_tol);
}

std::string ToText(const AnalysisReport& r) {
  std::string o;
  auto it = std::back_inserter(o);
  fmt::format_to(it, "{}: {} samples, {} mode ({} residuals per sample)\n", r.source, r.samples, ToString(r.mode),
                 ResidualsPerSample(r.mode));
  fmt::format_to(it, "rank {} of 36 (tolerance {:g} relative on singular values): rank[B1';1] {} x rank(mode) {}\n",
                 r.id.rank, r.id.rank_tol, r.id.rank_phi, r.id.rank_q);
  std::vector<std::string> sv;
  for (double s : r.id.singular_values) sv.push_back(fmt::format("{:.3g}", s));
  fmt::format_to(it, "singular values (scaled design): {}\n", fmt::join(sv, " "));
  fmt::format_to(it, "condition number (nonzero part): {:.4g}\n", r.id.condition);
  if (r.id.unobservable.empty()) {
    fmt::format_to(it, "unobservable: nothing - all 36 coefficients are identifiable\n");
  } else {
    fmt::format_to(it, "unobservable:\n");
    for (const auto& u : r.id.unobservable) fmt::format_to(it, "  - {}\n", u);
  }
  fmt::format_to(it, "attitude excitation: B1' direction spread (eigenvalues) {:.3g} {:.3g} {:.3g}",
                 r.direction_spread[0], r.direction_spread[1], r.direction_spread[2]);
  if (r.has_attitude)
    fmt::format_to(it, "; roll/pitch/yaw ranges {:.1f}/{:.1f}/{:.1f} deg", r.attitude_range_deg[0],
                   r.attitude_range_deg[1], r.attitude_range_deg[2]);
  fmt::format_to(it, "\n");
  if (r.achievable_comp_percent)
    fmt::format_to(it, "achievable compensation in this mode (vs gref_*): {:.4f} % of the interference\n",
                   *r.achievable_comp_percent);
  else
    fmt::format_to(it, "achievable compensation: needs gref_* columns\n");
  fmt::format_to(it, "noise sigma {:.4g} nT ({}): Cramer-Rao bound on the identifiable coefficients {:.4g} "
                     "(RMS, internal scaling k/1e-3, b/10 nT); predicted RMS |delta D|_F {:.4g} nT/m\n",
                 r.sigma_nT, r.sigma_source, r.crlb_rms_internal, r.predicted_residual_rms_nT_m);
  if (r.model_error_bias_internal)
    fmt::format_to(it, "model-error bias of the least-squares optimum (from gref_*: {}) {:.4g} (internal scaling); "
                       "expected squared error = bound^2 + bias^2\n",
                   r.mode == Mode::kConstraint ? "its asymmetry and trace, which this mode assumes zero"
                                               : "subtracted in this mode",
                   *r.model_error_bias_internal);
  return o;
}

std::string ToJson(const AnalysisReport& r) {
  nlohmann::json j;
  j["source"] = r.source;
  j["mode"] = ToString(r.mode);
  j["samples"] = r.samples;
  j["rank"] = r.id.rank;
  j["rank_tolerance"] = r.id.rank_tol;
  j["rank_phi"] = r.id.rank_phi;
  j["rank_mode"] = r.id.rank_q;
  j["singular_values"] = r.id.singular_values;
  j["condition_number"] = std::isfinite(r.id.condition) ? nlohmann::json(r.id.condition) : nlohmann::json(nullptr);
  j["unobservable"] = r.id.unobservable;
  j["direction_spread"] = {r.direction_spread[0], r.direction_spread[1], r.direction_spread[2]};
  if (r.has_attitude)
    j["attitude_range_deg"] = {r.attitude_range_deg[0], r.attitude_range_deg[1], r.attitude_range_deg[2]};
  j["achievable_comp_percent"] = r.achievable_comp_percent ? nlohmann::json(*r.achievable_comp_percent) : nlohmann::json(nullptr);
  j["sigma_nT"] = std::isfinite(r.sigma_nT) ? nlohmann::json(r.sigma_nT) : nlohmann::json(nullptr);
  j["sigma_source"] = r.sigma_source;
  j["crlb_rms_internal"] = r.crlb_rms_internal;
  j["model_error_bias_internal"] =
      r.model_error_bias_internal ? nlohmann::json(*r.model_error_bias_internal) : nlohmann::json(nullptr);
  j["predicted_residual_rms_nT_m"] = r.predicted_residual_rms_nT_m;
  return j.dump(2) + "\n";
}

}  // namespace gradcomp
