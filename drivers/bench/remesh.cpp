// bench_remesh: the quality stage (issue 5's in-house remedies, default
// settings) against CGAL's PMP::isotropic_remeshing with the curve edges
// protected, on the same conforming meshes, in the same run.
//
//   bench_remesh TEXGEN_DIR [--generated] [--triangles N] [--rings R] [--iterations I]
//
// TEXGEN_DIR holds TexGen folders with yarn_<i>.stl ("-": none). --generated
// adds the default generated RVE, --triangles N one scaled to about N
// triangles. Per RVE, on 2 threads:
//   - detect, then repair with --quality none: the conforming meshes and the
//     curve chains both sides share;
//   - ours: repair with the default quality stage; its time is the stage's
//     own (improve + check), beside the conforming repair's;
//   - CGAL, twice: every repaired tow copied into a Surface_mesh, its curve edges
//     marked constrained and protected (neither split nor collapsed, their
//     vertices not moved: both tows keep the same curve, so the pair stays
//     conforming) and its curve vertices constrained; remeshed on the
//     triangles within R rings (default 2; 0: the whole tow) of a curve
//     vertex, I iterations
//     (default 3), target edge length the median edge of the input tow, raised
//     to 3/4 of the longest protected or patch-border edge (CGAL's
//     precondition for protected constraints). Tows run in parallel (each
//     call is serial), so both sides use 2 threads; the time is that of the
//     remeshing calls alone (best of 2; the copies into Surface_mesh are not
//     counted), ours that of the stage's improve and check (best of 2). A tow
//     CGAL throws on is counted and left as it was (the build defines
//     NDEBUG, so CGAL's preconditions are not checked: the target rule above
//     keeps the protected-constraint one true). Then again with nothing constrained or
//     protected: CGAL remeshes each tow's curves on its own, so the pairs no
//     longer conform (the curve vertices moved or removed and the curve
//     edges lost say how much).
// Reported for both: triangles under 5 degrees (ours also: whose input
// triangle was not), smallest angle, largest and 99th-percentile aspect
// ratio, the largest relative volume change of a tow, triangles, time. For
// CGAL also the triangles under 5 degrees with a corner on a curve (a curve
// vertex of the conforming mesh), the curve vertices moved or removed and the
// curve edges lost (non-zero: the pair is no longer conforming).
#include "core/generator.h"
#include "core/improve.h"
#include "core/quality.h"
#include "drivers/bench/common.h"
#include "io/mesh_formats.h"
#include "parallel/detect.h"
#include "parallel/repair.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;
using VI = Mesh::Vertex_index;
using FI = Mesh::Face_index;
using EI = Mesh::Edge_index;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}


// Quality figures over a set of triangles.
struct Figures {
  int64_t triangles = 0, under5 = 0, new_under5 = -1;  // new: -1 when not known
  double min_angle = 180, max_aspect = 0, p99 = 0, max_dvol = 0, seconds = 0;
  std::vector<double> aspects;
  void add(const rve::Vec3& a, const rve::Vec3& b, const rve::Vec3& c) {
    const rve::TriangleQuality q = rve::triangle_quality(a, b, c);
    ++triangles;
    under5 += q.min_angle < 5;
    min_angle = std::min(min_angle, q.min_angle);
    max_aspect = std::max(max_aspect, q.aspect);
    aspects.push_back(q.aspect);
  }
  void finish() { p99 = aspects.empty() ? 0 : rve::percentile_nearest_rank(aspects, 99, 100); }
};

void print(const char* who, const Figures& f) {
  char nw[32] = "-";
  if (f.new_under5 >= 0) std::snprintf(nw, sizeof nw, "%lld", static_cast<long long>(f.new_under5));
  std::printf("%-34s %10lld %8lld %8s %9.3g %9.3g %8.3g %9.2g %9.4f\n", who, static_cast<long long>(f.triangles),
              static_cast<long long>(f.under5), nw, f.min_angle, f.max_aspect, f.p99, f.max_dvol, f.seconds);
}

