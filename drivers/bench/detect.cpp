// Detection against CGAL's PMP::surface_intersection over the same tow pairs,
// in the same run: the raw TexGen sets, the default generated RVE and a large
// generated one (5 M triangles unless told otherwise), our detect at 1 and 2
// threads.
//
//   bench_detect TEXGEN_DIR [--triangles N] [--cgal-budget S] [--repeat R]
//                           [--no-generated] [--no-large] [--profile]
//                           [--only SET] [--no-cgal]
//
// TEXGEN_DIR holds the TexGen folders (plain_weave_2x2/yarn_<i>.stl, ...);
// "-" skips them. Per data set it prints:
//   - our detect (parallel/detect.h, default options: self-intersection check
//     and depth included), the fastest of R runs per thread count, with the
//     time of each stage (DetectTimings), triangles per second of the total,
//     and the peak resident memory so far (getrusage ru_maxrss: the process's
//     high-water mark, so it includes the meshes and any earlier data set);
//   - the peak of one detect at 2 threads on its own (the peak reset first,
//     Linux clear_refs 5: the input loaded and nothing else held), in MiB and
//     bytes per input triangle;
//   - CGAL: PMP::surface_intersection on every tow pair whose boxes overlap
//     (the pairs our broad phase collides), serially (CGAL is serial here),
//     timing only the call (copies into Surface_mesh excluded). When the
//     pairs would take longer than the budget (default 30 s), CGAL runs on an
//     evenly spaced subset of them until the budget is spent and its time is
//     extrapolated per pair; the output says so;
//   - the ratio CGAL time / our total at 1 and 2 threads.
// Reading files is excluded everywhere. --profile adds the broad phase alone,
// with and without the self pairs of the self-intersection check. For quick
// comparisons of our side alone (A/B of a change): --only SET runs one data
// set (plain_weave_2x2, twill_2_2_4x4, plain_weave_2x2_texgen_refined,
// default or large), --no-cgal skips CGAL and the ratios.
#include "core/generator.h"
#include "drivers/bench/common.h"
#include "core/tri_tri.h"
#include "io/read_inputs.h"
#include "parallel/broad_phase.h"
#include "parallel/detect.h"
#include "parallel/generate.h"
#include "parallel/self_check.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/intersection.h>
#include <CGAL/Surface_mesh.h>
#include <sys/resource.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

using rve::Tow;
namespace par = rve::parallel;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // Linux: KiB
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

size_t triangles_of(const std::vector<Tow>& tows) {
  size_t n = 0;
  for (const Tow& t : tows) n += t.triangles.size();
  return n;
}

// --- Ours ------------------------------------------------------------------------

struct OurRun {
  par::DetectTimings t;  // of the fastest run
  double cpu = 0;        // process CPU time (user + sys) of that run, all threads
  int64_t intersecting = 0, curves = 0, closed = 0;
  double length = 0;
};

OurRun run_ours(const std::vector<Tow>& tows, int threads, int repeat) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  OurRun best;
  best.t.total = 1e300;
  for (int r = 0; r < repeat; ++r) {
    const double c0 = cpu_seconds();
    const par::DetectResult d = par::detect(tows);
    const double cpu = cpu_seconds() - c0;
    if (d.timings.total < best.t.total) {
      best.t = d.timings;
      best.cpu = cpu;
      best.intersecting = d.intersecting_pairs();
      best.curves = d.curves();
      best.closed = d.closed_curves();
      best.length = d.curve_length();
    }
  }
  return best;
}

void print_ours(const char* label, int threads, const OurRun& o, size_t triangles) {
  const par::DetectTimings& t = o.t;
  std::printf(
      "  ours %-9s %d thr: total %8.4f s (cpu %.4f s; bvh %.4f, broad %.4f, self %.4f, narrow %.4f, curves %.4f, "
      "depth %.4f) %6.2f M tri/s; %lld crossing pairs, %lld curves (%lld closed), length %.6g; "
      "peak RSS %.0f MiB\n",
      label, threads, t.total, o.cpu, t.bvh, t.broad, t.self, t.narrow, t.curves, t.depth,
      static_cast<double>(triangles) / t.total / 1e6, static_cast<long long>(o.intersecting),
      static_cast<long long>(o.curves), static_cast<long long>(o.closed), o.length, peak_rss_mib());
}

// --- CGAL ------------------------------------------------------------------------

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;

