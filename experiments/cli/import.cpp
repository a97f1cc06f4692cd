// gradcomp import: a foreign flight-data file (MATLAB .mat, HDF5, SGL XYZ, CSV) and a
// column mapping -> a gradcomp recording CSV.
#include <fmt/format.h>

#include <optional>

#include "experiments/cli/commands.hpp"
#include "model/io/column_map.hpp"
#include "model/common.hpp"
#include "model/io/flight_import.hpp"
#include "model/io/import_stream.hpp"

namespace gradcomp::cli {

namespace {
struct ImportArgs {
  std::string file, out, map, format, separator, decimal, print_map;
  std::optional<double> line;
};

char DialectChar(const std::string& s, const char* option) {
  if (s.empty()) return 0;
  if (s == "tab" || s == "\\t" || s == "\t") return '\t';
  if (s == "," || s == ";" || s == ".") return s[0];
  throw InputError(fmt::format("{} '{}': expected {}", option, s,
                               std::string(option) == "--decimal" ? "'.' or ','" : "',', ';' or tab"));
}
}  // namespace

Runner AddImport(CLI::App& app) {
  auto a = std::make_shared<ImportArgs>();
  CLI::App* sub = app.add_subcommand(
      "import",
      "Read a flight-data file (MATLAB .mat v5/v7.3, HDF5 .h5, SGL .xyz, CSV) into a recording CSV through a "
      "column mapping");
  sub->add_option("file", a->file, "Flight-data file");
  sub->add_option("--out", a->out,
                  "Recording to write (t, roll, pitch, yaw, b1x.., f_nT as mapped): CSV, or HDF5 for a .h5/.hdf5 name");
  sub->add_option("--map", a->map,
                  "Column mapping: a built-in name (magnav-tl, sgl) or a mapping TOML file; default: the file "
                  "already uses gradcomp's column names");
  sub->add_option("--line", a->line, "Keep only the rows of this flight line (the mapping's line_column)");
  sub->add_option("--format", a->format, "csv, xyz, mat or hdf5 (default: from the name or the first bytes; a pipe, whose bytes cannot be looked at first, needs csv or xyz)");
  sub->add_option("--separator", a->separator, "CSV separator: ',', ';' or tab (default: from the header)");
  sub->add_option("--decimal", a->decimal, "CSV decimal mark: '.' or ',' (default: detected)");
  sub->add_option("--print-map", a->print_map, "Print a built-in mapping (to copy and edit) and exit");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    if (!a->print_map.empty()) {
      const std::string_view text = BuiltinMapText(a->print_map);
      if (text.empty())
        throw InputError(fmt::format("--print-map {}: no such built-in mapping; built-in: {}", a->print_map,
                                     fmt::join(BuiltinMapNames(), ", ")));
      fmt::print("{}", text);
      return 0;
    }
    if (a->file.empty()) throw InputError("import: a flight-data file is required (gradcomp import FILE --out REC.csv)");
    if (a->out.empty()) throw InputError("import: --out REC.csv is required");
    CsvDialect dialect;
    dialect.separator = DialectChar(a->separator, "--separator");
    dialect.decimal = DialectChar(a->decimal, "--decimal");
    if (dialect.separator == '.') throw InputError("--separator '.': expected ',', ';' or tab");
    if (dialect.decimal == ';' || dialect.decimal == '\t') throw InputError("--decimal: expected '.' or ','");
    std::optional<FlightFormat> format;
    if (!a->format.empty()) format = FlightFormatFromString(a->format);
    // A chunk of rows at a time (model/io/import_stream.hpp): the file's header now, its
    // rows as they are mapped and written.
    FlightChunkReader reader(a->file, format, dialect);
    const ColumnTable& table = reader.header();
    ColumnMap map;
    try {
      if (a->map.empty()) {
        map = IdentityMap(table);
        if (!table.Find("b1x"))
          throw InputError(fmt::format("{}: the file has no column b1x; name a mapping with --map {} or --map "
                                       "MAP.toml (gradcomp import --print-map NAME shows one to copy)",
                                       a->file, fmt::join(BuiltinMapNames(), "|")));
      } else {
        map = LoadColumnMap(a->map);
      }
    } catch (const InputError&) {
      reader.Drain();  // an error in the file comes first, as when it was read whole
      throw;
    }
    ImportOptions opt;
    opt.line = a->line;
    const std::string how = a->map.empty() ? "its own column names" : "mapping " + a->map;
    const std::string comment = fmt::format("imported by gradcomp import from {} with {}{}", a->file, how,
                                            a->line ? fmt::format(", line {}", *a->line) : std::string());
    // A .h5 / .hdf5 --out is written as an HDF5 recording (one dataset per column).
    const ImportSummary t = ImportFlightChunks(reader, map, opt, a->out, comment);
    fmt::print("wrote {}: {} rows, columns {} (from {}, {})\n", a->out, t.rows, fmt::join(t.names, ","), a->file,
               how);
    return 0;
  };
}

}  // namespace gradcomp::cli
