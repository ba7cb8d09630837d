// The quality stage of repair (parallel/improve.h, core/improve.h) on
// constructed cases where the curve passes 1e-7 from a vertex and 1e-7 along
// an edge, and on a generated RVE: snapping acts, every output stays closed,
// manifold and oriented, the constraints stay valid (bitwise-shared curve
// vertices, chains of edges), the volume barely changes, CGAL's corefine on
// the improved meshes finds nothing beyond our curves, and the output is the
// same at 1 and 2 threads.
#include "parallel/improve.h"

#include "cgal_corefine.h"
#include "cgal_triangle_overlap.h"
#include "core/generator.h"
#include "core/quality.h"
#include "core/validate.h"
#include "parallel/detect.h"
#include "parallel/generate.h"
#include "parallel/repair.h"
#include "repair_checks.h"
#include "result_compare.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <set>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

// A closed cylinder about the z axis, z in [0, h], outward.
Tow make_cylinder(double r, double h, int segments, const std::string& name) {
  Tow t;
  t.name = name;
  for (int k = 0; k < 2; ++k) {
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * std::numbers::pi * j / segments;
      t.vertices.emplace_back(r * std::cos(ph), r * std::sin(ph), k * h);
    }
  }
  const int bottom = 2 * segments, top = bottom + 1;
  t.vertices.emplace_back(0, 0, 0);
  t.vertices.emplace_back(0, 0, h);
  for (int j = 0; j < segments; ++j) {
    const int b0 = j, b1 = (j + 1) % segments, t0 = segments + j, t1 = segments + (j + 1) % segments;
    t.triangles.push_back({b0, b1, t1});
    t.triangles.push_back({b0, t1, t0});
    t.triangles.push_back({top, t0, t1});
    t.triangles.push_back({bottom, b1, b0});
  }
  return t;
}

struct Outcome {
  DetectResult det;
  RepairResult rep;
};

// The input of a MeshImprover on a mesh that is its own input tow: every
// triangle its own parent (`parent` filled here, kept by the caller).
ImproveInput own_input(const Tow& t, std::vector<int32_t>& parent) {
  parent.resize(t.triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  ImproveInput in;
  in.mesh = &t;
  in.input = &t;
  in.parent_triangle = &parent;
  return in;
}

Outcome run(const std::vector<Tow>& tows, bool improve, int threads = 2) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  Outcome o;
  o.det = detect(tows);
  RepairOptions opt;
  opt.improve = improve;
  o.rep = repair(tows, o.det, opt);
  return o;
}

double min_angle_of(const RepairResult& r) {
  double m = 180;
  for (const TowRepair& t : r.tows) m = std::min(m, tow_quality(t.mesh).min_angle.min);
  return m;
}

bool has_edge(const Tow& m, int32_t u, int32_t w) {
  for (const Tri& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      if ((t[k] == u && t[(k + 1) % 3] == w) || (t[k] == w && t[(k + 1) % 3] == u)) return true;
    }
  }
  return false;
}

double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Constraints after coarsening: vertex pairs bitwise equal, sorted, unique;
// each chain a chain of mesh edges on its side; the shared vertices along
// chain_a, mapped to b, are the shared vertices along chain_b in the same
// order; every detected curve point lies within `deviation` (plus rounding)
// of the final chain on a.
::testing::AssertionResult coarsened_constraints_valid(const PairCurves& pc, const Tow& a, const Tow& b,
                                                       const PairConstraints& c, double deviation) {
  if (!std::is_sorted(c.vertex_pairs.begin(), c.vertex_pairs.end()) ||
      std::adjacent_find(c.vertex_pairs.begin(), c.vertex_pairs.end()) != c.vertex_pairs.end()) {
    return ::testing::AssertionFailure() << "vertex_pairs not sorted and unique";
  }
  std::set<int32_t> a_shared, b_shared;
  for (const auto& vp : c.vertex_pairs) {
    if (a.vertices[vp[0]] != b.vertices[vp[1]]) return ::testing::AssertionFailure() << "pair not bitwise equal";
    a_shared.insert(vp[0]);
    b_shared.insert(vp[1]);
  }
  for (size_t k = 0; k < c.num_curves(); ++k) {
    // The shared points along each chain, as coordinates (two coincident
    // curve points can be one vertex on one side and two on the other),
    // repeats next to each other collapsed.
    std::vector<Vec3> sa, sb;
    for (int side = 0; side < 2; ++side) {
      const Tow& m = side ? b : a;
      const auto& off = side ? c.chain_offsets_b : c.chain_offsets_a;
      const auto& ch = side ? c.chain_b : c.chain_a;
      const auto& shared = side ? b_shared : a_shared;
      auto& seq = side ? sb : sa;
      const int64_t n = off[k + 1] - off[k];
      for (int64_t i = off[k]; i < off[k + 1]; ++i) {
        const bool last = i + 1 == off[k + 1];
        if (!(last && !c.chain_closed[k])) {
          const int32_t w = last ? ch[off[k]] : ch[i + 1];
          if (n > 1 && !has_edge(m, ch[i], w)) {
            return ::testing::AssertionFailure() << "curve " << k << " side " << side << ": no edge " << ch[i] << "-" << w;
          }
        }
        if (shared.count(ch[i]) && (seq.empty() || seq.back() != m.vertices[ch[i]])) seq.push_back(m.vertices[ch[i]]);
      }
      if (c.chain_closed[k] && seq.size() > 1 && seq.back() == seq.front()) seq.pop_back();
    }
    if (sa != sb) {
      size_t i = 0;
      while (i < sa.size() && i < sb.size() && sa[i] == sb[i]) ++i;
      return ::testing::AssertionFailure() << "curve " << k << ": chains disagree on the shared points ("
                                           << sa.size() << " and " << sb.size() << " points, first difference at "
                                           << i << ")";
    }
  }
  // Fidelity: every detected point near the final curves (as polylines on a).
  double scale = a.bounds().diagonal();
  std::vector<Vec3> on_curves;
  for (const Curve& cv : pc.curves) {
    for (int32_t q : cv.points) on_curves.push_back(pc.positions[q]);
  }
  for (const Vec3& p : on_curves) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < c.num_curves(); ++k) {
      const int64_t b0 = c.chain_offsets_a[k], e0 = c.chain_offsets_a[k + 1];
      for (int64_t i = b0; i < e0; ++i) {
        const int32_t u = c.chain_a[i], w = i + 1 < e0 ? c.chain_a[i + 1] : c.chain_a[b0];
        best = std::min(best, distance_to_segment(p, a.vertices[u], a.vertices[w]));
      }
    }
    if (best > deviation + 1e-12 * scale) {
      return ::testing::AssertionFailure() << "a curve point lies " << best << " from the final curve (bound "
                                           << deviation << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

// The bound on a tow's relative volume change: the budgets of the snaps,
// merges and refinements, of the flips and of the smoothing's moves together.
double volume_bound() {
  const ImproveOptions o;
  return o.total_volume_change();
}

// Everything the quality stage promises, on every tow and pair of `o`.
void expect_valid(const std::vector<Tow>& tows, const Outcome& o, double max_rel_volume) {
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowRepair& tr = o.rep.tows[t];
    const TowValidation v = validate_tow(tr.mesh);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward) << "tow " << t;
    EXPECT_EQ(v.zero_area_triangles, 0) << "tow " << t;
    EXPECT_EQ(v.unreferenced_vertices, 0) << "tow " << t;
    ASSERT_EQ(tr.parent_triangle.size(), tr.mesh.triangles.size());
    for (int32_t p : tr.parent_triangle) {
      ASSERT_GE(p, 0);
      ASSERT_LT(p, static_cast<int32_t>(tows[t].triangles.size()));
    }
    const double v_in = validate_tow(tows[t]).volume;
    EXPECT_LE(std::abs(v.volume - v_in), max_rel_volume * std::abs(v_in)) << "tow " << t;
    if (!tr.source_vertex.empty()) {
      ASSERT_EQ(tr.source_vertex.size(), tr.mesh.vertices.size());
      for (size_t k = 0; k < tr.source_vertex.size(); ++k) {
        ASSERT_GE(tr.source_vertex[k], -1);
        ASSERT_LT(tr.source_vertex[k], static_cast<int32_t>(tows[t].vertices.size()));
      }
    }
  }
  ASSERT_EQ(o.rep.constraints.size(), o.rep.constraint_pair.size());
  for (size_t k = 0; k < o.rep.constraints.size(); ++k) {
    const PairConstraints& c = o.rep.constraints[k];
    const PairCurves& pc = o.det.pairs[o.rep.constraint_pair[k]];
    if (o.rep.improvement.curve_points_merged == 0) {
      EXPECT_TRUE(test::constraints_valid(pc, o.rep.tows[c.tow_a].mesh, o.rep.tows[c.tow_b].mesh, c))
          << "pair " << c.tow_a << " " << c.tow_b;
    }
    EXPECT_TRUE(coarsened_constraints_valid(pc, o.rep.tows[c.tow_a].mesh, o.rep.tows[c.tow_b].mesh, c,
                                            o.rep.improvement.curve_deviation))
        << "pair " << c.tow_a << " " << c.tow_b;
  }
}

