// Recordings in Python: read from a Recording CSV, built from numpy arrays, or
// simulated from an experiment (a file or a dict); columns as numpy views.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <cmath>
#include <algorithm>
#include <cstring>

#include "experiments/config/config.hpp"
#include "model/compensation.hpp"
#include "model/io/flight_import.hpp"
#include "python/bindings.hpp"

namespace gradcomp::python {

namespace {

// The reader's limit on field and tensor values (model/recording.cpp).
constexpr double kMaxAbs = 1e9;

std::string ShapeText(const py::array& a) {
  std::vector<std::string> d;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) d.push_back(std::to_string(a.shape(i)));
  return "(" + fmt::format("{}", fmt::join(d, ", ")) + (a.ndim() == 1 ? ",)" : ")");
}

// One column group from an array argument: float64 of shape (rows, width) or
// (rows, *tail) (tail multiplying to width), finite, |x| <= 1e9. rows < 0: any count.
// Returns the values in C order; sets rows when it was < 0.
std::vector<double> Column(const py::handle& obj, const char* name, const std::vector<py::ssize_t>& tail,
                           const char* unit, py::ssize_t& rows, bool bounded = true) {
  py::ssize_t width = 1;
  std::vector<std::string> tail_text;
  for (py::ssize_t t : tail) {
    width *= t;
    tail_text.push_back(std::to_string(t));
  }
  const std::string expected =
      tail.empty() ? "(rows,)"
                   : fmt::format("(rows, {}){}", fmt::join(tail_text, ", "),
                                 tail.size() > 1 ? fmt::format(" or (rows, {})", width) : std::string());
  if (!py::isinstance<py::array>(obj))
    throw InputError(fmt::format("{}: expected a numpy array of shape {} ({}), got {}", name, expected, unit,
                                 py::str(py::type::of(obj).attr("__name__")).cast<std::string>()));
  const auto a = py::reinterpret_borrow<py::array>(obj);
  const py::dtype dt = a.dtype();
  if (dt.kind() != 'f' || dt.itemsize() != 8 || !dt.attr("isnative").cast<bool>())
    throw InputError(fmt::format("{}: expected dtype float64 in native byte order, got {} ({}; convert with "
                                 ".astype(float))",
                                 name, dt.attr("name").cast<std::string>(), dt.attr("str").cast<std::string>()));
  bool ok = a.ndim() >= 1;
  if (ok && a.ndim() == 1) ok = tail.empty();
  else if (ok && a.ndim() == 2) ok = (tail.size() == 1 && a.shape(1) == tail[0]) || (tail.size() > 1 && a.shape(1) == width);
  else if (ok) {
    ok = static_cast<std::size_t>(a.ndim()) == tail.size() + 1;
    for (std::size_t i = 0; ok && i < tail.size(); ++i) ok = a.shape(static_cast<py::ssize_t>(i + 1)) == tail[i];
  }
  if (!ok) throw InputError(fmt::format("{}: expected shape {} ({}), got shape {}", name, expected, unit, ShapeText(a)));
  const py::ssize_t n = a.shape(0);
  if (rows < 0) {
    if (n < 1) throw InputError(fmt::format("{}: no rows", name));
    rows = n;
  } else if (n != rows) {
    throw InputError(fmt::format("{}: {} rows, but b_nT has {}", name, n, rows));
  }
  // C order without a cast (the dtype is float64 already): a copy only when strided.
  const auto c = py::array_t<double, py::array::c_style>::ensure(a);
  std::vector<double> out(static_cast<std::size_t>(n * width));
  std::memcpy(out.data(), c.data(), out.size() * sizeof(double));
  for (std::size_t i = 0; i < out.size(); ++i)
    if (!std::isfinite(out[i]) || (bounded && std::abs(out[i]) > kMaxAbs))
      throw InputError(fmt::format("{}: row {}, entry {}: {} is not a finite number{}", name,
                                   i / static_cast<std::size_t>(width), i % static_cast<std::size_t>(width), out[i],
                                   bounded ? " of at most 1e9 in magnitude" : ""));
  return out;
}

// The number of vector sensors of a b_nT array: (rows, N, 3) or (rows, 3 N), N from 1
// to kMaxRecordingSensors. InputError naming b_nT otherwise (Column checks the rest).
int SensorCount(const py::handle& obj) {
  if (!py::isinstance<py::array>(obj))
    throw InputError(fmt::format("b_nT: expected a numpy array of shape (rows, N, 3) or (rows, 3 N) (nT), got {}",
                                 py::str(py::type::of(obj).attr("__name__")).cast<std::string>()));
  const auto a = py::reinterpret_borrow<py::array>(obj);
  const bool three = a.ndim() == 3 && a.shape(2) == 3;
  const bool two = a.ndim() == 2 && a.shape(1) % 3 == 0;
  const py::ssize_t n = three ? a.shape(1) : two ? a.shape(1) / 3 : 0;
  if (n < 1 || n > kMaxRecordingSensors)
    throw InputError(fmt::format("b_nT: expected shape (rows, N, 3) or (rows, 3 N) for N = 1 to {} vector sensors "
                                 "(nT), got shape {}",
                                 kMaxRecordingSensors, ShapeText(a)));
  return static_cast<int>(n);
}

// A table of named columns from Python (a DataFrame's): each a float64 array of one
// row count. Under gradcomp's own names and no mapping it is read as a recording CSV
// would be (every column group, the same checks); with a mapping, as import maps a
// flight-data file.
RecordingPtr FromColumns(const std::vector<std::string>& names, const std::vector<py::array_t<double>>& columns,
                         const std::string& map, std::optional<double> line, const std::string& source) {
  auto d = std::make_shared<RecordingData>();
  const std::size_t rows = columns.empty() ? 0 : static_cast<std::size_t>(columns[0].size());
  if (map.empty() && !line) {
    // The recording CSV's text in shortest round-trip form: the reader's checks and
    // column groups, bit for bit the values given.
    int sensors = 0;
    while (std::find(names.begin(), names.end(), fmt::format("b{}x", sensors + 1)) != names.end()) ++sensors;
    fmt::memory_buffer text;
    fmt::format_to(fmt::appender(text), "{}\n", fmt::join(names, ","));
    std::vector<const double*> col;
    for (const auto& c : columns) col.push_back(c.data());
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < col.size(); ++c) {
        if (c > 0) text.push_back(',');
        fmt::format_to(fmt::appender(text), "{}", col[c][r]);
      }
      text.push_back('\n');
    }
    ReadOptions ro;
    ro.min_sensors = std::clamp(sensors, 1, kMaxRecordingSensors);
    d->rec = ParseRecordingCsv(std::string_view(text.data(), text.size()), source, ro);
  } else {
    ColumnTable table;
    table.source = source;
    table.names = names;
    for (const auto& c : columns) table.columns.emplace_back(c.data(), c.data() + c.size());
    d->rec = MappedRecording(table, map, line);
  }
  d->positions_m = FourSensorArray(d->rec);
  return d;
}