std::unique_ptr<Mesh> to_mesh(const Tow& t) {
  auto m = std::make_unique<Mesh>();
  std::vector<Mesh::Vertex_index> vi;
  vi.reserve(t.vertices.size());
  for (const rve::Vec3& p : t.vertices) vi.push_back(m->add_vertex({p.x(), p.y(), p.z()}));
  for (const rve::Tri& f : t.triangles) {
    if (m->add_face(vi[f[0]], vi[f[1]], vi[f[2]]) == Mesh::null_face()) return nullptr;
  }
  return m;
}

struct CgalRun {
  int64_t pairs = 0;     // tow pairs whose boxes overlap
  int64_t run = 0;       // of those, run through CGAL
  int64_t failed = 0;    // threw or a tow was not a valid Surface_mesh
  double seconds = 0;    // in surface_intersection, over the pairs run
  double length = 0;     // total polyline length over the pairs run
  double estimate() const { return run == pairs ? seconds : seconds / run * pairs; }
};

CgalRun run_cgal(const std::vector<Tow>& tows, double budget_s) {
  std::vector<rve::Box3> boxes;
  for (const Tow& t : tows) boxes.push_back(t.bounds());
  const std::vector<par::TowPair> pairs = par::overlapping_box_pairs(boxes);
  CgalRun out;
  out.pairs = static_cast<int64_t>(pairs.size());
  if (pairs.empty()) return out;

  // Evenly spaced order: pair 0, n/2, n/4, 3n/4, ... (bit-reversed index), so a
  // prefix of any length samples the whole list.
  std::vector<size_t> order;
  size_t bits = 0;
  while ((size_t{1} << bits) < pairs.size()) ++bits;
  for (size_t k = 0; k < (size_t{1} << bits); ++k) {
    size_t r = 0;
    for (size_t b = 0; b < bits; ++b) r |= ((k >> b) & 1) << (bits - 1 - b);
    if (r < pairs.size()) order.push_back(r);
  }

  std::map<int32_t, std::unique_ptr<Mesh>> meshes;  // built when first needed
  auto mesh = [&](int32_t i) -> const Mesh* {
    auto it = meshes.find(i);
    if (it == meshes.end()) it = meshes.emplace(i, to_mesh(tows[i])).first;
    return it->second.get();
  };
  for (size_t k : order) {
    if (out.run > 0 && out.seconds >= budget_s) break;  // at least one pair
    const Mesh* a = mesh(pairs[k].tow_a);
    const Mesh* b = mesh(pairs[k].tow_b);
    ++out.run;
    if (!a || !b) {
      ++out.failed;
      continue;
    }
    std::vector<std::vector<Kernel::Point_3>> polylines;
    const auto t0 = Clock::now();
    try {
      CGAL::Polygon_mesh_processing::surface_intersection(*a, *b, std::back_inserter(polylines));
    } catch (const std::exception&) {
      ++out.failed;
    }
    out.seconds += seconds_since(t0);
    for (const auto& pl : polylines) {
      for (size_t i = 1; i < pl.size(); ++i) out.length += std::sqrt(CGAL::squared_distance(pl[i - 1], pl[i]));
    }
  }
  return out;
}

// --- Where the broad phase's time goes ----------------------------------------