// CGAL's corefine of the two improved meshes inserts nothing farther than
// 1e-9 of the pair's size from one of our curve vertices.
void expect_nothing_new(const Outcome& o, int32_t a, int32_t b) {
  const Tow& ma = o.rep.tows[a].mesh;
  const Tow& mb = o.rep.tows[b].mesh;
  Box3 box = ma.bounds();
  box.extend(mb.bounds());
  const double scale = box.diagonal();
  std::vector<Vec3> curve;
  for (const PairConstraints& c : o.rep.constraints) {
    for (int32_t v : c.chain_a) curve.push_back(o.rep.tows[c.tow_a].mesh.vertices[v]);
  }
  const test::CgalCorefine cf = test::cgal_corefine(ma, mb);
  ASSERT_TRUE(cf.ok()) << cf.error;
  const test::NearestReport na = test::nearest_distances(cf.inserted_a, curve, 1e-9 * scale);
  const test::NearestReport nb = test::nearest_distances(cf.inserted_b, curve, 1e-9 * scale);
  EXPECT_EQ(na.farther_than_tol, 0) << "max distance " << na.max_distance;
  EXPECT_EQ(nb.farther_than_tol, 0) << "max distance " << nb.max_distance;
}

// Every triangle pair of the pair's two meshes with overlapping boxes, by
// CGAL's exact intersection: how many meet beyond their shared corners
// without a corner at an unshared chain vertex (zero-area triangles, which
// CGAL cannot intersect, are left out and counted by validate_tow).
int64_t meet_beyond_shared_count(const Outcome& o, const PairConstraints& c) {
  const Tow& a = o.rep.tows[c.tow_a].mesh;
  const Tow& b = o.rep.tows[c.tow_b].mesh;
  std::set<int32_t> shared_a, unshared_a, unshared_b;
  for (const auto& vp : c.vertex_pairs) shared_a.insert(vp[0]);
  std::set<int32_t> shared_b;
  for (const auto& vp : c.vertex_pairs) shared_b.insert(vp[1]);
  for (int32_t v : c.chain_a) {
    if (!shared_a.count(v)) unshared_a.insert(v);
  }
  for (int32_t v : c.chain_b) {
    if (!shared_b.count(v)) unshared_b.insert(v);
  }
  auto box = [](const Tow& m, const Tri& t) {
    Box3 bx;
    for (int32_t v : t) bx.extend(m.vertices[v]);
    return bx;
  };
  std::vector<Box3> bb(b.triangles.size());
  for (size_t f = 0; f < b.triangles.size(); ++f) bb[f] = box(b, b.triangles[f]);
  int64_t tested = 0, beyond = 0;
  for (size_t fa = 0; fa < a.triangles.size(); ++fa) {
    const Tri& ta = a.triangles[fa];
    const Box3 ba = box(a, ta);
    for (size_t fb = 0; fb < b.triangles.size(); ++fb) {
      if (!ba.overlaps(bb[fb])) continue;
      const Tri& tb = b.triangles[fb];
      if (is_zero_area_exact(a.vertices[ta[0]], a.vertices[ta[1]], a.vertices[ta[2]]) ||
          is_zero_area_exact(b.vertices[tb[0]], b.vertices[tb[1]], b.vertices[tb[2]])) {
        continue;
      }
      ++tested;
      if (!test::cgal_meet_beyond_shared(a.vertices[ta[0]], a.vertices[ta[1]], a.vertices[ta[2]], b.vertices[tb[0]],
                                         b.vertices[tb[1]], b.vertices[tb[2]])) {
        continue;
      }
      bool at_unshared = false;
      for (int32_t v : ta) at_unshared = at_unshared || unshared_a.count(v);
      for (int32_t v : tb) at_unshared = at_unshared || unshared_b.count(v);
      if (!at_unshared) ++beyond;
    }
  }
  EXPECT_GT(tested, 0);
  return beyond;
}

// A sphere cut by a box face 1e-7 from one of its vertices (the vertex at 45
// degrees on the equator lies inside the box at depth 1e-7).
std::vector<Tow> near_vertex_case() {
  Tow s = test::make_sphere(Vec3::Zero(), 1.0, 8, 16, "sphere");
  const double x = std::sqrt(0.5) - 1e-7;
  return {s, test::make_box(Vec3(x, -3, -3), Vec3(3, 3, 3), "box")};
}

// A cylinder cut by the plane y = 1e-7: the curve runs 1e-7 along the
// vertical edge at angle 0 (and 1e-7 from the cap centres).
std::vector<Tow> along_edge_case() {
  return {make_cylinder(1.0, 1.0, 12, "cylinder"), test::make_box(Vec3(-3, 1e-7, -1), Vec3(3, 3, 2), "box")};
}

// The acceptance of a change by the worst angle of its star (core/improve.h
// worst_acceptable, CollapseEval::improves), on exact figures.
TEST(Improve, WorstAngleAcceptance) {
  const double deg = std::numbers::pi / 180;
  // No drop (0.1 % of rounding allowed): taken whatever the poor counts.
  EXPECT_TRUE(worst_acceptable(3 * deg, 3 * deg, 1, 1));
  EXPECT_TRUE(worst_acceptable(3 * deg, 2.998 * deg, 1, 2));
  EXPECT_FALSE(worst_acceptable(3 * deg, 2.99 * deg, 1, 1));
  EXPECT_FALSE(worst_acceptable(20 * deg, 6 * deg, 0, 0));  // no poor triangle to lose
  // Fewer poor triangles: the worst may fall to a tenth of what it was.
  EXPECT_TRUE(worst_acceptable(3 * deg, 0.31 * deg, 2, 1));
  EXPECT_FALSE(worst_acceptable(3 * deg, 0.29 * deg, 2, 1));
  EXPECT_FALSE(worst_acceptable(3 * deg, 0.31 * deg, 2, 2));
  // A snap (CollapseEval::improves) does not trade: its worst angle may not
  // drop, whatever the poor counts; the deficit must drop too; at rounding
  // distance only the deficit counts.
  CollapseEval e;
  e.ok = true;
  e.old_worst = 3 * deg, e.new_worst = 0.5 * deg, e.old_poor = 2, e.new_poor = 1;
  e.old_deficit = 2, e.new_deficit = 1;
  EXPECT_FALSE(e.improves());
  e.new_worst = 3 * deg;
  EXPECT_TRUE(e.improves());
  e.new_deficit = 2;
  EXPECT_FALSE(e.improves());
  e.new_deficit = 1, e.new_worst = 0.5 * deg;
  e.rounding = true;
  EXPECT_TRUE(e.improves());
  e.ok = false;
  EXPECT_FALSE(e.improves());
}

