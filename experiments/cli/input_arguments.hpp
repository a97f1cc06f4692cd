// Every file named on the command line is an input of the command (model/io/
// input_files.hpp), so that no command's output can replace one, whatever the command.
#pragma once

#include <CLI/CLI.hpp>

#include "model/io/input_files.hpp"

namespace gradcomp::cli {

// Notes in `inputs` every value of every option and positional argument of the chosen
// subcommand except --out, the output: a value that names a file (also a piece of a
// comma-separated list, and the value of a key=value) is that file; a run directory
// (one with results.sqlite or manifest.json) is the files the run wrote (for `table`,
// which reads the database alone and rewrites the tables derived from it, the store
// without those tables). Then refuses
// at once an existing --out file that is one of them (InputError), before any work.
void NoteInputArguments(const CLI::App& app, InputFiles& inputs);

}  // namespace gradcomp::cli
