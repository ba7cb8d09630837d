// The subcommands of rverepair. Each registers its options on the CLI11 app
// and returns the function that runs it (returning an exit code).
#pragma once

#include "drivers/cli_common.h"

#include <CLI/CLI.hpp>

#include <functional>

namespace rve::cli {

using Command = std::function<int()>;

// Number checks for options. CLI11's own (Range, PositiveNumber,
// NonNegativeNumber) let NaN through (it fails none of their comparisons:
// `--tolerance nan` ran) and print their bound as DBL_MAX written out in
// full; these refuse NaN and say what is wanted in a few words.
// A number x with lo <= x <= hi (NaN refused; infinities only where a bound is one).
CLI::Validator number_in(double lo, double hi);
CLI::Validator positive_number();      // a finite x > 0
CLI::Validator non_negative_number();  // a finite x >= 0
CLI::Validator gmsh_file();            // io::gmsh_path_problem says nothing
CLI::Validator xdmf_named_file();      // io::xdmf_name_problem says nothing (an .h5 with its .xmf)

Command register_detect(CLI::App& app, const GlobalOptions& g);
Command register_check(CLI::App& app, const GlobalOptions& g);
Command register_repair(CLI::App& app, const GlobalOptions& g);
Command register_generate(CLI::App& app, const GlobalOptions& g);
Command register_batch(CLI::App& app, const GlobalOptions& g);

}  // namespace rve::cli