double area_of(const Tow& m) {
  double a = 0;
  for (const Tri& t : m.triangles) a += 0.5 * (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).norm();
  return a;
}

// The smallest angle (degrees) of the triangles at vertex v.
double star_min_deg(const Tow& m, int32_t v) {
  double w = 180;
  for (const Tri& f : m.triangles) {
    if (f[0] == v || f[1] == v || f[2] == v) {
      w = std::min(w, triangle_quality(m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]).min_angle);
    }
  }
  return w;
}

// The smoothing's search (core/improve.h, smooth): a free vertex at the tip
// of a needle (3.4 degrees) over a short curve edge, where the mean of its
// neighbours lies farther from the edge and would sharpen the needle: the
// mean is refused, a step towards the edge is taken and lifts the star's
// smallest angle over 5 degrees, in the plane, the curve vertices and the
// boundary where they were, the area unchanged.
TEST(Improve, NeedleTipMovesTowardsItsShortEdge) {
  Tow t;
  t.name = "patch";
  t.vertices = {Vec3(0, 0, 0),      Vec3(0.06, 0, 0),   Vec3(0.03, 1, 0),  Vec3(-1, 1, 0),
                Vec3(1.06, 1, 0),   Vec3(-0.6, 2.6, 0), Vec3(0.66, 2.6, 0)};
  // p = 0, q = 1 (the curve edge), a = 2 (the tip), then a's other neighbours.
  t.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 4, 2}, {2, 5, 3}, {2, 6, 5}, {2, 4, 6}};
  ASSERT_LT(star_min_deg(t, 2), 3.5);
  {  // the plain smoothing target: the mean of the neighbours sharpens the needle
    Tow at_mean = t;
    Vec3 mean = Vec3::Zero();
    for (int v : {0, 1, 3, 4, 5, 6}) mean += t.vertices[v];
    at_mean.vertices[2] = mean / 6;
    ASSERT_LT(star_min_deg(at_mean, 2), star_min_deg(t, 2));
  }
  std::vector<int32_t> parent;
  ImproveInput in = own_input(t, parent);
  in.locked = {1, 1, 0, 0, 0, 0, 0};
  in.locked_edges = {{0, 1}};
  ImproveOptions opt;
  opt.snap = opt.flip = opt.coarsen = opt.refine = false;
  opt.smooth = true;
  MeshImprover m(in, opt);
  m.improve(opt);
  const ImproveResult r = m.finish();
  ASSERT_EQ(r.mesh.vertices.size(), t.vertices.size());
  ASSERT_EQ(r.mesh.triangles.size(), t.triangles.size());
  EXPECT_GE(star_min_deg(r.mesh, 2), 5.0);
  EXPECT_LT(r.mesh.vertices[2].y(), t.vertices[2].y());  // towards the edge
  EXPECT_EQ(r.mesh.vertices[2].z(), 0.0);                 // on the input surface
  for (int v : {0, 1, 3, 4, 5, 6}) EXPECT_TRUE(r.mesh.vertices[v] == t.vertices[v]) << v;
  EXPECT_NEAR(area_of(r.mesh), area_of(t), 1e-12);
  EXPECT_EQ(r.stats.smoothed_vertices, 1);
}

// The volume-keeping moves (ImproveOptions::keep_star_volume) on the needle
// above, bent along the tip's line y = 1: the curve edge's side (y < 1) lies
// on the plane z = s (1 - y), the rest on z = 0, the outward normal +z (the
// volume is taken about vertex 0, an unused point below). With s > 0 (a
// valley) the tip's step towards the edge, projected onto the surface, would
// add volume: the move is shifted inward along the star's normal, keeps the
// volume to rounding and needs no budget; without the shift, or on a ridge
// (s < 0, where the step would remove volume and is not shifted unless
// ImproveOptions::keep_star_volume_outward), a budget of 1e-9 refuses it.
// With a budget it takes, the ridge's move is made on the surface; with
// outward shifts it is shifted outward, reported, and stopped by a
// no_outward mark on the tip.
TEST(Improve, VolumeKeepingMovesShiftAlongTheStarsNormal) {
  // reversed: every triangle the other way round (an inward-oriented tow:
  // its signed volume is negative, its inside still below).
  auto bent = [](double s, bool reversed = false) {
    Tow t;
    t.name = "bent";
    auto at = [&](double x, double y) { return Vec3(x, y, y < 1 ? s * (1 - y) : 0.0); };
    t.vertices = {Vec3(0.03, 1, -10), at(0, 0),     at(0.06, 0),    at(0.03, 1), at(-1, 1),
                  at(1.06, 1),        at(-0.6, 2.6), at(0.66, 2.6)};
    // p = 1, q = 2 (the curve edge), a = 3 (the tip), then a's other neighbours.
    t.triangles = {{1, 2, 3}, {1, 3, 4}, {2, 5, 3}, {3, 6, 4}, {3, 7, 6}, {3, 5, 7}};
    if (reversed) {
      for (Tri& f : t.triangles) std::swap(f[1], f[2]);
    }
    return t;
  };
  auto run_with = [&](const Tow& t, bool keep, double budget, bool outward = false,
                      std::vector<char> no_outward = {}) {
    std::vector<int32_t> parent;
    ImproveInput in = own_input(t, parent);
    in.locked = {0, 1, 1, 0, 0, 0, 0, 0};
    in.locked_edges = {{1, 2}};
    in.no_outward = std::move(no_outward);
    ImproveOptions opt;
    opt.snap = opt.flip = opt.coarsen = opt.refine = false;
    opt.smooth = true;
    opt.keep_star_volume = keep;
    opt.keep_star_volume_outward = outward;
    opt.max_smooth_volume_change = budget;
    MeshImprover m(in, opt);
    m.improve(opt);
    return m.finish();
  };
  const double s = 0.05;
  const Tow valley = bent(s), ridge = bent(-s);
  ASSERT_GT(signed_volume(valley), 0);
  ASSERT_LT(star_min_deg(valley, 3), 5.0);
  {
    const ImproveResult r = run_with(valley, true, 1e-9);
    ASSERT_EQ(r.mesh.vertices.size(), valley.vertices.size());
    EXPECT_EQ(r.stats.smoothed_vertices, 1);
    const Vec3& tip = r.mesh.vertices[3];
    EXPECT_GE(star_min_deg(r.mesh, 3), 5.0);
    EXPECT_LT(tip.y(), 1.0);                           // towards the edge
    EXPECT_LT(tip.z(), s * (1 - tip.y()) - 1e-6);      // inside the input surface, not on it
    // The shift, along the star's normal, is at most a tenth of the move.
    const double shift = s * (1 - tip.y()) - tip.z();
    EXPECT_LE(shift, 0.1 * (tip - valley.vertices[3]).norm());
    const double v0 = signed_volume(valley);
    EXPECT_LE(std::abs(r.stats.volume_after - v0), 1e-12 * v0);
    for (int v : {1, 2, 4, 5, 6, 7}) EXPECT_TRUE(r.mesh.vertices[v] == valley.vertices[v]) << v;
  }
  EXPECT_EQ(run_with(valley, false, 1e-9).stats.smoothed_vertices, 0);  // the volume it would add is over the budget
  // A steeper valley (slope 0.3): the shift would exceed a tenth of the
  // move, so the move is judged on the surface, and the budget refuses it.
  EXPECT_EQ(run_with(bent(0.3), true, 1e-9).stats.smoothed_vertices, 0);
  EXPECT_EQ(run_with(bent(0.3), true, 1e-2).stats.smoothed_vertices, 1);
  // Inward-oriented, the same geometry: the valley's step is shifted the
  // same way (inward, -z) to the same point, the ridge's is not.
  {
    const Tow rv = bent(s, true);
    ASSERT_LT(signed_volume(rv), 0);
    const ImproveResult r = run_with(rv, true, 1e-9), o = run_with(valley, true, 1e-9);
    EXPECT_EQ(r.stats.smoothed_vertices, 1);
    EXPECT_LE((r.mesh.vertices[3] - o.mesh.vertices[3]).norm(), 1e-12);
    EXPECT_LT(r.mesh.vertices[3].z(), s * (1 - r.mesh.vertices[3].y()) - 1e-6);
    EXPECT_LE(std::abs(r.stats.volume_after - signed_volume(rv)), 1e-12 * std::abs(signed_volume(rv)));
    EXPECT_EQ(run_with(bent(-s, true), true, 1e-9).stats.smoothed_vertices, 0);
  }
  EXPECT_EQ(run_with(ridge, true, 1e-9).stats.smoothed_vertices, 0);    // a loss is not shifted
  EXPECT_TRUE(run_with(valley, true, 1e-9).shifted_outward.empty());    // (an inward shift)
  {  // ... unless outward shifts are allowed: then it is, outward, and reported
    const ImproveResult r = run_with(ridge, true, 1e-9, true);
    EXPECT_EQ(r.stats.smoothed_vertices, 1);
    const Vec3& tip = r.mesh.vertices[3];
    EXPECT_LT(tip.y(), 1.0);
    const double lift = tip.z() + s * (1 - tip.y());  // above the input surface z = -s (1 - y): outside
    EXPECT_GT(lift, 1e-6);
    EXPECT_LE(lift, 0.1 * (tip - ridge.vertices[3]).norm());
    EXPECT_LE(std::abs(r.stats.volume_after - signed_volume(ridge)), 1e-12 * signed_volume(ridge));
    EXPECT_EQ(r.shifted_outward, std::vector<int32_t>{3});
    // A vertex named in ImproveInput::no_outward is not.
    std::vector<char> bar(ridge.vertices.size(), 0);
    bar[3] = 1;
    EXPECT_EQ(run_with(ridge, true, 1e-9, true, bar).stats.smoothed_vertices, 0);
    bar[3] = 0, bar[4] = 1;
    EXPECT_EQ(run_with(ridge, true, 1e-9, true, bar).stats.smoothed_vertices, 1);
  }
  {
    const ImproveResult r = run_with(ridge, true, 1e-2);
    EXPECT_EQ(r.stats.smoothed_vertices, 1);
    const Vec3& tip = r.mesh.vertices[3];
    EXPECT_NEAR(tip.z(), -s * (1 - tip.y()), 1e-12);  // on the input surface
    EXPECT_LT(r.stats.volume_after, signed_volume(ridge));
  }
}

