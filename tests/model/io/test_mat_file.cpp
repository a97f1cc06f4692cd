// MATLAB .mat reader: MagNav.jl's shipped v5 file, and v5 / v7.3 files written here
// with matio's writer (independent of the reader's code path).
#include <gtest/gtest.h>
#include <matio.h>

#include <cstdint>
#include <string>
#include <vector>

#include "model/io/mat_file.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

TEST(MatFile, ReadsMagNavStructOfColumnsScalarsAndMatrices) {
  const ColumnTable t = ReadMatFile(std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/test_data_TL.mat");
  const auto x = t.Find("TL_data.flux_a_x");
  ASSERT_TRUE(x.has_value());
  ASSERT_EQ(t.columns[*x].size(), 1000u);
  EXPECT_DOUBLE_EQ(t.columns[*x][0], -38915.713);  // first sample as MagNav.jl lists it
  EXPECT_NEAR(t.scalars.at("TL_data.fs"), 10.0, 1e-6);
  ASSERT_EQ(t.matrices.count("TL_data.A_a"), 1u);
  EXPECT_EQ(t.matrices.at("TL_data.A_a").rows, 1000u);
  EXPECT_EQ(t.matrices.at("TL_data.A_a").cols, 18u);
  EXPECT_EQ(t.others.at("TL_data.A_a"), "1000x18 matrix");
  const auto trimmed = t.Find("TL_data.mag_1_uc_f_t");
  ASSERT_TRUE(trimmed.has_value());
  EXPECT_EQ(t.columns[*trimmed].size(), 960u);  // columns may differ in length
  // Integer classes become doubles (the parameter file stores trim as uint8).
  const ColumnTable p = ReadMatFile(std::string(GRADCOMP_TEST_DATA_DIR) + "/magnav/test_data_params.mat");
  EXPECT_EQ(p.scalars.at("params.TL.trim"), 20.0);
  EXPECT_EQ(p.scalars.at("params.TL.Bt_scale"), 50000.0);
  EXPECT_TRUE(Contains(p.others.at("params.imu_model"), "text"));
}

void WriteTestMat(const std::string& path, mat_ft version) {
  mat_t* m = Mat_CreateVer(path.c_str(), nullptr, version);
  ASSERT_NE(m, nullptr);
  double col[5] = {1.5, -2.0, 3.25, 4.0, 5.0};
  size_t dcol[2] = {5, 1};
  matvar_t* v = Mat_VarCreate("col", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dcol, col, 0);
  Mat_VarWrite(m, v, MAT_COMPRESSION_NONE);
  Mat_VarFree(v);
  std::int16_t row[4] = {7, -8, 9, 10};
  size_t drow[2] = {1, 4};
  v = Mat_VarCreate("row_int", MAT_C_INT16, MAT_T_INT16, 2, drow, row, 0);
  Mat_VarWrite(m, v, MAT_COMPRESSION_NONE);
  Mat_VarFree(v);
  double mat[6] = {1, 2, 3, 4, 5, 6};  // 2 x 3, column-major
  size_t dmat[2] = {2, 3};
  v = Mat_VarCreate("mat", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dmat, mat, 0);
  Mat_VarWrite(m, v, MAT_COMPRESSION_NONE);
  Mat_VarFree(v);
  // A struct with a scalar and a column.
  const char* fields[2] = {"fs", "y"};
  size_t d11[2] = {1, 1};
  matvar_t* s = Mat_VarCreateStruct("rec", 2, d11, fields, 2);
  double fs = 20.0;
  Mat_VarSetStructFieldByName(s, "fs", 0, Mat_VarCreate("fs", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, d11, &fs, 0));
  double y[3] = {0.5, 0.25, 0.125};
  size_t dy[2] = {3, 1};
  Mat_VarSetStructFieldByName(s, "y", 0, Mat_VarCreate("y", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dy, y, 0));
  Mat_VarWrite(m, s, MAT_COMPRESSION_NONE);
  Mat_VarFree(s);
  Mat_Close(m);
}

void ExpectTestMat(const ColumnTable& t) {
  const auto c = t.Find("col");
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(t.columns[*c], (std::vector<double>{1.5, -2.0, 3.25, 4.0, 5.0}));
  const auto r = t.Find("row_int");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(t.columns[*r], (std::vector<double>{7, -8, 9, 10}));
  ASSERT_EQ(t.matrices.count("mat"), 1u);
  EXPECT_EQ(t.matrices.at("mat")(1, 2), 6.0);
  EXPECT_EQ(t.matrices.at("mat")(0, 1), 3.0);
  EXPECT_EQ(t.scalars.at("rec.fs"), 20.0);
  const auto y = t.Find("rec.y");
  ASSERT_TRUE(y.has_value());
  EXPECT_EQ(t.columns[*y], (std::vector<double>{0.5, 0.25, 0.125}));
}

TEST(MatFile, ReadsVersion5) {
  TempDir dir;
  WriteTestMat(dir.File("v5.mat"), MAT_FT_MAT5);
  ExpectTestMat(ReadMatFile(dir.File("v5.mat")));
}

TEST(MatFile, ReadsVersion73) {
  TempDir dir;
  WriteTestMat(dir.File("v73.mat"), MAT_FT_MAT73);
  ASSERT_EQ(test::ReadFile(dir.File("v73.mat")).substr(512, 4), "\x89HDF");  // really HDF5 inside
  ExpectTestMat(ReadMatFile(dir.File("v73.mat")));
}

TEST(MatFile, RefusesWhatIsNotAMatFile) {
  TempDir dir;
  test::WriteFile(dir.File("x.mat"), "not a mat file\n");
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ReadMatFile(dir.File("x.mat")); }), "x.mat: not a MATLAB .mat file"));
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ReadMatFile(dir.File("missing.mat")); }), "missing.mat"));
}

}  // namespace
}  // namespace gradcomp
