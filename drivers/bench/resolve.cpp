// bench_resolve: overlap resolution (`repair --resolve priority|split`)
// against conforming-only repair on the same input, at 1 and 2 threads.
//
//   bench_resolve INPUT... [--threads 1,2] [--runs N]
//
// --runs: each resolution stage runs N times and the best is kept (default
// 2, as the repairs; more for profiling).
//
// Each INPUT is what `rverepair repair` reads (a folder of mesh files, one
// tow each, or an RVE .h5, e.g. from `rverepair generate --triangles
// 5000000`). Per input and thread count: detection + repair with the default
// quality stage, two ways (best of two runs each): conforming only (`--resolve none`, the baseline) and
// as the CLI repairs before it resolves (ImproveOptions::keep_crossings, a
// different quality stage); then the priority stage and the split stage
// (parallel/split_stage.h, with its priority / move / check parts) on the
// second repair's meshes, and the ratio (detection + that repair +
// resolution, best of two runs) / (detection + conforming-only repair) that issue 7 bounds by
// 1.5: what `rverepair repair` costs against `rverepair repair --resolve none`. Also the
// tow volume fraction before and after (tows' volume over the domain box; the
// tows' bounds where the input has no cell), the share of the overlap the
// split gave back, and the interfaces moved / fallen back / sharing vertices.
// Wall seconds per stage, and below them the process's CPU seconds (user +
// system, all threads) with the same ratios: on a shared machine the wall
// clock also measures the neighbours.
// Reading and writing are not timed.
#include "io/read_inputs.h"
#include "parallel/detect.h"
#include "parallel/repair.h"
#include "parallel/resolve_stage.h"
#include "parallel/split_stage.h"

#include <tbb/global_control.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

int g_runs = 2;  // of each resolution stage (--runs)

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// User + system CPU seconds of the process (all threads): on a shared
// machine a fairer measure of work than the wall clock.
double cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

std::vector<int> parse_threads(const std::string& s) {
  std::vector<int> out;
  size_t b = 0;
  for (size_t e; (e = s.find(',', b)) != std::string::npos; b = e + 1) out.push_back(std::stoi(s.substr(b, e - b)));
  out.push_back(std::stoi(s.substr(b)));
  return out;
}