// A cap at curve vertex O (2.9 degrees at P) whose long free edge PQ has a
// neighbour X slightly out of the plane: its flip to OX changes the volume by
// 1/6000 (2.5e-5 of the volume about vertex 0, which lies below the patch and
// is used by no triangle). The flips have their own budget: they take it with
// none left for the snaps and merges, and do not take the snaps' share when
// theirs is too small.
TEST(Improve, FlipsSpendTheirOwnVolumeBudget) {
  Tow t;
  t.name = "cap";
  // 0: the volume's origin (unused); P, Q, O (locked), R (locked), X.
  t.vertices = {Vec3(0, 0, -10), Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, 0.05, 0), Vec3(1, 1, 0),
                Vec3(1, -1, 0.01)};
  t.triangles = {{1, 2, 3}, {2, 4, 3}, {4, 1, 3}, {1, 5, 2}};
  std::vector<int32_t> parent;
  ImproveInput in = own_input(t, parent);
  in.locked = {0, 0, 0, 1, 1, 0};
  in.locked_edges = {{3, 4}};
  auto run_with = [&](double shared, double flips) {
    ImproveOptions opt;
    opt.snap = opt.smooth = opt.coarsen = opt.refine = false;
    opt.flip = true;
    opt.max_volume_change = shared;
    opt.max_flip_volume_change = flips;
    MeshImprover m(in, opt);
    m.improve(opt);
    return m.finish();
  };
  const double volume = signed_volume(t);
  ASSERT_GT(volume, 0);
  {
    const ImproveResult r = run_with(0, 1e-4);
    EXPECT_EQ(r.stats.flips, 1);
    std::set<std::array<int32_t, 3>> tris;
    for (Tri f : r.mesh.triangles) {
      std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
      tris.insert({f[0], f[1], f[2]});
    }
    EXPECT_EQ(tris, (std::set<std::array<int32_t, 3>>{{1, 5, 3}, {2, 3, 5}, {2, 4, 3}, {1, 3, 4}}));
    const double change = std::abs(r.stats.volume_after - volume) / volume;
    EXPECT_NEAR(change, (1.0 / 6000) / volume, 1e-12);
    EXPECT_LE(change, 1e-4);
  }
  EXPECT_EQ(run_with(1e-2, 0).stats.flips, 0);     // not from the snaps' budget
  EXPECT_EQ(run_with(1e-2, 2e-5).stats.flips, 0);  // 2.5e-5 needed
  // A vertex kept from snapping (ImproveInput::frozen kNoSnap) still takes
  // part in flips; a frozen one does not.
  for (const int32_t v : {1, 3, 5}) {
    in.frozen.assign(t.vertices.size(), 0);
    in.frozen[v] = kNoSnap;
    EXPECT_EQ(run_with(0, 1e-4).stats.flips, 1) << v;
    in.frozen[v] = kFrozen;
    EXPECT_EQ(run_with(0, 1e-4).stats.flips, 0) << v;
  }
}

// A closed hexagonal bipyramid whose ring vertex v sits at a tenth of the
// way from curve vertex c (the ring's next vertex, locked with the top apex
// and their chain edge): the snap merges v into c. Kept from snapping
// (kNoSnap) at either end, or frozen at either end, it does not; kNoSnap on
// a vertex of v's star other than the two ends does not stop it, a frozen
// one does.
TEST(Improve, NoSnapMarksStopSnapsOnly) {
  Tow t;
  t.name = "bipyramid";
  t.vertices.push_back(Vec3(0, 0, 1));   // 0: top (locked)
  t.vertices.push_back(Vec3(0, 0, -1));  // 1: bottom
  for (int k = 0; k < 6; ++k) t.vertices.push_back(Vec3(std::cos(k * std::numbers::pi / 3), std::sin(k * std::numbers::pi / 3), 0));
  t.vertices[2] = 0.9 * t.vertices[3] + 0.1 * t.vertices[2];  // v = 2, c = 3
  for (int k = 0; k < 6; ++k) {
    const int32_t a = 2 + k, b = 2 + (k + 1) % 6;
    t.triangles.push_back({0, a, b});
    t.triangles.push_back({1, b, a});
  }
  std::vector<int32_t> parent;
  ImproveInput in = own_input(t, parent);
  in.locked.assign(t.vertices.size(), 0);
  in.locked[0] = in.locked[3] = 1;
  in.locked_edges = {{0, 3}};
  auto snaps = [&](int32_t v, char mark) {
    in.frozen.assign(t.vertices.size(), 0);
    if (v >= 0) in.frozen[v] = mark;
    ImproveOptions opt;
    opt.flip = opt.smooth = opt.coarsen = opt.refine = false;
    opt.snap = true;
    opt.max_volume_change = 0.1;  // the move is 1.7 % of the volume
    MeshImprover m(in, opt);
    m.improve(opt);
    return m.finish().stats.collapses;
  };
  ASSERT_EQ(snaps(-1, 0), 1);
  for (const int32_t end : {2, 3}) {
    EXPECT_EQ(snaps(end, kNoSnap), 0) << end;
    EXPECT_EQ(snaps(end, kFrozen), 0) << end;
  }
  EXPECT_EQ(snaps(7, kNoSnap), 1);  // v's other ring neighbour
  EXPECT_EQ(snaps(7, kFrozen), 0);
}