// A flight-data file through a mapping, as `gradcomp import` reads it (--map, --line,
// --format), in memory.
RecordingPtr ImportFile(const std::string& path, const std::string& map, std::optional<double> line,
                        const std::string& format) {
  std::optional<FlightFormat> f;
  if (!format.empty()) f = FlightFormatFromString(format);
  auto d = std::make_shared<RecordingData>();
  {
    py::gil_scoped_release unlocked;
    ColumnTable table = ReadFlightFile(path, f);
    table.source = path;
    if (map.empty() && !table.Find("b1x"))
      throw InputError(fmt::format("{}: the file has no column b1x; name a mapping with map=\"{}\" or a mapping "
                                   "TOML file",
                                   path, fmt::join(BuiltinMapNames(), "\"|\"")));
    d->rec = MappedRecording(table, map, line);
  }
  d->positions_m = FourSensorArray(d->rec);
  return d;
}

// The seed's geometry as sensor positions (4, 3) in metres.
std::array<Vec3, 4> Positions(const py::handle& obj, const char* name) {
  py::ssize_t rows = 4;
  const std::vector<double> p = Column(obj, name, {3}, "m", rows);
  std::array<Vec3, 4> out;
  for (int i = 0; i < 4; ++i) out[static_cast<std::size_t>(i)] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return out;
}

