// The tolles-lawson model on the model interface: its rows and dense statistics
// against the Tolles-Lawson core (model/tolles_lawson.hpp, an independent QR solve),
// known coefficients of a synthetic recording, MagNav.jl's own compensation of its real
// flight data through lls with the peer's ridge, settings and bad input.
#include <gtest/gtest.h>

#include <Eigen/QR>

#include <cmath>
#include <cstdio>
#include <fmt/format.h>

#include "estimators/lls.hpp"
#include "estimators/model_uncertainty.hpp"
#include "estimators/registry.hpp"
#include "estimators/tolles_lawson_model.hpp"
#include "model/io/mat_file.hpp"
#include "test_support.hpp"
#include "tl_fixture.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::shared_ptr<const CalibrationModel> Tl(std::initializer_list<std::pair<const char*, const char*>> kv) {
  Settings s;
  for (const auto& [k, v] : kv) s.Set(k, v);
  return TollesLawsonModel().Configure(s);
}

// The model of the synthetic recording: the classic 16 terms.
const CalibrationModel& Tl16() {
  static const auto m = Tl({{"terms", test::kTlTerms}});
  return *m;
}

// The core's fit options of a configured model at 10 Hz.
TlFitOptions CoreOptions(const CalibrationModel& m) {
  return static_cast<const TollesLawsonModelImpl&>(m).FitOptions(10.0);
}

// Sensor 1 and f of a recording as vectors.
struct Columns {
  Eigen::VectorXd bx, by, bz, f;
  explicit Columns(const Recording& r) : bx(Eigen::Index(r.rows)), by(bx.size()), bz(bx.size()), f(bx.size()) {
    for (Eigen::Index i = 0; i < bx.size(); ++i) {
      const Vec3 b = r.B(std::size_t(i), 0);
      bx[i] = b.x(), by[i] = b.y(), bz[i] = b.z(), f[i] = r.f_nT[std::size_t(i)];
    }
  }
};

EstimatorSummary SolveTlLls(const ModelProblem& p, double ridge = 0) {
  EstimatorOptions o;
  o.bounds = Bounds::None();
  if (ridge > 0) o.settings.Set("ridge", fmt::format("{}", ridge));
  return DefaultRegistry().Create("lls")->Solve(p, o);
}

TEST(TollesLawsonModel, IsRegisteredWithMagNavsColumnsAndNoGradiometer) {
  const CalibrationModel& m = ModelByName("tolles-lawson");
  EXPECT_EQ(&m, &TollesLawsonModel());
  EXPECT_FALSE(m.UsesGradiometer());
  EXPECT_EQ(m.SensorsNeeded(), 1);
  ASSERT_EQ(m.Dimension(), 18);
  const auto names = TlColumnNames(ParseTlTerms("permanent,induced,eddy"));
  for (int i = 0; i < 18; ++i) EXPECT_EQ(m.Parameters()[std::size_t(i)].name, names[std::size_t(i)]);
  EXPECT_EQ(m.Parameters()[0].name, "cx");
  EXPECT_EQ(m.Parameters()[17].name, "cz*dBz");
  EXPECT_TRUE(m.ImpliedTheta(Eigen::VectorXd::Ones(18)).isZero());
}

