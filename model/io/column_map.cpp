#include "model/io/column_map.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <filesystem>
#include <iterator>
#include <toml++/toml.h>

#include "model/common.hpp"
#include "model/suggest.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp {

namespace {

// The built-in mappings, model/io/maps/*.toml, embedded at configure time.
struct BuiltinMap {
  const char* name;
  const char* text;
};
constexpr BuiltinMap kBuiltinMaps[] = {
#include "model/builtin_maps.inc"
};

enum class Kind { kTime, kAngle, kField };

struct Quantity {
  const char* name;
  Kind kind;
};

// The one list of quantities a mapping can fill, in the order a recording lists them.
const std::vector<Quantity>& Quantities() {
  static const std::vector<Quantity> q = [] {
    std::vector<Quantity> v = {{"t", Kind::kTime}, {"roll", Kind::kAngle}, {"pitch", Kind::kAngle},
                               {"yaw", Kind::kAngle}};
    // Names outlive the list: the quantities point into this static table.
    static const std::vector<std::string> b = [] {
      std::vector<std::string> names;
      for (int k = 0; k < kMaxRecordingSensors; ++k)
        for (int a = 0; a < 3; ++a) names.push_back(SensorColumnName(k, a));
      return names;
    }();
    for (const std::string& n : b) v.push_back({n.c_str(), Kind::kField});
    v.push_back({"f_nT", Kind::kField});
    for (const char* n : {"f1_nT", "f2_nT", "f3_nT", "f4_nT"}) v.push_back({n, Kind::kField});
    return v;
  }();
  return q;
}

const Quantity* FindQuantity(const std::string& n) {
  for (const auto& q : Quantities())
    if (n == q.name) return &q;
  return nullptr;
}

// Factor to nT, deg or s; nullopt for a unit that does not fit the kind.
std::optional<double> UnitFactor(const std::string& unit, Kind kind) {
  if (kind == Kind::kField) {
    if (unit == "nT") return 1.0;
    if (unit == "uT" || unit == "\xC2\xB5T" || unit == "\xCE\xBCT") return 1e3;
    if (unit == "G") return 1e5;
    if (unit == "T") return 1e9;
  } else if (kind == Kind::kAngle) {
    if (unit == "deg") return 1.0;
    if (unit == "rad") return 180.0 / kPi;
  } else {
    if (unit == "s") return 1.0;
  }
  return std::nullopt;
}

const char* UnitsOf(Kind k) {
  return k == Kind::kField ? "nT, uT, G or T" : k == Kind::kAngle ? "deg or rad" : "s";
}

std::string Where(const std::string& source, const toml::node& n, const std::string& key) {
  return fmt::format("{}:{}: {}", source, n.source().begin.line, key);
}

std::string StringAt(const toml::node& n, const std::string& source, const std::string& key) {
  if (auto s = n.value<std::string>()) return *s;
  throw InputError(fmt::format("{}: expected a string (a column name)", Where(source, n, key)));
}

}  // namespace

std::vector<std::string> BuiltinMapNames() {
  std::vector<std::string> n;
  for (const auto& m : kBuiltinMaps) n.emplace_back(m.name);
  return n;
}

std::string_view BuiltinMapText(const std::string& name) {
  for (const auto& m : kBuiltinMaps)
    if (name == m.name) return m.text;
  return {};
}

