// The field use case for Python (experiments/usecase/field.hpp): the World Magnetic
// Model at arrays of positions. The package's field() broadcasts its arguments.
#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "experiments/usecase/field.hpp"
#include "python/bindings.hpp"

namespace gradcomp::python {

namespace {
using Column = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::dict FieldOf(const Column& lat, const Column& lon, const Column& height_km, const Column& date,
                 const std::string& cof) {
  FieldRequest q;
  q.cof = cof;
  q.names = OptionNames::Python();
  const MagneticModel model = FieldModel(q);
  FieldPositions positions;
  const Column* in[] = {&lat, &lon, &height_km, &date};
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (in[i]->ndim() != 1) throw InputError("field: positions must be 1-D after broadcasting");
    positions[i].assign(in[i]->data(), in[i]->data() + in[i]->size());
  }
  FieldTable t;
  {
    py::gil_scoped_release release;
    t = FieldOfPositions(model, positions, [](std::size_t r) { return fmt::format("field: position [{}]", r); });
  }
  py::dict out;
  for (std::size_t c = 0; c < t.names.size(); ++c) out[py::str(t.names[c])] = Owned(std::move(t.columns[c]), {static_cast<py::ssize_t>(t.rows)});
  return out;
}
}  // namespace

void BindField(py::module_& m) {
  m.def("_field", &FieldOf, py::arg("lat"), py::arg("lon"), py::arg("height_km"), py::arg("date"), py::arg("cof"));
}

}  // namespace gradcomp::python
