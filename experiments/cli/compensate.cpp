// gradcomp compensate: the command line of the compensation use case
// (experiments/usecase/compensate.hpp): parse, call, print.
#include <fmt/format.h>

#include "experiments/cli/commands.hpp"
#include "experiments/usecase/compensate.hpp"

namespace gradcomp::cli {

Runner AddCompensate(CLI::App& app) {
  auto q = std::make_shared<CompensationRequest>();
  CLI::App* sub = app.add_subcommand(
      "compensate",
      "Apply coefficients to a recording (seed eq. 18): adds gxx..gzz and gm_xx..gm_zz; for a tolles-lawson file "
      "f_tl_nT (the modelled interference) and f_c_nT (f_nT compensated); for an array-coefficients file gxx..gzz "
      "and gm_xx..gm_zz fitted to the N sensors' compensated and measured differences");
  AddRecordingOptions(*sub, q->recording, "; the rows skipped are not written");
  sub->add_option("--coeffs", q->coefficients, "Coefficients JSON from calibrate")->required();
  sub->add_option("--out", q->out, "Compensated CSV to write, or an HDF5 recording for a .h5/.hdf5 name")->required();
  sub->add_option("--array", q->array,
                  "TOML file with the recording's [array] table: refused unless it is the coefficients' array "
                  "(the recording's '# array positions_m' comment, which simulate writes, is checked too)");
  return [sub, q]() -> int {
    if (!sub->parsed()) return -1;
    for (const std::string& line : CompensateFile(*q, Console()).lines) fmt::print("{}\n", line);
    return kExitOk;
  };
}

}  // namespace gradcomp::cli
