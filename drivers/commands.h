// The subcommands of rverepair. Each registers its options on the CLI11 app
// and returns the function that runs it (returning an exit code).
#pragma once

#include "drivers/cli_common.h"

#include <CLI/CLI.hpp>

#include <functional>

namespace rve::cli {

using Command = std::function<int()>;

Command register_detect(CLI::App& app, const GlobalOptions& g);
Command register_check(CLI::App& app, const GlobalOptions& g);
Command register_repair(CLI::App& app, const GlobalOptions& g);
Command register_generate(CLI::App& app, const GlobalOptions& g);
Command register_batch(CLI::App& app, const GlobalOptions& g);

}  // namespace rve::cli
