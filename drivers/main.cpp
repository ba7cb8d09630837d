// rverepair: repairs the tow meshes of textile RVEs. The only place that
// catches everything and turns it into an exit code.
#include "core/error.h"
#include "drivers/allocator.h"
#include "drivers/cli_common.h"
#include "drivers/commands.h"
#include "core/versions.h"
#include "io/versions.h"
#include "parallel/mpi_context.h"
#include "parallel/versions.h"

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include <tbb/info.h>

#include <cstdio>
#include <exception>
#include <string>
#include <new>

namespace {

int run(int argc, char** argv, const rve::parallel::MpiContext& mpi) {
  using namespace rve::cli;
  GlobalOptions g;
  CLI::App app{"rverepair " RVE_VERSION
               ": makes the tow meshes of textile RVEs conforming along their intersection curves.\n"
               "Exit codes: 0 ok, 1 usage, 2 input error, 3 findings (unusable tows, self-intersections,\n"
               "open curves, failed repairs), 4 output error, 5 internal error."};
  app.require_subcommand(1);
  app.set_version_flag("--version", RVE_VERSION);
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "Only warnings and errors");
  app.add_flag("-v,--verbose", verbose, "Debug detail");
  // (At most 65536, as a job file's "threads": 1e8 hung in TBB's allocation.)
  app.add_option("-t,--threads", g.threads, "Worker threads (default: all cores; at most 65536)")
      ->check(number_in(0, 65536));
  app.add_option("--progress-interval", g.progress_interval_s,
                 "Seconds between progress lines when stderr is not a terminal")
      ->check(positive_number());

  std::vector<std::pair<CLI::App*, Command>> commands;
  auto add = [&](const char* name, Command c) { commands.emplace_back(app.get_subcommand(name), std::move(c)); };
  add("detect", register_detect(app, g));
  add("check", register_check(app, g));
  add("generate", register_generate(app, g));
  add("batch", register_batch(app, g));
  add("repair", register_repair(app, g));
  // Global flags are accepted after the subcommand too.
  for (auto& [sub, cmd] : commands) sub->fallthrough();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  g.verbosity = quiet ? Verbosity::kQuiet : verbose ? Verbosity::kVerbose : Verbosity::kNormal;
  // Under mpirun only rank 0 prints (progress, tables, warnings, errors:
  // every rank raises the same error, parallel/mpi_context.h).
  if (!mpi.is_root()) g.verbosity = Verbosity::kQuiet;
  setup_logging(g);
  if (!mpi.is_root()) spdlog::set_level(spdlog::level::off);
  if (spdlog::should_log(spdlog::level::debug)) {
    std::string line;
    for (int k = 0; k < argc; ++k) line += (k ? " " : "") + std::string(argv[k]);
    const int threads = mpi.threads_for(g.threads);
    spdlog::debug("rverepair {} ({}, {}, {}, CLI11 {}); {} threads", RVE_VERSION, rve::core_library_versions(),
                  rve::parallel::library_versions(), rve::io::library_versions(), CLI11_VERSION,
                  threads > 0 ? threads : tbb::info::default_concurrency());
    spdlog::debug("command: {}", line);
  }
  spdlog::debug("malloc huge pages: {}", huge_pages_state());
  try {
    for (auto& [sub, cmd] : commands) {
      if (!sub->parsed()) continue;
      // Under mpirun, detect and repair split their work over the ranks and
      // batch shares its jobs; the other commands run on rank 0 alone (on
      // every rank they would write the same files at once).
      const std::string name = sub->get_name();
      if (!mpi.is_root() && name != "detect" && name != "repair" && name != "batch") return kExitOk;
      // detect and repair read their input while MPI starts (their first
      // collective waits for it); batch calls MPI itself.
      if (name != "detect" && name != "repair") mpi.wait_started();
      return cmd();
    }
    return kExitUsage;
  } catch (const CLI::Error& e) {
    spdlog::error("{}", e.what());
    return kExitUsage;
  } catch (const OutputError& e) {
    spdlog::error("{}", e.what());
    return kExitOutput;
  } catch (const rve::Error& e) {
    spdlog::error("{}", e.what());
    return kExitInput;
  } catch (const std::bad_alloc&) {
    spdlog::error("out of memory");
    return kExitInternal;
  } catch (const std::exception& e) {
    spdlog::error("internal error: {}", e.what());
    return kExitInternal;
  }
}

}  // namespace

int main(int argc, char** argv) {
  rve::cli::use_huge_pages(argv);  // may re-execute this program once, before anything starts
  rve::cli::keep_freed_memory();
  rve::cli::install_signal_cleanup();
  // MPI only when started by mpirun (parallel/mpi_context.h).
  rve::parallel::MpiContext mpi(&argc, &argv);
  const int rc = run(argc, argv, mpi);
  // Every rank ends with the same exit code (rank 0's findings, any rank's
  // error: all ranks raise the same one, so the largest is the common code).
  return mpi.max(rc);
}
