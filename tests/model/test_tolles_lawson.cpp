// Tolles-Lawson: design matrix, derivatives, Butterworth filter and fit, checked
// against analytic truth, published filter coefficients and MagNav.jl's own output
// on its real flight data (tests/data/magnav, test_data_TL.mat).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "model/io/mat_file.hpp"
#include "model/rng.hpp"
#include "model/tolles_lawson.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;

// Product of the sections as one polynomial pair (b, a) in z^-1.
void ToTransferFunction(const Butterworth& f, std::vector<double>* b, std::vector<double>* a) {
  *b = {1.0};
  *a = {1.0};
  auto mul = [](const std::vector<double>& p, const std::array<double, 3>& q) {
    std::vector<double> r(p.size() + 2, 0.0);
    for (std::size_t i = 0; i < p.size(); ++i)
      for (std::size_t j = 0; j < 3; ++j) r[i + j] += p[i] * q[j];
    return r;
  };
  for (const auto& s : f.sections) {
    *b = mul(*b, {s[0], s[1], s[2]});
    *a = mul(*a, {1.0, s[3], s[4]});
  }
  while (b->size() > 1 && b->back() == 0.0 && a->back() == 0.0) {
    b->pop_back();
    a->pop_back();
  }
}

void ExpectPolynomial(const std::vector<double>& got, const std::vector<double>& want, double tol,
                      const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(got[i], want[i], tol) << what << " [" << i << "]";
}

// Reference coefficients of the standard (bilinear, prewarped) digital Butterworth
// design, as tabulated by SciPy's signal.butter for the same arguments.
TEST(Butterworth, BandPassOrder4MatchesPublishedCoefficients) {
  const Butterworth f = DesignButterworth(4, 0.1, 0.9, 10.0);
  EXPECT_EQ(f.sections.size(), 4u);
  std::vector<double> b, a;
  ToTransferFunction(f, &b, &a);
  ExpectPolynomial(b, {0.00223489169808233, 0, -0.00893956679232931, 0, 0.01340935018849396, 0,
                       -0.00893956679232931, 0, 0.00223489169808233},
                   1e-14, "b");
  ExpectPolynomial(a, {1.0, -6.5715072754461925, 19.030138916000173, -31.754413014587726, 33.421633988809134,
                       -22.73087042070526, 9.757330177244835, -2.4167663056152353, 0.26445481644350444},
                   1e-11, "a");
}

TEST(Butterworth, LowHighAndOddBandPassMatchPublishedCoefficients) {
  std::vector<double> b, a;
  ToTransferFunction(DesignButterworth(2, 0.0, 1.0, 10.0), &b, &a);
  ExpectPolynomial(b, {0.06745527388907192, 0.13491054777814385, 0.06745527388907192}, 1e-14, "low b");
  ExpectPolynomial(a, {1.0, -1.1429805025399011, 0.41280159809618877}, 1e-14, "low a");
  ToTransferFunction(DesignButterworth(3, 0.5, 5.0, 10.0), &b, &a);
  ExpectPolynomial(b, {0.7294407226390823, -2.188322167917247, 2.188322167917247, -0.7294407226390823}, 1e-13,
                   "high b");
  ExpectPolynomial(a, {1.0, -2.374094743709352, 1.929355669091215, -0.5320753683120918}, 1e-13, "high a");
  ToTransferFunction(DesignButterworth(3, 0.2, 2.0, 10.0), &b, &a);
  ExpectPolynomial(b, {0.07674590690231364, 0, -0.23023772070694093, 0, 0.23023772070694093, 0,
                       -0.07674590690231364},
                   1e-13, "odd band b");
  ExpectPolynomial(a, {1.0, -3.4767608600037736, 5.080184864109622, -4.231005282691018, 2.2392861745041346,
                       -0.6943733767743354, 0.0842735738496219},
                   1e-12, "odd band a");
}

