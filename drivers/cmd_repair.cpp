// rverepair repair INPUT... -o OUT.h5 [--json FILE] [--export-dir DIR --export-format obj|ply|stl|off|vtk|vtp|vtu]
//
// Reads the inputs, detects the curves, repairs (parallel/repair.h), writes
// the repaired RVE in HDF5 format version 2 (io/repair_store.h) with its .xmf,
// with --resolve priority|split (split by default) resolves the overlaps (parallel/resolve_stage.h,
// parallel/split_stage.h) and
// writes the resolved meshes instead, with their tie interfaces,
// and optionally the report as JSON and one mesh file per tow. Exit code 3
// (findings) when a tow's repair failed, a tow intersects itself, a pair was
// skipped for either reason, a curve is open, or a tow's resolution failed
// (that tow is written repaired, unresolved); every other tow is written.
//
// Under mpirun with more than one rank, detection and repair are split over
// the ranks (parallel/distributed.h); rank 0 alone reports and writes, and the
// files are the same bytes as those of a single process.
#include "drivers/commands.h"
#include "drivers/detect_report.h"
#include "drivers/input_check.h"
#include "drivers/quality_report.h"
#include "drivers/repair_report.h"
#include "drivers/resolve_verify.h"

#include "io/atomic_file.h"
#include "io/gmsh.h"
#include "io/mesh_formats.h"
#include "io/read_inputs.h"
#include "io/repair_store.h"
#include "parallel/detect.h"
#include "parallel/distributed.h"
#include "parallel/mpi_context.h"
#include "parallel/repair.h"
#include "parallel/resolve_stage.h"
#include "parallel/split_stage.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>