// A Python value of an experiment dict as TOML (bool before int: bool is an int).
// Sinks: where a converted value goes (a table's key or the end of an array).
struct TableSink {
  toml::table& table;
  std::string name;
  template <class V>
  void Put(V&& v) { table.insert_or_assign(name, std::forward<V>(v)); }
};
struct ArraySink {
  toml::array& array;
  template <class V>
  void Put(V&& v) { array.push_back(std::forward<V>(v)); }
};

template <class Sink>
void ToToml(const py::handle& v, const std::string& key, Sink& sink);

toml::table TableOf(const py::handle& obj, const std::string& key) {
  toml::table t;
  for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(obj)) {
    if (!py::isinstance<py::str>(k))
      throw InputError(fmt::format("experiment dict: key {} of '{}' is not a string", py::repr(k).cast<std::string>(),
                                   key.empty() ? "the top level" : key));
    const std::string name = k.cast<std::string>();
    TableSink sink{t, name};
    ToToml(v, key.empty() ? name : key + "." + name, sink);
  }
  return t;
}

template <class Sink>
void ToToml(const py::handle& v, const std::string& key, Sink& sink) {
  const py::module_ np = py::module_::import("numpy");
  if (py::isinstance<py::bool_>(v) || py::isinstance(v, np.attr("bool_"))) {
    sink.Put(v.cast<bool>());
  } else if (py::isinstance<py::int_>(v) || py::isinstance(v, np.attr("integer"))) {
    sink.Put(static_cast<std::int64_t>(v.cast<long long>()));
  } else if (py::isinstance<py::float_>(v) || py::isinstance(v, np.attr("floating"))) {
    sink.Put(v.cast<double>());
  } else if (py::isinstance<py::str>(v)) {
    sink.Put(v.cast<std::string>());
  } else if (py::isinstance<py::dict>(v)) {
    sink.Put(TableOf(v, key));
  } else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) || py::isinstance<py::array>(v)) {
    toml::array arr;
    ArraySink inner{arr};
    const py::list items = py::isinstance<py::array>(v) ? py::list(v.attr("tolist")())
                                                          : py::list(py::reinterpret_borrow<py::object>(v));
    for (const auto& item : items) ToToml(item, key, inner);
    sink.Put(std::move(arr));
  } else {
    throw InputError(fmt::format("experiment dict: key '{}': a value of type {} (expected a number, string, bool, "
                                 "list or dict)",
                                 key, py::str(py::type::of(v).attr("__name__")).cast<std::string>()));
  }
}

ExperimentConfig Experiment(const py::object& experiment) {
  if (py::isinstance<py::dict>(experiment)) return ParseExperiment(TableOf(experiment, ""), "experiment dict");
  return LoadExperiment(py::str(py::module_::import("os").attr("fspath")(experiment)).cast<std::string>());
}

py::object Tensor(py::handle self, bool has, const std::vector<double>& v, std::size_t rows) {
  if (!has) return py::none();
  return View(self, v.data(), {static_cast<py::ssize_t>(rows), 3, 3});
}

RecordingPtr FromArrays(const py::object& b_nT, const py::object& gref, const py::object& gtrue, const py::object& t_s,
                        const py::object& attitude_deg, const py::object& f_nT, const py::object& positions_m,
                        const std::string& source) {
  auto d = std::make_shared<RecordingData>();
  Recording& r = d->rec;
  r.source = source;
  py::ssize_t rows = -1;
  // (rows, N, 3) or (rows, 3 N) for N vector sensors, 1 to 16; stored 3 max(4, N) wide,
  // NaN beyond the sensors present (the layout of model/recording.hpp).
  const int sensors = SensorCount(b_nT);
  const std::vector<double> b = Column(b_nT, "b_nT", {sensors, 3}, "nT", rows);
  r.rows = static_cast<std::size_t>(rows);
  r.sensors = sensors;
  r.b_nT.assign(r.rows * r.BWidth(), std::nan(""));
  for (std::size_t s = 0; s < r.rows; ++s)
    std::copy_n(b.data() + 3 * static_cast<std::size_t>(sensors) * s, 3 * sensors, r.b_nT.data() + r.BWidth() * s);
  if (!gref.is_none()) {
    r.gref = Column(gref, "gref", {3, 3}, "nT/m", rows);
    r.has_gref = true;
  }
  if (!gtrue.is_none()) {
    r.gtrue = Column(gtrue, "gtrue", {3, 3}, "nT/m", rows);
    r.has_gtrue = true;
  }
  if (!t_s.is_none()) {
    r.t_s = Column(t_s, "t_s", {}, "s", rows, /*bounded=*/false);
    r.has_t = true;
  }
  if (!attitude_deg.is_none()) {
    r.attitude = Column(attitude_deg, "attitude_deg", {3}, "deg: roll, pitch, yaw", rows);
    r.has_attitude = true;
  }
  if (!f_nT.is_none()) {
    r.f_nT = Column(f_nT, "f_nT", {}, "nT", rows);
    r.has_f = true;
  }
  if (!positions_m.is_none()) d->positions_m = Positions(positions_m, "positions_m");
  return d;
}

