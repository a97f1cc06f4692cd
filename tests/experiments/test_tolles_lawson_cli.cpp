// gradcomp calibrate --model tolles-lawson and compensate on the shipped real flight
// data (MagNav.jl's test_data_TL.mat, settings from its test_data_params.mat): the
// compensated signal reproduces the peer's mag_1_c; bad input exits 2 naming the key.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <string>

#include "cli_support.hpp"
#include "experiments/results/coefficients_io.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/mat_file.hpp"
#include "model/recording.hpp"
#include "test_support.hpp"
#include "model/tolles_lawson.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::Quote;
using test::RunCli;
using test::TempDir;


class TollesLawsonCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto r = RunCli(dir_.path().string(),
                          "import " + Quote(test::MagNavData("test_data_TL.mat")) + " --map magnav-tl --out rec.csv");
    ASSERT_EQ(r.status, 0) << r.err;
  }
  std::string Path() const { return dir_.path().string(); }
  TempDir dir_;
};

TEST_F(TollesLawsonCli, CalibrateAndCompensateReproduceMagNavsCompensation) {
  const ColumnTable prm = ReadMatFile(test::MagNavData("test_data_params.mat"));
  const std::string model_sets =
      fmt::format("--set band_hz={},{} --set trim={} --set bt_scale_nT={}", prm.scalars.at("params.TL.pass1"),
                  prm.scalars.at("params.TL.pass2"), std::lround(prm.scalars.at("params.TL.trim")),
                  prm.scalars.at("params.TL.Bt_scale"));
  // ridge is lls's setting, not the model's.
  const std::string sets = model_sets + fmt::format(" --set ridge={}", prm.scalars.at("params.TL.lambda"));
  std::string out;
  auto r = test::RunCliBoth(Path(), "calibrate rec.csv --model tolles-lawson --estimator lls " + sets + " --out c.json",
                            &out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(Contains(out, "condition number")) << out;
  const CoefficientsFile c = ReadCoefficients(dir_.File("c.json"));
  EXPECT_EQ(c.model, "tolles-lawson");
  ASSERT_EQ(c.parameters.size(), 18);
  ASSERT_TRUE(c.has_condition_number);
  EXPECT_GT(c.condition_number, 1e3);  // 5875 on this segment
  EXPECT_LT(c.condition_number, 1e6);
  EXPECT_EQ(c.rows_fitted, 960);
  const std::string json = test::ReadFile(dir_.File("c.json"));
  EXPECT_TRUE(Contains(json, "\"terms\": \"permanent,induced,eddy\"")) << json.substr(0, 400);
  EXPECT_FALSE(Contains(json, "positions_m"));  // no gradiometer
  // The parameter names in MagNav.jl's column order.
  EXPECT_LT(json.find("\"cx\",\n"), json.find("\"cx*Bx\",\n"));
  EXPECT_LT(json.find("\"cz*Bz\",\n"), json.find("\"cx*dBx\",\n"));

  // analyze names the design's condition number as calibrate does: one number.
  std::string analysis;
  ASSERT_EQ(RunCli(Path(), "analyze rec.csv --model tolles-lawson " + model_sets, &analysis).status, 0);
  EXPECT_TRUE(Contains(analysis, fmt::format("condition number of the design {:.4g} (", c.condition_number)))
      << analysis;
  EXPECT_TRUE(Contains(out, fmt::format("condition number of the design {:.4g} (", c.condition_number))) << out;
  std::string said;
  r = RunCli(Path(), "compensate rec.csv --coeffs c.json --out comp.csv", &said);
  ASSERT_EQ(r.status, 0) << r.err;
  const ColumnTable t = ReadCsvTable(dir_.File("comp.csv"));
  const ColumnTable peer = ReadMatFile(test::MagNavData("test_data_TL.mat"));
  const auto& mag_1_c = peer.columns[*peer.Find("TL_data.mag_1_c")];
  const auto& fc = t.columns[*t.Find("f_c_nT")];
  const auto& ftl = t.columns[*t.Find("f_tl_nT")];
  const auto& f = t.columns[*t.Find("f_nT")];
  ASSERT_EQ(fc.size(), 1000u);
  double mean = 0, sq = 0;
  for (std::size_t i = 0; i < 1000; ++i) {
    EXPECT_NEAR(fc[i], f[i] - ftl[i], 1e-9 * std::abs(f[i]));
    mean += fc[i] - mag_1_c[i];
  }
  mean /= 1000;
  for (std::size_t i = 0; i < 1000; ++i) sq += std::pow(fc[i] - mag_1_c[i] - mean, 2);
  EXPECT_LT(std::sqrt(sq / 999), 0.1);
  // The figures of merit compensate prints, against the columns it wrote: the sample
  // std of f_nT and f_c_nT, and in the calibration's band (the peer's pass band at
  // 10 Hz, its trim) their ratio.
  const auto std_of = [](const Eigen::VectorXd& x) {
    return std::sqrt((x.array() - x.mean()).square().sum() / static_cast<double>(x.size() - 1));
  };
  const Eigen::VectorXd fv = Eigen::Map<const Eigen::VectorXd>(f.data(), 1000);
  const Eigen::VectorXd fcv = Eigen::Map<const Eigen::VectorXd>(fc.data(), 1000);
  EXPECT_TRUE(Contains(said, fmt::format("std of f_nT over 1000 rows: {:.4g} nT before, {:.4g} nT after", std_of(fv),
                                         std_of(fcv))))
      << said;
  const Butterworth bpf =
      DesignButterworth(4, prm.scalars.at("params.TL.pass1"), prm.scalars.at("params.TL.pass2"), 10.0);
  const auto trim = static_cast<Eigen::Index>(std::lround(prm.scalars.at("params.TL.trim")));
  const Eigen::VectorXd fb = FiltFilt(bpf, fv).segment(trim, 1000 - 2 * trim);
  const Eigen::VectorXd fcb = FiltFilt(bpf, fcv).segment(trim, 1000 - 2 * trim);
  EXPECT_TRUE(Contains(said, fmt::format("improvement ratio {:.4g} (in band)", std_of(fb) / std_of(fcb)))) << said;
  EXPECT_GT(std_of(fb) / std_of(fcb), 1.0);  // the compensation reduces the in-band variation
  // Once more: compensate refuses to write its columns twice.
  r = RunCli(Path(), "compensate comp.csv --coeffs c.json --out comp2.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "f_tl_nT")) << r.err;
}

// The coefficients file carries the coefficients' covariance. Without a filter
// (band_hz=none, the rows independent) it is the least-squares covariance
// sigma^2 (A^T A)^-1 of the design A of every row, sigma^2 = |f - A c|^2 / (rows - 18):
// computed here from the recording's columns by a QR of A; with the default band-pass
// filter it is present and says that it takes the rows for independent.
TEST_F(TollesLawsonCli, TheCoefficientsFileCarriesTheLeastSquaresCovariance) {
  ASSERT_EQ(RunCli(Path(), "calibrate rec.csv --model tolles-lawson --estimator lls --set band_hz=none --out n.json")
                .status,
            0);
  const CoefficientsFile c = ReadCoefficients(dir_.File("n.json"));
  ASSERT_TRUE(c.has_uncertainty);
  const ColumnTable t = ReadCsvTable(dir_.File("rec.csv"));
  const auto column = [&](const std::string& name) {
    const auto it = std::find(t.names.begin(), t.names.end(), name);
    EXPECT_NE(it, t.names.end()) << name;
    const std::vector<double>& v = t.columns[static_cast<std::size_t>(it - t.names.begin())];
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())));
  };
  const Eigen::MatrixXd a = TlDesignMatrix(column("b1x"), column("b1y"), column("b1z"));
  ASSERT_EQ(a.cols(), 18);
  const Eigen::VectorXd r = column("f_nT") - a * c.parameters;
  const double sigma2 = r.squaredNorm() / static_cast<double>(a.rows() - 18);
  EXPECT_NEAR(c.sigma_nT * c.sigma_nT, sigma2, 1e-6 * sigma2);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  // The coefficients are the least-squares solution itself (condition number 1.7e5).
  const Eigen::VectorXd ls = qr.solve(column("f_nT"));
  EXPECT_LT((c.parameters - ls).norm(), 1e-8 * ls.norm());
  const Eigen::MatrixXd rinv =
      Eigen::MatrixXd(qr.matrixQR().topRows(18).triangularView<Eigen::Upper>()).inverse();
  const Eigen::MatrixXd want = sigma2 * rinv * rinv.transpose();
  ASSERT_EQ(c.parameter_covariance.rows(), 18);
  EXPECT_LT((c.parameter_covariance - want).norm(), 1e-4 * want.norm());
  // With the filter: present, and what it assumes said.
  ASSERT_EQ(RunCli(Path(), "calibrate rec.csv --model tolles-lawson --estimator lls --out f.json").status, 0);
  const CoefficientsFile f = ReadCoefficients(dir_.File("f.json"));
  ASSERT_TRUE(f.has_uncertainty);
  EXPECT_TRUE(Contains(f.sigma_source, "taken as independent")) << f.sigma_source;
  EXPECT_GT(f.parameter_covariance.diagonal().minCoeff(), 0.0);
}

