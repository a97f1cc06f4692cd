# model: physics and simulation of the seed paper. Depends on nothing of ours.
# Two rooms in one library: the physics (this folder) and the readers and writers of
# files (io/: one reader per flight-data format behind the table of
# io/flight_import.cpp, the recording CSV, the atomic output file).
add_library(gradcomp_model
  dipole.cpp
  suggest.cpp
  localisation.cpp
  gradiometer.cpp
  array_geometry.cpp
  array_simulator.cpp
  background.cpp
  vehicle.cpp
  compensation.cpp
  trajectory.cpp
  simulator.cpp
  recording.cpp
  tolles_lawson.cpp
  figures_of_merit.cpp
  sensor_errors.cpp
  hard_iron_drift.cpp
  geographic_field.cpp
  plausibility.cpp
  wmm.cpp
  io/recording_csv.cpp
  io/recording_stream.cpp
  io/atomic_file.cpp
  io/input_files.cpp
  io/mat_file.cpp
  io/hdf5_file.cpp
  io/hdf5_recording.cpp
  io/xyz_file.cpp
  io/csv_table.cpp
  io/column_map.cpp
  io/flight_import.cpp
  io/import_stream.cpp
  io/mat_v5_check.cpp)
target_include_directories(gradcomp_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gradcomp_model PUBLIC Eigen3::Eigen fmt::fmt PRIVATE gradcomp_warnings)

# Foreign flight-data formats: MATLAB .mat (v5 and v7.3) through matio, HDF5 through
# its C library (scripts/install-deps.sh: libmatio-dev, libhdf5-dev); zlib (zlib1g-dev)
# for the structural check of a v5 file's compressed variables (io/mat_v5_check.cpp).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET GLOBAL matio)
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET GLOBAL hdf5)
find_package(ZLIB REQUIRED)
target_link_libraries(gradcomp_model PRIVATE PkgConfig::MATIO PkgConfig::HDF5 ZLIB::ZLIB tomlplusplus::tomlplusplus)

# The built-in column mappings (io/maps/*.toml) are ordinary mapping files a user can
# copy; they are embedded so that `--map NAME` works from any directory.
set(_gradcomp_maps magnav-tl sgl)
set(_gradcomp_maps_inc "// Generated from model/io/maps/*.toml by model/CMakeLists.txt.\n")
foreach(_m IN LISTS _gradcomp_maps)
  set(_f ${CMAKE_CURRENT_SOURCE_DIR}/io/maps/${_m}.toml)
  file(READ ${_f} _txt)
  string(APPEND _gradcomp_maps_inc "{\"${_m}\", R\"gcmap(${_txt})gcmap\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_f})
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/model/builtin_maps.inc
     CONTENT "${_gradcomp_maps_inc}" @ONLY)
target_include_directories(gradcomp_model PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

# The World Magnetic Model shipped with the project (data/WMM.COF, data/WMM.md): its
# coefficients embedded, so that every command and the Python module have it.
set(_gradcomp_wmm ${CMAKE_CURRENT_SOURCE_DIR}/data/WMM.COF)
file(READ ${_gradcomp_wmm} _wmm_txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_gradcomp_wmm})
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/model/builtin_wmm.inc
     CONTENT "// Generated from model/data/WMM.COF by model/CMakeLists.txt.\nR\"gcwmm(${_wmm_txt})gcwmm\"\n" @ONLY)