RecordingPtr SimulateRecording(const py::object& experiment, std::optional<long long> samples,
                               const py::object& seed_arg) {
  const ExperimentConfig cfg = Experiment(experiment);
  // The checks and defaults of `gradcomp simulate` (experiments/cli/simulate.cpp).
  std::size_t n = cfg.TotalSamples();
  if (samples) {
    if (*samples < 1 || *samples > 100000000)
      throw InputError(fmt::format("samples: expected an integer from 1 to 1e8, got {}", *samples));
    n = static_cast<std::size_t>(*samples);
  }
  const std::uint64_t seed = SeedArgument(seed_arg, "seed").value_or(cfg.seed);
  std::vector<SimulatedSample> sim;
  {
    py::gil_scoped_release unlocked;
    sim = Simulate(cfg.scenario, n, seed);
  }
  auto d = std::make_shared<RecordingData>();
  d->rec = ToRecording(sim, fmt::format("{} (simulated, seed {}, {} samples)", cfg.name, seed, n));
  d->positions_m = cfg.scenario.positions_m;
  d->truth = TrueCoefficients(cfg.scenario.vehicle);
  return d;
}

}  // namespace

ArrayInput ArrayInputOf(const py::object& array, const RecordingData& data) {
  ArrayInput in;
  if (array.is_none()) {
    in.positions_m = data.positions_m;
  } else if (py::isinstance<py::str>(array) || py::hasattr(array, "__fspath__")) {
    in.path = py::str(py::module_::import("os").attr("fspath")(array)).cast<std::string>();
  } else {
    in.positions_m = Positions(array, "array");
  }
  return in;
}

