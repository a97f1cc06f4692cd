// Calibration models as plugins: what the estimators fit.
//
// A model has a parameter vector p (names, units, an internal scaling x = p / scale and
// a default box), per-sample residuals with an analytic Jacobian, and the compensation
// its estimate implies. Every model here is written as an affine core composed with a
// smooth map:
//   r_s(x) = y_s - A_s z(x),   z = Lift(x) (the core's internal coordinates),
// so the residuals of sample s are affine in z and the Jacobian is
//   dr_s/dx = -A_s dz/dx.
// Affine models have z = x (Lift is the identity). The L2 objective
//   F(x) = sum_s |r_s(x)|^2
// then depends on the data only through the core's sufficient statistics: for the
// seed's coefficients (problem.hpp) the Kronecker form of O(36^2); for any other affine
// core the dense form F = Syy + 2 z^T g + z^T H z with H = sum A_s^T A_s. Its gradient
// is (dz/dx)^T grad_z F and its Gauss-Newton Hessian (dz/dx)^T (2 H) (dz/dx), exact
// for affine models. Nothing in the objective grows with the sample count.
//
// Most models read the gradiometer (a recording, an array and a mode: CalibrationProblem
// holds the data). A model that brings its own affine data (UsesGradiometer() false,
// e.g. Tolles-Lawson on a scalar magnetometer) builds its residual rows from the
// recording alone (BuildRows): r_s = y_s - A_s z, one residual per row, and the same
// dense statistics apply; no array, no mode.
//
// Models: coefficients (the seed's 36 k, b; the default), physical (the seed's K_i,
// B_i^h mapped by eq. 14), eddy (coefficients plus eddy-current terms) and
// tolles-lawson (a scalar magnetometer's interference from one vector sensor). See the
// header of each model for its equations.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "estimators/prior.hpp"
#include "estimators/problem.hpp"
#include "estimators/setting_table.hpp"
#include "model/figures_of_merit.hpp"
#include "model/vehicle.hpp"

namespace gradcomp {

struct ModelParameter {
  std::string name;   // e.g. "k21_xx", "K2_xy", "B1h_x", "e31_zy"
  std::string unit;   // "1" (dimensionless), "nT", "s"
  double scale = 1;   // internal coordinate x = value / scale is O(1)
  double box_lower = 0, box_upper = 0;  // default box, physical units
};

// Box bounds on a model's parameters in its physical units; +-inf allowed.
struct ParameterBounds {
  Eigen::VectorXd lower, upper;
  static ParameterBounds Unbounded(int n);
  bool IsFinite() const { return lower.allFinite() && upper.allFinite(); }
  bool Contains(const Eigen::VectorXd& p) const {
    return (p.array() >= lower.array()).all() && (p.array() <= upper.array()).all();
  }
};

class ModelProblem;
class Settings;  // estimator.hpp

// The affine data of a model that brings its own (UsesGradiometer() false): rows
// r_s = y_s - A_s z in the core's internal coordinates, one residual per row, and
// what the model says about them with every calibration.
struct AffineRows {
  Eigen::MatrixXd a;  // rows x CoreDimension()
  Eigen::VectorXd y;  // rows
  // Condition number of the model's design (its physical units, as the model defines
  // it); 0 when the model reports none.
  double condition_number = 0;
  std::string warning;  // non-empty: to be said with the calibration
  std::string note;     // what the rows are (e.g. "960 of 1000 rows after the filter's trim")
};

// What compensate appends for a model with its own data: column names and, per row of
// the recording, their values (row-major, rows x names).
struct AppendedColumns {
  std::vector<std::string> names;
  std::vector<double> values;
  // A scalar model's figures of merit of what it compensated (model/figures_of_merit.hpp).
  std::optional<ScalarFigures> figures;
};

class CalibrationModel {
 public:
  virtual ~CalibrationModel() = default;
  virtual const std::string& Name() const = 0;
  virtual const std::string& Description() const = 0;
  virtual const std::vector<ModelParameter>& Parameters() const = 0;
  int Dimension() const { return static_cast<int>(Parameters().size()); }
  // Modes whose residuals the model defines: the seed's constraint and reference modes
  // for every model of the coefficients here; the scalar and integrated modes only for
  // the sensors' own models (sensor_model.hpp).
  virtual bool Supports(Mode m) const { return !SensorsMode(m); }
  // Residuals per sample in a mode: the seed's (4 or 9) unless the model defines its own.
  virtual int SampleResidualCount(Mode m) const { return ResidualsPerSample(m); }
  // The noise covariance (n x n, per unit white noise on the sensors' readings) of
  // sample s's residuals at internal x, for the Cramer-Rao bound. False (the default):
  // the mode's constant covariance (the seed's residual map applied to the noise).
  virtual bool SampleNoiseCovariance(const ModelProblem&, std::size_t, const double*, Eigen::MatrixXd*) const {
    return false;
  }
  // Checks the recording has what the model reads (rows [first, first + count));
  // throws InputError naming the recording and what is missing. Default: nothing.
  virtual void CheckData(const Recording&, std::size_t, std::size_t) const {}
  // The model reads the gradiometer (array and mode). False: it builds its own rows
  // from the recording (BuildRows) and needs only SensorsNeeded() vector sensors.
  virtual bool UsesGradiometer() const { return true; }
  virtual int SensorsNeeded() const { return 4; }
  // The model carries its own array and mode in its settings (array-coefficients: a
  // layout preset of N sensors), so the commands' --array and --mode are refused for it
  // and the experiment harness (four sensors of the seed's vehicle) does not run it.
  virtual bool CarriesArray() const { return false; }
  // Whether lls and the rank analysis take the design with its columns equilibrated
  // (rank and minimum norm in |D x|, D the columns' norms) rather than in the internal
  // coordinates. True where those coordinates are the parameters' nominal scales and
  // the data decide the columns' sizes (Tolles-Lawson: its terms differ by orders of
  // magnitude from flight to flight); false for the gradiometer's models, scaled to
  // O(1) by design, whose minimum-norm member of a rank-deficient mode's solutions is
  // the one the analysis (achievable compensation, the bound) refers to.
  virtual bool EquilibratesItsDesign() const { return false; }
  // The optional recording columns the model reads in mode m (a mask of
  // model/recording.hpp's ColumnGroup), so that a command ignores the others (a 'nan'
  // in a column nobody reads is no error). Default: gref_* in the reference mode, and
  // t when the model NeedsRate().
  virtual unsigned RecordingColumns(Mode m) const;

