// bench_repair: detection + repair per stage against CGAL's PMP::corefine run
// pairwise on copies of the same intersecting tow pairs (what a user of CGAL
// alone would do), at 1 and 2 threads.
//
//   bench_repair TEXGEN_DIR [--generated] [--triangles N] [--cgal-pairs N]
//
// TEXGEN_DIR holds TexGen folders with yarn_<i>.stl ("-": none; the raw sets: the
// clipped sets crash CGAL, see ../shared/NOTES.md). --generated adds the
// default generated RVE (core/generator.h default_rve_params()), --triangles N
// a generated RVE scaled to about N triangles. --cgal-pairs N runs CGAL on at
// most the first N intersecting pairs of each RVE and extrapolates its total
// by pair count (0: all). Prints one table per RVE; timings in seconds.
// The peak of one detect + repair is printed as the process's resident peak
// (shared libraries, input and all) and as the part above what was resident
// just before it: the memory the job itself needs. The latter means that
// for the first RVE of a run only (later ones reuse what earlier ones freed):
// to measure one set alone, give a folder that holds only that set.
#include "core/generator.h"
#include "core/quality.h"
#include "drivers/bench/common.h"
#include "io/mesh_formats.h"
#include "parallel/detect.h"
#include "parallel/repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Surface_mesh.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}


