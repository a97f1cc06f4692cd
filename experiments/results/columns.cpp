#include "experiments/results/columns.hpp"

#include <cmath>
#include <fmt/format.h>
#include <limits>

namespace gradcomp {

namespace {

using R = TrialRow;
constexpr auto kI = ColumnType::kInteger;
constexpr auto kR = ColumnType::kReal;
constexpr auto kT = ColumnType::kText;
constexpr auto kUsable = Summarized::kUsableTrials;
constexpr auto kAll = Summarized::kAllTrials;
constexpr auto kNo = Summarized::kNo;

const ResultColumn kColumns[] = {
    {"point", kI, "", "sweep point, 0-based, in sweep order", &R::point, true, kNo},
    {"repetition", kI, "", "repetition of the point, 0-based", &R::repetition, true, kNo},
    {"seed", kT, "", "the trial's data seed (each estimator's is derived from it and its name)", &R::seed, true, kNo},
    {"estimator_seed", kT, "", "the estimator's seed, DeriveSeed({seed, FNV-1a hash of its name})",
     &R::estimator_seed, true, kNo},
    {"estimator", kT, "", "estimator name", &R::estimator, true, kNo},
    {"mode", kT, "", "calibration mode: constraint, reference, scalar or integrated, each also +prior (the MAP with the [prior] calibration)", &R::mode, true, kNo},
    {"samples", kI, "", "calibration samples", &R::samples, true, kNo},
    {"status", kT, "", "how the solve ended (SolveStatus canonical name)", &R::status, true, kNo},
    {"usable", kI, "", "1 when the status gives a usable theta (IsUsable), else 0; metrics are NaN when 0",
     &R::usable, true, kNo},
    {"iterations", kI, "", "iterations or generations", &R::iterations, true, kNo},
    {"evaluations", kI, "", "objective evaluations", &R::evaluations, true, kNo},
    {"solve_s", kR, "s", "wall-clock time of the solve", &R::solve_s, true, kAll},
    {"objective", kR, "(nT/m)^2", "F(theta) on the calibration set", &R::objective, true, kUsable},
    {"comp_percent", kR, "%",
     "100 (1 - sum |G^ - Gref|_2 / sum |G_m - Gref|_2) on the test set, |.|_2 the spectral norm per sample",
     &R::comp_percent, true, kUsable},
    {"comp_frobenius_percent", kR, "%", "comp_percent with the Frobenius norm |.|_F per sample instead",
     &R::comp_frobenius_percent, true, kUsable},
    {"before_nT_m", kR, "nT/m", "mean |G_m - Gref|_2 on the test set", &R::before_nT_m, true, kUsable},
    {"after_nT_m", kR, "nT/m", "mean |G^ - Gref|_2 on the test set", &R::after_nT_m, true, kUsable},
    {"after_true_nT_m", kR, "nT/m", "mean |G^ - Gtrue|_2 on the test set", &R::after_true_nT_m, true, kUsable},
    {"theta_err", kR, "", "|theta^ - theta| / |theta| (internal scaling)", &R::theta_err, true, kUsable},
    {"theta_err_identifiable", kR, "", "theta_err after projecting on the identifiable subspace",
     &R::theta_err_identifiable, true, kUsable},
    {"crlb_theta", kR, "", "Cramer-Rao bound of theta_err_identifiable (relative RMS)", &R::crlb_theta, true, kAll},
    {"bias_theta", kR, "",
     "model error's bias of theta_err_identifiable at the least-squares optimum (relative; E err^2 = crlb^2 + bias^2)",
     &R::bias_theta, true, kAll},
    // Not averaged: summary.csv and the tables give efficiency_ratio_of_means instead.
    {"efficiency", kR, "", "crlb_theta^2 / theta_err_identifiable^2 of this trial", &R::efficiency, true, kNo},
    {"achievable_comp_percent", kR, "%", "comp_percent of the true theta projected on the identifiable subspace",
     &R::achievable_comp_percent, true, kAll},
    {"loc_before_m", kR, "m", "median error of the target's position located from the uncompensated test samples",
     &R::loc_before_m, true, kAll},
    {"loc_after_m", kR, "m", "median error of the target's position located from the compensated test samples",
     &R::loc_after_m, true, kUsable},
    {"loc_crlb_m", kR, "m", "Cramer-Rao bound of the located position (median over the windows)", &R::loc_crlb_m,
     true, kAll},
    {"f_before_nT", kR, "nT",
     "scalar models: std of f - fref (without truth: of f) on the test rows, mean removed", &R::f_before_nT, true,
     kUsable},
    {"f_after_nT", kR, "nT", "scalar models: the same after compensation (f - A p)", &R::f_after_nT, true, kUsable},
    {"f_before_band_nT", kR, "nT", "scalar models: f_before_nT in the model's pass band (NaN unfiltered)",
     &R::f_before_band_nT, true, kUsable},
    {"f_after_band_nT", kR, "nT", "scalar models: f_after_nT in the model's pass band (NaN unfiltered)",
     &R::f_after_band_nT, true, kUsable},
    {"condition_number", kR, "", "scalar models: condition number of the (filtered) calibration design",
     &R::condition_number, true, kUsable},
    {"rank", kI, "", "identifiable parameters of the model's (36 for the seed's coefficients) for this mode and data", &R::rank, true, kNo},
    {"message", kT, "", "the estimator's own words", &R::message, true, kNo},
    {"mode_order", kI, "", "position of the mode in calibration.mode", &R::mode_order, false, kNo},
    {"estimator_order", kI, "", "position of the estimator in estimators.names", &R::estimator_order, false, kNo},
};

}  // namespace

std::string NumberText(double v) { return std::isnan(v) ? "nan" : fmt::format("{}", v); }

std::span<const ResultColumn> TrialColumns() { return kColumns; }

std::string ColumnText(const ResultColumn& c, const TrialRow& r) {
  struct V {
    const TrialRow& r;
    std::string operator()(long long R::*f) const { return fmt::format("{}", r.*f); }
    std::string operator()(int R::*f) const { return fmt::format("{}", r.*f); }
    std::string operator()(double R::*f) const { return NumberText(r.*f); }
    std::string operator()(std::string R::*f) const { return r.*f; }
    std::string operator()(TrialMode R::*f) const { return ToString(r.*f); }
    std::string operator()(SolveStatus R::*f) const { return ToString(r.*f); }
    std::string operator()(bool (R::*f)() const) const { return (r.*f)() ? "1" : "0"; }
  };
  return std::visit(V{r}, c.field);
}

double ColumnNumber(const ResultColumn& c, const TrialRow& r) {
  struct V {
    const TrialRow& r;
    double operator()(long long R::*f) const { return static_cast<double>(r.*f); }
    double operator()(int R::*f) const { return r.*f; }
    double operator()(double R::*f) const { return r.*f; }
    double operator()(bool (R::*f)() const) const { return (r.*f)() ? 1 : 0; }
    double operator()(std::string R::*) const { return std::numeric_limits<double>::quiet_NaN(); }
    double operator()(TrialMode R::*) const { return std::numeric_limits<double>::quiet_NaN(); }
    double operator()(SolveStatus R::*) const { return std::numeric_limits<double>::quiet_NaN(); }
  };
  return std::visit(V{r}, c.field);
}

}  // namespace gradcomp
