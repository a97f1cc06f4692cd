#include "experiments/usecase/field.hpp"

#include <array>
#include <cmath>
#include <functional>
#include <fmt/format.h>
#include <iterator>
#include <nlohmann/json.hpp>

#include "model/io/flight_import.hpp"

namespace gradcomp {

MagneticModel FieldModel(const FieldRequest& q) {
  return q.cof.empty() ? MagneticModel::Builtin() : MagneticModel::Load(q.cof);
}

// The point's four coordinates: where the request holds each, what names it, where it
// goes.
struct Coordinate {
  std::optional<double> FieldRequest::*value;
  std::string OptionNames::*name;
  double GeodeticPoint::*point;
};
constexpr Coordinate kCoordinates[] = {
    {&FieldRequest::latitude_deg, &OptionNames::latitude, &GeodeticPoint::latitude_deg},
    {&FieldRequest::longitude_deg, &OptionNames::longitude, &GeodeticPoint::longitude_deg},
    {&FieldRequest::height_km, &OptionNames::height, &GeodeticPoint::height_km},
    {&FieldRequest::decimal_year, &OptionNames::date, &GeodeticPoint::decimal_year},
};

GeodeticPoint FieldPoint(const FieldRequest& q) {
  std::vector<std::string> all, missing;
  GeodeticPoint p;
  for (const Coordinate& c : kCoordinates) {
    const std::string name = OptionNames::Bare(q.names.*c.name);
    all.push_back(name);
    if (!(q.*c.value)) missing.push_back(name);
    p.*c.point = (q.*c.value).value_or(0.0);
  }
  if (!missing.empty())
    throw InputError(fmt::format("the field at a point needs {} (missing: {}); or give a file of positions",
                                 fmt::join(all, ", "), fmt::join(missing, ", ")));
  return p;
}

FieldElements FieldAt(const MagneticModel& model, const GeodeticPoint& p, const OptionNames& names) {
  try {
    return model.Evaluate(p);
  } catch (const InputError& e) {
    throw InputError(fmt::format("{} {}, {} {}, {} {}, {} {}: {}", names.latitude, p.latitude_deg, names.longitude,
                                 p.longitude_deg, names.height, p.height_km, names.date, p.decimal_year, e.what()));
  }
}

namespace {

// The positions' columns: name in the file, what it is, and the request's value that
// stands in for a column the file lacks (none for lat and lon).
struct PositionColumn {
  const char* name;
  const char* what;
  std::optional<double> FieldRequest::*fallback;
  std::string OptionNames::*option;
};
constexpr PositionColumn kPositionColumns[] = {
    {"lat", "geodetic latitude in degrees", &FieldRequest::latitude_deg, &OptionNames::latitude},
    {"lon", "longitude in degrees east", &FieldRequest::longitude_deg, &OptionNames::longitude},
    {"height_km", "height above the WGS-84 ellipsoid in km", &FieldRequest::height_km, &OptionNames::height},
    {"date", "decimal year", &FieldRequest::decimal_year, &OptionNames::date},
};

}  // namespace

FieldTable FieldOfPositions(const MagneticModel& model, const FieldPositions& positions,
                            const std::function<std::string(std::size_t)>& where) {
  const std::size_t rows = positions[0].size();
  for (const std::vector<double>& c : positions)
    if (c.size() != rows) throw std::logic_error("FieldOfPositions: columns of different lengths");
  FieldTable out;
  const auto& elements = FieldElementColumns();
  for (const PositionColumn& c : kPositionColumns) out.names.emplace_back(c.name);
  for (const FieldElementColumn& e : elements) out.names.emplace_back(e.name);
  out.columns.assign(out.names.size(), std::vector<double>(rows));
  out.rows = rows;
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < positions.size(); ++c) {
      const double v = positions[c][r];
      if (!std::isfinite(v))
        throw InputError(fmt::format("{}, column '{}': expected a number ({}), got {}", where(r), kPositionColumns[c].name,
                                     kPositionColumns[c].what, v));
      out.columns[c][r] = v;
    }
    const GeodeticPoint p{positions[0][r], positions[1][r], positions[2][r], positions[3][r]};
    FieldElements f;
    try {
      f = model.Evaluate(p);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", where(r), e.what()));
    }
    for (std::size_t k = 0; k < elements.size(); ++k) out.columns[positions.size() + k][r] = f.*elements[k].value;
  }
  return out;
}