// Analytic: a Butterworth response is 1/sqrt(2) at the (prewarped) band edges, zero
// at DC and Nyquist for a band-pass, and 1 at the centre.
TEST(Butterworth, ResponseAtEdgesIsHalfPower) {
  for (int order : {1, 2, 4, 5}) {
    const Butterworth f = DesignButterworth(order, 0.1, 0.9, 10.0);
    EXPECT_NEAR(f.Magnitude(0.1, 10.0), 1.0 / std::sqrt(2.0), 1e-10) << order;
    EXPECT_NEAR(f.Magnitude(0.9, 10.0), 1.0 / std::sqrt(2.0), 1e-10) << order;
    EXPECT_NEAR(f.Magnitude(0.0, 10.0), 0.0, 1e-12) << order;
    EXPECT_NEAR(f.Magnitude(5.0, 10.0), 0.0, 1e-12) << order;
    const double f0 = 10.0 / kPi * std::atan(std::sqrt(std::tan(kPi * 0.01) * std::tan(kPi * 0.09)));
    EXPECT_NEAR(f.Magnitude(f0, 10.0), 1.0, 1e-12) << order;
  }
  const Butterworth lp = DesignButterworth(3, 0.0, 1.0, 10.0);
  EXPECT_NEAR(lp.Magnitude(1.0, 10.0), 1.0 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(lp.Magnitude(0.0, 10.0), 1.0, 1e-12);
}

TEST(Butterworth, BadBandsAreRefused) {
  EXPECT_TRUE(Contains(InputErrorMessage([] { DesignButterworth(4, 0.0, 6.0, 10.0); }), "nothing to filter"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { DesignButterworth(4, 0.9, 0.1, 10.0); }), "lower edge"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { DesignButterworth(0, 0.1, 0.9, 10.0); }), "filter_order"));
}

// Forward-backward filtering: zero phase (a sinusoid in the pass band comes out
// scaled by |H|^2 and unshifted) and known values of the standard odd-extension,
// steady-state-start implementation (SciPy's sosfiltfilt with padlen 24 = DSP.jl's).
TEST(FiltFilt, ZeroPhaseAndPublishedValues) {
  const Butterworth f = DesignButterworth(4, 0.1, 0.9, 10.0);
  const int n = 2000;
  Eigen::VectorXd x(n);
  const double fr = 0.4;
  for (int i = 0; i < n; ++i) x[i] = std::sin(2 * kPi * fr * i / 10.0);
  const Eigen::VectorXd y = FiltFilt(f, x);
  const double h2 = std::pow(f.Magnitude(fr, 10.0), 2);
  for (int i = 500; i < 1500; ++i) ASSERT_NEAR(y[i], h2 * x[i], 1e-4) << i;  // a phase lag of 1e-4 rad would show

  Eigen::VectorXd v(60);
  for (int i = 0; i < 60; ++i) v[i] = std::sin(i * 0.7) + 0.01 * i * i;
  const Eigen::VectorXd w = FiltFilt(f, v);
  EXPECT_NEAR(w[0], 1.2827097960023552, 1e-10);
  EXPECT_NEAR(w[1], 1.187350441688272, 1e-10);
  EXPECT_NEAR(w[10], 0.08416463312361033, 1e-10);
  EXPECT_NEAR(w[30], -0.5428385098068311, 1e-10);
  EXPECT_NEAR(w[58], 0.43710996846367745, 1e-10);
  EXPECT_NEAR(w[59], 0.2728963222718467, 1e-10);
  EXPECT_TRUE(Contains(InputErrorMessage([&] { FiltFilt(f, v.head(24)); }), "needs more than 24"));
}