  // Model settings (KEY=VALUE, e.g. terms=permanent,induced): one row per key, which
  // both checks a value before the model reads it and documents it (`gradcomp models`,
  // docs/models.md), as the estimators' tables do. Default: no settings.
  virtual const SettingTable& SettingsTable() const;
  std::vector<std::string> SettingKeys() const;  // the table's names, in its order
  // The model configured by `settings` (its parameters may depend on them): every key
  // checked against SettingsTable() (an unknown key with the nearest known one, the
  // type and the range), then read by the model (Configured). The result may be this
  // model itself (no settings given); it is kept alive by the pointer. Throws
  // InputError naming the model and the key.
  std::shared_ptr<const CalibrationModel> Configure(const Settings& settings) const;
  // `all` (a command's --set) split by key: the model's keys added to *model_settings,
  // the others (the estimator's) to *rest.
  void SplitSettings(const Settings& all, Settings* model_settings, Settings* rest) const;
  // The settings this model was configured with, canonical (every key, as text).
  virtual std::vector<std::pair<std::string, std::string>> SettingValues() const { return {}; }
  // Residuals affine in the parameters (Lift is the identity).
  virtual bool Affine() const = 0;
  // The model needs dB1'/dt from the recording's t column.
  virtual bool NeedsRate() const { return false; }
  // The parameters are the seed's 36 coefficients theta themselves (an affine core of
  // the coefficients): CalibrationProblem's specialised forms, its closed-form rank and
  // uncertainty, the seed's bounds (BoundsChoice) and seed eq. 18 apply to them.
  bool ParametersAreTheta() const { return CoreIsCoefficients() && Affine(); }
  // Names of the --bounds presets the model accepts besides "none".
  virtual std::vector<std::string> BoundsPresets() const { return {}; }
  // A named preset in physical units; throws InputError for an unknown name.
  virtual ParameterBounds BoundsPreset(const std::string& name) const;
  ParameterBounds DefaultBox() const;

  // Physical <-> internal coordinates. Default: x_i = p_i / scale_i, same order.
  virtual Eigen::VectorXd ToInternal(const Eigen::VectorXd& p) const;
  virtual Eigen::VectorXd FromInternal(const Eigen::VectorXd& x) const;
  ParameterBounds ToInternal(const ParameterBounds& b) const;

  // --- The affine core. ---
  // Uses the seed coefficients' sufficient statistics (z is the 36 coefficients in
  // CalibrationProblem's internal layout); otherwise the dense statistics of an affine
  // core of CoreDimension() unknowns.
  virtual bool CoreIsCoefficients() const = 0;
  virtual int CoreDimension() const { return kNumTheta; }
  // Residuals (n) of sample s at core coordinates z; jac (n x CoreDimension(),
  // row-major) if not null. Affine in z.
  virtual void CoreResiduals(const ModelProblem& p, std::size_t s, const double* z, double* r,
                             double* jac) const;
  // z = Lift(x) and dz/dx (CoreDimension() x Dimension(), column-major) if not null.
  // Default: the identity.
  virtual void Lift(const double* x, double* z, double* dzdx) const;
  // The rows of a model with its own data, from rows [first, first + count) of rec.
  // Throws InputError naming a missing column or a bad setting for this recording.
  // Default (gradiometer models): std::logic_error.
  virtual AffineRows BuildRows(const Recording& rec, std::size_t first, std::size_t count) const;

