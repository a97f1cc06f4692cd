// The one table of result columns (SPEC "trials.csv"): name, type, unit and meaning of
// every column of a trial row. The SQLite schema, its binding and reading, trials.csv
// and the summary statistics are all generated from it; adding a metric is one line
// in TrialColumns() plus its computation (run/trial.cpp).
#pragma once

#include <limits>
#include <span>
#include <string>
#include <variant>

#include "estimators/estimator.hpp"
#include "estimators/problem.hpp"
#include "experiments/config/trial_mode.hpp"

namespace gradcomp {

// One (sweep point, repetition, mode, estimator): a calibration and its metrics.
struct TrialRow {
  long long point = 0, repetition = 0;
  int mode_order = 0, estimator_order = 0;
  TrialMode mode;
  std::string estimator, seed, estimator_seed;
  SolveStatus status = SolveStatus::kFailed;
  std::string message;
  long long samples = 0, iterations = 0, evaluations = 0;
  int rank = -1;
  double solve_s = 0, objective = 0, comp_percent = 0, before_nT_m = 0, after_nT_m = 0,
         after_true_nT_m = 0, theta_err = 0, theta_err_identifiable = 0;
  // comp_percent with the Frobenius instead of the spectral norm per sample (for
  // comparison with work that uses it); NaN in runs written before it existed.
  double comp_frobenius_percent = std::numeric_limits<double>::quiet_NaN();
  // Cramer-Rao bound of theta_err_identifiable (relative RMS), CRLB / MSE on the
  // identifiable subspace, and the mode's best comp_percent on the test set.
  double crlb_theta = 0, efficiency = 0, achievable_comp_percent = 0;
  // The model error's bias of theta_err_identifiable at the least-squares optimum
  // (relative, as crlb_theta; estimators/uncertainty.hpp ModelErrorBias): the expected
  // squared error is crlb_theta^2 + bias_theta^2. 0 in reference mode; NaN for models
  // other than the coefficients and in runs written before it existed.
  double bias_theta = std::numeric_limits<double>::quiet_NaN();
  // The target located from the test samples (run/localisation_metric.hpp): median
  // position error before and after compensation and the fit's position CRLB; NaN
  // without a target or with [localisation] enabled = false.
  double loc_before_m = std::numeric_limits<double>::quiet_NaN();
  double loc_after_m = std::numeric_limits<double>::quiet_NaN();
  double loc_crlb_m = std::numeric_limits<double>::quiet_NaN();
  // Models of a scalar magnetometer (run/scalar_evaluation.hpp): standard deviation of
  // the interference (or, without truth, of f) on the test rows before and after
  // compensation, unfiltered and in the model's pass band, and the condition number of
  // the calibration design; NaN for gradiometer models.
  double f_before_nT = std::numeric_limits<double>::quiet_NaN();
  double f_after_nT = std::numeric_limits<double>::quiet_NaN();
  double f_before_band_nT = std::numeric_limits<double>::quiet_NaN();
  double f_after_band_nT = std::numeric_limits<double>::quiet_NaN();
  double condition_number = std::numeric_limits<double>::quiet_NaN();

  bool usable() const { return IsUsable(status); }  // Solve maps a non-finite theta to a failure status
};

enum class ColumnType { kInteger, kReal, kText };

// Which trials a column's summary statistics (summary.csv) are taken over.
enum class Summarized { kNo, kUsableTrials, kAllTrials };

// Where a column's value lives: a member of TrialRow, or (not stored) derived from it.
using TrialField = std::variant<long long TrialRow::*, int TrialRow::*, double TrialRow::*, std::string TrialRow::*,
                                TrialMode TrialRow::*, SolveStatus TrialRow::*, bool (TrialRow::*)() const>;

struct ResultColumn {
  const char* name;
  ColumnType type;
  const char* unit;  // "" when dimensionless or not a quantity
  const char* description;
  TrialField field;
  bool in_csv;            // a column of trials.csv
  Summarized summarized;  // mean, std, median in summary.csv

  bool stored() const { return !std::holds_alternative<bool (TrialRow::*)() const>(field); }
};

// In trials.csv order (the sweep keys follow `point` there); database-only columns last.
std::span<const ResultColumn> TrialColumns();

// A number as trials.csv and summary.csv write it: "nan", or fmt's shortest text that
// reads back to the same double.
std::string NumberText(double v);
// A value as text, as trials.csv writes it: numbers in shortest form ("nan" for NaN),
// enums by their canonical names, booleans 0/1.
std::string ColumnText(const ResultColumn& c, const TrialRow& r);
// A numeric column's value (integers widened); NaN for text columns.
double ColumnNumber(const ResultColumn& c, const TrialRow& r);

}  // namespace gradcomp
