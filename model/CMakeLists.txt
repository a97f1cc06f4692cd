# model: physics and simulation of the seed paper. Depends on nothing of ours.
add_library(gradcomp_model
  dipole.cpp
  gradiometer.cpp
  background.cpp
  vehicle.cpp
  compensation.cpp
  trajectory.cpp
  simulator.cpp
  recording.cpp
  atomic_file.cpp
  tolles_lawson.cpp
  mat_file.cpp)
target_include_directories(gradcomp_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gradcomp_model PUBLIC Eigen3::Eigen fmt::fmt PRIVATE gradcomp_warnings)

# Foreign flight-data formats: MATLAB .mat (v5 and v7.3) through matio, HDF5 through
# its C library (scripts/install-deps.sh: libmatio-dev, libhdf5-dev).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
target_link_libraries(gradcomp_model PRIVATE PkgConfig::MATIO PkgConfig::HDF5)