// A planar patch: the chain p - c - q turns at c, and a free vertex v just
// inside the turn (its only neighbours p, c, q) makes slivers there; the
// snap of v into c leaves the ear (p, c, q). With keep_crossings the snap is
// refused unless both curve edges are ear edges (ImproveInput::ear_edges:
// the tow comes first in their pair) and the ear is not a triangle the other
// tow has (partner_ears).
TEST(Improve, SnapEarsOnlyAlongEarEdgesAndNotThePartners) {
  Tow t;
  t.name = "turn";
  //            p = 0       c = 1       q = 2       v = 3           A = 4         B = 5        C = 6        D = 7
  t.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0.95, 0.03, 0), Vec3(-1, -1, 0), Vec3(3, -1, 0),
                Vec3(3, 3, 0), Vec3(-1, 3, 0)};
  t.triangles = {{0, 1, 3}, {1, 2, 3}, {2, 0, 3}, {4, 1, 0}, {4, 5, 1}, {5, 6, 1}, {1, 6, 2}, {6, 7, 2}, {2, 7, 0}, {0, 7, 4}};
  std::vector<int32_t> parent;
  ImproveInput in = own_input(t, parent);
  in.locked = {1, 1, 1, 0, 0, 0, 0, 0};
  in.locked_edges = {{0, 1}, {1, 2}};
  auto snaps = [&](bool keep) {
    ImproveOptions opt;
    opt.flip = opt.smooth = opt.coarsen = opt.refine = false;
    opt.snap = true;
    opt.keep_crossings = keep;
    MeshImprover m(in, opt);
    m.improve(opt);
    const ImproveResult r = m.finish();
    if (r.stats.collapses == 1) {  // the ear is there
      bool ear = false;
      for (Tri f : r.mesh.triangles) {
        std::sort(f.begin(), f.end());
        ear = ear || f == Tri{0, 1, 2};
      }
      EXPECT_TRUE(ear);
    }
    return r.stats.collapses;
  };
  EXPECT_EQ(snaps(false), 1);
  EXPECT_EQ(snaps(true), 0);  // no ear edges: no ear
  in.ear_edges = {{1, 0}};
  EXPECT_EQ(snaps(true), 0);  // one curve edge is not an ear edge
  in.ear_edges = {{1, 0}, {2, 1}};
  EXPECT_EQ(snaps(true), 1);
  in.partner_ears = {{2, 1, 0}};
  EXPECT_EQ(snaps(true), 0);  // the other tow has it
  in.partner_ears = {{0, 1, 4}};
  EXPECT_EQ(snaps(true), 1);  // another triple
  // A partner triangle follows a curve merge: with the chain extended by w
  // (w - p - c - q, w in place of the corner triangle (p, D, A)), the other
  // tow's (w, c, q) is (p, c, q) once w is merged into p, as on both tows.
  t.vertices.push_back(Vec3(-0.5, 0.3, 0));  // w = 8
  t.triangles.erase(std::find(t.triangles.begin(), t.triangles.end(), Tri{0, 7, 4}));
  for (const Tri f : {Tri{0, 7, 8}, Tri{8, 7, 4}, Tri{0, 8, 4}}) t.triangles.push_back(f);
  parent.resize(t.triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  in.locked.push_back(1);
  in.locked_edges = {{0, 1}, {1, 2}, {8, 0}};
  in.ear_edges = {{0, 1}, {1, 2}, {8, 0}};
  auto merged_then_snaps = [&] {
    ImproveOptions opt;
    opt.flip = opt.smooth = opt.coarsen = opt.refine = false;
    opt.snap = opt.keep_crossings = true;
    MeshImprover m(in, opt);
    EXPECT_TRUE(m.curve_collapse(8, 0));
    m.improve(opt);
    return m.finish().stats.collapses;
  };
  in.partner_ears = {};
  EXPECT_EQ(merged_then_snaps(), 1);
  in.partner_ears = {{8, 1, 2}};
  EXPECT_EQ(merged_then_snaps(), 0);
}

// A planar 4 x 3 grid (diagonals from (x, y) to (x + 1, y + 1)) with the
// chain (1, 1) - (2, 1): merging curve vertex m = (1, 1) into c = (2, 1) is
// valid with kNoSnap on m, on c or on a vertex of m's star, and not with any
// of them frozen.
TEST(Improve, NoSnapMarksLeaveCurveMergesValid) {
  Tow t;
  t.name = "grid";
  auto id = [](int x, int y) { return static_cast<int32_t>(y * 4 + x); };
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 4; ++x) t.vertices.push_back(Vec3(x, y, 0));
  }
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) {
      t.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      t.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  }
  std::vector<int32_t> parent;
  ImproveInput in = own_input(t, parent);
  in.locked.assign(t.vertices.size(), 0);
  const int32_t m = id(1, 1), c = id(2, 1), star = id(1, 2);
  in.locked[m] = in.locked[c] = 1;
  in.locked_edges = {{m, c}};
  auto valid = [&](int32_t v, char mark) {
    in.frozen.assign(t.vertices.size(), 0);
    if (v >= 0) in.frozen[v] = mark;
    const ImproveOptions opt;
    MeshImprover imp(in, opt);
    return imp.evaluate_curve_collapse(m, c).ok;
  };
  ASSERT_TRUE(valid(-1, 0));
  for (const int32_t v : {m, c, star}) {
    EXPECT_TRUE(valid(v, kNoSnap)) << v;
    EXPECT_FALSE(valid(v, kFrozen)) << v;
  }
}

TEST(Improve, CurveNearAVertexIsSnapped) {
  const std::vector<Tow> tows = near_vertex_case();
  const Outcome plain = run(tows, false);
  const Outcome good = run(tows, true);
  ASSERT_EQ(good.det.intersecting_pairs(), 1);
  EXPECT_LT(min_angle_of(plain.rep), 1e-3);  // the sliver the curve makes at the vertex
  EXPECT_GE(good.rep.improvement.collapses, 1);
  EXPECT_EQ(good.rep.improvement.reverted_tows, 0);
  EXPECT_GT(min_angle_of(good.rep), 1.0) << "plain " << min_angle_of(plain.rep);
  EXPECT_GE(good.rep.improvement.curve_points_merged, 1);
  EXPECT_LE(good.rep.improvement.max_relative_volume_change, volume_bound());
  expect_valid(tows, good, volume_bound());
  expect_nothing_new(good, 0, 1);
}