// Noise-free synthetic data: the filtered rows are linear in the design, so the
// least-squares optimum is the truth; the dense statistics equal the sum of the
// per-sample residuals; the Jacobian is the negative (scaled) design.
TEST(TollesLawsonModel, RecoversKnownCoefficientsAndItsStatisticsAreTheRows) {
  const test::TlDataset d = test::MakeTlDataset(600);
  const ModelProblem p(Tl16(), d.rec);
  EXPECT_EQ(p.samples(), 560u);  // 600 less 2 x trim 20
  EXPECT_EQ(p.residuals_per_sample(), 1);
  EXPECT_FALSE(p.has_linear());
  EXPECT_GT(p.rows().condition_number, 1.0);
  EXPECT_LT(p.rows().condition_number, 1e6);
  EXPECT_TRUE(p.rows().warning.empty()) << p.rows().warning;
  const EstimatorSummary s = SolveTlLls(p);
  ASSERT_EQ(s.status, SolveStatus::kConverged) << s.BriefReport();
  EXPECT_LT(test::RelErr(s.parameters, d.truth), 1e-7) << s.parameters.transpose();
  EXPECT_LT(s.objective, 1e-12 * p.ZeroObjective());

  Rng rng(3);
  const int dim = p.dimension();
  ASSERT_EQ(dim, 16);
  Eigen::VectorXd x(dim);
  for (int i = 0; i < dim; ++i) x[i] = rng.Uniform(-2, 2);
  EXPECT_NEAR(p.Objective(x.data()), p.ObjectiveBySamples(x.data()), 1e-9 * p.ObjectiveBySamples(x.data()));
  // Gradient by central differences.
  Eigen::VectorXd g(dim);
  p.ObjectiveAndGradient(x.data(), g.data());
  for (int k = 0; k < dim; ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp[k] += 1e-4, xm[k] -= 1e-4;
    EXPECT_NEAR(g[k], (p.Objective(xp.data()) - p.Objective(xm.data())) / 2e-4, 1e-6 * g.norm()) << k;
  }
  // Residual of one row against the core's filtered design, in physical units.
  const TlFitOptions fo = CoreOptions(Tl16());
  const Columns col(d.rec);
  const TlFilteredData fd = TlFilterAndTrim(TlDesignMatrix(col.bx, col.by, col.bz, fo.design), col.f, fo);
  const Eigen::VectorXd c = p.FromInternal(x);
  double r = 0;
  RowMatrix jac(1, dim);
  p.SampleResiduals(100, x.data(), &r, jac.data());
  EXPECT_NEAR(r, fd.scalar_nT[100] - fd.design.row(100).dot(c), 1e-9 * std::abs(fd.scalar_nT[100]) + 1e-9);
  for (int k = 0; k < dim; ++k)
    EXPECT_NEAR(jac(0, k), -fd.design(100, k) * Tl16().Parameters()[std::size_t(k)].scale, 1e-12);
  EXPECT_NEAR(p.rows().condition_number, ConditionNumber(fd.design), 1e-9 * p.rows().condition_number);
  // Identifiability and the CRLB work without a mode (white noise on the one residual).
  const ModelIdentifiability id = AnalyzeModelIdentifiability(p, x);
  EXPECT_EQ(id.rank, 16);
  const ModelCramerRao crb = ModelCramerRaoBound(p, x, 0.1);
  EXPECT_NEAR(crb.fisher_internal.trace(), 0.5 * p.CoreHessian().trace(), 1e-9 * crb.fisher_internal.trace());
}

// Ridge: lls minimises F + lambda |coef|^2, the normal equations (A'A + lambda I) coef =
// A'y of MagNav.jl's linreg; the core solves the same by QR of the augmented system.
TEST(TollesLawsonModel, RidgeIsMagNavsLambdaOnTheCoefficientsInNanotesla) {
  const test::TlDataset d = test::MakeTlDataset(600, 0.5, 9);
  const ModelProblem p(Tl16(), d.rec);
  const Columns col(d.rec);
  TlFitOptions fo = CoreOptions(Tl16());
  for (double lambda : {0.0, 1e-4, 1e-2}) {
    fo.ridge = lambda;
    const TlFit core = FitTollesLawson(col.bx, col.by, col.bz, col.f, fo);
    const EstimatorSummary s = SolveTlLls(p, lambda);
    EXPECT_LT(test::RelErr(s.parameters, core.coef), 1e-7) << "lambda " << lambda;
    EXPECT_NEAR(p.rows().condition_number, core.condition_number, 1e-9 * core.condition_number);
    if (lambda > 0) {
      EXPECT_LT(s.parameters.norm(), SolveTlLls(p).parameters.norm());
    }
  }
}