TEST(TollesLawson, CentralDifferenceIsExactForQuadraticsInsideAndOneSidedAtTheEnds) {
  Eigen::VectorXd x(6);
  for (int i = 0; i < 6; ++i) x[i] = 3.0 + 2.0 * i + 0.5 * i * i;
  const Eigen::VectorXd d = CentralDifference(x);
  for (int i = 1; i < 5; ++i) EXPECT_DOUBLE_EQ(d[i], 2.0 + 1.0 * i);  // exact derivative
  EXPECT_DOUBLE_EQ(d[0], x[1] - x[0]);
  EXPECT_DOUBLE_EQ(d[5], x[5] - x[4]);
}

TEST(TollesLawson, TermsParseInMagNavOrderAndRefuseConflicts) {
  const auto t = ParseTlTerms("bias, eddy8,p,i5");
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[0], TlTerm::kPermanent);
  EXPECT_EQ(t[1], TlTerm::kInduced5);
  EXPECT_EQ(t[2], TlTerm::kEddy8);
  EXPECT_EQ(t[3], TlTerm::kBias);
  EXPECT_EQ(TlColumnNames(t).size(), 3u + 5u + 8u + 1u);
  EXPECT_EQ(TlColumnNames(ParseTlTerms("permanent,induced,eddy")).size(), 18u);
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseTlTerms("permanent,induced,induced3"); }), "two variants"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseTlTerms("permanent,edy"); }), "unknown Tolles-Lawson term 'edy'"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { ParseTlTerms("permanent,,eddy"); }), "empty term"));
}

// Design columns from their definitions, on a random field.
TEST(TollesLawson, DesignColumnsFollowTheirDefinitions) {
  Rng rng(17);
  const int n = 30;
  Eigen::VectorXd bx(n), by(n), bz(n);
  for (int i = 0; i < n; ++i) {
    bx[i] = 2e4 + rng.Uniform(-3e3, 3e3);
    by[i] = -1e4 + rng.Uniform(-3e3, 3e3);
    bz[i] = 4e4 + rng.Uniform(-3e3, 3e3);
  }
  TlDesignOptions o;
  o.terms = ParseTlTerms("permanent,induced5,eddy3,fdm,bias");
  o.bt_scale_nT = 1000.0;
  const Eigen::MatrixXd a = TlDesignMatrix(bx, by, bz, o);
  ASSERT_EQ(a.cols(), 3 + 5 + 3 + 3 + 1);
  const int i = 7;
  const double bt = std::sqrt(bx[i] * bx[i] + by[i] * by[i] + bz[i] * bz[i]);
  const double cx = bx[i] / bt, cy = by[i] / bt, cz = bz[i] / bt;
  EXPECT_NEAR(a(i, 0), cx, 1e-15);
  EXPECT_NEAR(a(i, 2), cz, 1e-15);
  EXPECT_NEAR(a(i, 3), cx * bx[i] / 1000.0, 1e-12);
  EXPECT_NEAR(a(i, 7), cy * bz[i] / 1000.0, 1e-12);  // induced5: xx xy xz yy yz
  EXPECT_NEAR(a(i, 9), cy * (by[i + 1] - by[i - 1]) / 2.0 / 1000.0, 1e-12);
  const double cx_next = bx[i + 1] / std::sqrt(bx[i + 1] * bx[i + 1] + by[i + 1] * by[i + 1] + bz[i + 1] * bz[i + 1]);
  const double cx_prev = bx[i - 1] / std::sqrt(bx[i - 1] * bx[i - 1] + by[i - 1] * by[i - 1] + bz[i - 1] * bz[i - 1]);
  EXPECT_NEAR(a(i, 11), (cx_next - cx_prev) / 2.0, 1e-15);
  EXPECT_EQ(a(i, 14), 1.0);
}