ColumnMap ParseColumnMap(std::string_view text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}: {}", source, e.source().begin.line, e.description()));
  }
  ColumnMap m;
  m.source = source;
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (key == "field_unit") {
      m.field_unit = StringAt(node, source, key);
      if (!UnitFactor(m.field_unit, Kind::kField))
        throw InputError(fmt::format("{}: unknown unit '{}'; expected nT, uT, G or T", Where(source, node, key),
                                     m.field_unit));
    } else if (key == "line_column") {
      m.line_column = StringAt(node, source, key);
    } else if (key == "time") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(fmt::format("{}: expected a table", Where(source, node, key)));
      for (const auto& [tk, tn] : *t) {
        const std::string k2 = "time." + std::string(tk.str());
        if (tk.str() == "column") {
          m.time_column = StringAt(tn, source, k2);
        } else if (tk.str() == "fs_hz") {
          if (auto s = tn.value_exact<std::string>()) m.fs_scalar = *s;
          else if (auto v = tn.value<double>(); v && *v > 0 && std::isfinite(*v)) m.fs_hz = *v;
          else
            throw InputError(fmt::format("{}: expected a positive sample rate in Hz or the name of a scalar in "
                                         "the file",
                                         Where(source, tn, k2)));
        } else {
          throw InputError(fmt::format("{}: unknown key; [time] takes column or fs_hz", Where(source, tn, k2)));
        }
      }
      const int ways = int(m.time_column.has_value()) + int(m.fs_scalar.has_value()) + int(m.fs_hz.has_value());
      if (ways > 1)
        throw InputError(fmt::format("{}: [time] takes either column or fs_hz, not both", Where(source, node, key)));
    } else if (key == "columns") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(fmt::format("{}: expected a table", Where(source, node, key)));
      for (const auto& [qk, qn] : *t) {
        const std::string q(qk.str());
        const std::string k2 = "columns." + q;
        if (q == "t")
          throw InputError(fmt::format("{}: the time comes from [time] (column = \"...\" or fs_hz)",
                                       Where(source, qn, k2)));
        if (!FindQuantity(q)) {
          std::vector<std::string> names;
          for (const auto& known : Quantities()) names.emplace_back(known.name);
          throw InputError(fmt::format("{}: unknown gradcomp quantity '{}'{}; known: roll, pitch, yaw, b1x..b16z, "
                                       "f_nT, f1_nT..f4_nT",
                                       Where(source, qn, k2), q, DidYouMean(q, names)));
        }
        m.columns.emplace_back(q, StringAt(qn, source, k2));
      }
    } else if (key == "units") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(fmt::format("{}: expected a table", Where(source, node, key)));
      for (const auto& [uk, un] : *t) m.units.emplace_back(std::string(uk.str()), StringAt(un, source, "units." + std::string(uk.str())));
    } else if (key == "axes") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(fmt::format("{}: expected a table", Where(source, node, key)));
      for (const auto& [ak, an] : *t) {
        const std::string s(ak.str());
        const std::string k2 = "axes." + s;
        int sensor = 0;
        const auto [end, ec] = std::from_chars(s.data() + std::min<std::size_t>(1, s.size()), s.data() + s.size(), sensor);
        if (s.size() < 2 || s[0] != 'b' || s[1] == '0' || ec != std::errc() || end != s.data() + s.size() ||
            sensor < 1 || sensor > kMaxRecordingSensors)
          throw InputError(fmt::format("{}: expected a sensor b1..b{}", Where(source, an, k2), kMaxRecordingSensors));
        const toml::array* arr = an.as_array();
        const toml::node& axes_node = an;  // clang before 16 cannot capture a structured binding
        auto bad = [&]() {
          return InputError(fmt::format("{}: expected three signed sensor axes such as [\"+x\", \"-z\", \"+y\"], "
                                        "each axis once",
                                        Where(source, axes_node, k2)));
        };
        if (!arr || arr->size() != 3) throw bad();
        std::array<int, 3> ax{};
        bool used[3] = {false, false, false};
        for (std::size_t i = 0; i < 3; ++i) {
          const auto v = (*arr)[i].value<std::string>();
          if (!v || v->size() != 2 || (v->at(0) != '+' && v->at(0) != '-') || v->at(1) < 'x' || v->at(1) > 'z')
            throw bad();
          const int axis = v->at(1) - 'x';
          if (used[axis]) throw bad();
          used[axis] = true;
          ax[i] = (v->at(0) == '-' ? -1 : 1) * (axis + 1);
        }
        m.axes[static_cast<std::size_t>(sensor - 1)] = ax;
      }
    } else {
      throw InputError(fmt::format("{}: unknown key; a mapping has field_unit, line_column, [time], [columns], "
                                   "[units], [axes]",
                                   Where(source, node, key)));
    }
  }
  // Units named for source columns must be known for the quantity they feed.
  for (const auto& [col, unit] : m.units) {
    const std::string& column = col;  // captured below (clang before 16 cannot capture a binding)
    const auto it =
        std::find_if(m.columns.begin(), m.columns.end(), [&](const auto& p) { return p.second == column; });
    const bool is_time = m.time_column && *m.time_column == col;
    if (it == m.columns.end() && !is_time)
      throw InputError(fmt::format("{}: [units] names '{}', which no quantity in [columns] or [time] uses",
                                   source, col));
    const Kind kind = is_time ? Kind::kTime : FindQuantity(it->first)->kind;
    if (!UnitFactor(unit, kind))
      throw InputError(fmt::format("{}: units.\"{}\": unknown unit '{}' for {}; expected {}", source, col, unit,
                                   is_time ? "t" : it->first, UnitsOf(kind)));
  }
  return m;
}