// The curve edges (u < w) and vertices of every tow, from the constraints.
struct Curves {
  std::vector<std::vector<std::array<int32_t, 2>>> edges;
  std::vector<std::vector<int32_t>> vertices;
};

Curves curves_of(const rve::parallel::RepairResult& r) {
  Curves c;
  c.edges.resize(r.tows.size());
  c.vertices.resize(r.tows.size());
  for (const rve::PairConstraints& p : r.constraints) {
    for (int side = 0; side < 2; ++side) {
      const int32_t t = side == 0 ? p.tow_a : p.tow_b;
      const auto& off = side == 0 ? p.chain_offsets_a : p.chain_offsets_b;
      const auto& chain = side == 0 ? p.chain_a : p.chain_b;
      for (size_t k = 0; k + 1 < off.size(); ++k) {
        const int64_t b = off[k], e = off[k + 1];
        for (int64_t i = b; i < e; ++i) {
          c.vertices[t].push_back(chain[i]);
          const int64_t j = i + 1 < e ? i + 1 : (p.chain_closed[k] && e - b > 2 ? b : -1);
          if (j >= 0) c.edges[t].push_back({std::min(chain[i], chain[j]), std::max(chain[i], chain[j])});
        }
      }
    }
  }
  for (size_t t = 0; t < r.tows.size(); ++t) {
    auto& e = c.edges[t];
    std::sort(e.begin(), e.end());
    e.erase(std::unique(e.begin(), e.end()), e.end());
    auto& v = c.vertices[t];
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  return c;
}

double median_edge(const rve::Tow& t) {
  std::vector<double> len;
  len.reserve(t.triangles.size());
  for (const rve::Tri& f : t.triangles) len.push_back((t.vertices[f[0]] - t.vertices[f[1]]).norm());
  if (len.empty()) return 0;
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

// The corners of triangle f and their vertices.
struct Corners {
  rve::Vec3 p[3];
  VI v[3];
};
Corners corners(const Mesh& m, FI f) {
  Corners c;
  int k = 0;
  for (VI x : CGAL::vertices_around_face(m.halfedge(f), m)) {
    const K::Point_3& q = m.point(x);
    c.p[k % 3] = rve::Vec3(q.x(), q.y(), q.z()), c.v[k % 3] = x;
    ++k;
  }
  return c;
}

double volume_of(const Mesh& m) {
  double v = 0;
  for (FI f : m.faces()) {
    const Corners c = corners(m, f);
    v += c.p[0].dot(c.p[1].cross(c.p[2])) / 6.0;
  }
  return v;
}

struct CgalTow {
  Figures fig;
  int64_t under5_at_curve = 0;  // of fig.under5: with a corner on a curve
  double target = 0;            // the target edge length used
  int64_t moved = 0, lost_edges = 0;
  bool threw = false, remeshed = false;
};

// One tow through CGAL's isotropic remeshing (see the file's comment), in
// three steps so that only the remeshing itself is timed: the copy and its
// maps (prepare), the call (run), the figures (measure).
struct CgalJob {
  Mesh m;
  std::vector<VI> vid;
  Mesh::Property_map<EI, bool> ecm;
  Mesh::Property_map<VI, bool> vcm;
  std::vector<FI> patch;
  std::vector<char> on_curve;
  double before = 0, target = 0;
  bool threw = false, remeshed = false;
};

void prepare(CgalJob& j, const rve::Tow& input, const rve::Tow& conforming,
             const std::vector<std::array<int32_t, 2>>& curve_edges, const std::vector<int32_t>& curve_vertices,
             int rings, bool protect) {
  Mesh& m = j.m;
  // Removed elements keep their indices (no recycling): the input's vertex
  // indices keep naming the same vertices, so the conformity count below is
  // exact.
  m.set_recycle_garbage(false);
  j.vid.reserve(conforming.vertices.size());
  for (const rve::Vec3& p : conforming.vertices) j.vid.push_back(m.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  for (size_t f = 0; f < conforming.triangles.size(); ++f) {
    const rve::Tri& t = conforming.triangles[f];
    // Face f is the f-th added: a repaired tow is closed and manifold.
    if (m.add_face(j.vid[t[0]], j.vid[t[1]], j.vid[t[2]]) != FI(static_cast<Mesh::size_type>(f))) {
      throw std::runtime_error(input.name + ": triangle " + std::to_string(f) + " is not manifold");
    }
  }
  j.ecm = m.add_property_map<EI, bool>("e:curve", false).first;
  j.vcm = m.add_property_map<VI, bool>("v:curve", false).first;
  double longest = 0;
  // protect: the curve edges constrained and protected, the curve vertices
  // constrained; else nothing is (CGAL remeshes the curves like any edge).
  if (protect) {
    for (const auto& [u, w] : curve_edges) {
      const auto [h, found] = CGAL::halfedge(j.vid[u], j.vid[w], m);
      if (found) j.ecm[CGAL::edge(h, m)] = true;
      longest = std::max(longest, (conforming.vertices[u] - conforming.vertices[w]).norm());
    }
    for (int32_t v : curve_vertices) j.vcm[j.vid[v]] = true;
  }
  j.on_curve.assign(conforming.vertices.size(), 0);
  for (int32_t v : curve_vertices) j.on_curve[v] = 1;
  // The patch: triangles within `rings` rings of a curve vertex.
  std::vector<char> near(conforming.vertices.size(), 0), in(conforming.triangles.size(), 0);
  for (int32_t v : curve_vertices) near[v] = 1;
  if (rings == 0) std::fill(in.begin(), in.end(), 1);  // the whole tow
  for (int r = 0; r < rings; ++r) {
    for (size_t f = 0; f < conforming.triangles.size(); ++f) {
      const rve::Tri& t = conforming.triangles[f];
      if (near[t[0]] || near[t[1]] || near[t[2]]) in[f] = 1;
    }
    for (size_t f = 0; f < conforming.triangles.size(); ++f) {
      if (in[f]) near[conforming.triangles[f][0]] = near[conforming.triangles[f][1]] = near[conforming.triangles[f][2]] = 1;
    }
  }
  for (size_t f = 0; f < conforming.triangles.size(); ++f) {
    if (in[f]) j.patch.push_back(FI(static_cast<Mesh::size_type>(f)));
  }
  // Patch border edges count as constrained: they must be short enough too.
  for (const FI f : j.patch) {
    for (Mesh::Halfedge_index h : CGAL::halfedges_around_face(m.halfedge(f), m)) {
      const FI g = m.face(m.opposite(h));
      if (g == Mesh::null_face() || !in[static_cast<size_t>(g.idx())]) {
        const K::Point_3 &p = m.point(m.source(h)), &q = m.point(m.target(h));
        longest = std::max(longest, std::sqrt(CGAL::squared_distance(p, q)));
      }
    }
  }
  j.before = volume_of(m);
  j.target = std::max(median_edge(input), 0.75 * longest * (1 + 1e-6));
}

void run(CgalJob& j, int iterations, bool protect) {
  if (j.patch.empty()) return;
  try {
    PMP::isotropic_remeshing(j.patch, j.target, j.m,
                             CGAL::parameters::number_of_iterations(iterations)
                                 .edge_is_constrained_map(j.ecm)
                                 .vertex_is_constrained_map(j.vcm)
                                 .protect_constraints(protect));
    j.remeshed = true;
  } catch (const std::exception&) {
    j.threw = true;
  }
}

CgalTow measure(const CgalJob& j, const rve::Tow& conforming, const std::vector<std::array<int32_t, 2>>& curve_edges,
                const std::vector<int32_t>& curve_vertices) {
  CgalTow out;
  const Mesh& m = j.m;
  out.target = j.target, out.threw = j.threw, out.remeshed = j.remeshed;
  // Conformity: every curve vertex where it was, every curve edge still an edge.
  for (int32_t v : curve_vertices) {
    const rve::Vec3& p = conforming.vertices[v];
    if (m.is_removed(j.vid[v]) || m.point(j.vid[v]) != K::Point_3(p.x(), p.y(), p.z())) ++out.moved;
  }
  for (const auto& [u, w] : curve_edges) {
    if (m.is_removed(j.vid[u]) || m.is_removed(j.vid[w]) || !CGAL::halfedge(j.vid[u], j.vid[w], m).second) {
      ++out.lost_edges;
    }
  }
  for (FI f : m.faces()) {
    const Corners c = corners(m, f);
    bool at = false;  // a corner is a curve vertex of the conforming mesh (still there)
    for (VI x : c.v) at = at || (x.idx() < j.on_curve.size() && j.on_curve[x.idx()]);
    const int64_t before_add = out.fig.under5;
    out.fig.add(c.p[0], c.p[1], c.p[2]);
    if (out.fig.under5 > before_add) out.under5_at_curve += at;
  }
  out.fig.max_dvol = j.before != 0 ? std::abs(volume_of(m) - j.before) / std::abs(j.before) : 0;
  return out;
}

void bench(const std::string& label, const std::vector<rve::Tow>& tows, int rings, int iterations) {
  namespace par = rve::parallel;
  size_t triangles = 0;
  for (const rve::Tow& t : tows) triangles += t.triangles.size();
  std::printf("\n== %s: %zu tows, %zu triangles (2 threads; CGAL: %d rings, %d iterations)\n", label.c_str(),
              tows.size(), triangles, rings, iterations);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
  const par::DetectResult det = par::detect(tows);
  // The conforming meshes (best of 2 for the time).
  par::RepairResult base;
  double base_t = 1e300;
  for (int rep = 0; rep < 2; ++rep) {
    par::RepairResult r = par::repair(tows, det);
    if (r.timings.total < base_t) base_t = r.timings.total, base = std::move(r);
  }
  // Ours: the default quality stage (best of 2).
  par::RepairOptions o;
  o.improve = true;
  par::RepairResult ours;
  double ours_t = 1e300;
  for (int rep = 0; rep < 2; ++rep) {
    par::RepairResult r = par::repair(tows, det, o);
    const double t = r.improvement.improve_seconds + r.improvement.check_seconds;
    if (t < ours_t) ours_t = t, ours = std::move(r);
  }
  Figures fo, fb;
  fo.new_under5 = 0;
  rve::QualityMetrics mi;
  for (size_t t = 0; t < tows.size(); ++t) {
    const par::TowRepair& tr = ours.tows[t];
    mi.compute_angles(tows[t]);
    for (size_t f = 0; f < tr.mesh.triangles.size(); ++f) {
      const rve::Tri& x = tr.mesh.triangles[f];
      const int64_t before = fo.under5;
      fo.add(tr.mesh.vertices[x[0]], tr.mesh.vertices[x[1]], tr.mesh.vertices[x[2]]);
      if (fo.under5 > before && mi.min_angle(tr.parent_triangle[f]) >= 5) ++fo.new_under5;
    }
    const par::TowRepair& tb = base.tows[t];
    for (const rve::Tri& x : tb.mesh.triangles) fb.add(tb.mesh.vertices[x[0]], tb.mesh.vertices[x[1]], tb.mesh.vertices[x[2]]);
  }
  fo.finish(), fb.finish();
  fo.max_dvol = ours.improvement.max_relative_volume_change;
  fo.seconds = ours_t;
  fb.seconds = base_t;
  std::printf("%-34s %10s %8s %8s %9s %9s %8s %9s %9s\n", "", "triangles", "under5", "new_und5", "min_angle",
              "max_asp", "p99_asp", "max_dvol", "time_s");
  print("conforming only (--quality none)", fb);
  print("ours (default quality stage)", fo);
  // CGAL on the conforming meshes, tows in parallel: curve edges protected
  // (the pairs stay conforming), then not protected (CGAL may split and
  // collapse them, each tow on its own: the pairs no longer conform).
  const Curves curves = curves_of(base);
  double cgal_wall = 0;
  for (const bool protect : {true, false}) {
    // Best of 2 for the remeshing calls (the copies are made afresh and not
    // timed); the figures are those of the second run.
    std::vector<CgalJob> jobs;
    double wall = 1e300;
    auto wanted = [&](size_t t) {
      return base.tows[t].status == par::TowRepairStatus::kRepaired && !curves.vertices[t].empty();
    };
    for (int rep = 0; rep < 2; ++rep) {
      jobs = std::vector<CgalJob>(tows.size());
      tbb::parallel_for(size_t(0), tows.size(), [&](size_t t) {
        if (wanted(t)) prepare(jobs[t], tows[t], base.tows[t].mesh, curves.edges[t], curves.vertices[t], rings, protect);
      });
      const double c0 = now_s();
      tbb::parallel_for(tbb::blocked_range<size_t>(0, tows.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          if (wanted(t)) run(jobs[t], iterations, protect);
        }
      });
      wall = std::min(wall, now_s() - c0);
    }
    std::vector<CgalTow> per(tows.size());
    tbb::parallel_for(size_t(0), tows.size(), [&](size_t t) {
      if (wanted(t)) per[t] = measure(jobs[t], base.tows[t].mesh, curves.edges[t], curves.vertices[t]);
    });
    jobs.clear();
    if (protect) cgal_wall = wall;
    Figures fc;
    int64_t moved = 0, lost = 0, threw = 0, remeshed = 0, at_curve = 0;
    std::vector<double> targets;
    for (size_t t = 0; t < tows.size(); ++t) {
      const CgalTow& c = per[t];
      if (!c.remeshed && !c.threw) {  // not remeshed: the conforming mesh as it is
        const par::TowRepair& tb = base.tows[t];
        for (const rve::Tri& x : tb.mesh.triangles) fc.add(tb.mesh.vertices[x[0]], tb.mesh.vertices[x[1]], tb.mesh.vertices[x[2]]);
        continue;
      }
      fc.triangles += c.fig.triangles, fc.under5 += c.fig.under5;
      fc.min_angle = std::min(fc.min_angle, c.fig.min_angle), fc.max_aspect = std::max(fc.max_aspect, c.fig.max_aspect);
      fc.aspects.insert(fc.aspects.end(), c.fig.aspects.begin(), c.fig.aspects.end());
      fc.max_dvol = std::max(fc.max_dvol, c.fig.max_dvol);
      moved += c.moved, lost += c.lost_edges, threw += c.threw, remeshed += c.remeshed;
      at_curve += c.under5_at_curve;
      targets.push_back(c.target);
    }
    fc.finish();
    fc.seconds = wall;
    print(protect ? "CGAL isotropic, curves protected" : "CGAL isotropic, curves free", fc);
    std::sort(targets.begin(), targets.end());
    std::printf("  %lld tows remeshed, %lld threw; target edge length median %.3g; under 5 degrees with a corner "
                "on a curve %lld; curve vertices moved or removed %lld, curve edges lost %lld\n",
                static_cast<long long>(remeshed), static_cast<long long>(threw),
                targets.empty() ? 0.0 : targets[targets.size() / 2], static_cast<long long>(at_curve),
                static_cast<long long>(moved), static_cast<long long>(lost));
  }
  std::printf("time: conforming repair %.4f s; quality stage ours %.4f s (%.0f %% of the repair), CGAL (protected) "
              "%.4f s (%.1fx ours)\n",
              base_t, ours_t, 100.0 * ours_t / base_t, cgal_wall, ours_t > 0 ? cgal_wall / ours_t : 0.0);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s TEXGEN_DIR [--generated] [--triangles N] [--rings R] [--iterations I]\n", argv[0]);
    return 1;
  }
  rve::bench::RveChoice choice;
  int rings = 2, iterations = 3;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (choice.parse(argc, argv, i)) continue;
    if (a == "--rings" && i + 1 < argc) rings = std::max(0, std::atoi(argv[++i]));
    else if (a == "--iterations" && i + 1 < argc) iterations = std::max(1, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 1;
    }
  }
  try {
    rve::bench::for_each_rve(argv[1], choice, [&](const std::string& label, const std::vector<rve::Tow>& tows) {
      bench(label, tows, rings, iterations);
    });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