Mesh to_mesh(const rve::Tow& t) {
  Mesh m;
  std::vector<Mesh::Vertex_index> v;
  v.reserve(t.vertices.size());
  for (const rve::Vec3& p : t.vertices) v.push_back(m.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  for (const rve::Tri& f : t.triangles) m.add_face(v[f[0]], v[f[1]], v[f[2]]);
  return m;
}

struct CgalTimes {
  double copy = 0, corefine = 0;
  int64_t pairs = 0, run = 0, failed = 0;
  // Quality of the corefined copies (both sides of every pair run).
  double min_angle = 180, max_aspect = 0;
  int64_t triangles = 0, below5 = 0;
};

// Quality of one corefined mesh, into `c`.
void measure(const Mesh& m, CgalTimes& c) {
  for (Mesh::Face_index f : m.faces()) {
    rve::Vec3 p[3];
    int k = 0;
    for (Mesh::Vertex_index v : CGAL::vertices_around_face(m.halfedge(f), m)) {
      const K::Point_3& q = m.point(v);
      p[k++ % 3] = rve::Vec3(q.x(), q.y(), q.z());
    }
    const rve::TriangleQuality q = rve::triangle_quality(p[0], p[1], p[2]);
    c.min_angle = std::min(c.min_angle, q.min_angle);
    c.max_aspect = std::max(c.max_aspect, q.aspect);
    c.below5 += q.min_angle < 5;
    ++c.triangles;
  }
}

CgalTimes cgal_corefine(const std::vector<rve::Tow>& tows, const rve::parallel::DetectResult& det,
                        int64_t limit) {
  CgalTimes c;
  for (const rve::PairCurves& pc : det.pairs) {
    if (pc.status != rve::PairStatus::kIntersecting) continue;
    ++c.pairs;
    if (limit > 0 && c.run >= limit) continue;
    ++c.run;
    double t0 = now_s();
    Mesh a = to_mesh(tows[pc.tow_a]), b = to_mesh(tows[pc.tow_b]);
    c.copy += now_s() - t0;
    t0 = now_s();
    try {
      PMP::corefine(a, b);
    } catch (const std::exception&) {
      ++c.failed;
    }
    c.corefine += now_s() - t0;
    measure(a, c);
    measure(b, c);
  }
  return c;
}

void bench(const std::string& label, const std::vector<rve::Tow>& tows, int64_t cgal_limit) {
  size_t triangles = 0;
  for (const rve::Tow& t : tows) triangles += t.triangles.size();
  std::printf("\n== %s: %zu tows, %zu triangles\n", label.c_str(), tows.size(), triangles);
  std::printf("%7s %8s %8s %8s %8s %8s %8s %8s %8s %8s %6s %6s\n", "threads", "detect", "gather", "embed",
              "constr", "quality", "repair", "total", "inserted", "retri", "pairs", "failed");
  // The peak of one detect + conforming repair at 2 threads, the input
  // loaded and nothing else held (issue 4's bound is per input triangle):
  // measured first, as a CLI run would see it; the process peak printed at
  // the end also holds the best-of-3 results, the CGAL runs and the quality
  // modes.
  double run_peak = 0, run_base = 0;
  bool run_peak_ok = false;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    run_peak_ok = rve::bench::reset_peak_rss();
    run_base = rve::bench::peak_rss_since_reset_mib();  // (just reset: the resident memory now)
    rve::parallel::DetectResult d = rve::parallel::detect(tows);
    rve::parallel::RepairResult r = rve::parallel::repair(tows, d);
    run_peak = rve::bench::peak_rss_since_reset_mib();
  }
  double ours_2 = 0;
  rve::parallel::DetectResult det;
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    double best_total = 1e300;
    rve::parallel::RepairResult best;
    for (int rep = 0; rep < 3; ++rep) {  // best of 3: the machine is shared
      rve::parallel::DetectResult d = rve::parallel::detect(tows);
      rve::parallel::RepairResult r = rve::parallel::repair(tows, d);
      const double total = d.timings.total + r.timings.total;
      if (total < best_total) {
        best_total = total;
        det = std::move(d);
        best = std::move(r);
      }
    }
    const auto& t = best.timings;
    std::printf("%7d %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f %8lld %8lld %6zu %6lld\n", threads,
                det.timings.total, t.gather, t.embed, t.constraints, t.quality, t.total, best_total,
                static_cast<long long>(best.inserted_vertices()),
                static_cast<long long>(best.retriangulated_triangles()), best.constraints.size(),
                static_cast<long long>(best.failed_tows()));
    if (threads == 2) ours_2 = best_total;
  }
  if (run_peak_ok && run_peak > 0) {
    const double per = 1048576.0 / static_cast<double>(std::max<size_t>(triangles, 1));
    std::printf("peak RSS of one detect + repair (2 threads, input loaded): %.0f MB (%.0f bytes per input triangle); "
                "%.1f MB above the %.1f MB resident before it (%.0f bytes per input triangle)\n",
                run_peak, run_peak * per, run_peak - run_base, run_base, (run_peak - run_base) * per);
  }
  const CgalTimes c = cgal_corefine(tows, det, cgal_limit);
  const double scale = c.run > 0 ? static_cast<double>(c.pairs) / static_cast<double>(c.run) : 0;
  std::printf("CGAL PMP::corefine on copies, 1 thread: %lld intersecting pairs (%lld run, %lld threw): "
              "corefine %.4f s, copies %.4f s%s\n",
              static_cast<long long>(c.pairs), static_cast<long long>(c.run), static_cast<long long>(c.failed),
              c.corefine * scale, c.copy * scale, scale > 1 ? " (extrapolated by pair count)" : "");
  if (ours_2 > 0) {
    std::printf("ratio CGAL corefine / ours (detect + repair, 2 threads): %.1fx\n", c.corefine * scale / ours_2);
  }
  std::printf("CGAL corefine output quality (the two meshes of each pair run): %lld triangles, min angle %.3g "
              "deg, max aspect %.3g, %lld under 5 deg\n",
              static_cast<long long>(c.triangles), c.min_angle, c.max_aspect, static_cast<long long>(c.below5));
  // The quality stage per remedy (issue 5), 2 threads, best of 2.
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    std::printf("%8s %8s %8s %8s %9s %9s %9s %9s %9s %9s %8s\n", "quality", "repair", "improve", "check",
                "min_angle", "max_asp", "p99_asp", "under5", "new_und5", "max_move", "dvol");
    // The five modes as the CLI runs them with --resolve none, then `all`
    // with the options the CLI sets when a resolution follows (its default:
    // ears only on a pair's first tow, the flips' larger budget;
    // drivers/cmd_repair.cpp), the resolution itself not run.
    std::vector<std::string> modes(rve::parallel::kQualityModes.begin(), rve::parallel::kQualityModes.end());
    modes.push_back("all+res");
    for (const std::string& label : modes) {
      const bool resolving = label == "all+res";
      const char* mode = resolving ? "all" : label.c_str();
      rve::parallel::RepairOptions o;
      rve::parallel::set_quality_mode(mode, o);  // (as the CLI, --resolve none)
      if (resolving) {
        o.quality.improve.keep_crossings = true;
        o.quality.improve.max_flip_volume_change = rve::kResolvingFlipVolumeChange;
      }
      rve::parallel::RepairResult best;
      double best_t = 1e300;
      for (int rep = 0; rep < 2; ++rep) {
        rve::parallel::RepairResult r = rve::parallel::repair(tows, det, o);
        if (r.timings.total < best_t) best_t = r.timings.total, best = std::move(r);
      }
      double min_angle = 180, max_aspect = 0;
      std::vector<double> aspects;
      int64_t under5 = 0, new_under5 = 0;
      rve::QualityMetrics mo, mi;
      for (size_t t = 0; t < tows.size(); ++t) {
        const rve::parallel::TowRepair& tr = best.tows[t];
        if (tr.mesh.triangles.empty()) continue;
        mo.compute(tr.mesh);
        mi.compute(tows[t]);
        for (int32_t f = 0; f < mo.size(); ++f) {
          min_angle = std::min(min_angle, mo.min_angle(f));
          max_aspect = std::max(max_aspect, mo.aspect(f));
          aspects.push_back(mo.aspect(f));
          under5 += mo.min_angle(f) < 5;
          new_under5 += mo.min_angle(f) < 5 && mi.min_angle(tr.parent_triangle[f]) >= 5;
        }
      }
      const double p99 = aspects.empty() ? 0 : rve::percentile_nearest_rank(aspects, 99, 100);
      const auto& im = best.improvement;
      std::printf("%8s %8.4f %8.4f %8.4f %9.3g %9.3g %9.3g %9lld %9lld %9.3g %8.2g\n", label.c_str(), best.timings.total,
                  im.improve_seconds, im.check_seconds, min_angle, max_aspect, p99, static_cast<long long>(under5),
                  static_cast<long long>(new_under5), im.max_displacement, im.max_relative_volume_change);
    }
  }
  std::printf("process peak RSS so far, CGAL and quality runs included: %.0f MB (%.0f bytes per input triangle)\n",
              peak_rss_mb(),
              peak_rss_mb() * 1048576.0 / static_cast<double>(std::max<size_t>(triangles, 1)));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s TEXGEN_DIR [--generated] [--triangles N] [--cgal-pairs N]\n", argv[0]);
    return 1;
  }
  rve::bench::RveChoice choice;
  int64_t cgal_limit = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (choice.parse(argc, argv, i)) continue;
    if (a == "--cgal-pairs" && i + 1 < argc) cgal_limit = std::atoll(argv[++i]);
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 1;
    }
  }
  try {
    rve::bench::for_each_rve(argv[1], choice, [&](const std::string& label, const std::vector<rve::Tow>& tows) {
      bench(label, tows, cgal_limit);
    });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
