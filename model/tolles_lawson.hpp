// Tolles-Lawson compensation of a scalar magnetometer from a vector magnetometer's
// direction cosines (Tolles and Lawson 1950, "Magnetic compensation of MAD equipped
// aircraft", Airborne Instruments Laboratory report 201-1), in the formulation of
// MagNav.jl (create_TL_A, create_TL_coef, fdm, get_bpf, linreg, detrend).
//
// With the vector field B = (Bx, By, Bz) of a fluxgate, Bt = |B| and the direction
// cosines c = B / Bt, the interference on the scalar magnetometer is modelled as a
// linear combination A(t) * coef of these columns (scale S = Bt_scale, nT):
//   permanent (3):  cx, cy, cz
//   induced   (6):  cx Bx/S, cx By/S, cx Bz/S, cy By/S, cy Bz/S, cz Bz/S
//             (5):  the same without cz Bz/S;  (3): cx Bx/S, cy By/S, cz Bz/S
//   eddy      (9):  ci dBj/S for i, j in x, y, z (row-major: cx dBx, cx dBy, ..., cz dBz)
//             (8):  the same without cz dBz/S;  (3): cx dBx/S, cy dBy/S, cz dBz/S
//   fdm       (3):  dcx, dcy, dcz (the cosines' derivatives)
//   bias      (1):  1
// The induced terms are Tolles and Lawson's c_i c_j Bt (= c_i Bj). Their eddy-current
// terms are c_i dc_j Bt; MagNav.jl (the version that wrote the shipped test data,
// whose A_a this reproduces) uses c_i dBj instead, which differs by c_i c_j dBt.
// Derivatives d are MagNav's fdm: per
// sample (not per second), central differences (x[i+1] - x[i-1]) / 2 inside and
// one-sided differences at the two ends. Columns always come in the order above
// (MagNav.jl's), whatever the order of the term list.
//
// The fit (create_TL_coef): the design A and the measured scalar field are band-pass
// filtered (Butterworth, zero-phase forward-backward), `trim` samples are dropped at
// either end, and coef = (Af' Af + ridge I)^-1 Af' yf. Compensated signal:
// y - A coef (unfiltered A), or y - detrend(A coef) (MagNav's mag_1_c_d).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace gradcomp {

// Term groups, in MagNav.jl's column order.
enum class TlTerm { kPermanent, kInduced6, kInduced5, kInduced3, kEddy9, kEddy8, kEddy3, kFdm3, kBias };

// "permanent,induced,eddy" -> terms. Names (MagNav.jl's): permanent|p|permanent3|p3,
// induced|i|induced6|i6, induced5|i5, induced3|i3, eddy|e|eddy9|e9, eddy8|e8,
// eddy3|e3, fdm|f|d|fdm3|f3|d3, bias|b. Throws InputError naming an unknown or
// repeated term, or two variants of one group (induced and induced5).
std::vector<TlTerm> ParseTlTerms(const std::string& comma_list);
std::string TlTermName(TlTerm t);
// Number of design columns of a term group.
int TlTermColumns(TlTerm t);
// Names of the design columns ("cx", "cx*By", "cz*dBz", "dcx", "bias").
std::vector<std::string> TlColumnNames(const std::vector<TlTerm>& terms);

struct TlDesignOptions {
  std::vector<TlTerm> terms = {TlTerm::kPermanent, TlTerm::kInduced6, TlTerm::kEddy9};
  double bt_scale_nT = 50000.0;  // S above
};

// MagNav's fdm: per-sample central differences, one-sided at the ends (n >= 2;
// a single sample has derivative 0).
Eigen::VectorXd CentralDifference(const Eigen::VectorXd& x);

// The design matrix A (rows = samples, columns = TlColumnNames(terms)). Throws
// InputError when the vectors differ in length, a field magnitude is zero or not
// finite, or bt_scale_nT is not positive.
Eigen::MatrixXd TlDesignMatrix(const Eigen::VectorXd& bx_nT, const Eigen::VectorXd& by_nT,
                               const Eigen::VectorXd& bz_nT, const TlDesignOptions& opt = {});

