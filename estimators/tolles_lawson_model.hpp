// Model `tolles-lawson`: the interference of the vehicle on a scalar magnetometer
// (f_nT), modelled from one vector sensor's direction cosines (sensor 1, b1x..b1z) as
// a linear combination of the Tolles-Lawson design columns (Tolles and Lawson 1950; the
// MagNav.jl formulation; equations, column order and filter in model/tolles_lawson.hpp):
//   f_s = (A coef)_s + earth field + noise,   A = TlDesignMatrix(b1; terms, Bt_scale).
// The fit is MagNav.jl's create_TL_coef: A and f band-pass filtered (Butterworth,
// zero-phase), `trim` rows dropped at either end, then least squares on those rows:
//   r_s = f~_s - A~_s coef  (one residual per row, affine in coef),
// so F = sum r_s^2 (nT^2) has the dense sufficient statistics H = A~^T A~, g, Syy and
// every estimator runs on it. Ridge (lls/gls setting `ridge`, lambda) minimises
// F + lambda |coef|^2, i.e. (A~^T A~ + lambda I) coef = A~^T f~: MagNav.jl's linreg
// with its lambda (coefficients in nT, no normalisation by the row count).
// No array and no mode: the model brings its own rows (UsesGradiometer() false).
//
// Settings (KEY=VALUE): terms (comma list, default permanent,induced,eddy; see
// ParseTlTerms), bt_scale_nT (50000), band_hz (LOW,HIGH with 0 <= LOW < HIGH <=
// Nyquist, LOW = 0 a low-pass, HIGH = Nyquist a high-pass, as MagNav.jl's pass1/pass2;
// or none: no filter and no trim), filter_order (4, 1..20), trim (20, >= 0 rows). The
// sample rate of the filter is 1 / (median spacing of t); a recording without t, or
// with t spaced unevenly by more than 1 %, is refused when filtering.
//
// Parameters: the coefficients in MagNav.jl's column order, named by their column
// ("cx", "cx*By", "cz*dBz", "dcx", "bias"), all in nT. Internal scale and default box
// (for the estimators that need one), from the least-squares solution on the shipped
// MagNav.jl flight segment (|coef| <= 63 nT for permanent and induced, <= 472 nT for
// eddy, without ridge) times about ten, and physics where the data do not bound it:
//   permanent, induced, bias   scale 10 nT,  box +-1000 nT
//   eddy, fdm                  scale 100 nT, box +-5000 nT (per-sample derivatives at
//                              10 Hz; they scale with the sample rate)
//   band_hz=none: the induced diagonal and the bias then carry the earth's field
//   (sum_i c_i B_i / S = |B| / S), so induced and bias get scale S/5, box +-2 S.
// The condition number of the filtered design (physical units) comes with every
// calibration (AffineRows), with a warning above 1e6 (e.g. a one-heading segment).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "estimators/calibration_model.hpp"
#include "model/tolles_lawson.hpp"

namespace gradcomp {

// Typed settings of the model, read from KEY=VALUE text and checked before use.
struct TlModelSettings {
  std::vector<TlTerm> terms = {TlTerm::kPermanent, TlTerm::kInduced6, TlTerm::kEddy9};
  double bt_scale_nT = 50000.0;
  bool filter = true;
  double band_low_hz = 0.1, band_high_hz = 0.9;
  int filter_order = 4;
  int trim = 20;

  // The settings and what they accept, in the order SettingValues() lists them.
  static const SettingTable& Table();
  // Values already checked against Table() (CalibrationModel::Configure) read into
  // their types. Throws InputError naming the model and the key for what the table
  // cannot say: a term name, the band's form, LOW < HIGH (the band against the
  // recording's Nyquist frequency is checked when the rows are built).
  static TlModelSettings Read(const Settings& s);
  bool IsValid(std::string* error) const;
};

class TollesLawsonModelImpl final : public CalibrationModel {
 public:
  explicit TollesLawsonModelImpl(TlModelSettings settings = {});
  const std::string& Name() const override { return name_; }
  const std::string& Description() const override { return description_; }
  const std::vector<ModelParameter>& Parameters() const override { return parameters_; }
  bool Affine() const override { return true; }
  bool CoreIsCoefficients() const override { return false; }
  bool EquilibratesItsDesign() const override { return true; }
  int CoreDimension() const override { return static_cast<int>(parameters_.size()); }
  bool UsesGradiometer() const override { return false; }
  int SensorsNeeded() const override { return 1; }
  unsigned RecordingColumns(Mode) const override { return kColumnsTime | kColumnsF; }  // the filter's rate, f
  const SettingTable& SettingsTable() const override { return TlModelSettings::Table(); }
  std::vector<std::pair<std::string, std::string>> SettingValues() const override;
  AffineRows BuildRows(const Recording& rec, std::size_t first, std::size_t count) const override;
  Eigen::VectorXd ScalarInterference(const Eigen::VectorXd& p, const Recording& rec) const override;
  // f_tl_nT = ScalarInterference (the modelled interference) and f_c_nT = f_nT - f_tl_nT;
  // InputError without f_nT.
  AppendedColumns CompensationColumns(const Eigen::VectorXd& p, const Recording& rec) const override;
  // No gradiometer coefficients: zero.
  Theta ImpliedTheta(const Eigen::VectorXd&) const override { return Theta::Zero(); }
  // The vehicle's scalar-magnetometer interference (Vehicle::scalar) in this model's
  // columns (zero without one; columns the vehicle lacks are zero).
  Eigen::VectorXd TrueParameters(const Vehicle& v) const override;

  const TlModelSettings& settings() const { return settings_; }
  // The design options and fit options (ridge 0) for a recording sampled at fs_hz.
  TlFitOptions FitOptions(double fs_hz) const;
  // The unfiltered design matrix of rows [first, first + count) of rec (sensor 1).
  Eigen::MatrixXd Design(const Recording& rec, std::size_t first, std::size_t count) const;
  // Sample rate from t (1 / median spacing); InputError without t, with fewer than 2
  // rows, non-increasing or uneven (> 1 %) spacing.
  static double SampleRate(const Recording& rec, std::size_t first, std::size_t count);
  // Whether the band (band_hz) is a filter at sample rate fs: HIGH at most the Nyquist
  // frequency, and not LOW = 0 and HIGH = Nyquist at once.
  bool BandFits(double fs_hz) const;

 private:
  std::string name_ = "tolles-lawson", description_;
  TlModelSettings settings_;
  std::vector<ModelParameter> parameters_;

 protected:
  std::shared_ptr<const CalibrationModel> Configured(const Settings& settings) const override;
};

// The model with its default settings (the registry's entry).
const CalibrationModel& TollesLawsonModel();

}  // namespace gradcomp
