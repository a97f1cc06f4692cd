// The files of a run directory, regenerated from its database: trials.csv,
// summary.csv, table.md, table.tex (manifest.json is written by the harness).
#pragma once

#include <string>

namespace gradcomp {

enum class TableFormat { kMarkdown, kLatex };

// Writes trials.csv, summary.csv, table.md and table.tex into dir (atomically each).
void WriteRunOutputs(const std::string& dir);
// The comparison table of a run directory. Throws InputError when dir holds no run.
std::string RunTable(const std::string& dir, TableFormat format);

}  // namespace gradcomp