void profile_broad(const std::vector<Tow>& tows, int threads) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  for (const bool self : {false, true}) {
    par::BroadPhaseOptions opt;
    opt.self_pairs = self;
    par::broad_phase(tows, opt);  // warm
    const double c0 = cpu_seconds();
    const auto t0 = Clock::now();
    const par::BroadPhaseResult r = par::broad_phase(tows, opt);
    const double wall = seconds_since(t0), cpu = cpu_seconds() - c0;
    int64_t self_pairs = 0;
    for (const par::TowPairCandidates& c : r.pairs) {
      if (c.tow_a == c.tow_b) self_pairs += static_cast<int64_t>(c.pairs.size());
    }
    std::printf(
        "  profile broad phase %d thr, self pairs %-3s: %.4f s (cpu %.4f s): bvh %.4f, collide %.4f; "
        "%lld tow pairs, Embree reported %lld triangle pairs, kept %lld (%lld of them self pairs)\n",
        threads, self ? "on" : "off", wall, cpu, r.bvh_seconds, r.collide_seconds,
        static_cast<long long>(r.candidate_tow_pairs), static_cast<long long>(r.embree_pairs),
        static_cast<long long>(r.triangle_pairs), static_cast<long long>(self_pairs));
    if (self) {
      // The self-check alone as detect runs it (parallel/self_check.h), on
      // every tow with >= 2 triangles.
      std::vector<int32_t> ids;
      for (size_t i = 0; i < tows.size(); ++i) {
        if (tows[i].triangles.size() >= 2) ids.push_back(static_cast<int32_t>(i));
      }
      for (const bool prune : {false, true}) {
        par::detail::self_check(tows, ids, nullptr, prune);  // warm
        par::detail::SelfCheckStats st;
        const double c1 = cpu_seconds();
        const auto t1 = Clock::now();
        const std::vector<par::detail::SelfHits> sh = par::detail::self_check(tows, ids, &st, prune);
        const double w1 = seconds_since(t1), cpu1 = cpu_seconds() - c1;
        int64_t meet = 0;
        for (const auto& h : sh) meet += static_cast<int64_t>(h.hits.size());
        std::printf(
            "  profile self-check %d thr, pruning %s: %.4f s (cpu %.4f s); %lld non-adjacent box pairs, %lld to the "
            "exact test, %lld meet; %lld nodes (%lld triangles) pruned\n",
            threads, prune ? "on " : "off", w1, cpu1, static_cast<long long>(st.box_pairs),
            static_cast<long long>(st.exact_pairs), static_cast<long long>(meet),
            static_cast<long long>(st.pruned_nodes), static_cast<long long>(st.pruned_triangles));
      }
    }
    if (!self || threads != 1) continue;
    // The narrow phase alone, serially, on the self pairs and on the others.
    double t_self = 0, t_cross = 0;
    int64_t n_self = 0, n_cross = 0, hits_self = 0, hits_cross = 0;
    std::vector<rve::PairHit> hits;
    for (const par::TowPairCandidates& c : r.pairs) {
      std::vector<int32_t> ta, tb;
      for (const par::CandidatePair& q : c.pairs) ta.push_back(q.tri_a), tb.push_back(q.tri_b);
      hits.clear();
      const auto t1 = Clock::now();
      rve::intersect_candidates(tows[c.tow_a], tows[c.tow_b], ta.data(), tb.data(), ta.size(), hits);
      const double dt = seconds_since(t1);
      const bool is_self = c.tow_a == c.tow_b;
      (is_self ? t_self : t_cross) += dt;
      (is_self ? n_self : n_cross) += static_cast<int64_t>(ta.size());
      (is_self ? hits_self : hits_cross) += static_cast<int64_t>(hits.size());
    }
    std::printf(
        "  profile narrow phase 1 thr: self pairs %.4f s (%.0f ns/pair, %lld meet), other pairs %.4f s "
        "(%.0f ns/pair, %lld meet)\n",
        t_self, 1e9 * t_self / std::max<int64_t>(n_self, 1), static_cast<long long>(hits_self), t_cross,
        1e9 * t_cross / std::max<int64_t>(n_cross, 1), static_cast<long long>(hits_cross));
  }
}

// --- One data set ----------------------------------------------------------------

void bench(const std::string& label, const std::vector<Tow>& tows, int repeat, double budget_s,
           bool profile, bool cgal) {
  const size_t triangles = triangles_of(tows);
  std::printf("%s: %zu tows, %zu triangles\n", label.c_str(), tows.size(), triangles);
  std::fflush(stdout);
  {
    // One detect at 2 threads with the peak reset first, before the timed
    // runs (whose freed memory would stay resident and hide the need): what
    // it takes on top of the loaded input. (The process marks printed
    // elsewhere hold earlier data sets and CGAL's runs too.)
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    const double before = rve::bench::peak_rss_since_reset_mib();
    if (rve::bench::reset_peak_rss() && before > 0) {
      const double base = rve::bench::peak_rss_since_reset_mib();
      { const par::DetectResult d = par::detect(tows); }
      const double peak = rve::bench::peak_rss_since_reset_mib();
      std::printf("  peak of one detect (2 thr, input loaded): %.0f MiB, %.0f MiB above the %.0f MiB before it "
                  "(%.0f bytes per input triangle)\n",
                  peak, peak - base, base, (peak - base) * 1048576.0 / static_cast<double>(std::max<size_t>(triangles, 1)));
    }
  }
  const OurRun o1 = run_ours(tows, 1, repeat);
  print_ours(label.c_str(), 1, o1, triangles);
  const OurRun o2 = run_ours(tows, 2, repeat);
  print_ours(label.c_str(), 2, o2, triangles);
  std::fflush(stdout);
  if (profile) {
    profile_broad(tows, 1);
    profile_broad(tows, 2);
  }
  if (!cgal) {
    std::printf("  peak RSS %.0f MiB\n\n", peak_rss_mib());
    std::fflush(stdout);
    return;
  }

  const CgalRun c = run_cgal(tows, budget_s);
  if (c.run == c.pairs) {
    std::printf("  CGAL %-9s 1 thr: %8.4f s over all %lld overlapping tow pairs (%lld failed), length %.6g\n",
                label.c_str(), c.seconds, static_cast<long long>(c.pairs), static_cast<long long>(c.failed),
                c.length);
  } else {
    std::printf(
        "  CGAL %-9s 1 thr: %8.4f s over %lld of %lld overlapping tow pairs (budget %.0f s; %lld failed): "
        "%.4f s per pair, extrapolated %.3f s for all\n",
        label.c_str(), c.seconds, static_cast<long long>(c.run), static_cast<long long>(c.pairs), budget_s,
        static_cast<long long>(c.failed), c.seconds / std::max<int64_t>(c.run, 1), c.estimate());
  }
  std::printf("  ratio CGAL / ours: %.1fx at 1 thread, %.1fx at 2 threads%s; peak RSS %.0f MiB\n\n",
              c.estimate() / o1.t.total, c.estimate() / o2.t.total,
              c.run == c.pairs ? "" : " (CGAL extrapolated)", peak_rss_mib());
  std::fflush(stdout);
}

