// What a user meets with files of their own: each message says what the file is and
// what to do (a one-sensor command, a mistyped quantity, a parameter file given as data,
// a JSON, spreadsheet or pickle file given as a recording, a missing HDF5 file), and a
// Tolles-Lawson compensation and a short import written as HDF5 of the data's size.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "model/io/csv_table.hpp"
#include "model/io/hdf5_file.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

namespace fs = std::filesystem;
using test::Contains;
using test::RunCli;

class UserMessages : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(RunCli(Cwd(), "import " + test::Quote(test::MagNavData("test_data_TL.mat")) +
                                " --map magnav-tl --out tl.csv")
                  .status,
              0);
    ASSERT_EQ(RunCli(Cwd(), "calibrate tl.csv --model tolles-lawson --estimator lls --out tl.json").status, 0);
  }
  std::string Cwd() const { return dir_.path().string(); }
  // `args` is exit 2 and its message holds `says`.
  void ExpectRefused(const std::string& args, const std::string& says) {
    const auto r = RunCli(Cwd(), args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_TRUE(Contains(r.err, says)) << args << "\n" << r.err;
  }
  test::TempDir dir_;
};

TEST_F(UserMessages, SayWhatTheFileIsAndWhatToDo) {
  // A one-sensor command names its one sensor.
  test::WriteFile(dir_.File("f_only.csv"), "t,f_nT\n0,50000\n0.1,50001\n");
  ExpectRefused("calibrate f_only.csv --model tolles-lawson --estimator lls --out x.json",
                "missing column(s) b1x, b1y, b1z; this command needs sensor b1 complete");
  // A mistyped quantity gets the nearest one.
  test::WriteFile(dir_.File("typo.toml"), "[columns]\nf_nt = \"f_nT\"\nb1x = \"b1x\"\n");
  ExpectRefused("import tl.csv --map typo.toml --out y.csv", "unknown gradcomp quantity 'f_nt' (did you mean 'f_nT'?)");
  // A parameter file (scalars only) given as data.
  ExpectRefused("import " + test::Quote(test::MagNavData("test_data_params.mat")) + " --map magnav-tl --out z.csv",
                "it has no columns at all (scalars: ");
  // JSON, by name or by content, is not a recording: gradcomp's JSON files are coefficients.
  test::WriteFile(dir_.File("json.csv"), test::ReadFile(dir_.File("tl.json")));
  for (const char* file : {"tl.json", "json.csv"}) {
    ExpectRefused(std::string("calibrate ") + file + " --model tolles-lawson --estimator lls --out x.json",
                  "a JSON file is not a format gradcomp reads; gradcomp's JSON files are coefficients");
    ExpectRefused(std::string("import ") + file + " --out x.csv", "a JSON file is not a format gradcomp reads");
  }
  // Spreadsheets and pickles: export CSV.
  test::WriteFile(dir_.File("flight.xlsx"), std::string("PK\x03\x04", 4) + "rest of a zip");
  test::WriteFile(dir_.File("frame.pkl"), std::string("\x80\x04\x95", 3) + "pickled");
  ExpectRefused("import flight.xlsx --out x.csv", "an Excel workbook is not a format gradcomp reads; export the sheet as CSV");
  ExpectRefused("calibrate frame.pkl --model tolles-lawson --estimator lls --out x.json",
                "a Python pickle is not a format gradcomp reads");
  // A missing HDF5 file is missing, not "not HDF5".
  ExpectRefused("calibrate nothere.h5 --model tolles-lawson --estimator lls --out x.json",
                "nothere.h5: cannot open: No such file or directory");
  EXPECT_FALSE(fs::exists(dir_.File("x.json")));
  EXPECT_FALSE(fs::exists(dir_.File("x.csv")));
}

TEST_F(UserMessages, ATollesLawsonCompensationIsWrittenAsHdf5TooAndShortFilesStaySmall) {
  ASSERT_EQ(RunCli(Cwd(), "compensate tl.csv --coeffs tl.json --out comp.csv").status, 0);
  ASSERT_EQ(RunCli(Cwd(), "compensate tl.csv --coeffs tl.json --out comp.h5").status, 0);
  const ColumnTable csv = ReadCsvTable(dir_.File("comp.csv"));
  const ColumnTable h5 = ReadHdf5File(dir_.File("comp.h5"));
  for (const char* column : {"f_nT", "b1x", "f_tl_nT", "f_c_nT"}) {
    ASSERT_TRUE(csv.Find(column) && h5.Find(column)) << column;
    EXPECT_EQ(h5.columns[*h5.Find(column)], csv.columns[*csv.Find(column)]) << column;  // the same doubles
  }
  // 1000 rows of 7 columns are 56 kB of doubles; chunks of the data's size, not of
  // 65536 rows (3.7 MB).
  EXPECT_LT(fs::file_size(dir_.File("comp.h5")), 200000u);
  ASSERT_EQ(RunCli(Cwd(), "import tl.csv --out tl.h5").status, 0);
  EXPECT_LT(fs::file_size(dir_.File("tl.h5")), 150000u);
}

}  // namespace
}  // namespace gradcomp