// A digital Butterworth filter as second-order sections (b0 b1 b2 a1 a2, a0 = 1),
// designed from the analog prototype (poles exp(i pi (2k + n - 1) / 2n)), the
// low-pass -> band-pass (or high-pass) transform at prewarped edges
// W = 2 fs tan(pi f / fs), and the bilinear transform z = (1 + s/2fs) / (1 - s/2fs);
// the gain is 1 at the band centre (band-pass), DC (low-pass) or Nyquist (high-pass).
struct Butterworth {
  std::vector<std::array<double, 5>> sections;
  // Transfer function at z = exp(i 2 pi f / fs): |H|.
  double Magnitude(double f_hz, double fs_hz) const;
};
// low_hz <= 0: low-pass at high_hz; high_hz >= fs/2: high-pass at low_hz; both
// outside: InputError (nothing to filter). order >= 1 (a band-pass of order n has 2n poles).
Butterworth DesignButterworth(int order, double low_hz, double high_hz, double fs_hz);

// Zero-phase forward-backward filtering as MagNav.jl (DSP.jl filtfilt): odd
// extension by 6 samples per section at both ends, initial section states at the
// steady state of a step of the first (extended) sample, forward pass, backward pass.
// Throws InputError when the signal has no more samples than the extension.
Eigen::VectorXd FiltFilt(const Butterworth& f, const Eigen::VectorXd& x);

// Removes the least-squares line a + b i (MagNav's detrend).
Eigen::VectorXd DetrendLinear(const Eigen::VectorXd& y);

// Typed options of a Tolles-Lawson calibration, checked by IsValid before use.
struct TlFitOptions {
  TlDesignOptions design;
  bool filter = true;          // band-pass the design and the target before the fit
  double pass_low_hz = 0.1;    // <= 0: low-pass only
  double pass_high_hz = 0.9;   // >= fs/2: high-pass only
  int filter_order = 4;        // Butterworth order (poles of the low-pass prototype)
  int trim = 20;               // samples dropped at either end after filtering
  double fs_hz = 10.0;         // sample rate
  double ridge = 0.0;          // lambda of (A'A + lambda I)
  double condition_warn = 1e6; // warn when the (filtered) design's condition number exceeds this
  // false with a message naming the option when an option is out of range.
  bool IsValid(std::string* error) const;
};

struct TlFit {
  Eigen::VectorXd coef;          // in TlColumnNames(terms) order
  double condition_number = 0;   // sigma_max / sigma_min of the (filtered, trimmed) design
  double fit_residual_std_nT = 0;// std of yf - Af coef (the fitted rows)
  std::size_t rows_used = 0;     // rows of the fitted (trimmed) design
  std::string warning;           // non-empty when condition_number > condition_warn
};

// The rows the fit uses: design and target band-pass filtered (constant columns, the
// bias, left unfiltered as MagNav.jl's bpf_data) when opt.filter, then `trim` rows
// dropped at either end. Throws InputError for invalid options, mismatched lengths, a
// non-finite target, or fewer rows left than columns.
struct TlFilteredData {
  Eigen::MatrixXd design;
  Eigen::VectorXd scalar_nT;
};
TlFilteredData TlFilterAndTrim(const Eigen::MatrixXd& design, const Eigen::VectorXd& scalar_nT,
                               const TlFitOptions& opt);
// The warning said when condition_number exceeds opt.condition_warn (else empty).
std::string TlConditionWarning(double condition_number, const TlFitOptions& opt);

// Fits the coefficients on the samples given (create_TL_coef). Throws InputError
// for invalid options, mismatched lengths, or too few samples for the terms,
// trim and filter.
TlFit FitTollesLawson(const Eigen::VectorXd& bx_nT, const Eigen::VectorXd& by_nT,
                      const Eigen::VectorXd& bz_nT, const Eigen::VectorXd& scalar_nT,
                      const TlFitOptions& opt);
// The same from a design matrix already built (A rows = scalar_nT rows).
TlFit FitTollesLawson(const Eigen::MatrixXd& design, const Eigen::VectorXd& scalar_nT,
                      const TlFitOptions& opt);

// Modelled interference A coef and compensated signal scalar - A coef.
Eigen::VectorXd TlInterference(const Eigen::MatrixXd& design, const Eigen::VectorXd& coef);
Eigen::VectorXd TlCompensate(const Eigen::VectorXd& scalar_nT, const Eigen::MatrixXd& design,
                             const Eigen::VectorXd& coef);

// sigma_max / sigma_min (infinity when rank deficient).
double ConditionNumber(const Eigen::MatrixXd& a);

}  // namespace gradcomp
