// The field use case: the World Magnetic Model's elements (model/wmm.hpp) at one point,
// or at every row of a file of positions. One flow under `gradcomp field` and the
// Python module's field().
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "experiments/usecase/request.hpp"
#include "model/wmm.hpp"

namespace gradcomp {

struct FieldRequest {
  // The point, or (with `positions`) the values of the columns a file lacks.
  std::optional<double> latitude_deg, longitude_deg, height_km, decimal_year;
  // A file of positions (any flight-data format): columns lat and lon (degrees),
  // height_km and date (decimal year) unless given above. Empty: one point.
  std::string positions;
  std::string cof;  // a COF coefficient file; empty: the built-in WMM2025
  OptionNames names = OptionNames::CommandLine();
};

// The model a request names (the built-in one, or its COF file read).
MagneticModel FieldModel(const FieldRequest& q);

// The request's one point: InputError naming each option that is missing.
GeodeticPoint FieldPoint(const FieldRequest& q);
// The elements there: InputError naming the options when the point is outside the
// model (a latitude beyond the poles, a height or date outside its range).
FieldElements FieldAt(const MagneticModel& model, const GeodeticPoint& p, const OptionNames& names);

// Every row of the positions file: the positions as used (lat, lon, height_km, date)
// and each element of FieldElementColumns(), a column each. InputError naming the file,
// the row or line and the column for a missing column or a bad value.
struct FieldTable {
  std::vector<std::string> names;          // lat, lon, height_km, date, then the elements
  std::vector<std::vector<double>> columns;  // columns[c][row]
  std::size_t rows = 0;
};
FieldTable FieldAlong(const MagneticModel& model, const FieldRequest& q);
// The same for positions already in memory: lat, lon, height_km and date columns of one
// length; `where(r)` names row r in messages (e.g. "pos.csv: line 5").
using FieldPositions = std::array<std::vector<double>, 4>;
FieldTable FieldOfPositions(const MagneticModel& model, const FieldPositions& positions,
                            const std::function<std::string(std::size_t)>& where);

// The point's elements as the command prints them: text (a line per element with its
// rate) and JSON (the point, the model and every element by its table name).
std::string FieldText(const MagneticModel& model, const GeodeticPoint& p, const FieldElements& e);
std::string FieldJson(const MagneticModel& model, const GeodeticPoint& p, const FieldElements& e);
// The table as CSV, numbers in shortest round-trip form.
std::string FieldCsv(const FieldTable& t);

}  // namespace gradcomp