void bench(const std::string& path, const std::vector<int>& thread_counts) {
  const rve::Rve rve = rve::io::read_inputs({path});
  size_t triangles = 0;
  rve::Box3 domain = rve.domain;
  for (const rve::Tow& t : rve.tows) {
    triangles += t.triangles.size();
    if (rve.domain.empty()) domain.extend(t.bounds());
  }
  const double dv = (domain.max - domain.min).prod();
  std::printf("\n== %s: %zu tows, %zu triangles\n", path.c_str(), rve.tows.size(), triangles);
  std::printf("%7s %8s %8s %8s %8s %8s %8s %8s %8s %8s %7s %7s\n", "threads", "detect", "repair", "conform",
              "rep.keep", "priority", "split", "sp.prio", "sp.move", "sp.check", "x prio", "x split");
  for (int threads : thread_counts) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    double t0 = now_s(), c0 = cpu_s();
    const rve::parallel::DetectResult det = rve::parallel::detect(rve.tows);
    const double detect_s = now_s() - t0;
    const double detect_cpu = cpu_s() - c0;
    // The two repairs, each the best of two runs (interleaved: the first run
    // of a process pays for its allocations).
    rve::parallel::RepairOptions only, keep;
    only.improve = keep.improve = true;  // the CLI's default --quality all
    keep.quality.improve.keep_crossings = true;  // as the CLI sets it whenever it resolves (drivers/cmd_repair.cpp),
    keep.quality.improve.max_flip_volume_change = rve::kResolvingFlipVolumeChange;  // with this flip budget
    double repair_s = 1e300, keep_s = 1e300, repair_cpu = 1e300, keep_cpu = 1e300;
    rve::parallel::RepairResult rep;
    for (int run = 0; run < 2; ++run) {
      for (const bool k : {false, true}) {
        t0 = now_s(), c0 = cpu_s();
        rve::parallel::RepairResult r = rve::parallel::repair(rve.tows, det, k ? keep : only);
        const double w = now_s() - t0, c = cpu_s() - c0;
        (k ? keep_s : repair_s) = std::min(k ? keep_s : repair_s, w);
        (k ? keep_cpu : repair_cpu) = std::min(k ? keep_cpu : repair_cpu, c);
        if (k && run == 1) rep = std::move(r);
      }
    }
    const double conform_cpu = detect_cpu + repair_cpu;
    std::vector<rve::Tow> meshes;
    for (const auto& t : rep.tows) meshes.push_back(t.mesh);
    rve::parallel::ResolveStageOptions so;
    for (const rve::PairCurves& pc : det.pairs) {
      if (!pc.curves.empty() || pc.contacts > 0) so.not_nested.push_back({pc.tow_a, pc.tow_b});
    }
    const std::vector<int32_t> rank(meshes.size(), 0);
    double prio_s = 1e300, prio_cpu = 1e300;
    for (int run = 0; run < g_runs; ++run) {
      std::vector<rve::Tow> input = meshes;  // (copied untimed, as for the split: the CLI moves its meshes in)
      t0 = now_s(), c0 = cpu_s();
      const rve::parallel::ResolveStageResult pr =
          rve::parallel::resolve_priority_stage(std::move(input), rep.constraints, rank, so);
      prio_s = std::min(prio_s, now_s() - t0), prio_cpu = std::min(prio_cpu, cpu_s() - c0);
    }
    rve::parallel::SplitStageOptions sopt;
    sopt.priority = so;
    // Best of g_runs runs (2: like the repairs it is compared with).
    double split_s = 1e300, split_cpu = 1e300;
    rve::parallel::SplitStageResult sp;
    for (int run = 0; run < g_runs; ++run) {
      std::vector<rve::Tow> input = run + 1 < g_runs ? meshes : std::move(meshes);
      t0 = now_s(), c0 = cpu_s();
      rve::parallel::SplitStageResult r = rve::parallel::resolve_split_stage(std::move(input), rep.constraints, rank, sopt);
      split_s = std::min(split_s, now_s() - t0), split_cpu = std::min(split_cpu, cpu_s() - c0);
      if (run + 1 == g_runs) sp = std::move(r);
    }
    const double conform = detect_s + repair_s, resolving = detect_s + keep_s;
    std::printf("%7d %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %8.3f %7.2f %7.2f\n", threads, detect_s, repair_s,
                conform, keep_s, prio_s, split_s, sp.priority_seconds, sp.move_seconds, sp.check_seconds,
                (resolving + prio_s) / conform, (resolving + split_s) / conform);
    const double resolving_cpu = detect_cpu + keep_cpu;
    std::printf("%7s cpu s: conforming %.3f, repair before resolving %.3f, priority %.3f (x %.2f), split %.3f (x %.2f)\n",
                "", conform_cpu, keep_cpu, prio_cpu, (resolving_cpu + prio_cpu) / conform_cpu, split_cpu,
                (resolving_cpu + split_cpu) / conform_cpu);
    if (threads != thread_counts.back()) continue;
    double before = 0, after = 0, given = 0, returned = 0, move = 0;
    int64_t moved = 0, fallback = 0, none = 0, shared = 0;
    for (size_t t = 0; t < sp.base.volume_before.size(); ++t) {
      before += sp.base.volume_before[t];
      after += sp.base.volume_after[t];
      move = std::max(move, sp.max_displacement[t]);
    }
    for (const rve::parallel::SplitPair& p : sp.pairs) {
      given += p.overlap_volume;
      returned += p.volume_returned;
      moved += p.status == rve::parallel::SplitPairStatus::kSplit;
      fallback += p.status == rve::parallel::SplitPairStatus::kPriorityFallback;
      none += p.status == rve::parallel::SplitPairStatus::kNoFreeVertex;
      shared += !p.shares_vertices_with.empty();
    }
    std::printf("volume fraction %.4f -> %.4f (domain %.4g); overlap %.4g, split gave back %.1f %% of it; "
                "largest vertex move %.3g\n",
                before / dv, after / dv, dv, given, given > 0 ? 100 * returned / given : 0.0, move);
    std::printf("interfaces %zu: %lld moved, %lld fell back to priority, %lld without free vertex, %lld sharing "
                "vertices; %d check rounds, %lld meetings, %lld folds, %lld moved triangles checked; "
                "failed tows %lld; nested pairs %zu; peak RSS %.0f MB\n",
                sp.pairs.size(), static_cast<long long>(moved), static_cast<long long>(fallback),
                static_cast<long long>(none), static_cast<long long>(shared), sp.rounds,
                static_cast<long long>(sp.violations), static_cast<long long>(sp.folds),
                static_cast<long long>(sp.checked_triangles), static_cast<long long>(sp.base.failed),
                sp.base.nested.size(), peak_rss_mb());
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> inputs;
  std::vector<int> threads = {1, 2};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) {
      threads = parse_threads(argv[++i]);
    } else if (a == "--runs" && i + 1 < argc) {
      g_runs = std::max(1, std::stoi(argv[++i]));
    } else {
      inputs.push_back(a);
    }
  }
  if (inputs.empty()) {
    std::fprintf(stderr, "usage: bench_resolve INPUT... [--threads 1,2] [--runs N]\n");
    return 1;
  }
  try {
    for (const std::string& in : inputs) bench(in, threads);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_resolve: %s\n", e.what());
    return 2;
  }
  return 0;
}