std::string DataFile(const char* name) { return std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/" + name; }

// MagNav.jl's check on its real flight data, through the model: lls with the peer's
// lambda, then the compensation of the whole segment with the unfiltered design.
// MagNav.jl's real test flight (test_data_TL.mat): fluxgate A and the uncompensated
// scalar magnetometer, 1000 rows.
Recording MagNavTlRecording(const ColumnTable& d) {
  auto col = [&](const char* n) { return d.columns[*d.Find(n)]; };
  Recording rec;
  rec.source = "test_data_TL.mat";
  rec.rows = 1000;
  rec.sensors = 1;
  rec.has_t = rec.has_f = true;
  rec.b_nT.assign(12 * 1000, 0.0);
  const double fs = d.scalars.at("TL_data.fs");
  for (std::size_t i = 0; i < 1000; ++i) {
    rec.b_nT[12 * i] = col("TL_data.flux_a_x")[i];
    rec.b_nT[12 * i + 1] = col("TL_data.flux_a_y")[i];
    rec.b_nT[12 * i + 2] = col("TL_data.flux_a_z")[i];
    rec.f_nT.push_back(col("TL_data.mag_1_uc")[i]);
    rec.t_s.push_back(static_cast<double>(i) / fs);
  }
  return rec;
}

TEST(TollesLawsonModel, ReproducesMagNavsCompensationOnRealFlightData) {
  const ColumnTable d = ReadMatFile(DataFile("test_data_TL.mat"));
  const ColumnTable prm = ReadMatFile(DataFile("test_data_params.mat"));
  auto col = [&](const char* n) {
    const auto& v = d.columns[*d.Find(n)];
    return Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
  };
  const Recording rec = MagNavTlRecording(d);
  const auto model = Tl({{"band_hz", fmt::format("{},{}", prm.scalars.at("params.TL.pass1"),
                                                 prm.scalars.at("params.TL.pass2"))
                                         .c_str()},
                         {"trim", fmt::format("{}", std::lround(prm.scalars.at("params.TL.trim"))).c_str()},
                         {"bt_scale_nT", fmt::format("{}", prm.scalars.at("params.TL.Bt_scale")).c_str()}});
  const ModelProblem p(*model, rec);
  const EstimatorSummary s = SolveTlLls(p, prm.scalars.at("params.TL.lambda"));
  ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
  const Eigen::VectorXd fc = col("TL_data.mag_1_uc") - model->ScalarInterference(s.parameters, rec);
  const Eigen::VectorXd diff = fc - col("TL_data.mag_1_c");
  const double sd = std::sqrt((diff.array() - diff.mean()).square().sum() / 999.0);
  EXPECT_LT(sd, 0.1);
  // The default box holds the least-squares solution with a wide margin (without ridge,
  // the largest coefficients: about ten times smaller than the box).
  const EstimatorSummary plain = SolveTlLls(p);
  const ParameterBounds box = model->DefaultBox();
  for (int i = 0; i < 18; ++i) EXPECT_LT(std::abs(plain.parameters[i]), 0.2 * box.upper[i]) << i;
  std::printf("tolles-lawson on MagNav's segment: std(f_c - mag_1_c) %.4f nT, condition number %.4g, "
              "max |coef| %.3g nT (lambda %g), %.3g nT (lambda 0)\n",
              sd, p.rows().condition_number, s.parameters.cwiseAbs().maxCoeff(),
              prm.scalars.at("params.TL.lambda"), plain.parameters.cwiseAbs().maxCoeff());
}

// lls is exact on real data, unfiltered (the design's condition number about 1e5):
// MagNav.jl's 18 terms reach the least-squares optimum of an independent solve, a
// complete orthogonal decomposition of the rows themselves (in long double), with full
// rank, where the normal equations would square the condition number.
TEST(TollesLawsonModel, LlsIsTheLeastSquaresOptimumOnUnfilteredRealData) {
  const Recording rec = MagNavTlRecording(ReadMatFile(DataFile("test_data_TL.mat")));
  const auto model = Tl({{"band_hz", "none"}});
  const ModelProblem p(*model, rec);
  const AffineRows& rows = p.rows();
  EXPECT_GT(rows.condition_number, 1e4);
  using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using VectorL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  const MatrixL a = rows.a.cast<long double>();
  const VectorL y = rows.y.cast<long double>();
  Eigen::CompleteOrthogonalDecomposition<MatrixL> cod;
  cod.setThreshold(1e-15L);
  cod.compute(a);
  ASSERT_EQ(cod.rank(), 18);
  const VectorL x = cod.solve(y);
  const long double f_opt = (y - a * x).squaredNorm();
  const EstimatorSummary s = SolveTlLls(p);
  ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
  EXPECT_EQ(s.rank, 18) << s.message;
  const Eigen::VectorXd z = p.ToInternal(s.parameters);
  const long double f = (y - a * z.cast<long double>()).squaredNorm();
  EXPECT_LE(std::fabs(static_cast<double>(f / f_opt - 1.0L)), 1e-12) << s.message;
  const double dx = static_cast<double>((z.cast<long double>() - x).norm() / x.norm());
  EXPECT_LT(dx, 1e-8) << s.message;
  // The objective the estimators see (from the factor, without |y|^2's cancellation)
  // and the rank the calibration reports (decided as lls decides it).
  EXPECT_LE(std::fabs(p.Objective(z.data()) / static_cast<double>(f_opt) - 1.0), 1e-12);
  EXPECT_EQ(AnalyzeModelIdentifiability(p, z).rank, 18);
  std::printf("unfiltered: condition number %.3g, F %.10Lg (optimum %.10Lg), relative coefficient error %.2g\n",
              rows.condition_number, f, f_opt, dx);
}

// Physics of the design: in a uniform field the 18 default terms are degenerate
// (sum_i c_i B_i = |B| is constant and filtered away; sum_i c_i dB_i = 0), which the
// condition number and its warning say; the classic 16 terms are not.
TEST(TollesLawsonModel, UniformFieldMakesTheEighteenTermsDegenerate) {
  const test::TlDataset d = test::MakeTlDataset(400);
  const ModelProblem p18(TollesLawsonModel(), d.rec), p16(Tl16(), d.rec);
  EXPECT_GT(p18.rows().condition_number, 1e10);
  EXPECT_TRUE(Contains(p18.rows().warning, "condition number")) << p18.rows().warning;
  EXPECT_LT(p16.rows().condition_number, 1e4);
  EXPECT_TRUE(p16.rows().warning.empty());
}

TEST(TollesLawsonModel, OneHeadingSegmentWarnsWithTheConditionNumber) {
  test::TlDataset d = test::MakeTlDataset(400);
  // Straight and level: the field barely changes direction.
  for (std::size_t s = 0; s < d.rec.rows; ++s) {
    double* b = d.rec.b_nT.data() + 12 * s;
    b[0] = 2e4 + 1e-3 * std::sin(0.3 * double(s));
    b[1] = 1e4 + 1e-3 * std::cos(0.2 * double(s));
    b[2] = 4e4;
  }
  const ModelProblem p(Tl16(), d.rec);
  EXPECT_GT(p.rows().condition_number, 1e6);
  EXPECT_TRUE(Contains(p.rows().warning, "condition number")) << p.rows().warning;
  EXPECT_TRUE(Contains(p.rows().warning, fmt::format("{:.3g}", p.rows().condition_number))) << p.rows().warning;
}

TEST(TollesLawsonModel, SettingsConfigureTheTermsAndRoundTrip) {
  const auto m = Tl({{"terms", "bias,permanent,induced3"}, {"band_hz", "none"}, {"bt_scale_nT", "60000"}});
  ASSERT_EQ(m->Dimension(), 7);
  EXPECT_EQ(m->Parameters()[3].name, "cx*Bx");
  EXPECT_EQ(m->Parameters()[6].name, "bias");
  EXPECT_EQ(m->Parameters()[6].box_upper, 2 * 60000.0);  // unfiltered: the bias carries the earth's field
  EXPECT_EQ(&*TollesLawsonModel().Configure(Settings()), &TollesLawsonModel());
  Settings again;
  for (const auto& [k, v] : m->SettingValues()) again.Set(k, v);
  const auto m2 = TollesLawsonModel().Configure(again);
  EXPECT_EQ(m2->SettingValues(), m->SettingValues());
  EXPECT_EQ(m2->Dimension(), 7);
  // Unfiltered: the fit recovers the interference plus the earth's constant field,
  // which the induced diagonal carries (sum_i c_i B_i / S = |B| / S = 1 here); the
  // six induced terms hold it, eddy8 avoids sum_i c_i dB_i = 0.
  const test::TlDataset d = test::MakeTlDataset(300);
  const auto full = Tl({{"terms", "permanent,induced,eddy8"}, {"band_hz", "none"}});
  const ModelProblem p(*full, d.rec);
  EXPECT_EQ(p.samples(), 300u);  // no filter, no trim
  Eigen::VectorXd expected(17);
  expected << d.truth.head(8), 0.0, d.truth.tail(8);  // cz*Bz not in the data
  for (int i : {3, 6, 8}) expected[i] += 50000.0;     // cx*Bx, cy*By, cz*Bz
  const EstimatorSummary s = SolveTlLls(p);
  EXPECT_LT(test::RelErr(s.parameters, expected), 1e-8) << s.parameters.transpose();
}

TEST(TollesLawsonModel, BadSettingsAndRecordingsAreRefusedNamingTheKey) {
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"terms", "permanent,edy"}}); }), "'edy'"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"filter_order", "0"}}); }), "filter_order"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"trim", "-1"}}); }), "trim"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"band_hz", "0.9,0.1"}}); }), "band_hz"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"band_hz", "fast"}}); }), "band_hz"));
  EXPECT_TRUE(Contains(InputErrorMessage([] { Tl({{"bt_scale_nT", "-5"}}); }), "bt_scale_nT"));
  const std::string unknown = InputErrorMessage([] { Tl({{"ridge", "1"}}); });
  EXPECT_TRUE(Contains(unknown, "unknown setting 'ridge'")) << unknown;
  EXPECT_TRUE(Contains(unknown, "terms, bt_scale_nT, band_hz, filter_order, trim")) << unknown;

  const test::TlDataset d = test::MakeTlDataset(300);
  // Band beyond the Nyquist frequency of 10 Hz sampling.
  const auto wide = Tl({{"band_hz", "0.1,6"}});
  const std::string band = InputErrorMessage([&] { ModelProblem p(*wide, d.rec); });
  EXPECT_TRUE(Contains(band, "band_hz")) << band;
  EXPECT_TRUE(Contains(band, "5 Hz")) << band;
  Recording no_f = d.rec;
  no_f.has_f = false;
  no_f.f_nT.clear();
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ModelProblem p(TollesLawsonModel(), no_f); }), "f_nT"));
  Recording no_t = d.rec;
  no_t.has_t = false;
  no_t.t_s.clear();
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ModelProblem p(TollesLawsonModel(), no_t); }), "band_hz=none"));
  const auto unfiltered = Tl({{"band_hz", "none"}});
  EXPECT_EQ(ModelProblem(*unfiltered, no_t).samples(), 300u);
  Recording gap = d.rec;
  gap.t_s[150] += 0.05;
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ModelProblem p(TollesLawsonModel(), gap); }), "evenly"));
  // Too few rows for the trim and the terms.
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ModelProblem p(TollesLawsonModel(), d.rec, 0, 50); }), "rows for 18"))
      << InputErrorMessage([&] { ModelProblem p(TollesLawsonModel(), d.rec, 0, 50); });
  // A gradiometer model cannot be built without an array.
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ModelProblem p(CoefficientsModel(), d.rec); }), "array"));
}

}  // namespace
}  // namespace gradcomp
