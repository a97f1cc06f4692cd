// gradcomp._gradcomp: the extension module behind the Python package gradcomp
// (python/gradcomp/__init__.py adds the pure-Python parts: arguments, pandas, run's
// progress loop). Docstrings live in the package; python/gradcomp/__init__.pyi types it.
#include <fmt/format.h>
#include <pybind11/pybind11.h>

#include "python/bindings.hpp"

namespace gradcomp::python {

py::array View(py::handle owner, const double* data, const std::vector<py::ssize_t>& shape) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t stride = sizeof(double);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = stride;
    stride *= shape[i];
  }
  py::array a(py::dtype::of<double>(), shape, strides, data, owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

py::array Owned(std::vector<double> values, const std::vector<py::ssize_t>& shape) {
  auto* heap = new std::vector<double>(std::move(values));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t stride = sizeof(double);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = stride;
    stride *= shape[i];
  }
  return py::array(py::dtype::of<double>(), shape, strides, heap->data(), owner);
}

std::optional<std::uint64_t> SeedArgument(const py::object& seed, const char* what) {
  if (seed.is_none()) return std::nullopt;
  if (!py::isinstance<py::int_>(seed) || py::isinstance<py::bool_>(seed))
    throw InputError(fmt::format("{}: expected a non-negative integer", what));
  const unsigned long long v = PyLong_AsUnsignedLongLong(seed.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw InputError(fmt::format("{}: expected an integer from 0 to 2^64 - 1, got {}", what,
                                 py::str(seed).cast<std::string>()));
  }
  return static_cast<std::uint64_t>(v);
}

}  // namespace gradcomp::python

PYBIND11_MODULE(_gradcomp, m) {
  namespace py = pybind11;
  m.doc() = "The C++ core of the gradcomp package; use `import gradcomp`.";
  // The project's bad-input error, with the command line's message (which prints it
  // after "gradcomp: error: " and exits with status 2).
  py::register_exception<gradcomp::InputError>(m, "InputError", PyExc_ValueError);
  m.attr("__version__") = GRADCOMP_VERSION;
  gradcomp::python::BindRecording(m);
  gradcomp::python::BindCalibration(m);
  gradcomp::python::BindRun(m);
  gradcomp::python::BindField(m);
}