void BindRecording(py::module_& m) {
  py::class_<RecordingData, RecordingPtr>(
      m, "Recording",
      "A recording (docs/SPEC.md \"Recording CSV\"): its columns as read-only float64 numpy views of the C++ "
      "data, None when absent. From gradcomp.read_recording, gradcomp.recording or gradcomp.simulate.")
      .def_property_readonly("source", [](const RecordingData& d) { return d.rec.source; })
      .def_property_readonly("rows", [](const RecordingData& d) { return d.rec.rows; })
      .def("__len__", [](const RecordingData& d) { return d.rec.rows; })
      .def_property_readonly("sensors", [](const RecordingData& d) { return d.rec.sensors; })
      .def_property_readonly("b_nT",
                             [](py::object self) {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               // (rows, max(4, N), 3): a four-sensor row holds NaN beyond its sensors.
                               return View(self, r.b_nT.data(),
                                           {static_cast<py::ssize_t>(r.rows), static_cast<py::ssize_t>(r.BWidth() / 3), 3});
                             })
      .def_property_readonly("gref",
                             [](py::object self) {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               return Tensor(self, r.has_gref, r.gref, r.rows);
                             })
      .def_property_readonly("gtrue",
                             [](py::object self) {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               return Tensor(self, r.has_gtrue, r.gtrue, r.rows);
                             })
      .def_property_readonly("t_s",
                             [](py::object self) -> py::object {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               if (!r.has_t) return py::none();
                               return View(self, r.t_s.data(), {static_cast<py::ssize_t>(r.rows)});
                             })
      .def_property_readonly("attitude_deg",
                             [](py::object self) -> py::object {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               if (!r.has_attitude) return py::none();
                               return View(self, r.attitude.data(), {static_cast<py::ssize_t>(r.rows), 3});
                             })
      .def_property_readonly("f_nT",
                             [](py::object self) -> py::object {
                               const auto& r = self.cast<const RecordingData&>().rec;
                               if (!r.has_f) return py::none();
                               return View(self, r.f_nT.data(), {static_cast<py::ssize_t>(r.rows)});
                             })
      .def_property_readonly("positions_m",
                             [](const RecordingData& d) -> py::object {
                               if (!d.positions_m) return py::none();
                               std::vector<double> v;
                               for (const Vec3& p : *d.positions_m) v.insert(v.end(), {p[0], p[1], p[2]});
                               return Owned(std::move(v), {4, 3});
                             })
      .def_property_readonly("true_k",
                             [](const RecordingData& d) -> py::object {
                               if (!d.truth) return py::none();
                               return Matrix(d.truth->k);
                             })
      .def_property_readonly("true_b_nT",
                             [](const RecordingData& d) -> py::object {
                               if (!d.truth) return py::none();
                               return Matrix(d.truth->b_nT);
                             })
      .def("slice",
           [](const RecordingData& d, long long first, long long count) {
             if (first < 0 || static_cast<std::size_t>(first) >= d.rec.rows)
               throw InputError(fmt::format("first={}: expected a row index from 0 to {}", first, d.rec.rows - 1));
             const long long available = static_cast<long long>(d.rec.rows) - first;
             if (count < 1 || count > available)
               throw InputError(fmt::format("count={}: expected 1 to {} rows", count, available));
             auto out = std::make_shared<RecordingData>(d);
             out->rec = d.rec.Slice(static_cast<std::size_t>(first), static_cast<std::size_t>(count));
             return out;
           },
           py::arg("first"), py::arg("count"))
      .def("__getitem__",
           [](const RecordingData& d, const py::slice& slice) {
             // Python's slicing: rec[10:20], rec[-50:], rec[:100]; a step of 1 only.
             py::ssize_t start = 0, stop = 0, step = 0, length = 0;
             if (!slice.compute(static_cast<py::ssize_t>(d.rec.rows), &start, &stop, &step, &length))
               throw py::error_already_set();
             if (step != 1) throw InputError(fmt::format("recording[::{}]: expected a step of 1 (rows in order)", step));
             if (length < 1) throw InputError(fmt::format("recording[{}:{}]: no rows (of {})", start, stop, d.rec.rows));
             auto out = std::make_shared<RecordingData>(d);
             out->rec = d.rec.Slice(static_cast<std::size_t>(start), static_cast<std::size_t>(length));
             return out;
           },
           py::arg("rows"))
      .def("__repr__", [](const RecordingData& d) {
        std::vector<std::string> cols = {"b_nT"};
        if (d.rec.has_gref) cols.push_back("gref");
        if (d.rec.has_gtrue) cols.push_back("gtrue");
        if (d.rec.has_t) cols.push_back("t_s");
        if (d.rec.has_attitude) cols.push_back("attitude_deg");
        if (d.rec.has_f) cols.push_back("f_nT");
        return fmt::format("<gradcomp.Recording '{}': {} rows, {} vector sensor(s), {}>", d.rec.source, d.rec.rows,
                           d.rec.sensors, fmt::join(cols, ", "));
      });

  m.def(
      "_read_recording",
      [](const std::string& path, int min_sensors) {
        if (min_sensors < 1 || min_sensors > kMaxRecordingSensors)
          throw InputError(fmt::format("min_sensors: expected 1 to {}", kMaxRecordingSensors));
        auto d = std::make_shared<RecordingData>();
        ReadOptions ro;
        ro.min_sensors = min_sensors;
        d->rec = ReadRecording(path, ro);
        d->positions_m = FourSensorArray(d->rec);  // its "# array positions_m" comment
        return d;
      },
      py::arg("path"), py::arg("min_sensors") = 4);
  m.def("_from_arrays", &FromArrays, py::arg("b_nT"), py::arg("gref"), py::arg("gtrue"), py::arg("t_s"),
        py::arg("attitude_deg"), py::arg("f_nT"), py::arg("positions_m"), py::arg("source"));
  m.def("_from_columns", &FromColumns, py::arg("names"), py::arg("columns"), py::arg("map"), py::arg("line"),
        py::arg("source"));
  m.def("_import_file", &ImportFile, py::arg("path"), py::arg("map"), py::arg("line"), py::arg("format"));
  m.def("_simulate", &SimulateRecording, py::arg("experiment"), py::arg("samples"), py::arg("seed"));
}

}  // namespace gradcomp::python