ColumnMap LoadColumnMap(const std::string& name_or_path) {
  const std::string_view text = BuiltinMapText(name_or_path);
  if (!text.empty()) return ParseColumnMap(text, fmt::format("built-in map '{}'", name_or_path));
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec))
    throw InputError(fmt::format("--map {}: neither a built-in mapping ({}) nor a mapping file",
                                 name_or_path, fmt::join(BuiltinMapNames(), ", ")));
  return ParseColumnMap(ReadWholeFile(name_or_path, "a column mapping (TOML)"), name_or_path);
}

ColumnMap IdentityMap(const ColumnTable& table) {
  ColumnMap m;
  m.source = "the identity mapping (gradcomp's own column names)";
  for (const auto& q : Quantities()) {
    if (!table.Find(q.name)) continue;
    if (std::string(q.name) == "t") m.time_column = "t";
    else m.columns.emplace_back(q.name, q.name);
  }
  return m;
}

ColumnPlan PlanColumnMap(const ColumnTable& table, const ColumnMap& map, const ImportOptions& opt,
                         const std::vector<std::size_t>& lengths) {
  const std::string& file = table.source;
  auto describe_missing = [&](const std::string& col) {
    const auto o = table.others.find(col);
    if (o != table.others.end()) return fmt::format("'{}' is a {}, not a column", col, o->second);
    if (table.scalars.count(col)) return fmt::format("'{}' is a scalar, not a column", col);
    // What the file has instead: its columns, else its scalars and other variables (a
    // parameter file has no columns at all).
    const auto list = [](const std::vector<std::string>& names) {
      std::string some;
      for (std::size_t i = 0; i < names.size() && i < 12; ++i) some += (i ? ", " : "") + names[i];
      if (names.size() > 12) some += fmt::format(", ... ({} in all)", names.size());
      return some;
    };
    if (!table.names.empty()) return fmt::format("the file has no column '{}' (it has {})", col, list(table.names));
    std::vector<std::string> scalars, others;
    for (const auto& [name, value] : table.scalars) scalars.push_back(name);
    for (const auto& [name, what] : table.others) others.push_back(name);
    return fmt::format("the file has no column '{}': it has no columns at all (scalars: {}; other variables: {}): "
                       "is it the data file?",
                       col, scalars.empty() ? "none" : list(scalars), others.empty() ? "none" : list(others));
  };
  auto column = [&](const std::string& col, const std::string& quantity) -> std::size_t {
    const auto c = table.Find(col);
    if (!c)
      throw InputError(fmt::format("{}: mapping {} names column '{}' for {}, but {}", file, map.source, col, quantity,
                                   describe_missing(col)));
    return *c;
  };
  auto unit_of = [&](const std::string& col, Kind kind) {
    for (const auto& [c, u] : map.units)
      if (c == col) return *UnitFactor(u, kind);
    return kind == Kind::kField ? *UnitFactor(map.field_unit, kind) : 1.0;
  };

  ColumnPlan plan;
  // Which quantities, in recording order.
  std::vector<Kind> kinds;
  for (const auto& q : Quantities()) {
    if (std::string(q.name) == "t") continue;
    for (const auto& [qq, col] : map.columns)
      if (qq == q.name) plan.uses.push_back({qq, col, 0, 1.0}), kinds.push_back(q.kind);
  }
  auto& uses = plan.uses;
  // Sensors: complete triplets, 1..k without holes.
  int sensors = 0;
  for (int k = 0; k < kMaxRecordingSensors; ++k) {
    int have = 0;
    for (const char a : {'x', 'y', 'z'}) {
      const std::string n = fmt::format("b{}{}", k + 1, a);
      for (const auto& u : uses) have += u.quantity == n;
    }
    if (have != 0 && have != 3)
      throw InputError(fmt::format("{}: sensor b{} is incomplete: a mapping names b{}x, b{}y and b{}z or none of "
                                   "them",
                                   map.source, k + 1, k + 1, k + 1, k + 1));
    if (have == 3) {
      if (sensors != k)
        throw InputError(fmt::format("{}: sensor b{} is mapped but b{} is not; sensors are numbered from b1",
                                     map.source, k + 1, sensors + 1));
      sensors = k + 1;
    }
  }
  if (sensors == 0)
    throw InputError(fmt::format("{}: mapping {} names no vector sensor; a recording needs at least b1x, b1y, b1z",
                                 file, map.source));
  plan.sensors = sensors;

  // Lengths (when the reader knows them: binary formats; text columns are of one length).
  std::size_t n = 0;
  std::string first_col;
  auto check_len = [&](const std::string& col, std::size_t c) {
    if (c >= lengths.size()) return;
    const std::size_t len = lengths[c];
    if (first_col.empty()) {
      n = len;
      first_col = col;
    } else if (len != n) {
      throw InputError(fmt::format("{}: column '{}' has {} rows but '{}' has {}; a mapping takes columns of one "
                                   "length",
                                   file, col, len, first_col, n));
    }
  };
  for (std::size_t j = 0; j < uses.size(); ++j) {
    uses[j].index = column(uses[j].col, uses[j].quantity);
    uses[j].factor = unit_of(uses[j].col, kinds[j]);
    check_len(uses[j].col, uses[j].index);
  }
  if (map.time_column) {
    plan.time_index = column(*map.time_column, "t");
    plan.time_factor = unit_of(*map.time_column, Kind::kTime);
    check_len(*map.time_column, *plan.time_index);
  }
  if (opt.line) {
    if (!map.line_column)
      throw InputError(fmt::format("--line: mapping {} names no line_column", map.source));
    plan.line_index = column(*map.line_column, "line selection");
    check_len(*map.line_column, *plan.line_index);
  }
  plan.rows = n;
  // The sample rate (t = row / fs); its errors come after the line selection's.
  if (!map.time_column && (map.fs_scalar || map.fs_hz)) {
    double fs = 0;
    if (map.fs_scalar) {
      const auto it = table.scalars.find(*map.fs_scalar);
      if (it == table.scalars.end())
        plan.fs_error = fmt::format("{}: mapping {} takes the sample rate from scalar '{}', which the file lacks",
                                    file, map.source, *map.fs_scalar);
      else
        fs = it->second;
    } else {
      fs = *map.fs_hz;
    }
    if (plan.fs_error.empty() && (!(fs > 0) || !std::isfinite(fs)))
      plan.fs_error = fmt::format("{}: sample rate {} Hz: expected a positive number", file, fs);
    plan.fs_hz = fs;
  }
  plan.has_t = map.time_column || map.fs_scalar || map.fs_hz;
  for (std::size_t k = 0; k < static_cast<std::size_t>(sensors); ++k)
    for (std::size_t a = 0; a < 3; ++a) {
      const std::string nm = fmt::format("b{}{}", k + 1, "xyz"[a]);
      for (std::size_t j = 0; j < uses.size(); ++j)
        if (uses[j].quantity == nm) plan.sensor_use[k][a] = j;
    }
  if (plan.has_t) plan.names.push_back("t");
  for (const auto& u : uses) plan.names.push_back(u.quantity);
  // Attitude is a group: all three or none (as the recording reader wants).
  const int att = int(std::count(plan.names.begin(), plan.names.end(), "roll")) +
                  int(std::count(plan.names.begin(), plan.names.end(), "pitch")) +
                  int(std::count(plan.names.begin(), plan.names.end(), "yaw"));
  if (att != 0 && att != 3)
    plan.attitude_error = fmt::format("{}: attitude is incomplete: a mapping names roll, pitch and yaw or none of "
                                      "them",
                                      map.source);
  return plan;
}