TEST(Improve, CurveAlongAnEdgeIsSnapped) {
  const std::vector<Tow> tows = along_edge_case();
  const Outcome plain = run(tows, false);
  const Outcome good = run(tows, true);
  ASSERT_EQ(good.det.intersecting_pairs(), 1);
  EXPECT_LT(min_angle_of(plain.rep), 1e-3);
  EXPECT_GE(good.rep.improvement.collapses, 2);
  EXPECT_GT(min_angle_of(good.rep), 1.0) << "plain " << min_angle_of(plain.rep);
  EXPECT_LE(good.rep.improvement.max_relative_volume_change, volume_bound());
  expect_valid(tows, good, volume_bound());
  expect_nothing_new(good, 0, 1);
}

TEST(Improve, EveryRemedyKeepsTheInvariants) {
  const std::vector<Tow> tows = along_edge_case();
  for (int mode = 0; mode < 3; ++mode) {
    SCOPED_TRACE("mode " + std::to_string(mode));
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    Outcome o;
    o.det = detect(tows);
    RepairOptions opt;
    opt.improve = true;
    opt.quality.improve.snap = mode == 0;
    opt.quality.improve.flip = mode == 1;
    opt.quality.improve.smooth = mode == 2;
    o.rep = repair(tows, o.det, opt);
    expect_valid(tows, o, volume_bound());
    expect_nothing_new(o, 0, 1);
  }
}

// A box whose top face is two large triangles, crossed near a corner of one
// of them by a thin cylinder of `segments` sides: a dense closed curve in one
// large input triangle, which the embedding joins to the triangle's corners
// (and across the disk inside the curve) with fans of needles under 5
// degrees that no snap, flip or move can open.
std::vector<Tow> dense_curve_case(int segments) {
  Tow c = make_cylinder(0.1, 1.0, segments, "cylinder");
  for (Vec3& v : c.vertices) v += Vec3(0.75, -0.75, -0.5);
  return {test::make_box(Vec3(-1, -1, -1), Vec3(1, 1, 0), "box"), c};
}

// Output triangles under 5 degrees whose input triangle is not (the report's
// new_min_angle_below_5).
int64_t new_below5(const std::vector<Tow>& tows, const RepairResult& r) {
  int64_t n = 0;
  QualityMetrics mi, mo;
  for (size_t t = 0; t < tows.size(); ++t) {
    mo.compute(r.tows[t].mesh);
    mi.compute(tows[t]);
    for (int32_t f = 0; f < mo.size(); ++f) n += mo.min_angle(f) < 5 && mi.min_angle(r.tows[t].parent_triangle[f]) >= 5;
  }
  return n;
}

Outcome run_with(const std::vector<Tow>& tows, const ImproveOptions& im, int threads = 2) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  Outcome o;
  o.det = detect(tows);
  RepairOptions opt;
  opt.improve = true;
  opt.quality.improve = im;
  o.rep = repair(tows, o.det, opt);
  return o;
}

// Refinement alone (no snap, flip, move or coarsening) on the dense curve,
// whose fans lie on flat faces: the fans open up, and the surface is the
// embedded one (every refinement flip there is planar to rounding): same
// area and volume to 1e-12, every new vertex on its input triangle's plane
// (to rounding), closed, manifold, conforming, nothing new for CGAL's
// corefine, same bytes at 1 and 2 threads; and the same result with an
// empty flips' volume budget, since planar flips cost nothing (charging
// their rounding-level volume refused nearly every one: the default RVE
// with --max-volume-change 0 kept 3 Steiner points instead of 15,286).
TEST(Improve, DenseCurveFansAreRefinedWithoutChangingTheSurface) {
  const std::vector<Tow> tows = dense_curve_case(96);
  const Outcome plain = run(tows, false);
  ImproveOptions im;
  im.snap = im.flip = im.smooth = im.coarsen = false;
  const Outcome ref = run_with(tows, im);
  ASSERT_EQ(ref.det.intersecting_pairs(), 1);
  const int64_t before = new_below5(tows, plain.rep), after = new_below5(tows, ref.rep);
  std::cout << "refinement alone: new triangles under 5 degrees " << before << " -> " << after << "\n";
  EXPECT_GT(before, 300);
  EXPECT_LT(after, before / 10);
  expect_valid(tows, ref, 1e-9);
  expect_nothing_new(ref, 0, 1);
  int64_t steiner = 0;
  for (size_t t = 0; t < tows.size(); ++t) {
    const Tow& m0 = plain.rep.tows[t].mesh;
    const Tow& m1 = ref.rep.tows[t].mesh;
    EXPECT_NEAR(area_of(m1), area_of(m0), 1e-12 * area_of(m0)) << "tow " << t;
    EXPECT_NEAR(signed_volume(m1), signed_volume(m0), 1e-12 * std::abs(signed_volume(m0))) << "tow " << t;
    // The new vertices are the ones not in the embedded mesh; each lies on
    // the plane of every input triangle its triangles come from.
    std::set<std::array<double, 3>> old;
    for (const Vec3& v : m0.vertices) old.insert({v.x(), v.y(), v.z()});
    std::vector<char> is_new(m1.vertices.size(), 0);
    for (size_t v = 0; v < m1.vertices.size(); ++v) {
      is_new[v] = !old.count({m1.vertices[v].x(), m1.vertices[v].y(), m1.vertices[v].z()});
      steiner += is_new[v];
      if (is_new[v]) EXPECT_EQ(ref.rep.tows[t].source_vertex[v], -1);
    }
    for (size_t f = 0; f < m1.triangles.size(); ++f) {
      const Tri& p = tows[t].triangles[ref.rep.tows[t].parent_triangle[f]];
      const Vec3 &a = tows[t].vertices[p[0]], &b = tows[t].vertices[p[1]], &c = tows[t].vertices[p[2]];
      const Vec3 n = (b - a).cross(c - a).normalized();
      const double len = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      for (int32_t k : m1.triangles[f]) {
        if (is_new[k]) EXPECT_LE(std::abs(n.dot(m1.vertices[k] - a)), 1e-12 * len) << "tow " << t << " triangle " << f;
      }
    }
  }
  EXPECT_GT(steiner, 0);
  EXPECT_TRUE(test_compare::equal(ref.rep, run_with(tows, im, 1).rep));
  // Turned so that the flat faces lie off the axes (their volumes are then
  // rounding noise, not exact zeros): the same refinement with an empty
  // flips' budget.
  std::vector<Tow> turned = tows;
  for (Tow& t : turned) test::rotate(t, {0.8, 0.36, -0.48, 0.0});
  ImproveOptions no_budget = im;
  no_budget.max_flip_volume_change = 0;
  const Outcome with_budget = run_with(turned, im), without = run_with(turned, no_budget);
  EXPECT_EQ(with_budget.rep.improvement.steiner_vertices, without.rep.improvement.steiner_vertices);
  EXPECT_GT(without.rep.improvement.steiner_vertices, steiner / 2);
  EXPECT_TRUE(test_compare::equal(with_budget.rep, without.rep));
}

// The default quality stage on the same case: refinement runs between the
// snaps and the flips and moves, and takes the count far below theirs.
TEST(Improve, DenseCurveDefaultQualityStage) {
  const std::vector<Tow> tows = dense_curve_case(96);
  ImproveOptions off;
  off.refine = false;
  const Outcome unrefined = run_with(tows, off);
  const Outcome good = run(tows, true);
  const int64_t without = new_below5(tows, unrefined.rep), with = new_below5(tows, good.rep);
  std::cout << "default stage: new triangles under 5 degrees " << without << " without refinement, " << with
            << " with\n";
  EXPECT_LT(with, without / 10);
  EXPECT_GE(min_angle_of(good.rep), min_angle_of(unrefined.rep));
  expect_valid(tows, good, volume_bound());
  expect_nothing_new(good, 0, 1);
  EXPECT_TRUE(test_compare::equal(good.rep, run(tows, true, 1).rep));
}