FieldTable FieldAlong(const MagneticModel& model, const FieldRequest& q) {
  const ColumnTable in = ReadFlightFile(q.positions);
  // Each position column from the file, or the request's value for every row.
  std::array<std::optional<std::size_t>, 4> found;
  std::size_t rows = 0;
  bool sized = false;
  for (std::size_t i = 0; i < found.size(); ++i) {
    const PositionColumn& c = kPositionColumns[i];
    found[i] = in.Find(c.name);
    const bool given = (q.*c.fallback).has_value();
    const std::string option = OptionNames::Bare(q.names.*c.option);
    if (found[i] && given)
      throw InputError(fmt::format("{}: has a column '{}' and {} is given: say it once", in.source, c.name, option));
    if (!found[i] && !given)
      throw InputError(fmt::format("{}: no column '{}' ({}; it has {}), nor is {} given", in.source, c.name, c.what,
                                   in.names.empty() ? "no columns" : fmt::format("{}", fmt::join(in.names, ", ")),
                                   option));
    if (!found[i]) continue;
    const std::size_t n = in.Numeric(*found[i]).size();
    if (sized && n != rows)
      throw InputError(fmt::format("{}: column '{}' has {} rows, the others {}", in.source, c.name, n, rows));
    rows = n, sized = true;
  }
  if (rows == 0) throw InputError(fmt::format("{}: no rows of positions", in.source));
  FieldPositions positions;
  for (std::size_t i = 0; i < found.size(); ++i)
    positions[i] = found[i] ? in.columns[*found[i]]
                            : std::vector<double>(rows, *(q.*kPositionColumns[i].fallback));
  return FieldOfPositions(model, positions,
                          [&](std::size_t r) { return fmt::format("{}: {}", in.source, in.WhereRow(r)); });
}

std::string FieldText(const MagneticModel& model, const GeodeticPoint& p, const FieldElements& e) {
  std::string s = fmt::format("{} at latitude {} deg, longitude {} deg, height {} km, date {}:\n", model.name(),
                              p.latitude_deg, p.longitude_deg, p.height_km, p.decimal_year);
  const auto& columns = FieldElementColumns();
  const std::size_t half = columns.size() / 2;  // each element, then its rate
  for (std::size_t i = 0; i < half; ++i) {
    const FieldElementColumn& v = columns[i];
    const FieldElementColumn& d = columns[half + i];
    s += fmt::format("  {:<34} {:>12.3f} {:<4} {:>10.3f} {}\n", v.description, e.*v.value, v.unit, e.*d.value, d.unit);
  }
  return s;
}

std::string FieldJson(const MagneticModel& model, const GeodeticPoint& p, const FieldElements& e) {
  nlohmann::ordered_json j;
  j["model"] = model.name();
  j["lat"] = p.latitude_deg, j["lon"] = p.longitude_deg, j["height_km"] = p.height_km, j["date"] = p.decimal_year;
  for (const FieldElementColumn& c : FieldElementColumns()) j[c.name] = e.*c.value;
  return j.dump(2) + "\n";
}

std::string FieldCsv(const FieldTable& t) {
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{}\n", fmt::join(t.names, ","));
  for (std::size_t r = 0; r < t.rows; ++r) {
    for (std::size_t c = 0; c < t.columns.size(); ++c) fmt::format_to(it, "{}{}", c ? "," : "", t.columns[c][r]);
    out.push_back('\n');
  }
  return std::string(out.data(), out.size());
}

}  // namespace gradcomp
