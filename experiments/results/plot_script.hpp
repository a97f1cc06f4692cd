// The figures come from scripts/plot.py (python3 with matplotlib and numpy): how the
// C++ commands find it and run it.
#pragma once

#include <string>

namespace gradcomp {

// scripts/plot.py of the source tree, found from the working directory or from the
// executable's location upwards; empty when not found.
std::string FindPlotScript();

// True when /usr/bin/python3 can import matplotlib and numpy.
bool PythonHasMatplotlib();

// Runs `python3 SCRIPT RUN_DIR --out OUT_DIR --format FORMATS` without a shell (any
// path is passed as it is). The script's progress lines ("wrote ...") go to stderr, or
// nowhere when quiet; its error messages always reach stderr. Returns its exit status
// (127 when it could not be started).
int RunPlotScript(const std::string& script, const std::string& run_dir, const std::string& out_dir,
                  const std::string& formats, bool quiet);

}  // namespace gradcomp