WeaveParams small_rve() {
  WeaveParams p;
  p.weave = WeaveKind::kPlain;
  p.warp_count = 2;
  p.weft_count = 2;
  p.points_per_section = 16;
  p.sections_per_spacing = 8;
  return p;
}

TEST(Improve, GeneratedRveImprovesAndStaysValid) {
  const Rve rve = generate_rve(small_rve());
  const Outcome plain = run(rve.tows, false);
  const Outcome good = run(rve.tows, true);
  ASSERT_GT(good.det.intersecting_pairs(), 0);
  EXPECT_GT(good.rep.improvement.collapses + good.rep.improvement.flips, 0);
  // The worst triangle does not get worse and the count under 5 degrees drops.
  auto below5 = [](const RepairResult& r) {
    int64_t n = 0;
    for (const TowRepair& t : r.tows) n += tow_quality(t.mesh).min_angle_below[0];
    return n;
  };
  EXPECT_GE(min_angle_of(good.rep), min_angle_of(plain.rep));
  EXPECT_LT(below5(good.rep), below5(plain.rep));
  EXPECT_EQ(new_below5(rve.tows, good.rep), 0);  // measured: 288 embedded, 0 with or without refinement
  expect_valid(rve.tows, good, volume_bound());
  for (size_t k = 0; k < good.rep.constraints.size(); ++k) {
    expect_nothing_new(good, good.rep.constraints[k].tow_a, good.rep.constraints[k].tow_b);
  }
}

// The default generated RVE scaled to 100 k triangles: the new triangles
// under 5 degrees after the default stage. Measured 27, the largest aspect
// ratio 168 (26 before the smoothing's sliver-first sweep of 0.4.10; 27 and
// 3557 without the final snap pass, 2026-12-24; 108 without
// refinement; 85 before the refinement's apex points and its plane
// tolerance of 1e-4, 2026-12-24; earlier figures, before later changes: 213,
// 262 without refinement; 246 before the first crossings only kept their corners from
// snapping, 306 before the flips' own volume budget, 317 when a violation
// froze its whole ring from the first round; 511 and 583 before the
// smoothing's search and budget, 2026-12-23); the bound is the measurement
// plus 4 %, so a change that loses refinement, the flips' or the smoothing's
// gains fails.
constexpr int64_t kRveNewBelow5Bound = 28;

TEST(Improve, GeneratedDefaultRveNewSliversStayUnderBound) {
  const Rve rve = generate_rve(scale_to_triangles(default_rve_params(), 100000));
  ImproveOptions off;
  off.refine = false;
  const Outcome good = run(rve.tows, true);
  const int64_t refined = new_below5(rve.tows, good.rep);
  const int64_t unrefined = new_below5(rve.tows, run_with(rve.tows, off).rep);
  ImproveOptions no_final;
  no_final.final_snap = false;
  const Outcome early = run_with(rve.tows, no_final);
  const int64_t early_only = new_below5(rve.tows, early.rep);
  auto max_aspect = [](const RepairResult& r) {
    double m = 1;
    for (const TowRepair& t : r.tows) m = std::max(m, tow_quality(t.mesh).aspect.max);
    return m;
  };
  std::cout << "new triangles under 5 degrees: " << unrefined << " without refinement, " << early_only
            << " without the final snap pass, " << refined << " with both; largest aspect ratio "
            << max_aspect(early.rep) << " without the final snap pass, " << max_aspect(good.rep) << " with it\n";
  EXPECT_LE(refined, kRveNewBelow5Bound);
  EXPECT_LT(refined, unrefined);
  // The final snap pass: no more slivers, and the needle it removes (an
  // aspect ratio of 3557 without it) gone.
  EXPECT_LE(refined, early_only);
  EXPECT_LT(max_aspect(good.rep), 0.1 * max_aspect(early.rep));
  EXPECT_EQ(good.rep.improvement.reverted_tows, 0);
  for (size_t t = 0; t < rve.tows.size(); ++t) {
    const TowValidation v = validate_tow(good.rep.tows[t].mesh);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward) << "tow " << t;
    EXPECT_EQ(v.zero_area_triangles, 0) << "tow " << t;
  }
}

// The default generated RVE at full size (1.16 M triangles), where the
// first round's check finds violations: they keep only the violating
// triangles' corners from snapping (freeze them after the second round,
// their ring after later ones), and a merge that then fails to replay is
// dropped alone, on both tows, instead of its pair's whole coarsening (with
// the later merges planned without it). Measured 26 new triangles under 5
// degrees (27 before the final refinement pass of 0.4.10, 29 before the
// final snap pass, 31 before the refinement's apex points, 2026-12-24; 33 before
// later changes of 2026-12-23, 58 with the corners frozen outright, 72 before the flips' own
// volume budget, 223 with the pair banned, 305 with the ring frozen and the
// pair banned; 2026-12-23). The bound is the measurement plus 4 %.
TEST(Improve, FirstViolationsFreezeTheirCornersAndKeepOtherMerges) {
  const Rve rve = generate_rve(default_rve_params());
  const Outcome good = run(rve.tows, true);
  EXPECT_GT(good.rep.improvement.violations, 0);  // the case this is about
  // and two redos: the second round's violations freeze what the first's
  // kept from snapping (measured 3 rounds)
  EXPECT_GE(good.rep.improvement.rounds, 3);
  EXPECT_EQ(good.rep.improvement.reverted_tows, 0);
  const int64_t fresh = new_below5(rve.tows, good.rep);
  std::cout << "new triangles under 5 degrees: " << fresh << "\n";
  EXPECT_LE(fresh, 27);
  // Closed, manifold, conforming, and every curve point of the embedding
  // within the reported curve deviation of the output's chains (a merge kept
  // on a chord it was not judged on would break that).
  expect_valid(rve.tows, good, volume_bound());
}

// The twill that `generate --weave twill` makes with its defaults (16 tows,
// 33 k triangles): 192 crossings from the first round's snaps. The redo used
// to ban 32 of its 64 pairs' coarsening for merges that no longer replayed
// (738 new triangles under 5 degrees); dropping those merges alone left 419
// (403 with the flips' own volume budget), the violating triangles' corners
// being frozen. Kept from snapping only, so that the curve merges and flips
// there still happen, it has none: the target, met here (measured
// 1,996 curve points merged). The same result at 1 and 2 threads, through
// the redo.
TEST(Improve, GeneratedTwillKeepsItsOtherMerges) {
  WeaveParams p;
  p.weave = WeaveKind::kTwill;
  const Rve rve = generate_rve(p);
  const Outcome good = run(rve.tows, true);
  EXPECT_GT(good.rep.improvement.violations, 0);
  EXPECT_GE(good.rep.improvement.rounds, 2);
  EXPECT_EQ(good.rep.improvement.reverted_tows, 0);
  EXPECT_GE(good.rep.improvement.curve_points_merged, 1900);
  EXPECT_EQ(new_below5(rve.tows, good.rep), 0);
  expect_valid(rve.tows, good, volume_bound());
  EXPECT_TRUE(test_compare::equal(good.rep, run(rve.tows, true, 1).rep));
}

TEST(Improve, SameResultAtOneAndTwoThreads) {
  const Rve rve = generate_rve(small_rve());
  const Outcome o1 = run(rve.tows, true, 1);
  const Outcome o2 = run(rve.tows, true, 2);
  EXPECT_GT(o1.rep.improvement.collapses + o1.rep.improvement.flips, 0);
  EXPECT_TRUE(test_compare::equal(o1.rep, o2.rep));
}

}  // namespace
}  // namespace rve::parallel