std::vector<Tow> load_texgen(const std::filesystem::path& dir) {
  std::vector<std::string> files;
  for (int i = 0;; ++i) {
    const std::filesystem::path f = dir / ("yarn_" + std::to_string(i) + ".stl");
    if (!std::filesystem::exists(f)) break;
    files.push_back(f.string());
  }
  if (files.empty()) return {};
  return rve::io::read_inputs(files).tows;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s TEXGEN_DIR|- [--triangles N] [--cgal-budget S] [--repeat R] [--no-generated]\n"
                 "       [--no-large] [--profile] [--only SET] [--no-cgal]\n",
                 argv[0]);
    return 1;
  }
  const std::string texgen = argv[1];
  int64_t big = 5'000'000;
  double budget = 30;
  int repeat = 3;
  bool generated = true, profile = false, texgen_only = false, cgal = true;
  std::string only;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(1);
      }
      return argv[++i];
    };
    if (a == "--triangles") {
      big = std::stoll(next());
    } else if (a == "--cgal-budget") {
      budget = std::stod(next());
    } else if (a == "--repeat") {
      repeat = std::max(1, std::stoi(next()));
    } else if (a == "--no-generated") {
      generated = false;
    } else if (a == "--profile") {
      profile = true;
    } else if (a == "--no-large") {
      texgen_only = true;
    } else if (a == "--only") {
      only = next();
    } else if (a == "--no-cgal") {
      cgal = false;
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 1;
    }
  }
  const std::vector<std::string> sets = {"plain_weave_2x2", "twill_2_2_4x4", "plain_weave_2x2_texgen_refined",
                                         "default", "large"};
  if (!only.empty() && std::find(sets.begin(), sets.end(), only) == sets.end()) {
    std::fprintf(stderr, "--only: unknown set %s\n", only.c_str());
    return 1;
  }
  auto wanted = [&](const std::string& set) { return only.empty() || only == set; };
  try {
    if (texgen != "-") {
      for (const char* set : {"plain_weave_2x2", "twill_2_2_4x4", "plain_weave_2x2_texgen_refined"}) {
        if (!wanted(set)) continue;
        const std::vector<Tow> tows = load_texgen(std::filesystem::path(texgen) / set);
        if (tows.empty()) {
          std::fprintf(stderr, "no yarn_<i>.stl in %s/%s\n", texgen.c_str(), set);
          return 1;
        }
        bench(set, tows, repeat, budget, profile, cgal);
      }
    }
    if (generated && wanted("default")) {
      const auto t0 = Clock::now();
      rve::Rve def = par::generate_rve(rve::default_rve_params());
      std::printf("(default RVE generated in %.2f s)\n", seconds_since(t0));
      bench("default", def.tows, repeat, budget, profile, cgal);
    }
    if (generated && !texgen_only && wanted("large")) {
      const auto t1 = Clock::now();
      const rve::Rve large = par::generate_rve(rve::scale_to_triangles(rve::default_rve_params(), big));
      std::printf("(large RVE, default weave scaled to %lld triangles, generated in %.2f s)\n",
                  static_cast<long long>(big), seconds_since(t1));
      bench("large", large.tows, repeat, budget, profile, cgal);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