  // --- What an estimate means. ---
  // The compensation coefficients k, b (SPEC theta order) implied by the parameters.
  virtual Theta ImpliedTheta(const Eigen::VectorXd& p) const = 0;
  // Seed eq. 18 generalised: G^ of one sample, given its G_m, B1' and dB1'/dt (zero
  // when the model does not use the rate).
  virtual Mat3 Compensate(const Eigen::VectorXd& p, const Mat3& gm, const Vec3& b1_nT, const Vec3& db1dt_nT_s,
                          const Mat3& a) const;
  // A model of a scalar magnetometer (UsesGradiometer() false): the interference (nT)
  // it models on every row of rec at parameters p (unfiltered). Default: logic_error.
  virtual Eigen::VectorXd ScalarInterference(const Eigen::VectorXd& p, const Recording& rec) const;
  // What compensate appends for a model with its own data (UsesGradiometer() false) at
  // parameters p, for every row of rec; InputError naming the recording when it lacks
  // what the model compensates. Default: InputError (the gradiometer's models are
  // compensated by seed eq. 18, Compensate above).
  virtual AppendedColumns CompensationColumns(const Eigen::VectorXd& p, const Recording& rec) const;

 protected:
  // The model configured by settings already checked against SettingsTable() (at least
  // one given): what the model makes of them, including the checks that span keys.
  // Default (no settings): never called.
  virtual std::shared_ptr<const CalibrationModel> Configured(const Settings& settings) const;

 public:
  // The parameters of a simulated vehicle (the truth for tests and the harness).
  virtual Eigen::VectorXd TrueParameters(const Vehicle& v) const = 0;
  // The seed's words for one parameter direction (internal coordinates), for
  // identifiability reports. Default: the largest components by name.
  virtual std::string DescribeDirection(const Eigen::VectorXd& x) const;
};

// The models by name: coefficients (default), physical, eddy, tolles-lawson (each with
// its default settings).
const std::vector<const CalibrationModel*>& Models();
// Throws InputError listing the valid names.
const CalibrationModel& ModelByName(const std::string& name);
const CalibrationModel& CoefficientsModel();
std::string ModelNamesText();

// Time derivative of B1' (nT/s) per row: central differences, one-sided at the ends of
// each segment; a segment ends where the spacing of t exceeds 1.5 times the median
// spacing (a gap). Throws InputError (naming the recording and data row) without t,
// with fewer than 2 rows, or where t does not increase.
std::vector<Vec3> ReferenceRate(const Recording& rec);

// A model on a recording: what every estimator sees.
class ModelProblem {
 public:
  // The coefficients model on an existing problem (no copy, no second pass): the
  // problem every estimator solved before models existed. `linear` must outlive this.
  explicit ModelProblem(const CalibrationProblem& linear);
  // Any model on rows [first, first + count) of rec. Throws InputError when the model
  // does not support the mode or (NeedsRate) the recording has no usable t. A model
  // with its own data (UsesGradiometer() false) ignores grad and mode.
  // `model` and `rec` must outlive the problem.
  ModelProblem(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad, Mode mode);
  ModelProblem(const CalibrationModel& model, const Recording& rec, const Gradiometer& grad, Mode mode,
               std::size_t first, std::size_t count);
  // A model with its own data (no array, no mode); InputError for a gradiometer model.
  ModelProblem(const CalibrationModel& model, const Recording& rec);
  ModelProblem(const CalibrationModel& model, const Recording& rec, std::size_t first, std::size_t count);
  ModelProblem(const ModelProblem&) = delete;
  ModelProblem& operator=(const ModelProblem&) = delete;