// A synthetic interference that is exactly a combination of the design columns is
// recovered by the unfiltered fit (known optimum), and ridge shrinks it.
TEST(TollesLawson, FitRecoversKnownCoefficientsWithoutFilter) {
  Rng rng(5);
  const int n = 400;
  Eigen::VectorXd bx(n), by(n), bz(n);
  for (int i = 0; i < n; ++i) {
    const double h = 0.05 * i, p = 0.3 * std::sin(0.11 * i), r = 0.2 * std::cos(0.07 * i);
    bx[i] = 5e4 * std::cos(h) * std::cos(p) + rng.Normal();
    by[i] = 5e4 * std::sin(h) * std::cos(r) + rng.Normal();
    bz[i] = 3e4 + 1e4 * std::sin(p + r) + rng.Normal();
  }
  TlFitOptions o;
  o.filter = false;
  o.trim = 0;
  const Eigen::MatrixXd a = TlDesignMatrix(bx, by, bz, o.design);
  Eigen::VectorXd truth(18);
  for (int k = 0; k < 18; ++k) truth[k] = rng.Uniform(-20, 20);
  const Eigen::VectorXd y = a * truth;
  const TlFit fit = FitTollesLawson(bx, by, bz, y, o);
  EXPECT_LT(test::RelErr(fit.coef, truth), 1e-6) << "cond " << fit.condition_number;
  EXPECT_EQ(fit.rows_used, std::size_t(n));
  EXPECT_LT(TlCompensate(y, a, fit.coef).cwiseAbs().maxCoeff(), 1e-6);
  o.ridge = 1e3;
  const TlFit shrunk = FitTollesLawson(bx, by, bz, y, o);
  EXPECT_LT(shrunk.coef.norm(), fit.coef.norm());
}

TEST(TollesLawson, OneHeadingSegmentWarnsWithTheConditionNumber) {
  const int n = 300;
  Eigen::VectorXd bx(n), by(n), bz(n), y(n);
  for (int i = 0; i < n; ++i) {  // straight and level: the field barely changes direction
    bx[i] = 2e4 + 1e-3 * std::sin(0.3 * i);
    by[i] = 1e4 + 1e-3 * std::cos(0.2 * i);
    bz[i] = 4e4;
    y[i] = 5e4 + std::sin(0.1 * i);
  }
  TlFitOptions o;
  const TlFit fit = FitTollesLawson(bx, by, bz, y, o);
  EXPECT_GT(fit.condition_number, 1e6);
  EXPECT_TRUE(Contains(fit.warning, "condition number")) << fit.warning;
}

TEST(TollesLawson, BadOptionsAndInputsAreRefused) {
  TlFitOptions o;
  std::string err;
  o.ridge = -1;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_TRUE(Contains(err, "ridge"));
  o = {};
  o.pass_low_hz = 0.0;
  o.pass_high_hz = 6.0;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_TRUE(Contains(err, "band_hz=none"));
  Eigen::VectorXd b = Eigen::VectorXd::Constant(50, 1.0), z = Eigen::VectorXd::Zero(50);
  EXPECT_TRUE(Contains(InputErrorMessage([&] { TlDesignMatrix(z, z, z); }), "magnitude"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] { TlDesignMatrix(b, b, b.head(10)); }), "samples"));
  o = {};
  EXPECT_TRUE(Contains(InputErrorMessage([&] { FitTollesLawson(b, b * 2, b * 3, b, o); }), "rows for 18"));
}

// ---- MagNav.jl's own check, on its own real flight data --------------------------------