namespace rve::cli {

namespace {

struct RepairArgs {
  std::vector<std::string> inputs;
  std::string output;
  std::string json;
  std::string export_dir;
  std::string export_format = "obj";
  std::string gmsh;  // --gmsh OUT.msh (and OUT.geo)
  bool split_shells = false, split_groups = false;
  bool no_self_check = false;
  bool keep_unusable = false;
  std::string broad_phase = "trees";
  int gzip = 0;
  std::string quality = "all";
  double tolerance = 0.4;  // ImproveOptions::snap_tolerance
  double max_aspect = 100;
  // --max-volume-change: the bound on a tow's relative volume change, a
  // quarter for the snaps and curve merges, a quarter for the flips, a half
  // for the smoothing's moves (ImproveOptions); negative: not given (the
  // defaults: 1e-4 + 1e-4 + 2e-4, or 1e-4 + 2e-4 + 2e-4 when resolving).
  double max_volume_change = -1;
  std::string resolve = "split";
  std::string priority_order;  // comma-separated name substrings
  bool pair_volumes = false;
  bool no_verify = false;
};

// RepairOptions for --quality MODE (parallel::set_quality_mode) and the
// other quality options.
parallel::RepairOptions repair_options(const RepairArgs& a) {
  parallel::RepairOptions o;
  parallel::set_quality_mode(a.quality, o);
  ImproveOptions& im = o.quality.improve;
  im.snap_tolerance = a.tolerance;
  if (a.resolve != "none") im.max_flip_volume_change = kResolvingFlipVolumeChange;
  if (a.max_volume_change >= 0) {
    // A quarter, a quarter and a half, whatever the mode (the defaults of
    // --resolve none: 1e-4, 1e-4, 2e-4 of 4e-4).
    im.max_volume_change = im.max_flip_volume_change = a.max_volume_change / 4;
    im.max_smooth_volume_change = a.max_volume_change - 2 * im.max_volume_change;
  }
  // The resolution splits crossing surfaces; a snap that made both tows share
  // a triangle leaves a sheet where they coincide (measured: 4 tows of a
  // generated plain weave failed with non-manifold results).
  im.keep_crossings = a.resolve != "none";
  return o;
}

// Per-rank figures of a distributed run, under timings_s.mpi of the report.
nlohmann::json mpi_stats_json(const parallel::DistributedStats& s) {
  return {{"ranks", s.ranks},
          {"plan", s.plan_seconds},
          {"exchange", s.exchange_seconds},
          {"detect_estimate", s.detect_estimate},
          {"detect_busy", s.detect_busy},
          {"repair_estimate", s.repair_estimate},
          {"repair_busy", s.repair_busy}};
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The file --export-dir gets for tow t: DIR/tow_<t>.<format>.
std::string export_file(const RepairArgs& a, size_t t) {
  return (std::filesystem::path(a.export_dir) / ("tow_" + std::to_string(t) + "." + a.export_format)).string();
}

int run_repair(const RepairArgs& a, const GlobalOptions& g) {
  // (-o and its .xmf, the first two, are written before the export folder
  // is made; the others after it, so they may go into it.)
  const std::vector<std::pair<std::string, std::string>> outputs = {
      {"-o", a.output},
      {"the .xmf beside -o", io::xdmf_path_for(a.output)},
      {"--json", a.json},
      {"--gmsh", a.gmsh},
      {"the .geo beside --gmsh", a.gmsh.empty() ? "" : io::gmsh_geo_path_for(a.gmsh)},
      {"the _ties.inp beside --gmsh", a.gmsh.empty() ? "" : io::gmsh_ties_path_for(a.gmsh)}};
  refuse_clashing_outputs(outputs, a.export_dir, a.export_format);
  const parallel::MpiContext* mpi = parallel::MpiContext::current();
  // (Rank 0 alone writes, and checks: under mpirun a check that differed
  // between ranks, a folder one node does not see, left the others waiting
  // in the detection's collectives. Its error is raised on every rank by
  // the first checked stage.)
  refuse_export_into_input(a.inputs, a.export_dir);  // (a usage error: on every rank)
  parallel::deferred_stage(mpi, [&] {
    if (!mpi || mpi->is_root()) refuse_unwritable_outputs(outputs, a.inputs, a.export_dir, {a.export_dir}, 2);
  });
  const bool distributed = mpi && mpi->distributed();
  std::optional<ThreadLimit> threads(std::in_place, mpi ? mpi->threads_for(g.threads) : g.threads);
  RepairStageSeconds io_s;
  auto t0 = std::chrono::steady_clock::now();
  io::InputOptions in;
  in.mesh.split_shells = a.split_shells;
  in.mesh.split_groups = a.split_groups;
  // The provenance's SHA-256 of the inputs: beside the read in one process;
  // in a split run by rank 0 once it has the node's threads (below), not on
  // the way to its first share, where the other ranks would wait for it
  // (5 M triangles: ~0.1 s of rank 0's 1-thread read).
  in.hash = !distributed;
  Rve rve;
  // Checked with the first stage of the distributed detection (MPI starts meanwhile).
  parallel::deferred_stage(mpi, [&] { rve = io::read_inputs(a.inputs, in); });
  io_s.read = since(t0);
  if (!mpi || !mpi->has_deferred())  // (a failed read is reported by the check)
    spdlog::info("read {} tows, {} triangles in {:.3f} s ({} threads)", rve.tows.size(), rve.num_triangles(),
                 io_s.read, threads->threads());
  // Room on the disks and memory, on rank 0 (the writer), checked with the
  // first stage as the read is.
  parallel::deferred_stage(mpi, [&] {
    if (mpi && !mpi->is_root()) return;
    const auto n = static_cast<uint64_t>(rve.num_triangles()), nt = static_cast<uint64_t>(rve.tows.size());
    warn_if_short_of_memory(kRepairBytesPerTriangle * n, fmt::format("repairing {} triangles", n));
    std::vector<RoomNeed> needs = {{"-o", a.output, a.gzip > 0 ? 0 : kRepairedBytesPerTriangle * n},
                                   {"--gmsh", a.gmsh, a.gmsh.empty() ? 0 : kGmshBytesPerTriangle * n}};
    if (!a.export_dir.empty()) {
      // An export that would replace an input (a tow_<i> file linked or
      // hard-linked to one): refused now, not after -o is written.
      // (The estimate is within 7 %: 0.9 of it is a lower bound.)
      RoomNeed e{"--export-dir", a.export_dir, estimated_export_bytes(static_cast<int64_t>(n), static_cast<int64_t>(nt),
                                                                      a.export_format) * 9 / 10, true};
      for (uint64_t t = 0; t < nt; ++t) e.replaced.push_back(export_file(a, t));
      const std::vector<std::string> files = io::expand_inputs(a.inputs);
      for (const std::string& f : e.replaced) {
        for (const std::string& in : files) {
          if (io::same_file(f, in)) throw OutputError(Error("refusing to overwrite an input file (--export-dir)", {.file = f}));
        }
      }
      // Nor one linked to another output (written through the link: a
      // tow_0.obj linking to the --json file lost one of the two).
      std::vector<std::pair<std::string, std::string>> other;  // (key, option)
      for (const auto& [what, path] : outputs) {
        if (!path.empty()) other.emplace_back(output_key(path), what);
      }
      for (const std::string& f : e.replaced) {
        const std::string key = output_key(f);
        for (const auto& [k, what] : other) {
          if (k == key) {
            throw OutputError(Error("an export file that is a link to " + what + " ('" + written_file(f) +
                                        "'): one output would overwrite the other (--export-dir)",
                                    {.file = f}));
          }
        }
      }
      e.largest = nt ? e.bytes / nt : 0;
      needs.push_back(std::move(e));
    }
    refuse_if_no_room(needs);
  });

  // The input's quality figures, while the input is detected and repaired
  // (they read the input alone, and fill the threads' idle moments); the
  // report's output figures, beside the write, then wait for them. (Split
  // runs leave them to rank 0's end, when it has the node's threads.)
  InputQuality input_figures;
  tbb::task_group input_task;
  struct JoinOnExit {  // on every way out: the task reads `rve`
    tbb::task_group& g;
    ~JoinOnExit() {
      try {
        g.wait();
      } catch (...) {
      }
    }
  } join_input_task{input_task};
  if (!distributed) input_task.run([&] { input_figures = InputQuality(rve.tows); });

  // Every tow validated (the verdict of `check`): unusable ones are left out
  // and written unchanged.
  t0 = std::chrono::steady_clock::now();
  InputCheck input;
  int64_t repeated = 0;
  std::vector<std::string> protect;  // the input files
  parallel::deferred_stage(mpi, [&] {
    input = check_inputs(rve, a.keep_unusable, !mpi || mpi->is_root(), "left out and written unchanged");
    protect = io::expand_inputs(a.inputs);  // (also what the outputs may not overwrite)
    repeated = warn_repeated_inputs(protect, !mpi || mpi->is_root());
  });
  io_s.validate = since(t0);
  parallel::DetectOptions dopt;
  dopt.check_self = !a.no_self_check;
  dopt.refuse = input.refuse;
  dopt.tow_closed = input.closed;
  dopt.tow_shells = input.shells;
  dopt.broad.pair_engine = a.broad_phase == "embree" ? parallel::PairEngine::kEmbree : parallel::PairEngine::kTrees;
  Progress progress(g, "repair", 1);
  auto report = [&](const std::string& stage, int64_t done, int64_t total) { progress.stage(stage, done, total); };
  parallel::DistributedStats stats;
  parallel::DetectResult det = distributed ? parallel::distributed_detect(*mpi, rve.tows, dopt, report, &stats)
                                           : parallel::detect(rve.tows, dopt, report);
  parallel::RepairOptions ropt = repair_options(a);
  // Copies lie on their originals: no crossing check against them.
  if (input.copies > 0) ropt.quality.unchecked.assign(rve.tows.size(), 0);
  for (const nlohmann::json& c : input.copy_list) ropt.quality.unchecked[c["index"].get<size_t>()] = 1;
  parallel::RepairResult rep = distributed ? parallel::distributed_repair(*mpi, rve.tows, det, ropt, report, &stats)
                                           : parallel::repair(rve.tows, det, ropt, report);
  progress.finish();
  const int compute_threads = threads->threads();
  // (Collective: each rank's peak, the others' final, for the report.)
  std::vector<int64_t> rank_peaks;
  if (distributed) rank_peaks = gather_peak_memory(*mpi);
  if (distributed && !mpi->is_root()) return kExitOk;  // rank 0 reports and writes
  if (distributed) {
    // The other ranks sleep from here on (parallel/mpi_context.h): rank 0
    // takes the threads of this node's ranks for the report and the write.
    const int node = threads->threads() * mpi->local_size();
    threads.reset();
    threads.emplace(node);
    spdlog::debug("rank 0 reports and writes on {} threads", node);
  }
  tbb::task_group hashing;
  JoinOnExit join_hashing{hashing};
  if (distributed) {
    hashing.run([&] { io::hash_inputs(rve.provenance); });
  }

  // The report's quality figures read the output meshes only (the resolved
  // ones with --resolve): they are computed while the output is written (below).
  const bool resolving = a.resolve == "priority" || a.resolve == "split";
  warn_nested(rve, det.nested, resolving ? "" : ": left so (--resolve none)");
  t0 = std::chrono::steady_clock::now();
  const ImproveOptions& im = repair_options(a).quality.improve;
  nlohmann::json untimed = repair_json_untimed(
      rve, det, rep, {a.quality, a.max_aspect, im.total_volume_change()});
  untimed["unusable_tows"] = input.unusable;
  untimed["repeated_inputs"] = repeated;
  untimed["copied_tows"] = input.copies;
  untimed["input_validation"] = input_check_json(input);
  std::string table = repair_table(rve, det, rep);
  io_s.report = since(t0);

  // --resolve priority: every tow minus the tows that outrank it
  // (parallel/resolve_stage.h); split: then each interface moved part of the
  // way back, so both tows give up about half (parallel/split_stage.h).
  io::RepairedRve out;
  int64_t resolve_failed = 0;
  int64_t unverified = 0;     // pairs of resolved tows that still cross after the resolution
  int64_t self_crossing = 0;  // tows crossing themselves after the resolution
  int64_t still_nested = 0;  // pairs of resolved tows one inside the other after the resolution
  std::vector<std::array<int32_t, 2>> left_out;  // resolve.negligible_pairs
  if (resolving) {
    t0 = std::chrono::steady_clock::now();
    const std::vector<std::string> order = split_commas(a.priority_order);
    std::vector<std::string> names;
    std::vector<Tow> meshes;
    for (size_t t = 0; t < rve.tows.size(); ++t) {
      names.push_back(rve.tows[t].name);
      meshes.push_back(std::move(rep.tows[t].mesh));
    }
    parallel::ResolveStageOptions so;
    so.pair_volumes = a.pair_volumes;
    // Crossing: not nested. (Touching only may be: a tow inside another
    // that shares a face with it. Until 0.4.5 touching pairs were listed here
    // too, and such an overlap stayed with exit code 0; the nested test skips
    // the inner tow's vertices on the other surface.)
    for (const PairCurves& pc : det.pairs) {
      if (!pc.curves.empty()) so.not_nested.push_back({pc.tow_a, pc.tow_b});
    }
    // Nor any pair of a tow the detection refused (unusable or self-
    // intersecting): it is written unchanged, and an inside test against an
    // open or inverted surface means nothing.
    {
      std::vector<int32_t> out_of_it;
      for (const parallel::RefusedTow& r : det.refused_tows) out_of_it.push_back(r.tow);
      for (const parallel::SelfIntersection& x : det.self_intersections) out_of_it.push_back(x.tow);
      const auto nt = static_cast<int32_t>(rve.tows.size());
      for (int32_t r : out_of_it) {
        for (int32_t t = 0; t < nt; ++t) {
          if (t != r) so.not_nested.push_back({std::min(r, t), std::max(r, t)});
        }
      }
    }
    // Pairs whose curves have no length (tows side by side that cross only
    // at rounding level: a rotated twill's once coplanar neighbours) hold no
    // overlap to resolve, and their zero-length chains cut no patch: they
    // are left out of the resolution (resolve.negligible_pairs), as contacts.
    // (Resolving them left the loser's new surface open.)
    std::vector<PairConstraints> to_resolve;
    nlohmann::json negligible = nlohmann::json::array();
    // Each tow's box diagonal once (per pair, the boxes of the 5 M RVE's
    // 1,792 pairs were a serial pass over 35 M vertices).
    std::vector<double> diagonal(meshes.size(), 0.0);
    tbb::parallel_for(size_t(0), meshes.size(), [&](size_t t) { diagonal[t] = meshes[t].bounds().diagonal(); });
    for (const PairConstraints& c : rep.constraints) {
      const Tow& m = meshes[c.tow_a];
      double length = 0;
      for (size_t k = 0; k < c.num_curves(); ++k) {
        const int64_t b = c.chain_offsets_a[k], e = c.chain_offsets_a[k + 1];
        for (int64_t i = b; i + 1 < e; ++i) length += (m.vertices[c.chain_a[i + 1]] - m.vertices[c.chain_a[i]]).norm();
        if (c.chain_closed[k] && e - b > 1) length += (m.vertices[c.chain_a[b]] - m.vertices[c.chain_a[e - 1]]).norm();
      }
      if (c.num_curves() > 0 && length <= kRoundingDistance * diagonal[c.tow_a]) {
        negligible.push_back({c.tow_a, c.tow_b});
        so.not_nested.push_back({c.tow_a, c.tow_b});
        continue;
      }
      to_resolve.push_back(c);
    }
    const std::vector<int32_t> ranks = parallel::priority_ranks(names, order);
    parallel::ResolveStageResult res;
    parallel::SplitStageResult split;
    if (a.resolve == "split") {
      parallel::SplitStageOptions sp;
      sp.priority = so;
      sp.unchecked = ropt.quality.unchecked;  // (copies of other tows)
      split = parallel::resolve_split_stage(std::move(meshes), to_resolve, ranks, sp);
      res = std::move(split.base);
    } else {
      res = parallel::resolve_priority_stage(std::move(meshes), to_resolve, ranks, so);
    }
    // Refused tows (unusable, copies, self-intersecting) took no part: not
    // "resolved" (until 0.4.14 they were, in the report and @resolve_status).
    for (size_t t = 0; t < res.tows.size() && t < rep.tows.size(); ++t) {
      if (rep.tows[t].status == parallel::TowRepairStatus::kRefused && res.tows[t].status == ResolveStatus::kResolved &&
          res.tows[t].winners.empty()) {
        res.tows[t].status = ResolveStatus::kLeftOut;
        res.tows[t].message = "left out of the repair (refused), written as it is";
      }
    }
    const bool is_split = a.resolve == "split";
    untimed["resolve"] = resolve_json(rve, to_resolve, res, a.resolve, order, is_split ? &split : nullptr);
    untimed["resolve"]["negligible_pairs"] = negligible;
    for (const nlohmann::json& p : negligible) left_out.push_back({p[0].get<int32_t>(), p[1].get<int32_t>()});
    resolve_failed = res.failed;
    const nlohmann::json& jr = untimed["resolve"];
    auto num = [](const nlohmann::json& v) { return v.is_number() ? fmt_num(v.get<double>()) : std::string("n/a"); };
    table += fmt::format("resolve {}: {} tows gave up volume ({} in all), {} failed; tow volume fraction {} -> {}\n",
                         a.resolve, std::count(res.changed.begin(), res.changed.end(), 1),
                         fmt_num(jr["tow_volume_before"].get<double>() - jr["tow_volume_after"].get<double>()),
                         res.failed, num(jr["volume_fraction_before"]), num(jr["volume_fraction_after"]));
    if (is_split) {
      table += fmt::format("split: {} interfaces, {} moved, {} fell back to priority, {} share vertices with another "
                           "(three tows meet); largest vertex move {}; {} check rounds\n",
                           split.pairs.size(),
                           std::count_if(split.pairs.begin(), split.pairs.end(),
                                         [](const parallel::SplitPair& p) { return p.status == parallel::SplitPairStatus::kSplit; }),
                           jr["split_fallback_pairs"].get<int64_t>(), jr["split_shared_pairs"].get<int64_t>(),
                           num(jr["max_vertex_displacement"]), split.rounds);
    }
    out.resolve_mode = a.resolve;
    out.source_tow.resize(rve.tows.size());
    std::vector<std::vector<int32_t>> parents(rve.tows.size()), sources(rve.tows.size());
    for (size_t t = 0; t < rve.tows.size(); ++t) {
      const PriorityResult& p = res.tows[t];
      out.resolve_status.emplace_back(resolve_status_name(p.status));
      if (!res.changed[t]) continue;
      // parent_triangle through the tow each triangle came from; source_vertex:
      // the input vertex of the tow's own kept vertices, -1 for borrowed ones.
      for (const auto& [tow, f] : p.source_triangle) {
        parents[t].push_back(rep.tows[tow].parent_triangle[f]);
        out.source_tow[t].push_back(tow);
      }
      const std::vector<int32_t>& sv = rep.tows[t].source_vertex;
      const int32_t input_nv = static_cast<int32_t>(rve.tows[t].vertices.size());
      for (const auto& [tow, v] : p.source_vertex) {
        sources[t].push_back(tow != static_cast<int32_t>(t) ? -1 : !sv.empty() ? sv[v] : v < input_nv ? v : -1);
      }
    }
    for (size_t t = 0; t < rve.tows.size(); ++t) {
      rep.tows[t].mesh = std::move(res.meshes[t]);
      if (res.changed[t]) {
        rep.tows[t].parent_triangle = std::move(parents[t]);
        rep.tows[t].source_vertex = std::move(sources[t]);
      }
      if (is_split && !split.moved_vertices[t].empty()) {  // a moved vertex is no input vertex any more
        std::vector<int32_t>& sv = rep.tows[t].source_vertex;
        if (sv.empty()) {  // the repair's numbering: input vertices first, then the new ones
          const auto input_nv = static_cast<int32_t>(rve.tows[t].vertices.size());
          for (int32_t v = 0; v < static_cast<int32_t>(rep.tows[t].mesh.vertices.size()); ++v) sv.push_back(v < input_nv ? v : -1);
        }
        for (int32_t v : split.moved_vertices[t]) sv[v] = -1;
      }
    }
    rep.constraints = parallel::map_constraints(rep.constraints, res.vertex_map);
    for (parallel::ResolvedInterface& ri : res.interfaces) {
      out.interfaces.push_back({ri.winner, ri.loser, std::move(ri.vertex_pairs), std::move(ri.triangle_pairs)});
    }
    io_s.resolve = since(t0);
    spdlog::info("resolved the overlaps in {:.3f} s ({} failed)", io_s.resolve, res.failed);
    // Each tow whose resolution failed, by name and why (the first few; the report has all).
    int64_t named = 0;
    for (size_t t = 0; t < rve.tows.size() && named < 10; ++t) {
      const std::string& st = out.resolve_status[t];
      if (st == "resolved" || st == "left_out") continue;
      ++named;
      std::string why = res.tows[t].message;
      const std::string self = fmt::format("tow {} '{}': ", t, rve.tows[t].name);  // (some messages name it already)
      if (why.starts_with(self)) why.erase(0, self.size());
      spdlog::warn("tow {} '{}' was not resolved ({}): {}", t, rve.tows[t].name, st, why);
    }
    if (res.failed > named) spdlog::warn("... and {} more tows not resolved (see the report)", res.failed - named);
    // (The resolved meshes are detected again beside the write: verify_resolution.)
  }

  // The repaired RVE takes the output meshes (moved: the input is not needed any more).
  t0 = std::chrono::steady_clock::now();
  out.rve.domain = rve.domain;
  out.rve.periodic = rve.periodic;
  out.rve.units = rve.units;
  hashing.wait();
  out.rve.provenance = rve.provenance;
  out.rve.provenance.parameters.emplace_back("command", "repair");
  for (size_t t = 0; t < rve.tows.size(); ++t) {
    parallel::TowRepair& r = rep.tows[t];
    out.input_triangles.push_back(static_cast<int64_t>(rve.tows[t].triangles.size()));
    out.repair_status.emplace_back(parallel::tow_repair_status_name(r.status));
    out.rve.tows.push_back(std::move(r.mesh));
    out.parent_triangle.push_back(std::move(r.parent_triangle));
    out.source_vertex.push_back(std::move(r.source_vertex));
  }
  out.constraints = std::move(rep.constraints);
  // The quality figures as a task beside the write (HDF5 is written by this
  // thread alone); /report, written last, waits for them.
  nlohmann::json quality;
  tbb::task_group figures;
  figures.run([&] {
    std::vector<OutputView> views;
    for (size_t t = 0; t < out.rve.tows.size(); ++t) {
      views.push_back({&out.rve.tows[t], &out.parent_triangle[t], &out.source_vertex[t],
                       t < out.source_tow.size() ? &out.source_tow[t] : nullptr});
    }
    if (distributed) {
      quality = repair_quality_json(rve, views, a.max_aspect);
    } else {
      input_task.wait();
      quality = repair_quality_json(rve, views, a.max_aspect, &input_figures);
    }
  });
  // The resolution's verification too (resolve.verify).
  Verification verified;
  if (resolving && !a.no_verify) {
    figures.run([&] {
      const auto tv = std::chrono::steady_clock::now();
      verified = verify_resolution(rve, out.rve.tows, dopt, out.resolve_status, rep, det, left_out);
      io_s.verify = since(tv);
    });
  }
  double waited = 0;
  auto late_report = [&] {
    const auto w0 = std::chrono::steady_clock::now();
    figures.wait();
    add_quality_json(untimed, std::move(quality));
    if (resolving && !a.no_verify) untimed["resolve"]["verify"] = verified.json;
    waited = since(w0);
    return untimed.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  };
  try {
    as_output([&] {
      io::H5WriteOptions wo;
      wo.gzip_level = a.gzip;
      io::write_repaired_hdf5(a.output, out, det.pairs, wo, protect, late_report);
    });
  } catch (...) {
    figures.wait();  // the task reads `out`: it ends before `out` goes
    throw;
  }
  figures.wait();
  unverified = verified.crossing_pairs, self_crossing = verified.crossing_tows, still_nested = verified.nested_pairs;
  if (!a.export_dir.empty()) {
    const auto format = io::format_from_extension("x." + a.export_format);
    as_output([&] {
      std::error_code ec;
      std::filesystem::create_directories(a.export_dir, ec);
      if (ec) throw Error("cannot create the export folder: " + ec.message(), {.file = a.export_dir});
      for (size_t t = 0; t < out.rve.tows.size(); ++t) {
        if (out.rve.tows[t].triangles.empty()) {
          spdlog::warn("tow {} has no triangles: not exported", t);
          continue;
        }
        io::write_mesh_file(export_file(a, t), out.rve.tows[t], *format, protect);
      }
    });
  }
  if (!a.gmsh.empty()) {
    // The ties: the constraints' vertex pairs and, after --resolve, the interfaces'.
    std::vector<io::VertexTie> ties;
    for (const PairConstraints& c : out.constraints) {
      for (const auto& [va, vb] : c.vertex_pairs) ties.push_back({c.tow_a, va, c.tow_b, vb});
    }
    for (const io::TieInterface& ti : out.interfaces) {
      for (const auto& [vw, vl] : ti.vertex_pairs) ties.push_back({ti.winner, vw, ti.loser, vl});
    }
    // Refused tows, written unchanged, get no volume (an unusable surface
    // may bound none, and a copy lies on its original); so does an open tow
    // kept with --keep-unusable (an open surface bounds none). A kept
    // unusable tow that is closed (inverted, duplicate triangles) keeps its
    // volume: it was repaired and tied like the others.
    std::vector<std::string> no_volume(out.rve.tows.size());
    for (size_t t = 0; t < input.refuse.size() && t < no_volume.size(); ++t) no_volume[t] = input.refuse[t];
    for (size_t t = 0; t < input.closed.size() && t < no_volume.size(); ++t) {
      if (no_volume[t].empty() && !input.closed[t]) no_volume[t] = "an open surface (kept with --keep-unusable)";
    }
    for (size_t t = 0; t < no_volume.size(); ++t) {
      if (!no_volume[t].empty()) {
        spdlog::warn("--gmsh: tow {} '{}' gets no volume in {}: {}", t, out.rve.tows[t].name,
                     io::gmsh_geo_path_for(a.gmsh), no_volume[t]);
      }
    }
    as_output([&] { io::write_gmsh(a.gmsh, out.rve.tows, ties, protect, no_volume); });
  }
  io_s.write = since(t0) - waited;
  io_s.report += waited;
  spdlog::debug("report figures: {:.3f} s not overlapping the write", io_s.report);

  if (!a.json.empty()) {
    nlohmann::json j = with_timings(untimed, det, rep, io_s);
    if (distributed) j["timings_s"]["mpi"] = mpi_stats_json(stats);
    if (!rank_peaks.empty()) rank_peaks[0] = peak_memory_bytes();  // (rank 0 went on: its peak now)
    j["resources"] = resources_json(compute_threads, rank_peaks);
    write_json(a.json, j, protect);
  }
  {  // the meshes written (resolved, by default): the figures of the report
    const nlohmann::json& o = untimed["quality"]["output"];
    auto num = [](const nlohmann::json& v) { return v.is_number() ? fmt_num(v.get<double>()) : std::string("inf"); };
    table += fmt::format("output: {} triangles; min angle {} deg, max aspect ratio {}, p99 {}; {} under 5 degrees, {} of "
                         "them new (their input triangle was not)\n",
                         o["triangles"].get<int64_t>(), num(o["min_angle_deg"]), num(o["max_aspect_ratio"]),
                         num(o["p99_aspect_ratio"]), o["min_angle_below_5_10"][0].get<int64_t>(),
                         untimed["new_min_angle_below_5"].get<int64_t>());
  }
  if (g.verbosity == Verbosity::kVerbose && untimed.contains("tows_repair")) {
    // --verbose: one line per tow before the summary (what the report's
    // tows_repair and resolve.tows say).
    std::string per_tow = "tow  name                     input tri  repair     inserted  min angle  max aspect  resolve\n";
    const nlohmann::json* resolved = untimed.contains("resolve") ? &untimed["resolve"]["tows"] : nullptr;
    for (const nlohmann::json& x : untimed["tows_repair"]) {
      const auto t = x["tow"].get<size_t>();
      // (null: not finite, as the summary's "inf")
      auto num = [](const nlohmann::json& v) {
        return v.is_number() ? fmt_num(v.get<double>()) : std::string(v.is_null() ? "inf" : "-");
      };
      std::string res = "-";
      if (resolved && t < resolved->size()) {
        const nlohmann::json& r = (*resolved)[t];
        res = r["status"].get<std::string>();
        // (the tows the summary counts as having given up volume)
        if (r.value("changed", false)) res += ", gave up " + fmt_num(r.value("volume_given_up", 0.0));
      }
      per_tow += fmt::format("{:<4} {:<24} {:>9}  {:<10} {:>8}  {:>9}  {:>10}  {}\n", t, x["name"].get<std::string>(),
                             t < rve.tows.size() ? rve.tows[t].triangles.size() : 0, x["status"].get<std::string>(),
                             x["inserted_vertices"].get<int64_t>(), num(x["min_angle_deg"]), num(x["max_aspect_ratio"]),
                             res);
    }
    table = per_tow + table;
  }
  if (g.verbosity != Verbosity::kQuiet) std::fputs(table.c_str(), stdout);

  const int64_t failed = rep.failed_tows();
  const int64_t open = det.curves() - det.closed_curves();
  const int64_t skipped = static_cast<int64_t>(rep.skipped_pairs.size()) - rep.contact_pairs;
  Findings f;
  add_input_findings(f, repeated, input, "written unchanged", "repaired as it is", "repaired as they are");
  f.add(static_cast<int64_t>(det.self_intersections.size()), "self-intersecting tow", "self-intersecting tows");
  f.add(failed, "tow failed to repair", "tows failed to repair");
  f.add(skipped, "pair skipped", "pairs skipped");
  f.add(open, "open curve", "open curves");
  if (!resolving) {  // (resolving: the resolution takes them on, and its verification checks)
    f.add(static_cast<int64_t>(det.nested.size()), "nested tow pair (one inside the other, no curve)",
          "nested tow pairs (one inside the other, no curve)");
  }
  f.add(resolve_failed, "tow failed to resolve", "tows failed to resolve", " (written repaired, unresolved)");
  f.add(unverified, "pair of resolved tows still crossing", "pairs of resolved tows still crossing");
  f.add(still_nested, "pair of resolved tows still one inside the other",
        "pairs of resolved tows still one inside the other");
  f.add(self_crossing, "tow crossing itself after the resolution", "tows crossing themselves after the resolution");
  if (f.any()) {
    spdlog::warn("{}", f.line());
    return kExitFindings;
  }
  return kExitOk;
}

}  // namespace

Command register_repair(CLI::App& app, const GlobalOptions& g) {
  auto args = std::make_shared<RepairArgs>();
  CLI::App* sub = app.add_subcommand(
      "repair", "Make the tow meshes conforming along their intersection curves; write HDF5 (format 2)");
  sub->add_option("inputs", args->inputs, "Mesh files (.stl .obj .ply .off .vtk .vtp .vtu), folders of them, VTK multiblock (.vtm) and parallel (.pvtp .pvtu) files, or RVEs (.h5)")->required();
  sub->add_option("-o,--output", args->output, "The repaired RVE (.h5, with a ParaView .xmf beside it)")
      ->required()
      ->check(xdmf_named_file());
  sub->add_option("--json", args->json, "Write the report as JSON to FILE");
  sub->add_option("--export-dir", args->export_dir, "Also write each tow as DIR/tow_<index>.<ext>");
  sub->add_option("--gmsh", args->gmsh,
                  "Also write the repaired tows as a Gmsh mesh FILE.msh (MSH 4.1: one surface per shell), FILE.geo "
                  "beside it (a volume and a physical group per tow), which `gmsh -3 FILE.geo` meshes with tetrahedra, "
                  "and FILE_ties.inp (the ties of coincident nodes as Abaqus/CalculiX *EQUATION data for the deck "
                  "`gmsh -3 FILE.geo -format inp` writes)")
      ->check(gmsh_file());
  sub->add_option("--export-format", args->export_format, "Format of --export-dir files")
      ->check(CLI::IsMember({"obj", "ply", "stl", "off", "vtk", "vtp", "vtu"}));
  sub->add_option("--gzip", args->gzip, "Deflate level of the HDF5 datasets (0: uncompressed)")
      ->check(number_in(0, 9));
  sub->add_flag("--split-shells", args->split_shells, "Each shell of a mesh file is a tow");
  sub->add_flag("--split-groups", args->split_groups, "Each OBJ group / STL solid is a tow");
  sub->add_flag("--no-self-check", args->no_self_check, "Skip the self-intersection check of each tow");
  sub->add_flag("--keep-unusable", args->keep_unusable,
                "Repair tows `check` calls unusable (open, non-manifold, inverted, duplicate triangles) instead of "
                "writing them unchanged (they are still reported, exit code 3)");
  sub->add_option("--broad-phase", args->broad_phase,
                  "What collides the pairs of distinct tows: trees (the self-check's per-tow trees, no Embree scene) or "
                  "embree (one Embree BVH per tow, rtcCollide per pair); same candidates, same output")
      ->check(CLI::IsMember({"trees", "embree"}))
      ->capture_default_str();
  sub->add_option("--quality", args->quality,
                  "Element quality along the curves: none (conforming only), coarsen (merge close curve "
                  "points along their curves, on both tows), snap (coarsen, then merge free vertices into "
                  "nearby curve vertices), improve (coarsen, then Steiner points, edge flips and tangential "
                  "smoothing), all")
      ->check(CLI::IsMember(std::vector<std::string>(parallel::kQualityModes.begin(), parallel::kQualityModes.end())))
      ->capture_default_str();
  sub->add_option("--tolerance", args->tolerance,
                  "Snap a free vertex into a curve vertex closer than this times its mean edge length; also "
                  "the curve coarsening's bound (a curve point closer than this times the local free-edge length "
                  "to its neighbour along the curve is merged into it)")
      ->check(number_in(0.0, 0.5))
      ->capture_default_str();
  sub->add_option("--max-volume-change", args->max_volume_change,
                  "Bound on each tow's relative volume change by the quality stage (default 4e-4 with "
                  "--resolve none: 1e-4 for snaps and curve merges, 1e-4 for flips, 2e-4 for smoothing; "
                  "5e-4 when resolving, the flips' share 2e-4; a value given is split a quarter, a "
                  "quarter, a half)")
      ->check(number_in(0.0, 0.01));
  sub->add_option("--max-aspect", args->max_aspect, "Report the output triangles above this aspect ratio")
      ->check(positive_number())
      ->capture_default_str();
  sub->add_option("--resolve", args->resolve,
                  "Overlap resolution after the repair (default split): none (conforming only), priority (each tow gives up "
                  "its overlap with the tows that outrank it and takes their surface there, so tows touch "
                  "along a shared interface; /interfaces of the HDF5 file holds the tie vertex pairs), split "
                  "(priority, then the interface moved halfway back between the two tows, checked exactly "
                  "against every tow, so each gives up about half of the overlap)")
      ->check(CLI::IsMember({"none", "priority", "split"}))
      ->capture_default_str();
  sub->add_option("--priority-order", args->priority_order,
                  "Comma-separated tow-name substrings in winning order (e.g. binder,weft,warp): a tow "
                  "matching an earlier substring outranks one matching a later one or none; ties by input "
                  "index (lower wins). Default: input order")
      ->check([](const std::string& s) {
        for (const std::string& x : split_commas(s)) {
          if (x.empty()) return std::string("empty name substring in '" + s + "'");
        }
        return std::string();
      });
  sub->add_flag("--pair-volumes", args->pair_volumes,
                "With --resolve: also report each pair's own overlap volume (resolves every pair alone; "
                "costs several times the resolution itself)");
  sub->add_flag("--no-verify", args->no_verify,
                "With --resolve: skip the verification that detects the resolved meshes again (a pair of resolved "
                "tows still crossing, or a tow crossing itself, is a finding: exit code 3); it costs about a "
                "third of the run");
  return [args, &g] { return run_repair(*args, g); };
}

}  // namespace rve::cli
