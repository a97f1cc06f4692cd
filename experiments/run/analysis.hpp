// What a recording lets a calibration mode identify, and how well (gradcomp analyze).
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "estimators/uncertainty.hpp"
#include "model/recording.hpp"

namespace gradcomp {

struct AnalysisReport {
  std::string source;
  Mode mode = Mode::kConstraint;
  std::size_t samples = 0;
  Identifiability id;
  Eigen::Vector3d direction_spread = Eigen::Vector3d::Zero();  // eigenvalues of Cov(B1'/|B1'|), descending
  bool has_attitude = false;
  Eigen::Vector3d attitude_range_deg = Eigen::Vector3d::Zero();  // max - min of roll, pitch, yaw
  std::optional<double> achievable_comp_percent;  // needs gref_*
  double sigma_nT = 0;                            // given or estimated
  std::string sigma_source;                       // "given" or "estimated from the lls residuals"
  double crlb_rms_internal = 0;                   // sqrt(trace of the bound), internal scaling
  // |bias| of the least-squares optimum from the model error, internal scaling: in
  // constraint mode the asymmetry and trace of gref_* (ModelErrorBias); 0 in reference
  // mode; absent without gref_*. E |P (x^ - x)|^2 = crlb_rms^2 + bias^2.
  std::optional<double> model_error_bias_internal;
  double predicted_residual_rms_nT_m = 0;         // RMS |delta D|_F over the recording from the bound
};

// The sums over rows an analysis needs (the coefficients model): the mode's sufficient
// statistics, the reference mode's (with gref_*, for the achievable compensation), the
// model error's sum, the spread of B1's direction and the attitude's range. Summed per
// block of kStatisticsBlockRows rows from the first row analysed and added in block order,
// so a recording read whole and one read chunk by chunk on any thread count give the same
// bits.
struct AnalysisSums {
  Mode mode = Mode::kConstraint;
  bool has_gref = false, has_attitude = false;
  ProblemStatistics stats;                  // the mode's (gref_* subtracted in reference mode)
  ProblemStatistics reference;              // reference mode with gref_* (has_gref, constraint mode)
  Eigen::Matrix<double, 4, 9> phi_gref = Eigen::Matrix<double, 4, 9>::Zero();  // sum phi~ vec(gref)^T
  Eigen::Vector3d direction_mean = Eigen::Vector3d::Zero();  // of B1'/|B1'|
  Mat3 direction_m2 = Mat3::Zero();                          // sum (d - mean)(d - mean)^T
  Eigen::Vector3d attitude_lo = Eigen::Vector3d::Constant(1e300), attitude_hi = Eigen::Vector3d::Constant(-1e300);
  std::size_t samples() const { return stats.samples; }
  void Add(const AnalysisSums& next);  // this, then the next block in order
};

// The rows of a recording, chunk by chunk: calls consume(first_row, rows) for pieces of
// rows that together cover the recording once, each piece's rows counted from first_row,
// possibly on several threads at once; returns the recording's number of rows. A piece
// boundary must fall on every block boundary first + k kStatisticsBlockRows of the rows
// analysed (RecordingStream with chunk_rows = kStatisticsBlockRows, align_row = first).
using RowPass = std::function<std::size_t(const std::function<void(std::size_t first_row, const Recording& rows)>&)>;
// The whole of rec as one piece.
RowPass InMemoryPass(const Recording& rec);

// Rows [first, first + count) (count 0: to the last row) of one pass; *rows gets the
// recording's row count (nothing is summed beyond it).
AnalysisSums SumForAnalysis(const RowPass& pass, const Gradiometer& grad, Mode mode, bool has_gref,
                            bool has_attitude, std::size_t first, std::size_t count, std::size_t* rows = nullptr);

// The report from the sums; pass gives the rows again for the achievable compensation
// (when the recording has gref_*): a second pass over the same rows. Throws InputError
// for fewer than 4 samples.
AnalysisReport AnalyzeSums(const AnalysisSums& sums, const std::string& source, const RowPass& pass,
                           std::size_t first, const Gradiometer& grad, std::optional<double> sigma_nT,
                           double rank_tol = 1e-7);

// The whole of rec, in memory. Throws InputError for too few samples.
AnalysisReport Analyze(const Recording& rec, const Gradiometer& grad, Mode mode, std::optional<double> sigma_nT,
                       double rank_tol = 1e-7);
std::string ToText(const AnalysisReport& r);
std::string ToJson(const AnalysisReport& r);

// The compensation (comp_percent over rec, vs its gref_*) reached by the projection of
// theta on the identifiable subspace of `id`: what a mode can remove at best when
// theta is the truth.
double AchievableCompPercent(const Recording& rec, const Gradiometer& grad, const Identifiability& id,
                             const Theta& truth);

}  // namespace gradcomp