void RefuseTextInUsedColumns(const ColumnTable& table, const ColumnPlan& plan) {
  if (table.text_fields.empty()) return;
  for (const ColumnPlan::Use& u : plan.uses) table.RefuseText(u.index);
  if (plan.time_index) table.RefuseText(*plan.time_index);
  if (plan.line_index) table.RefuseText(*plan.line_index);
}

ImportedTable ApplyColumnMap(const ColumnTable& table, const ColumnMap& map, const ImportOptions& opt) {
  const std::string& file = table.source;
  std::vector<std::size_t> lengths;
  for (const auto& c : table.columns) lengths.push_back(c.size());
  const ColumnPlan plan = PlanColumnMap(table, map, opt, lengths);
  RefuseTextInUsedColumns(table, plan);
  const std::size_t n = plan.rows;
  const auto& uses = plan.uses;
  std::vector<std::size_t> rows;
  if (opt.line) {
    const auto& lc = table.columns[*plan.line_index];
    for (std::size_t r = 0; r < n; ++r)
      if (lc[r] == *opt.line) rows.push_back(r);
    if (rows.empty()) {
      std::vector<double> lines;
      for (double v : lc)
        if (std::find(lines.begin(), lines.end(), v) == lines.end() && !std::isnan(v)) lines.push_back(v);
      throw InputError(fmt::format("{}: --line {}: no rows with {} = {} (the file has lines {})", file, *opt.line,
                                   *map.line_column, *opt.line, fmt::join(lines, ", ")));
    }
  } else {
    for (std::size_t r = 0; r < n; ++r) rows.push_back(r);
  }

  ImportedTable out;
  out.rows = rows.size();
  out.sensors = plan.sensors;
  // Time.
  std::vector<double> t(rows.size());
  if (plan.time_index) {
    const auto& tc = table.columns[*plan.time_index];
    const double f = plan.time_factor;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      t[i] = tc[rows[i]] * f;
      if (!std::isfinite(t[i]))
        throw InputError(fmt::format("{}: {}, column {} (t): missing value", file, table.WhereRow(rows[i]),
                                     *map.time_column));
    }
  } else if (plan.has_t) {
    if (!plan.fs_error.empty()) throw InputError(plan.fs_error);
    for (std::size_t i = 0; i < rows.size(); ++i) t[i] = static_cast<double>(i) / plan.fs_hz;
  }
  if (plan.has_t && rows.size() > 1) {
    std::vector<double> dt(rows.size() - 1);
    for (std::size_t i = 0; i + 1 < rows.size(); ++i) {
      dt[i] = t[i + 1] - t[i];
      if (!(dt[i] > 0))
        throw InputError(fmt::format("{}: {}: t = {} s does not increase after {} s on the {} before", file,
                                     table.WhereRow(rows[i + 1]), t[i + 1], t[i], table.row_word));
    }
    std::vector<double> sorted = dt;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double med = sorted[sorted.size() / 2];
    for (std::size_t i = 0; i < dt.size(); ++i)
      if (dt[i] > 1.5 * med) throw InputError(GapMessage(file, table.WhereRow(rows[i + 1]), t[i + 1], t[i], med, map));
  }
  if (plan.has_t) {
    out.names.push_back("t");
    out.columns.push_back(std::move(t));
  }
  // Values, converted; sensor axes permuted.
  std::vector<std::vector<double>> vals;
  for (const auto& u : uses) {
    const auto& src = table.columns[u.index];
    const double f = u.factor;
    std::vector<double> v(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      v[i] = src[rows[i]] * f;
      if (!std::isfinite(v[i]))
        throw InputError(fmt::format("{}: {}, column {} ({}): missing value", file, table.WhereRow(rows[i]), u.col,
                                     u.quantity));
    }
    vals.push_back(std::move(v));
  }
  for (std::size_t k = 0; k < static_cast<std::size_t>(plan.sensors); ++k) {
    const auto& idx = plan.sensor_use[k];
    const auto& ax = map.axes[k];
    if (ax == std::array<int, 3>{1, 2, 3}) continue;
    std::array<std::vector<double>, 3> sensor = {vals[idx[0]], vals[idx[1]], vals[idx[2]]};
    for (std::size_t a = 0; a < 3; ++a) {
      const int v = ax[a];
      const double sign = v < 0 ? -1.0 : 1.0;
      const auto& from = sensor[static_cast<std::size_t>(std::abs(v) - 1)];
      for (std::size_t i = 0; i < rows.size(); ++i) vals[idx[a]][i] = sign * from[i];
    }
  }
  for (std::size_t j = 0; j < uses.size(); ++j) {
    out.names.push_back(uses[j].quantity);
    out.columns.push_back(std::move(vals[j]));
  }
  if (!plan.attitude_error.empty()) throw InputError(plan.attitude_error);
  return out;
}

std::string GapMessage(const std::string& file, const std::string& where, double t, double t_before, double median,
                       const ColumnMap& map) {
  return fmt::format("{}: {}: gap in t: {} s after {} s, where samples are {} s apart{}", file, where, t, t_before,
                     median,
                     map.line_column ? fmt::format("; the file holds several flight lines ({}): import one with --line",
                                                   *map.line_column)
                                     : std::string("; split the file at the gap"));
}

}  // namespace gradcomp
