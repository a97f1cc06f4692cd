// gradcomp field: the command line of the field use case (experiments/usecase/field.hpp):
// the World Magnetic Model at a point, or along a file of positions. Parse, call, print.
#include <fmt/format.h>
#include <optional>

#include "experiments/cli/commands.hpp"
#include "experiments/usecase/field.hpp"
#include "model/io/atomic_file.hpp"

namespace gradcomp::cli {

namespace {
struct FieldArgs {
  FieldRequest q;
  std::string out;
  bool json = false;
};
}  // namespace

Runner AddField(CLI::App& app) {
  auto a = std::make_shared<FieldArgs>();
  CLI::App* sub = app.add_subcommand(
      "field", "The Earth's main field from the World Magnetic Model 2025 (X, Y, Z, H, F, inclination, "
               "declination and their secular variation) at a point, or at every row of a file of positions");
  sub->add_option("positions", a->q.positions,
                  "File of positions (CSV or any flight-data format): columns lat, lon (degrees), height_km and "
                  "date (decimal year), each of the last two unless given by its option below");
  sub->add_option("--lat", a->q.latitude_deg, "Geodetic latitude (degrees, north positive, WGS-84)");
  sub->add_option("--lon", a->q.longitude_deg, "Longitude (degrees, east positive)");
  sub->add_option("--height-km", a->q.height_km, "Height above the WGS-84 ellipsoid (km, -1 to 850)");
  sub->add_option("--date", a->q.decimal_year, "Decimal year, e.g. 2026.5 (within the model's five years)");
  sub->add_option("--cof", a->q.cof, "A COF coefficient file in place of the built-in WMM2025");
  sub->add_flag("--json", a->json, "A point: print JSON instead of text");
  sub->add_option("--out", a->out, "A file of positions: write the CSV here (atomically) instead of to stdout");
  return [sub, a]() -> int {
    if (!sub->parsed()) return -1;
    const MagneticModel model = FieldModel(a->q);
    if (a->q.positions.empty()) {
      if (!a->out.empty()) throw InputError("--out: only with a file of positions (a point is printed)");
      const GeodeticPoint p = FieldPoint(a->q);
      const FieldElements e = FieldAt(model, p, a->q.names);
      fmt::print("{}", a->json ? FieldJson(model, p, e) : FieldText(model, p, e));
      return kExitOk;
    }
    if (a->json) throw InputError("--json: only for a point (a file of positions gives a CSV)");
    const std::string csv = FieldCsv(FieldAlong(model, a->q));
    if (a->out.empty()) {
      fmt::print("{}", csv);
    } else {
      WriteFileAtomically(a->out, csv);
    }
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