  const CalibrationModel& model() const { return *model_; }
  // The data at the coefficient level (G_m, B1', y_s, C, phi~, sufficient statistics).
  // Only for gradiometer models (has_linear()); std::logic_error otherwise.
  bool has_linear() const { return linear_ != nullptr; }
  const CalibrationProblem& linear() const;
  int dimension() const { return model_->Dimension(); }
  int core_dimension() const { return model_->CoreDimension(); }
  Mode mode() const { return mode_; }  // gradiometer models only
  // The recording and the first of its rows the problem reads (sample s is row first() + s).
  const Recording& recording() const { return *rec_; }
  std::size_t first() const { return first_; }
  std::size_t samples() const { return linear_ ? linear_->samples() : rows_samples_; }
  int residuals_per_sample() const { return linear_ ? model_->SampleResidualCount(mode_) : 1; }
  // A model with its own data: its rows (std::logic_error for gradiometer models).
  const AffineRows& rows() const;
  bool affine() const { return model_->Affine(); }
  // True when this is the coefficients model (its parameters are theta).
  bool is_coefficients() const { return model_->CoreIsCoefficients() && model_->Affine(); }
  // The coefficients model without a prior: estimators may use CalibrationProblem's
  // specialised forms (QrObjective, long-double objective) and stay bit-identical.
  bool uses_linear_forms() const { return is_coefficients() && !prior_; }

  // --- A Gaussian prior (prior.hpp), in internal coordinates. ---
  // Once set, Objective, ObjectiveAndGradient, Hessian and ObjectiveBySamples include
  // (x - x0)^T Lambda (x - x0) (its gradient, 2 Lambda); the per-sample estimators add
  // PriorResiduals as one more residual block. CoreHessian, ZeroObjective and
  // DataObjective stay the data's alone. Null: no prior.
  void SetPrior(std::shared_ptr<const PriorTerm> prior) { prior_ = std::move(prior); }
  const PriorTerm* prior() const { return prior_.get(); }
  // The data's F alone (no prior term).
  double DataObjective(const double* x) const;
  // dB1'/dt of sample s (nT/s); zero when the model does not use it.
  Vec3 Rate(std::size_t s) const { return rate_.empty() ? Vec3::Zero() : rate_[s]; }

  Eigen::VectorXd ToInternal(const Eigen::VectorXd& p) const { return model_->ToInternal(p); }
  Eigen::VectorXd FromInternal(const Eigen::VectorXd& x) const { return model_->FromInternal(x); }

  // --- Objective from sufficient statistics (independent of the sample count). ---
  // With a prior: F plus the prior's term (the MAP objective).
  double Objective(const double* x) const;
  double ObjectiveAndGradient(const double* x, double* grad) const;
  // F at z = 0: the linear problem's when the residuals are the seed's, else the dense
  // statistics' own.
  double ZeroObjective() const { return linear_ && !own_residuals_ ? linear_->ZeroObjective() : syy_; }
  // Gauss-Newton Hessian (d x d) at x: exact for affine models (plus 2 Lambda with a prior).
  Eigen::MatrixXd Hessian(const double* x) const;
  // The core's constant Hessian 2 H (core_dimension^2).
  Eigen::MatrixXd CoreHessian() const;
  // The upper-triangular factor R ((core_dimension + 1)^2) of the core's augmented
  // design [J | -y] (F(z) = |J z - y|^2 = |R [z; 1]|^2, streaming_qr.hpp), accumulated
  // from the same rows as the dense statistics, for a backward-stable solve; empty
  // for the coefficients model (its statistics are Kronecker-structured, problem.hpp).
  const Eigen::MatrixXd& CoreFactor() const { return factor_; }

  // --- Per-sample path. ---
  // Residuals r (n) at internal x; jac (n x d, row-major) if not null. The data's only:
  // the prior's are PriorResiduals.
  void SampleResiduals(std::size_t s, const double* x, double* r, double* jac) const;
  // F by summing the per-sample residuals (the generic path; a check of the above),
  // plus the prior's residuals.
  double ObjectiveBySamples(const double* x) const;

 private:
  void AccumulateDense();
  double DataObjectiveAndGradient(const double* x, double* grad) const;
  void BuildOwnRows(const Recording& rec, std::size_t first, std::size_t count);
  std::unique_ptr<CalibrationProblem> owned_;
  const CalibrationProblem* linear_ = nullptr;
  // A model with its own data: its rows, their count and F(0) = |y|^2.
  std::unique_ptr<AffineRows> rows_;
  std::size_t rows_samples_ = 0;
  double syy_ = 0;
  const CalibrationModel* model_;
  const Recording* rec_ = nullptr;
  std::size_t first_ = 0;
  Mode mode_ = Mode::kConstraint;
  // The model's residuals are not the seed's of this mode (SampleResidualCount differs).
  bool own_residuals_ = false;
  std::vector<Vec3> rate_;
  // Dense core statistics: F(z) = syy + 2 z^T g + z^T H z (only when !CoreIsCoefficients).
  Eigen::MatrixXd h_;
  Eigen::VectorXd g_;
  Eigen::MatrixXd factor_;  // CoreFactor()
  std::shared_ptr<const PriorTerm> prior_;
};

}  // namespace gradcomp