TEST_F(TollesLawsonCli, BadInputExitsTwoNamingTheKeyOrColumn) {
  struct Case {
    std::string args, expected;
  };
  for (const Case& c : std::vector<Case>{
           {"calibrate rec.csv --model tolles-lawson --estimator lls --set terms=permanent,edy --out c.json", "edy"},
           {"calibrate rec.csv --model tolles-lawson --estimator lls --set band_hz=0.1,7 --out c.json", "band_hz"},
           {"calibrate rec.csv --model tolles-lawson --estimator lls --set ridge=-1 --out c.json", "ridge"},
           {"calibrate rec.csv --model tolles-lawson --estimator lls --set colour=red --out c.json", "terms"},
           {"calibrate rec.csv --estimator lls --out c.json", "--array"},
           {"calibrate rec.csv --model tolles-lawson --estimator lls --prior p.json --out c.json", "takes no prior"},
       }) {
    const auto r = RunCli(Path(), c.args);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.err;
    EXPECT_TRUE(Contains(r.err, c.expected)) << c.args << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir_.File("c.json"))) << c.args;
  }
  // Without the scalar magnetometer or the vector sensor.
  const std::string text = test::ReadFile(dir_.File("rec.csv"));
  std::string no_f, no_b;
  {
    std::size_t start = 0;
    while (start < text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      const std::string line = text.substr(start, end - start);
      start = end + 1;
      if (line.empty() || line[0] == '#') continue;
      const std::size_t last = line.rfind(',');
      no_f += line.substr(0, last) + "\n";                                      // t,b1x,b1y,b1z
      no_b += line.substr(0, line.find(',')) + "," + line.substr(last + 1) + "\n";  // t,f_nT
    }
  }
  test::WriteFile(dir_.File("nof.csv"), no_f);
  test::WriteFile(dir_.File("nob.csv"), no_b);
  auto r = RunCli(Path(), "calibrate nof.csv --model tolles-lawson --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "f_nT")) << r.err;
  r = RunCli(Path(), "calibrate nob.csv --model tolles-lawson --estimator lls --out c.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "b1x")) << r.err;
  ASSERT_EQ(RunCli(Path(), "calibrate rec.csv --model tolles-lawson --estimator lls --out c.json").status, 0);
  r = RunCli(Path(), "compensate nof.csv --coeffs c.json --out comp.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Contains(r.err, "f_nT")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_.File("comp.csv")));
}

}  // namespace
}  // namespace gradcomp
