#include "estimators/setting_table.hpp"

#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <stdexcept>
#include <string_view>

namespace gradcomp {

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}

bool ParseDouble(std::string_view s, double* v) {
  auto res = std::from_chars(s.data(), s.data() + s.size(), *v);
  return res.ec == std::errc() && res.ptr == s.data() + s.size() && std::isfinite(*v);
}

bool ParseInteger(std::string_view s, long long* v) {
  auto res = std::from_chars(s.data(), s.data() + s.size(), *v);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

// A numeric range: each end optional, open or closed.
struct Interval {
  bool has_min = false, min_open = false, has_max = false, max_open = false;
  double min = 0, max = 0;
  bool Contains(double v) const {
    if (has_min && (min_open ? !(v > min) : !(v >= min))) return false;
    if (has_max && (max_open ? !(v < max) : !(v <= max))) return false;
    return true;
  }
};

Interval ParseInterval(const SettingSpec& spec) {
  const std::string_view r = Trim(spec.range);
  auto bad = [&]() -> Interval {
    throw std::logic_error(fmt::format("setting '{}': malformed range '{}'", spec.name, spec.range));
  };
  auto number = [&](std::string_view s) {
    double v = 0;
    if (!ParseDouble(Trim(s), &v)) bad();
    return v;
  };
  Interval in;
  if (r.empty()) return in;
  if (r.front() == '[' || r.front() == '(') {
    const auto comma = r.find(',');
    if (comma == std::string_view::npos || (r.back() != ']' && r.back() != ')')) return bad();
    in.has_min = in.has_max = true;
    in.min_open = r.front() == '(';
    in.max_open = r.back() == ')';
    in.min = number(r.substr(1, comma - 1));
    in.max = number(r.substr(comma + 1, r.size() - comma - 2));
    if (!(in.min <= in.max)) bad();
    return in;
  }
  for (const char* op : {">=", "<=", ">", "<"}) {
    const std::string_view o(op);
    if (r.substr(0, o.size()) != o) continue;
    const double v = number(r.substr(o.size()));
    if (o[0] == '>') in.has_min = true, in.min = v, in.min_open = o.size() == 1;
    else in.has_max = true, in.max = v, in.max_open = o.size() == 1;
    return in;
  }
  return bad();
}

std::vector<std::string> Choices(const SettingSpec& spec) {
  std::vector<std::string> out;
  std::string_view r = spec.range;
  while (true) {
    const auto bar = r.find('|');
    const std::string_view w = Trim(r.substr(0, bar));
    if (w.empty()) throw std::logic_error(fmt::format("setting '{}': malformed choices '{}'", spec.name, spec.range));
    out.emplace_back(w);
    if (bar == std::string_view::npos) break;
    r.remove_prefix(bar + 1);
  }
  return out;
}

}  // namespace

const char* ToString(SettingType t) {
  switch (t) {
    case SettingType::kNumber: return "number";
    case SettingType::kInteger: return "integer";
    case SettingType::kBool: return "boolean";
    case SettingType::kChoice: return "choice";
    case SettingType::kName: break;
  }
  return "name";
}

std::string RangeText(const SettingSpec& spec) {
  if (spec.type == SettingType::kBool) return "true | false";
  if (spec.type == SettingType::kChoice) return fmt::format("{}", fmt::join(Choices(spec), " | "));
  if (spec.type == SettingType::kNumber || spec.type == SettingType::kInteger) ParseInterval(spec);  // checks it
  return Trim(spec.range).empty() ? std::string("any") : std::string(Trim(spec.range));
}

std::string CheckSettingValue(const SettingSpec& spec, const std::string& value) {
  switch (spec.type) {
    case SettingType::kNumber:
    case SettingType::kInteger: {
      const Interval in = ParseInterval(spec);
      const bool integer = spec.type == SettingType::kInteger;
      const std::string what = fmt::format("{}{}", integer ? "an integer" : "a finite number",
                                           Trim(spec.range).empty() ? "" : " in " + RangeText(spec));
      double v = 0;
      long long i = 0;
      const bool parsed = integer ? ParseInteger(value, &i) : ParseDouble(value, &v);
      if (integer) v = static_cast<double>(i);
      if (!parsed || !in.Contains(v)) return fmt::format("expected {}, got '{}'", what, value);
      return "";
    }
    case SettingType::kBool:
      if (value == "true" || value == "false" || value == "1" || value == "0") return "";
      return fmt::format("expected true or false, got '{}'", value);
    case SettingType::kChoice:
      for (const auto& c : Choices(spec))
        if (c == value) return "";
      return fmt::format("expected {}, got '{}'", RangeText(spec), value);
    case SettingType::kName:
      if (!value.empty()) return "";
      return "expected a name, got an empty value";
  }
  return "";
}

}  // namespace gradcomp
