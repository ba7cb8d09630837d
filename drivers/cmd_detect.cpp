// rverepair detect INPUT... [--threads N] [--json FILE] [--curves FILE]
//
// Under mpirun with more than one rank the pairs are split over the ranks
// (parallel/distributed.h); rank 0 alone reports and writes.
#include "drivers/commands.h"
#include "drivers/detect_report.h"
#include "drivers/input_check.h"

#include "io/curves_store.h"
#include "io/h5_store.h"
#include "io/read_inputs.h"
#include "parallel/detect.h"
#include "parallel/distributed.h"
#include "parallel/mpi_context.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>

namespace rve::cli {

namespace {

struct DetectArgs {
  std::vector<std::string> inputs;
  std::string json;
  std::string curves;
  bool split_shells = false, split_groups = false;
  bool all_pairs = false;
  bool no_self_check = false;
  bool keep_unusable = false;
  std::string broad_phase = "trees";
};

int run_detect(const DetectArgs& a, const GlobalOptions& g) {
  refuse_clashing_outputs({{"--json", a.json},
                           {"--curves", a.curves},
                           {"the .xmf beside --curves", a.curves.empty() ? "" : io::xdmf_path_for(a.curves)}});
  const parallel::MpiContext* mpi = parallel::MpiContext::current();
  // (Rank 0 writes and checks; its error is raised on every rank by the
  // first checked stage: a check differing between ranks left them waiting.)
  parallel::deferred_stage(mpi, [&] {
    if (!mpi || mpi->is_root()) {
      refuse_unwritable_outputs({{"--json", a.json},
                                 {"--curves", a.curves},
                                 {"the .xmf beside --curves", a.curves.empty() ? "" : io::xdmf_path_for(a.curves)}},
                                a.inputs);
    }
  });
  const bool distributed = mpi && mpi->distributed();
  ThreadLimit threads(mpi ? mpi->threads_for(g.threads) : g.threads);
  const auto t0 = std::chrono::steady_clock::now();
  io::InputOptions in;
  in.mesh.split_shells = a.split_shells;
  in.mesh.split_groups = a.split_groups;
  in.hash = false;  // detect's report and curves record no provenance: no SHA-256 of the inputs
  Rve rve;
  // Checked with the first stage of the distributed detection (MPI starts meanwhile).
  parallel::deferred_stage(mpi, [&] { rve = io::read_inputs(a.inputs, in); });
  const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!mpi || !mpi->has_deferred())  // (a failed read is reported by the check)
    spdlog::info("read {} tows, {} triangles in {:.3f} s ({} threads)", rve.tows.size(), rve.num_triangles(),
                 read_s, threads.threads());

  // Every tow validated (the verdict of `check`): unusable ones are left out.
  InputCheck input;
  int64_t repeated = 0;
  std::vector<std::string> protect;  // the input files
  parallel::deferred_stage(mpi, [&] {
    input = check_inputs(rve, a.keep_unusable, !mpi || mpi->is_root());
    protect = io::expand_inputs(a.inputs);  // (also what the outputs may not overwrite)
    repeated = warn_repeated_inputs(protect, !mpi || mpi->is_root());
  });
  parallel::DetectOptions opt;
  opt.check_self = !a.no_self_check;
  opt.refuse = input.refuse;
  opt.tow_closed = input.closed;
  opt.tow_shells = input.shells;
  opt.broad.pair_engine = a.broad_phase == "embree" ? parallel::PairEngine::kEmbree : parallel::PairEngine::kTrees;
  Progress progress(g, "detect", 1);
  auto report = [&](const std::string& stage, int64_t done, int64_t total) { progress.stage(stage, done, total); };
  parallel::DistributedStats stats;
  parallel::DetectResult r = distributed ? parallel::distributed_detect(*mpi, rve.tows, opt, report, &stats)
                                         : parallel::detect(rve.tows, opt, report);
  progress.finish();
  std::vector<int64_t> rank_peaks;  // (collective)
  if (distributed) rank_peaks = gather_peak_memory(*mpi);
  if (distributed && !mpi->is_root()) return kExitOk;  // rank 0 reports and writes

  if (!a.json.empty()) {
    nlohmann::json j = detect_json(rve, r, read_s);
    j["unusable_tows"] = input.unusable;
    j["repeated_inputs"] = repeated;
    j["copied_tows"] = input.copies;
    j["input_validation"] = input_check_json(input);
    j["timings_s"]["validate"] = input.seconds;
    j["timings_s"]["total"] = j["timings_s"]["total"].get<double>() + input.seconds;
    if (distributed) {
      j["timings_s"]["mpi"] = {{"ranks", stats.ranks},
                               {"plan", stats.plan_seconds},
                               {"exchange", stats.exchange_seconds},
                               {"detect_estimate", stats.detect_estimate},
                               {"detect_busy", stats.detect_busy}};
    }
    j["resources"] = resources_json(threads.threads(), rank_peaks);
    write_json(a.json, j, protect);
  }
  if (!a.curves.empty()) as_output([&] { io::write_curves_file(a.curves, r.pairs, protect); });
  if (g.verbosity != Verbosity::kQuiet) std::fputs(detect_table(rve, r, a.all_pairs).c_str(), stdout);

  warn_nested(rve, r.nested, "");
  int64_t open = r.curves() - r.closed_curves();
  Findings f;
  add_input_findings(f, repeated, input, "left out", "detected on as it is", "detected on as they are");
  f.add(static_cast<int64_t>(r.self_intersections.size()), "self-intersecting tow", "self-intersecting tows");
  f.add(open, "open curve", "open curves");
  f.add(static_cast<int64_t>(r.nested.size()), "nested tow pair (one inside the other, no curve)",
        "nested tow pairs (one inside the other, no curve)");
  if (f.any()) {
    spdlog::warn("{}", f.line());
    return kExitFindings;
  }
  return kExitOk;
}

}  // namespace

Command register_detect(CLI::App& app, const GlobalOptions& g) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* sub = app.add_subcommand("detect", "Find the tow pairs whose surfaces cross, as closed curves");
  sub->add_option("inputs", args->inputs, "Mesh files (.stl .obj .ply .off .vtk .vtp .vtu), folders of them, VTK multiblock (.vtm) and parallel (.pvtp .pvtu) files, or RVEs (.h5)")->required();
  sub->add_option("--json", args->json, "Write the report as JSON to FILE");
  sub->add_option("--curves", args->curves, "Write the curves to FILE (.h5, with a ParaView .xmf beside it)")
      ->check(xdmf_named_file());
  sub->add_flag("--split-shells", args->split_shells, "Each shell of a mesh file is a tow");
  sub->add_flag("--split-groups", args->split_groups, "Each OBJ group / STL solid is a tow");
  sub->add_flag("--all-pairs", args->all_pairs, "List every pair in the table, not the first 20");
  sub->add_flag("--no-self-check", args->no_self_check, "Skip the self-intersection check of each tow");
  sub->add_flag("--keep-unusable", args->keep_unusable,
                "Detect on tows `check` calls unusable (open, non-manifold, inverted, duplicate triangles) instead of "
                "leaving them out (they are still reported, exit code 3)");
  sub->add_option("--broad-phase", args->broad_phase,
                  "What collides the pairs of distinct tows: trees (the self-check's per-tow trees, no Embree scene) or "
                  "embree (one Embree BVH per tow, rtcCollide per pair); same candidates, same output")
      ->check(CLI::IsMember({"trees", "embree"}))
      ->capture_default_str();
  return [args, &g] { return run_detect(*args, g); };
}

}  // namespace rve::cli
