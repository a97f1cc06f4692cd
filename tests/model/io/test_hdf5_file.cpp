// HDF5 reader: files written here with the HDF5 C library, one dataset per column.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <string>
#include <vector>

#include "model/io/hdf5_file.hpp"
#include "test_support.hpp"

namespace gradcomp {
namespace {

using test::Contains;
using test::InputErrorMessage;
using test::TempDir;

void Write(hid_t where, const char* name, hid_t mem_type, const std::vector<hsize_t>& dims, const void* data) {
  const hid_t space = dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  const hid_t ds = H5Dcreate2(where, name, mem_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(ds);
  H5Sclose(space);
}

TEST(Hdf5File, ReadsOneDatasetPerColumnScalarsAndMatrices) {
  TempDir dir;
  const std::string path = dir.File("flight.h5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const double tt[4] = {0.0, 0.1, 0.2, 0.3};
  Write(f, "tt", H5T_NATIVE_DOUBLE, {4}, tt);
  const int flux[4] = {100, -200, 300, 400};
  Write(f, "flux_a_x", H5T_NATIVE_INT, {4, 1}, flux);
  const double dt = 0.1;
  Write(f, "dt", H5T_NATIVE_DOUBLE, {}, &dt);
  const double m[6] = {1, 2, 3, 4, 5, 6};  // 2 x 3, row-major
  Write(f, "m", H5T_NATIVE_DOUBLE, {2, 3}, m);
  const hid_t g = H5Gcreate2(f, "ins", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const float roll[4] = {1.5f, 2.5f, 3.5f, 4.5f};
  Write(g, "roll", H5T_NATIVE_FLOAT, {4}, roll);
  H5Gclose(g);
  const hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, 4);
  Write(f, "label", str, {}, "abcd");
  H5Tclose(str);
  H5Fclose(f);

  const ColumnTable t = ReadHdf5File(path);
  ASSERT_TRUE(t.Find("tt").has_value());
  EXPECT_EQ(t.columns[*t.Find("tt")], (std::vector<double>{0.0, 0.1, 0.2, 0.3}));
  EXPECT_EQ(t.columns[*t.Find("flux_a_x")], (std::vector<double>{100, -200, 300, 400}));
  EXPECT_EQ(t.columns[*t.Find("ins/roll")], (std::vector<double>{1.5, 2.5, 3.5, 4.5}));
  EXPECT_EQ(t.scalars.at("dt"), 0.1);
  EXPECT_EQ(t.matrices.at("m")(1, 0), 4.0);
  EXPECT_EQ(t.matrices.at("m")(0, 2), 3.0);
  EXPECT_EQ(t.others.at("m"), "2x3 matrix");
  EXPECT_TRUE(Contains(t.others.at("label"), "non-numeric"));
}

TEST(Hdf5File, RefusesWhatIsNotHdf5) {
  TempDir dir;
  test::WriteFile(dir.File("x.h5"), "plain text\n");
  EXPECT_TRUE(Contains(InputErrorMessage([&] { ReadHdf5File(dir.File("x.h5")); }), "not an HDF5 file"));
}

}  // namespace
}  // namespace gradcomp
