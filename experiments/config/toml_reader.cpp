#include "experiments/config/toml_reader.hpp"

#include "model/io/atomic_file.hpp"
#include "model/suggest.hpp"

#include <cmath>
#include <fmt/format.h>
#include <sstream>

namespace gradcomp {

std::string ScalarNodeText(const toml::node& n) {
  if (auto i = n.as_integer()) return fmt::format("{}", i->get());
  if (auto f = n.as_floating_point()) return fmt::format("{}", f->get());
  if (auto s = n.as_string()) return s->get();
  if (auto b = n.as_boolean()) return b->get() ? "true" : "false";
  throw InputError("estimator settings must be numbers, strings or booleans");
}

toml::table ParseTomlFile(const std::string& path) {
  try {
    // Read as every file is (a directory is an error, never an empty table).
    return toml::parse(ReadWholeFile(path, "a TOML file"), path);
  } catch (const toml::parse_error& e) {
    const auto& src = e.source();
    if (src.begin.line == 0)
      throw InputError(fmt::format("{}: {}", path, e.description()));
    throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", path, src.begin.line,
                                 src.begin.column, e.description()));
  }
}

TomlReader::TomlReader(const toml::table& table, std::string file, std::string prefix)
    : table_(table), file_(std::move(file)), prefix_(std::move(prefix)) {}

std::string TomlReader::Where(const std::string& key) const {
  const toml::node* n = table_.get(key);
  const auto& src = n ? n->source() : table_.source();
  if (src.begin.line > 0) return fmt::format("{}:{}: {}", file_, src.begin.line, Path(key));
  return fmt::format("{}: {}", file_, Path(key));
}

void TomlReader::Fail(const std::string& key, const std::string& expected) const {
  throw InputError(fmt::format("{}: expected {}", Where(key), expected));
}

const toml::node* TomlReader::Get(const std::string& key) {
  used_.insert(key);
  return table_.get(key);
}

std::optional<double> TomlReader::Number(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  double v;
  if (auto i = n->as_integer()) v = static_cast<double>(i->get());
  else if (auto f = n->as_floating_point()) v = f->get();
  else Fail(key, "a number");
  if (!std::isfinite(v)) Fail(key, "a finite number");
  return v;
}

std::optional<long long> TomlReader::Integer(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  if (auto i = n->as_integer()) return i->get();
  if (auto f = n->as_floating_point()) {
    const double v = f->get();
    if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 9e15) return static_cast<long long>(v);
  }
  Fail(key, "an integer");
}

std::optional<std::string> TomlReader::String(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  if (auto s = n->as_string()) return s->get();
  Fail(key, "a string");
}

std::optional<bool> TomlReader::Bool(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  if (auto b = n->as_boolean()) return b->get();
  Fail(key, "true or false");
}

namespace {
bool ToNumbers(const toml::array& a, std::vector<double>* out) {
  out->clear();
  for (const auto& el : a) {
    if (auto i = el.as_integer()) out->push_back(static_cast<double>(i->get()));
    else if (auto f = el.as_floating_point()) out->push_back(f->get());
    else return false;
    if (!std::isfinite(out->back())) return false;
  }
  return true;
}
}  // namespace

std::optional<std::vector<double>> TomlReader::Numbers(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  std::vector<double> v;
  const toml::array* a = n->as_array();
  if (!a || !ToNumbers(*a, &v)) Fail(key, "an array of finite numbers");
  return v;
}

std::optional<Vec3> TomlReader::Vector3(const std::string& key) {
  auto v = Numbers(key);
  if (!v) return std::nullopt;
  if (v->size() != 3) Fail(key, fmt::format("an array of 3 numbers, got {}", v->size()));
  return Vec3((*v)[0], (*v)[1], (*v)[2]);
}

const toml::array* TomlReader::SizedArray(const std::string& key, std::size_t n, const std::string& expected) {
  const toml::node* node = Get(key);
  if (!node) return nullptr;
  const toml::array* a = node->as_array();
  if (!a || a->size() != n) Fail(key, expected);
  return a;
}

Vec3 TomlReader::Row3(const toml::node& el, const std::string& key, const std::string& expected) const {
  std::vector<double> row;
  const toml::array* r = el.as_array();
  if (!r || !ToNumbers(*r, &row) || row.size() != 3) Fail(key, expected);
  return Vec3(row[0], row[1], row[2]);
}

std::optional<std::vector<Vec3>> TomlReader::Vectors3(const std::string& key, std::size_t n) {
  const std::string expected = fmt::format("an array of {} arrays of 3 numbers", n);
  const toml::array* a = SizedArray(key, n, expected);
  if (!a) return std::nullopt;
  std::vector<Vec3> out;
  for (const auto& el : *a) out.push_back(Row3(el, key, expected));
  return out;
}

std::optional<std::vector<Mat3>> TomlReader::Matrices3(const std::string& key, std::size_t n) {
  const std::string expected = fmt::format("an array of {} 3x3 matrices (arrays of 3 rows of 3 numbers)", n);
  const toml::array* a = SizedArray(key, n, expected);
  if (!a) return std::nullopt;
  std::vector<Mat3> out;
  for (const auto& el : *a) {
    const toml::array* m = el.as_array();
    if (!m || m->size() != 3) Fail(key, expected);
    Mat3 mat;
    for (std::size_t r = 0; r < 3; ++r) mat.row(static_cast<int>(r)) = Row3((*m)[r], key, expected).transpose();
    out.push_back(mat);
  }
  return out;
}

std::optional<std::vector<std::string>> TomlReader::Strings(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return std::nullopt;
  if (auto s = n->as_string()) return std::vector<std::string>{s->get()};
  const toml::array* a = n->as_array();
  if (!a) Fail(key, "a string or an array of strings");
  std::vector<std::string> out;
  for (const auto& el : *a) {
    auto s = el.as_string();
    if (!s) Fail(key, "a string or an array of strings");
    out.push_back(s->get());
  }
  return out;
}

const toml::table* TomlReader::Table(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return nullptr;
  if (auto t = n->as_table()) return t;
  Fail(key, "a table");
}

const toml::array* TomlReader::Array(const std::string& key) {
  const toml::node* n = Get(key);
  if (!n) return nullptr;
  if (auto a = n->as_array()) return a;
  Fail(key, "an array");
}

void TomlReader::RejectUnknown() const {
  for (const auto& [k, v] : table_) {
    const std::string key(k.str());
    if (!used_.count(key)) {
      const auto& src = v.source();
      const std::string where = src.begin.line > 0 ? fmt::format("{}:{}", file_, src.begin.line) : file_;
      std::vector<std::string> known;
      for (const auto& u : used_)
        if (!table_.contains(u)) known.push_back(u);  // the keys this table takes that the file does not give
      const std::string hint = DidYouMean(key, known);
      throw InputError(fmt::format("{}: unknown key '{}'{}", where, Path(key),
                                   hint.empty() && !prefix_.empty()
                                       ? fmt::format(" (not a key of [{}]; it takes: {})", prefix_, fmt::join(used_, ", "))
                                       : hint));
    }
  }
}

}  // namespace gradcomp
