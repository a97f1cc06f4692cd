// The glue of the Python module (python/module.cpp): what the binding files share.
// The module wraps the C++ libraries; it computes nothing of its own.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "experiments/results/coefficients_io.hpp"
#include "experiments/usecase/request.hpp"
#include "model/gradiometer.hpp"
#include "model/recording.hpp"

namespace gradcomp::python {

namespace py = pybind11;

// A recording and, when it was simulated, the array and the vehicle's true
// coefficients (seed eq. 14) it was simulated with.
struct RecordingData {
  Recording rec;
  std::optional<std::array<Vec3, 4>> positions_m;
  std::optional<Coefficients> truth;
};
using RecordingPtr = std::shared_ptr<RecordingData>;

// A read-only numpy view of `data` (C order) that keeps `owner` alive: no copy.
py::array View(py::handle owner, const double* data, const std::vector<py::ssize_t>& shape);
// A numpy array that owns `values` (moved, no copy), C order.
py::array Owned(std::vector<double> values, const std::vector<py::ssize_t>& shape);
// A 3x9 or 3x3 Eigen matrix (any storage order) as a new C-order array.
template <class M>
py::array Matrix(const M& m) {
  std::vector<double> v;
  v.reserve(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) v.push_back(m(r, c));
  return Owned(std::move(v), {static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
}

// The `array=` argument of calibrate and analyze as the use cases take it: a TOML file
// with an [array] table (str or os.PathLike), a (4, 3) array of sensor positions in
// metres, or None for the array a simulated recording was made with (or its file's
// '# array positions_m' comment; without one, not given). InputError for a bad array.
ArrayInput ArrayInputOf(const py::object& array, const RecordingData& data);

// A seed argument: None, or an integer from 0 to 2^64 - 1 (the harness's trial seeds
// use the full range). Throws InputError naming `what` otherwise.
std::optional<std::uint64_t> SeedArgument(const py::object& seed, const char* what);

// The bindings, one function per file.
void BindRecording(py::module_& m);    // recording.cpp: Recording, read_recording, simulate
void BindCalibration(py::module_& m);  // calibration.cpp: calibrate, compensate, analyze, lists
void BindRun(py::module_& m);          // run.cpp: the run handle behind gradcomp.run
void BindField(py::module_& m);        // field.cpp: the World Magnetic Model behind gradcomp.field

}  // namespace gradcomp::python