std::string DataFile(const char* name) { return std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/" + name; }

Eigen::VectorXd Column(const ColumnTable& t, const std::string& name) {
  const auto c = t.Find(name);
  if (!c) throw std::runtime_error("no column " + name);
  return Eigen::Map<const Eigen::VectorXd>(t.columns[*c].data(), static_cast<Eigen::Index>(t.columns[*c].size()));
}

double SampleStd(const Eigen::VectorXd& v) {
  return std::sqrt((v.array() - v.mean()).square().sum() / double(v.size() - 1));
}

TEST(TollesLawsonMagNav, DesignMatrixAndCompensationMatchThePeerOnRealFlightData) {
  const ColumnTable d = ReadMatFile(DataFile("test_data_TL.mat"));
  const ColumnTable p = ReadMatFile(DataFile("test_data_params.mat"));
  const Eigen::VectorXd bx = Column(d, "TL_data.flux_a_x"), by = Column(d, "TL_data.flux_a_y"),
                        bz = Column(d, "TL_data.flux_a_z"), uc = Column(d, "TL_data.mag_1_uc");
  ASSERT_EQ(bx.size(), 1000);
  TlFitOptions o;
  o.fs_hz = d.scalars.at("TL_data.fs");
  o.pass_low_hz = p.scalars.at("params.TL.pass1");
  o.pass_high_hz = p.scalars.at("params.TL.pass2");
  o.trim = static_cast<int>(std::lround(p.scalars.at("params.TL.trim")));
  o.ridge = p.scalars.at("params.TL.lambda");
  o.design.bt_scale_nT = p.scalars.at("params.TL.Bt_scale");
  EXPECT_NEAR(o.fs_hz, 10.0, 1e-6);  // stored as 9.9999999994
  EXPECT_EQ(o.trim, 20);
  EXPECT_EQ(o.design.bt_scale_nT, 50000.0);

  const auto& aa = d.matrices.at("TL_data.A_a");
  ASSERT_EQ(aa.rows, 1000u);
  ASSERT_EQ(aa.cols, 18u);
  const Eigen::MatrixXd peer = Eigen::Map<const Eigen::MatrixXd>(aa.data.data(), 1000, 18);
  const Eigen::MatrixXd a = TlDesignMatrix(bx, by, bz, o.design);
  // Relative difference per entry, against the column's scale (MagNav's isapprox is
  // the norm-wise version of this).
  double max_rel = 0.0;
  for (Eigen::Index c = 0; c < 18; ++c) {
    const double scale = peer.col(c).cwiseAbs().maxCoeff();
    max_rel = std::max(max_rel, (a.col(c) - peer.col(c)).cwiseAbs().maxCoeff() / scale);
  }
  EXPECT_LT(max_rel, 1e-8);
  EXPECT_LT((a - peer).norm() / peer.norm(), 1e-8);

  const TlFit fit = FitTollesLawson(a, uc, o);
  const Eigen::VectorXd c1 = TlCompensate(uc, a, fit.coef);
  const Eigen::VectorXd c1d = uc - DetrendLinear(TlInterference(a, fit.coef));
  const double std_c = SampleStd(c1 - Column(d, "TL_data.mag_1_c"));
  const double std_cd = SampleStd(c1d - Column(d, "TL_data.mag_1_c_d"));
  EXPECT_LT(std_c, 0.1);
  EXPECT_LT(std_cd, 0.1);
  // The peer's compensation itself (mag_1_comp = A_a TL_a_1) is reproduced from its
  // coefficients: checks the column order of the design.
  const Eigen::VectorXd peer_coef = Column(d, "TL_data.TL_a_1");
  EXPECT_LT((TlInterference(a, peer_coef) - Column(d, "TL_data.mag_1_comp")).cwiseAbs().maxCoeff(), 1e-8);

  // Reported, not asserted: the coefficients are ill-determined on this segment.
  const double coef_rel = (fit.coef - peer_coef).norm() / peer_coef.norm();
  std::printf("MagNav check: max relative A_a difference %.3g (norm-wise %.3g); std(mag_1_c diff) %.4f nT, "
              "std(mag_1_c_d diff) %.4f nT; coefficients differ from TL_a_1 by %.1f %% (norm-wise), "
              "max |diff| %.3g; condition number of the filtered design %.4g, rows used %zu\n",
              max_rel, (a - peer).norm() / peer.norm(), std_c, std_cd, 100 * coef_rel,
              (fit.coef - peer_coef).cwiseAbs().maxCoeff(), fit.condition_number, fit.rows_used);
  EXPECT_TRUE(fit.warning.empty()) << fit.warning;
}

}  // namespace
}  // namespace gradcomp