namespace rve::parallel {
namespace {

// Output triangles with a corner above 179.99 degrees whose longest edge is
// not on a curve chain of the tow.
int64_t free_caps(const Outcome& o) {
  const double cos_max = std::cos((180.0 - 0.01) * std::numbers::pi / 180.0);
  int64_t n = 0;
  for (size_t t = 0; t < o.rep.tows.size(); ++t) {
    std::set<std::pair<int32_t, int32_t>> curve;
    for (const PairConstraints& c : o.rep.constraints) {
      for (int side = 0; side < 2; ++side) {
        if ((side == 0 ? c.tow_a : c.tow_b) != static_cast<int32_t>(t)) continue;
        const auto& off = side == 0 ? c.chain_offsets_a : c.chain_offsets_b;
        const auto& ch = side == 0 ? c.chain_a : c.chain_b;
        for (size_t k = 0; k + 1 < off.size(); ++k) {
          const int64_t b = off[k], e = off[k + 1];
          for (int64_t i = b; i < e; ++i) {
            if (i + 1 == e && !c.chain_closed[k]) break;
            const int32_t u = ch[i], w = ch[i + 1 == e ? b : i + 1];
            curve.insert({std::min(u, w), std::max(u, w)});
          }
        }
      }
    }
    const Tow& m = o.rep.tows[t].mesh;
    for (const Tri& f : m.triangles) {
      for (int k = 0; k < 3; ++k) {  // the corner at f[k], opposite edge (f[k+1], f[k+2])
        const Vec3 a = m.vertices[f[(k + 1) % 3]] - m.vertices[f[k]], b = m.vertices[f[(k + 2) % 3]] - m.vertices[f[k]];
        const double la = a.norm(), lb = b.norm();
        if (!(la > 0 && lb > 0) || a.dot(b) / (la * lb) > cos_max) continue;
        const int32_t u = f[(k + 1) % 3], w = f[(k + 2) % 3];
        n += !curve.count({std::min(u, w), std::max(u, w)});
      }
    }
  }
  return n;
}

// Output triangles whose shortest edge is under 1e-9 of their longest.
int64_t needles(const Outcome& o) {
  int64_t n = 0;
  for (const TowRepair& r : o.rep.tows) {
    for (const Tri& f : r.mesh.triangles) {
      double lo = 1e300, hi = 0;
      for (int k = 0; k < 3; ++k) {
        const double l = (r.mesh.vertices[f[(k + 1) % 3]] - r.mesh.vertices[f[k]]).norm();
        lo = std::min(lo, l), hi = std::max(hi, l);
      }
      n += lo < 1e-9 * hi;
    }
  }
  return n;
}

// The raw TexGen sets (real modeller output): the quality stage acts, every
// output stays valid, conforming and within the volume budget, and CGAL's
// corefine of every repaired pair finds nothing beyond our curves.
class ImproveTexGen : public ::testing::TestWithParam<const char*> {};

TEST_P(ImproveTexGen, ImprovesAndStaysValid) {
  const std::vector<Tow> tows = test::read_texgen_stl(GetParam());
  ASSERT_FALSE(tows.empty());
  const Outcome plain = run(tows, false);
  const Outcome good = run(tows, true);
  ASSERT_GT(good.det.intersecting_pairs(), 0);
  EXPECT_GT(good.rep.improvement.curve_points_merged + good.rep.improvement.collapses, 0);
  EXPECT_EQ(good.rep.improvement.reverted_tows, 0);
  EXPECT_GE(min_angle_of(good.rep), min_angle_of(plain.rep));
  // The conforming output of these sets already holds a few zero-area
  // triangles and places where two tows meet off their shared vertices (the
  // embedding's, see README "Known limitations"): the quality stage must not
  // add to either.
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowValidation vp = validate_tow(plain.rep.tows[t].mesh), vg = validate_tow(good.rep.tows[t].mesh);
    EXPECT_TRUE(vg.closed && vg.manifold && vg.consistently_oriented && vg.outward) << "tow " << t;
    EXPECT_LE(vg.zero_area_triangles, vp.zero_area_triangles) << "tow " << t;
    const double v_in = validate_tow(tows[t]).volume;
    EXPECT_LE(std::abs(vg.volume - v_in), volume_bound() * 1.0001 * std::abs(v_in)) << "tow " << t;
  }
  for (size_t k = 0; k < good.rep.constraints.size(); ++k) {
    const PairConstraints& c = good.rep.constraints[k];
    const PairCurves& pc = good.det.pairs[good.rep.constraint_pair[k]];
    EXPECT_TRUE(coarsened_constraints_valid(pc, good.rep.tows[c.tow_a].mesh, good.rep.tows[c.tow_b].mesh, c,
                                            good.rep.improvement.curve_deviation))
        << "pair " << c.tow_a << " " << c.tow_b;
  }
  // No new triangle under 5 degrees (issue 5's target). Measured 0 on both
  // sets; the plain weave's 12 all lay where two curves leave a junction (a
  // long curve edge, the other curve's first point close to its end) until
  // the refinement's apex points (core/refine.cpp; 6 with the apex points
  // alone, before the plane's tolerance of 1e-4).
  const int64_t fresh = new_below5(tows, good.rep);
  std::cout << GetParam() << ": new triangles under 5 degrees " << new_below5(tows, plain.rep) << " -> " << fresh << "\n";
  EXPECT_EQ(fresh, 0);
  // Caps (a corner within 0.01 degree of 180: the apex lies on the long edge
  // to rounding; the raw plain weave's end caps make them where a curve point
  // falls on an input edge's line) are flipped away unless their long edge
  // is a curve edge, which no flip may change. A cap's own normal points
  // anywhere, so the flip's turn test must not trust it.
  const int64_t caps_before = free_caps(plain), caps_after = free_caps(good);
  std::cout << GetParam() << ": caps with a free long edge " << caps_before << " -> " << caps_after << "\n";
  EXPECT_EQ(caps_after, 0);
  // Needles (shortest edge under 1e-9 of the longest: two vertices at
  // rounding distance, e.g. TexGen's -9.6e-17 for 0 beside a curve point on
  // the plane): snapped or merged at rounding distance whatever the worst
  // angle (both noise). Measured on the plain weave: 186 -> 2 (6 before
  // the rounding rule of evaluate_collapse).
  const int64_t needles_before = needles(plain), needles_after = needles(good);
  std::cout << GetParam() << ": needles " << needles_before << " -> " << needles_after << "\n";
  EXPECT_LE(needles_after, 2);
  ASSERT_EQ(plain.rep.constraints.size(), good.rep.constraints.size());
  for (size_t k = 0; k < good.rep.constraints.size(); ++k) {
    const int64_t before = meet_beyond_shared_count(plain, plain.rep.constraints[k]);
    const int64_t after = meet_beyond_shared_count(good, good.rep.constraints[k]);
    EXPECT_LE(after, before) << "pair " << good.rep.constraints[k].tow_a << " " << good.rep.constraints[k].tow_b;
    std::cout << GetParam() << " pair " << good.rep.constraints[k].tow_a << " " << good.rep.constraints[k].tow_b
              << ": triangle pairs meeting off shared vertices " << before << " -> " << after << "\n";
  }
  std::cout << GetParam() << ": min angle " << min_angle_of(plain.rep) << " -> " << min_angle_of(good.rep)
            << " deg; " << good.rep.improvement.curve_points_merged << " curve points merged, "
            << good.rep.improvement.collapses << " snaps, " << good.rep.improvement.flips << " flips\n";
}

INSTANTIATE_TEST_SUITE_P(Sets, ImproveTexGen, ::testing::Values("plain_weave_2x2", "twill_2_2_4x4"));

}  // namespace
}  // namespace rve::parallel
