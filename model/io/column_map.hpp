// Column mappings (--map): which source column of a foreign flight-data file is which
// gradcomp quantity, in which unit, and how each sensor's axes map onto the body
// axes. The built-in mappings (model/io/maps/*.toml) are ordinary mapping files, embedded
// in the program so that they work from anywhere; `gradcomp import --map NAME` uses
// them, `--map FILE.toml` a user's own.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "model/io/column_table.hpp"
#include "model/recording.hpp"

namespace gradcomp {

// Every sensor's axes as the body's (+x, +y, +z).
inline std::array<std::array<int, 3>, kMaxRecordingSensors> IdentityAxes() {
  std::array<std::array<int, 3>, kMaxRecordingSensors> a{};
  a.fill({1, 2, 3});
  return a;
}

struct ColumnMap {
  std::string source;                       // file name or "built-in map 'sgl'", for messages
  std::optional<std::string> time_column;   // t from this column (s)
  std::optional<std::string> fs_scalar;     // or t = row / fs with fs a scalar of the file
  std::optional<double> fs_hz;              // or a fixed fs
  // quantity -> source column (t excluded), in the order the file lists them.
  std::vector<std::pair<std::string, std::string>> columns;
  std::string field_unit = "nT";
  std::vector<std::pair<std::string, std::string>> units;  // source column -> unit
  // axes[k][i]: body axis i of sensor k+1 = sign * sensor axis |v| - 1 (v = +-1..3).
  std::array<std::array<int, 3>, kMaxRecordingSensors> axes = IdentityAxes();
  std::optional<std::string> line_column;
};

// Strict: unknown keys, quantities, units or axes are InputErrors naming the file,
// line and key.
ColumnMap ParseColumnMap(std::string_view toml_text, const std::string& source);
// A built-in name (magnav-tl, sgl) or a path to a mapping file.
ColumnMap LoadColumnMap(const std::string& name_or_path);
std::vector<std::string> BuiltinMapNames();
// Text of a built-in map (empty when there is none of that name).
std::string_view BuiltinMapText(const std::string& name);

// The identity mapping: every gradcomp quantity the file holds under its own name
// (t, roll, pitch, yaw, b1x..b4z, f_nT), in nT, deg and s.
ColumnMap IdentityMap(const ColumnTable& table);

struct ImportOptions {
  std::optional<double> line;  // keep only rows whose line_column equals this
};

// A recording's columns in gradcomp's names and units (nT, s, deg): t, roll, pitch,
// yaw, b1x..b4z, f_nT, those the map provides, in that order.
struct ImportedTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::size_t rows = 0;
  int sensors = 0;  // complete vector sensors 1..sensors
};

// Applies a mapping. InputError (naming the file, the source column, the quantity and
// the row or line) for: a mapped column or scalar the file lacks (saying what the file
// has under that name when it is a matrix or text), a missing value in a mapped
// column, columns of different lengths, an incomplete sensor, a time that does not
// increase or jumps (a gap of more than 1.5 median steps), a line that is not there.
ImportedTable ApplyColumnMap(const ColumnTable& table, const ColumnMap& map, const ImportOptions& opt = {});

// What a mapping takes from a file, checked against the file's names (and the column
// lengths, when known): the part of ApplyColumnMap that needs no row, shared with the
// chunked import (model/io/import_stream.hpp). Throws ApplyColumnMap's InputErrors for the
// mapping and the names; the sample rate's and the attitude's errors are kept for
// after the row checks, where ApplyColumnMap reports them.
struct ColumnPlan {
  struct Use {
    std::string quantity, col;  // gradcomp quantity, source column
    std::size_t index = 0;      // the source column's index in the table
    double factor = 1.0;        // to nT or deg
  };
  std::vector<Use> uses;  // recording order, t excluded
  int sensors = 0;
  std::size_t rows = 0;  // the used columns' common length (0 when no length is known)
  bool has_t = false;    // a time column or a sample rate
  std::optional<std::size_t> time_index;  // the time column
  double time_factor = 1.0;
  double fs_hz = 0;         // t = kept row / fs when there is no time column
  std::string fs_error;     // why the sample rate cannot be used (empty: it can)
  std::optional<std::size_t> line_index;  // the line column, with --line
  // sensor_use[k][a]: the use holding body axis a of sensor k+1.
  std::array<std::array<std::size_t, 3>, kMaxRecordingSensors> sensor_use{};
  std::vector<std::string> names;  // the output columns: t (when has_t), then the uses
  std::string attitude_error;      // roll, pitch, yaw named in part (empty: fine)
};
// InputError for text in a column the plan reads (ColumnTable::text_fields): the
// columns it maps, its time column and its line column; other columns may hold text.
void RefuseTextInUsedColumns(const ColumnTable& table, const ColumnPlan& plan);
// lengths[c]: rows of table column c; empty when the columns are of one length (text).
ColumnPlan PlanColumnMap(const ColumnTable& table, const ColumnMap& map, const ImportOptions& opt,
                         const std::vector<std::size_t>& lengths);
// The message for a gap in t at `where` ("line 12", "row 7").
std::string GapMessage(const std::string& file, const std::string& where, double t, double t_before, double median,
                       const ColumnMap& map);

}  // namespace gradcomp
