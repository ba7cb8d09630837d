// The split stage (parallel/split_stage.h) on conforming input from detect()
// + repair(): two spheres (the lens shared about half and half), a cube
// pushed into a cube (finely meshed faces, so the inside patch has free
// vertices: each gives up about half of the exact overlap box), two crossing
// polygonal cylinders (overlap volume exact by integrating the sections'
// chords; stacked axes: the two give up 62 / 38 %; meeting axes, the
// Steinmetz solid: 24 / 76 %, since the halfway surface's two planes would
// touch), the TexGen sets (about half back), three boxes
// around one region (the interfaces meet: shared vertices reported, all
// outputs pairwise disjoint by CGAL), nested tows (a cavity kept; a tow
// crossing another with a second shell wholly inside it), the TexGen sets
// and a small generated RVE (every output valid, CGAL's intersection of
// every resolved pair empty (raw twill); on the plain weave, where CGAL's
// corefinement crashes, and on the clipped twill (coplanar cut faces)
// no CGAL-classified sample point inside both tows of a pair while
// the repaired pair has some; detection finds no crossing pair), the
// loser's copies checked on their winner twins, and the same bits at 1 and
// 2 threads.
// After each: every tow closed, manifold, consistently oriented and outward;
// the tie interfaces bitwise shared; the union's volume kept.
#include "parallel/split_stage.h"

#include "cgal_boolean.h"
#include "io_test_util.h"
#include "core/error.h"
#include "core/generator.h"
#include "core/quality.h"
#include "core/validate.h"
#include "parallel/detect.h"
#include "parallel/generate.h"
#include "parallel/repair.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <map>
#include <string>
#include <tuple>
#include <vector>

namespace rve {
namespace {

using parallel::SplitPairStatus;
using parallel::SplitStageResult;

// A box [lo, hi] whose faces are n[k] x n[k'] grids of squares split in two:
// a closed, outward mesh with vertices inside its faces.
Tow grid_box(const Vec3& lo, const Vec3& hi, std::array<int, 3> n, const std::string& name) {
  Tow t;
  t.name = name;
  std::map<std::array<int, 3>, int32_t> index;
  auto vertex = [&](int i, int j, int k) {
    const std::array<int, 3> key{i, j, k};
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    const Vec3 p(lo[0] + (hi[0] - lo[0]) * i / n[0], lo[1] + (hi[1] - lo[1]) * j / n[1],
                 lo[2] + (hi[2] - lo[2]) * k / n[2]);
    t.vertices.push_back(p);
    return index[key] = static_cast<int32_t>(t.vertices.size() - 1);
  };
  // Face with normal +-axis d at layer 0 or n[d]: grid over the other two axes (u, v).
  for (int d = 0; d < 3; ++d) {
    const int u = (d + 1) % 3, v = (d + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      for (int a = 0; a < n[u]; ++a) {
        for (int b = 0; b < n[v]; ++b) {
          auto at = [&](int da, int db) {
            std::array<int, 3> c{};
            c[d] = side * n[d];
            c[u] = a + da;
            c[v] = b + db;
            return vertex(c[0], c[1], c[2]);
          };
          const int32_t p00 = at(0, 0), p10 = at(1, 0), p11 = at(1, 1), p01 = at(0, 1);
          // (u, v, d) is right-handed: counter-clockwise in (u, v) faces +d.
          if (side == 1) {
            t.triangles.push_back({p00, p10, p11});
            t.triangles.push_back({p00, p11, p01});
          } else {
            t.triangles.push_back({p00, p11, p10});
            t.triangles.push_back({p00, p01, p11});
          }
        }
      }
    }
  }
  return t;
}

double volume(const Tow& t) { return validate_tow(t).volume; }

struct Split {
  std::vector<Tow> input;
  parallel::DetectResult det;
  parallel::RepairResult rep;
  SplitStageResult res;
};

Split run_split(std::vector<Tow> tows, std::vector<int32_t> rank = {}) {
  Split s;
  s.input = std::move(tows);
  s.det = parallel::detect(s.input);
  s.rep = parallel::repair(s.input, s.det);
  std::vector<Tow> meshes;
  for (const auto& t : s.rep.tows) meshes.push_back(t.mesh);
  if (rank.empty()) rank.assign(meshes.size(), 0);
  parallel::SplitStageOptions o;
  for (const PairCurves& pc : s.det.pairs) {
    if (!pc.curves.empty() || pc.contacts > 0) o.priority.not_nested.push_back({pc.tow_a, pc.tow_b});
  }
  s.res = parallel::resolve_split_stage(std::move(meshes), s.rep.constraints, rank, o);
  return s;
}

void expect_valid(const Tow& t, int64_t cavities = 0) {
  ValidationOptions vo;
  vo.max_inward_shells = cavities;
  const TowValidation v = validate_tow(t, vo);
  EXPECT_TRUE(v.usable) << t.name << ": " << (v.reasons.empty() ? "" : v.reasons[0]);
  EXPECT_TRUE(v.closed) << t.name;
  EXPECT_TRUE(v.manifold) << t.name;
  EXPECT_TRUE(v.consistently_oriented) << t.name;
  // A cavity (an inward shell inside the tow's other shells) is sound: the
  // validation finds each as such, and no shell inward.
  EXPECT_TRUE(v.outward) << t.name;
  EXPECT_EQ(v.inward_shells, 0) << t.name;
  EXPECT_EQ(v.cavity_shells, cavities) << t.name;
}

// The tie's facets: one (winner, loser) triangle pair per triangle the loser
// borrowed from the winner, the loser's corners the winner's in reverse
// order, bit for bit (after the split's moves too), sorted, each once.
void expect_facets(const parallel::ResolveStageResult& b, const parallel::ResolvedInterface& ri) {
  EXPECT_EQ(ri.unmapped_triangles, 0);
  const Tow& w = b.meshes[ri.winner];
  const Tow& l = b.meshes[ri.loser];
  int64_t borrowed = 0;
  for (const auto& st : b.tows[ri.loser].source_triangle) borrowed += st[0] == ri.winner;
  ASSERT_EQ(static_cast<int64_t>(ri.triangle_pairs.size()), borrowed) << ri.winner << " " << ri.loser;
  EXPECT_TRUE(std::is_sorted(ri.triangle_pairs.begin(), ri.triangle_pairs.end()));
  std::vector<int32_t> losers;
  for (const auto& [fw, fl] : ri.triangle_pairs) {
    ASSERT_EQ(b.tows[ri.loser].source_triangle[fl][0], ri.winner);
    losers.push_back(fl);
    const Tri& tw = w.triangles[fw];
    const Tri& tl = l.triangles[fl];
    bool reversed = false;
    for (int r = 0; r < 3 && !reversed; ++r) {
      bool all = true;
      for (int k = 0; k < 3; ++k) {
        all = all && std::memcmp(l.vertices[tl[k]].data(), w.vertices[tw[(r + 3 - k) % 3]].data(), 24) == 0;
      }
      reversed = all;
    }
    ASSERT_TRUE(reversed) << "winner triangle " << fw << ", loser triangle " << fl;
  }
  std::sort(losers.begin(), losers.end());
  EXPECT_EQ(std::adjacent_find(losers.begin(), losers.end()), losers.end());
}

// Every output valid, every interface bitwise shared, the reported volumes
// those of the meshes, and the total kept (what one tow gives back the other
// takes).
void expect_consistent(const Split& s) {
  const parallel::ResolveStageResult& b = s.res.base;
  ASSERT_EQ(b.failed, 0);
  ASSERT_EQ(s.res.pairs.size(), b.interfaces.size());
  for (size_t t = 0; t < b.meshes.size(); ++t) {
    SCOPED_TRACE("tow " + std::to_string(t));
    expect_valid(b.meshes[t]);
    EXPECT_NEAR(b.volume_after[t], volume(b.meshes[t]), 1e-9 * b.volume_before[t]);
  }
  for (const parallel::ResolvedInterface& ri : b.interfaces) {
    EXPECT_EQ(ri.unmapped, 0);
    for (const auto& [wv, lv] : ri.vertex_pairs) {
      ASSERT_EQ(std::memcmp(b.meshes[ri.winner].vertices[wv].data(), b.meshes[ri.loser].vertices[lv].data(), 24), 0);
    }
    expect_facets(b, ri);
  }
}

// No two outputs share volume (CGAL, to 1e-9 of the smaller tow).
void expect_disjoint_cgal(const Split& s) {
  const std::vector<Tow>& m = s.res.base.meshes;
  for (const parallel::ResolvedInterface& ri : s.res.base.interfaces) {
    const test::CgalBoolean x = test::cgal_intersection_volume(m[ri.winner], m[ri.loser]);
    ASSERT_TRUE(x.ok()) << x.error;
    EXPECT_NEAR(x.volume, 0.0, 1e-9 * std::min(volume(m[ri.winner]), volume(m[ri.loser])))
        << "tows " << ri.winner << ", " << ri.loser;
  }
}

TEST(SplitStage, TwoSpheresShareTheLens) {
  const Split s = run_split({test::make_sphere(Vec3(0, 0, 0), 1.0, 14, 20, "a"),
                             test::make_sphere(Vec3(1.1, 0.13, 0.07), 1.0, 12, 18, "b")});
  expect_consistent(s);
  expect_disjoint_cgal(s);
  ASSERT_EQ(s.res.pairs.size(), 1u);
  const parallel::SplitPair& p = s.res.pairs[0];
  EXPECT_EQ(p.status, SplitPairStatus::kSplit) << p.halvings << " halvings";
  EXPECT_EQ(p.fraction, 0.5);
  EXPECT_GT(p.free_vertices, 0);
  EXPECT_TRUE(p.shares_vertices_with.empty());
  // The lens: CGAL on the inputs; the priority step takes it all from b.
  const test::CgalBoolean lens = test::cgal_intersection_volume(s.input[0], s.input[1]);
  ASSERT_TRUE(lens.ok()) << lens.error;
  EXPECT_NEAR(p.overlap_volume, lens.volume, 1e-9 * lens.volume);
  const std::vector<double>& vb = s.res.base.volume_before;
  const std::vector<double>& va = s.res.base.volume_after;
  EXPECT_NEAR(va[0] + va[1], vb[0] + vb[1] - lens.volume, 1e-9 * (vb[0] + vb[1]));
  const double lost_a = vb[0] - va[0], lost_b = vb[1] - va[1];
  EXPECT_NEAR(lost_a, p.volume_returned, 1e-12);
  EXPECT_GT(lost_a, 0.35 * lens.volume);
  EXPECT_GT(lost_b, 0.35 * lens.volume);
  EXPECT_GT(s.res.max_displacement[0], 0);
  EXPECT_EQ(s.res.max_displacement[0], s.res.max_displacement[1]);
}

TEST(SplitStage, CubePushedIntoCubeEachGivesUpHalf) {
  // b's bottom 0.2 inside a's top: the overlap is the box
  // [0.13, 0.87] x [0.11, 0.89] x [0.8, 1]. Grid steps avoid b's faces.
  const Vec3 blo(0.13, 0.11, 0.8), bhi(0.87, 0.89, 1.85);
  const Split s = run_split({grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {20, 20, 20}, "a"),
                             grid_box(blo, bhi, {9, 7, 11}, "b")});
  expect_consistent(s);
  expect_disjoint_cgal(s);
  ASSERT_EQ(s.res.pairs.size(), 1u);
  const parallel::SplitPair& p = s.res.pairs[0];
  EXPECT_EQ(p.status, SplitPairStatus::kSplit);
  const double exact = 0.74 * 0.78 * 0.2;
  EXPECT_NEAR(p.overlap_volume, exact, 1e-12);
  const std::vector<double>& vb = s.res.base.volume_before;
  const std::vector<double>& va = s.res.base.volume_after;
  EXPECT_NEAR(va[0] + va[1], vb[0] + vb[1] - exact, 1e-12);
  const double lost_a = vb[0] - va[0], lost_b = vb[1] - va[1];
  EXPECT_GT(lost_a, 0.35 * exact) << p.free_vertices << " free, " << p.frozen_vertices << " frozen, fraction "
                                  << p.fraction << ", largest move " << p.max_displacement;
  EXPECT_GT(lost_b, 0.35 * exact);
  // They touch: detection on the outputs finds no crossing pair.
  const parallel::DetectResult again = parallel::detect(s.res.base.meshes);
  EXPECT_EQ(again.intersecting_pairs(), 0);
}

// A closed, outward prism along axis `axis` (0: x, 1: y) from -half to
// +half: a regular n-gon of circumradius r in the cross-section plane (the
// other horizontal axis u and z), centred at z = lift, first corner at angle phase from +u,
// `slices` rings along the axis, the two caps fans around a centre vertex.
Tow polygon_prism(int axis, double r, int n, double phase, double lift, double half, int slices,
                  const std::string& name) {
  Tow t;
  t.name = name;
  const int along = axis, u = 1 - axis;
  auto point = [&](double s, double cu, double cz) {
    Vec3 p;
    p[along] = s, p[u] = cu, p[2] = cz;
    return p;
  };
  for (int i = 0; i <= slices; ++i) {
    const double s = -half + 2 * half * i / slices;
    for (int k = 0; k < n; ++k) {
      const double a = phase + 2 * M_PI * k / n;
      t.vertices.push_back(point(s, r * std::cos(a), lift + r * std::sin(a)));
    }
  }
  const auto c0 = static_cast<int32_t>(t.vertices.size());
  t.vertices.push_back(point(-half, 0, lift));
  t.vertices.push_back(point(half, 0, lift));
  auto at = [&](int i, int k) { return static_cast<int32_t>(i * n + (k % n)); };
  // (along, u, z) is right-handed for axis x ((x, y, z)) and left-handed for
  // axis y ((y, x, z)): the winding flips with it.
  const bool flip = axis == 1;
  auto add = [&](int32_t a, int32_t b, int32_t c) {
    if (flip) std::swap(b, c);
    t.triangles.push_back({a, b, c});
  };
  for (int i = 0; i < slices; ++i) {
    for (int k = 0; k < n; ++k) {  // corners counter-clockwise in (u, z): these face outward
      add(at(i, k), at(i + 1, k + 1), at(i + 1, k));
      add(at(i, k), at(i, k + 1), at(i + 1, k + 1));
    }
  }
  for (int k = 0; k < n; ++k) {
    add(c0, at(0, k + 1), at(0, k));                      // cap at -half faces -along
    add(c0 + 1, at(slices, k), at(slices, k + 1));        // cap at +half faces +along
  }
  return t;
}

// The width at height z of a regular n-gon (circumradius r, first corner at
// `phase`) in the (u, z) plane: its chord along u.
double chord(double r, int n, double phase, double z) {
  double lo = 1e300, hi = -1e300;
  for (int k = 0; k < n; ++k) {
    const double a = phase + 2 * M_PI * k / n, b = phase + 2 * M_PI * (k + 1) / n;
    const double u0 = r * std::cos(a), z0 = r * std::sin(a), u1 = r * std::cos(b), z1 = r * std::sin(b);
    if ((z0 - z) * (z1 - z) > 0 || z0 == z1) continue;
    const double x = u0 + (u1 - u0) * (z - z0) / (z1 - z0);
    lo = std::min(lo, x), hi = std::max(hi, x);
  }
  return hi > lo ? hi - lo : 0.0;
}

// Two polygonal cylinders, radius 0.5, along x (axis at z = 0) and along y
// (axis at z = lift). At height z their overlap is the rectangle w_x(z) x
// w_y(z) of the two cross-sections' chords, so its volume is the integral of
// their product, a quadratic between the corners' heights: Gauss's 2-point
// rule per piece gives it exactly. lift 0: the Steinmetz solid (16 r^3 / 3 for
// circles).
struct Cylinders {
  Split s;
  double exact = 0;
};

Cylinders crossing_cylinders(double lift) {
  const double r = 0.5;
  const int na = 40, nb = 36;
  const double pa = 0.013, pb = 0.071;  // phases: no corner of one at a corner height of the other
  Cylinders c;
  c.s = run_split({polygon_prism(0, r, na, pa, 0, 1.5, 40, "warp"), polygon_prism(1, r, nb, pb, lift, 1.4, 37, "weft")});
  std::vector<double> zs;
  for (int k = 0; k < na; ++k) zs.push_back(r * std::sin(pa + 2 * M_PI * k / na));
  for (int k = 0; k < nb; ++k) zs.push_back(lift + r * std::sin(pb + 2 * M_PI * k / nb));
  std::sort(zs.begin(), zs.end());
  auto f = [&](double z) { return chord(r, na, pa, z) * chord(r, nb, pb, z - lift); };
  for (size_t i = 0; i + 1 < zs.size(); ++i) {  // 2-point Gauss per piece: exact for cubics, no corner sampled
    const double m = 0.5 * (zs[i] + zs[i + 1]), h = 0.5 * (zs[i + 1] - zs[i]), g = h / std::sqrt(3.0);
    c.exact += h * (f(m - g) + f(m + g));
  }
  return c;
}

// Checks common to both cases; returns the share of the overlap each tow gave up.
std::array<double, 2> expect_cylinders_resolved(const Cylinders& c) {
  const Split& s = c.s;
  for (const Tow& t : s.input) expect_valid(t);
  expect_consistent(s);
  expect_disjoint_cgal(s);
  EXPECT_EQ(s.res.pairs.size(), 1u);
  if (s.res.pairs.size() != 1) return {0, 0};
  const parallel::SplitPair& p = s.res.pairs[0];
  EXPECT_EQ(p.status, SplitPairStatus::kSplit);
  EXPECT_NEAR(p.overlap_volume, c.exact, 1e-9 * c.exact);  // what the priority step takes from the loser
  const std::vector<double>& vb = s.res.base.volume_before;
  const std::vector<double>& va = s.res.base.volume_after;
  EXPECT_NEAR(va[0] + va[1], vb[0] + vb[1] - c.exact, 1e-9 * (vb[0] + vb[1]));
  EXPECT_EQ(parallel::detect(s.res.base.meshes).intersecting_pairs(), 0);  // they touch
  return {(vb[0] - va[0]) / c.exact, (vb[1] - va[1]) / c.exact};
}

TEST(SplitStage, TwoCrossingCylindersStacked) {
  // Tows crossing over each other as in a weave: axes 0.3 apart.
  const Cylinders c = crossing_cylinders(0.3);
  const test::CgalBoolean x = test::cgal_intersection_volume(c.s.input[0], c.s.input[1]);
  ASSERT_TRUE(x.ok()) << x.error;
  EXPECT_NEAR(x.volume, c.exact, 1e-9 * c.exact);
  const auto [a, b] = expect_cylinders_resolved(c);
  EXPECT_GT(a, 0.35) << c.s.res.pairs[0].frozen_vertices << " frozen";
  EXPECT_GT(b, 0.35);
}

TEST(SplitStage, TwoCrossingCylindersSteinmetz) {
  // Axes meeting: the overlap is the Steinmetz solid, and the halfway
  // surface is the two planes x = +-y, which meet along the z axis: the two
  // halves of the interface would touch there, so the check halves the move
  // (each side still gives up a fair part, less than half).
  const Cylinders c = crossing_cylinders(0.0);
  const double r = 0.5;
  EXPECT_LT(c.exact, 16 * r * r * r / 3);  // inscribed polygons: a little under the circles'
  EXPECT_GT(c.exact, 0.99 * 16 * r * r * r / 3);
  const auto [a, b] = expect_cylinders_resolved(c);
  EXPECT_GT(a, 0.1);
  EXPECT_GT(b, 0.1);
  EXPECT_NEAR(a + b, 1.0, 1e-9);
}

TEST(SplitStage, ThreeTowsSharingARegion) {
  // a > b > c around one corner of a, with a region inside all three.
  const Split s = run_split({grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {6, 6, 6}, "a"),
                             grid_box(Vec3(0.6, 0.55, 0.5), Vec3(1.6, 1.5, 1.45), {7, 5, 6}, "b"),
                             grid_box(Vec3(0.7, 0.3, 0.65), Vec3(1.7, 1.25, 1.6), {5, 7, 6}, "c")});
  expect_consistent(s);
  expect_disjoint_cgal(s);
  ASSERT_EQ(s.res.pairs.size(), 3u);
  int64_t shared = 0;
  for (const parallel::SplitPair& p : s.res.pairs) shared += !p.shares_vertices_with.empty();
  EXPECT_GT(shared, 0);
  // The union's volume is kept: sum after = sum before - (ab + ac + bc - abc) (boxes).
  const double ab = 0.4 * 0.45 * 0.5, ca = 0.3 * 0.7 * 0.35, cb = 0.9 * 0.7 * 0.8, cab = 0.3 * 0.45 * 0.35;
  double before = 0, after = 0;
  for (size_t t = 0; t < 3; ++t) before += s.res.base.volume_before[t], after += s.res.base.volume_after[t];
  EXPECT_NEAR(after, before - (ab + ca + cb - cab), 1e-12);
}

TEST(SplitStage, NestedTowBecomesACavity) {
  // c wholly inside a, no curve: found by boxes and one inside test. c wins
  // (input order): a keeps c's surface as a cavity; nothing moves.
  const Split s = run_split({grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {3, 3, 3}, "a"),
                             grid_box(Vec3(0.3, 0.35, 0.4), Vec3(0.6, 0.55, 0.7), {2, 2, 2}, "c")},
                            {1, 0});
  const parallel::ResolveStageResult& b = s.res.base;
  ASSERT_EQ(b.nested.size(), 1u);
  EXPECT_EQ(b.nested[0].tow_a, 0);
  EXPECT_EQ(b.nested[0].tow_b, 1);
  ASSERT_EQ(b.failed, 0) << b.tows[0].message;
  expect_valid(b.meshes[0], 1);
  expect_valid(b.meshes[1]);
  const double inner = 0.3 * 0.2 * 0.3;
  EXPECT_NEAR(b.volume_after[0], 1.0 - inner, 1e-12);
  EXPECT_NEAR(volume(b.meshes[0]), 1.0 - inner, 1e-12);
  EXPECT_EQ(validate_tow(b.meshes[0], {.max_inward_shells = 1}).shells, 2);
  ASSERT_EQ(s.res.pairs.size(), 1u);
  EXPECT_EQ(s.res.pairs[0].status, SplitPairStatus::kNoFreeVertex);
  EXPECT_NEAR(s.res.pairs[0].overlap_volume, inner, 1e-12);
  // The other way round c has nothing left: a failure, reported.
  const Split r = run_split({grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {3, 3, 3}, "a"),
                             grid_box(Vec3(0.3, 0.35, 0.4), Vec3(0.6, 0.55, 0.7), {2, 2, 2}, "c")});
  EXPECT_EQ(r.res.base.failed, 1);
  EXPECT_EQ(r.res.base.tows[1].status, ResolveStatus::kInvalidResult);
  EXPECT_EQ(r.res.base.tows[0].status, ResolveStatus::kResolved);
}

// The shell of `t` holding triangle 0 alone (vertices kept: unreferenced
// ones do not change a volume).
Tow first_shell(const Tow& t) {
  const Shells sh = compute_shells(t);
  Tow o = t;
  o.triangles.clear();
  for (size_t f = 0; f < t.triangles.size(); ++f) {
    if (sh.shell[f] == sh.shell[0]) o.triangles.push_back(t.triangles[f]);
  }
  return o;
}

TEST(SplitStage, CrossingTowWithAShellInsideTheOther) {
  // Tow a: a box through b's face plus a second shell wholly inside b. When a
  // wins, b keeps that shell as a cavity and splits the crossing; when b
  // wins, a's inner shell is dropped and a gives up the crossing overlap.
  Tow a = grid_box(Vec3(0.8, 0.2, 0.3), Vec3(1.6, 0.7, 0.65), {5, 4, 3}, "a");
  const Tow inner = grid_box(Vec3(0.2, 0.3, 0.25), Vec3(0.45, 0.6, 0.5), {2, 2, 2}, "inner");
  const auto off = static_cast<int32_t>(a.vertices.size());
  for (const Vec3& v : inner.vertices) a.vertices.push_back(v);
  for (const Tri& f : inner.triangles) a.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  const Tow b = grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {6, 6, 6}, "b");
  const double cross = 0.2 * 0.5 * 0.35, shell = 0.25 * 0.3 * 0.25;
  {
    const Split s = run_split({a, b}, {0, 1});
    const parallel::ResolveStageResult& r = s.res.base;
    ASSERT_EQ(r.failed, 0) << r.tows[1].message;
    expect_valid(r.meshes[0]);
    expect_valid(r.meshes[1], 1);
    double before = r.volume_before[0] + r.volume_before[1], after = r.volume_after[0] + r.volume_after[1];
    EXPECT_NEAR(after, before - cross - shell, 1e-12);
    EXPECT_NEAR(r.volume_before[1] - r.volume_after[1], shell + cross - s.res.pairs[0].volume_returned, 1e-12);
    EXPECT_EQ(validate_tow(r.meshes[1], {.max_inward_shells = 1}).shells, 2);
    // CGAL takes a closed component that coincides with another mesh's
    // cavity as inside it, so the oracle sees a's crossing shell alone (the
    // volumes above account for the cavity).
    const test::CgalBoolean x = test::cgal_intersection_volume(first_shell(r.meshes[0]), r.meshes[1]);
    ASSERT_TRUE(x.ok()) << x.error;
    EXPECT_NEAR(x.volume, 0.0, 1e-9);
  }
  {
    const Split s = run_split({a, b}, {1, 0});
    const parallel::ResolveStageResult& r = s.res.base;
    ASSERT_EQ(r.failed, 0) << r.tows[0].message;
    expect_valid(r.meshes[0]);
    expect_valid(r.meshes[1]);
    EXPECT_EQ(validate_tow(r.meshes[0]).shells, 1);
    EXPECT_NEAR(r.volume_before[0] - r.volume_after[0], shell + cross - s.res.pairs[0].volume_returned, 1e-12);
    expect_disjoint_cgal(s);
  }
}

// Where CGAL's corefinement crashes (the plain weave), CGAL's
// Side_of_triangle_mesh on 100 000 points per resolved pair: none inside both
// outputs, while the same points find the repaired (unresolved) pair's
// overlap, which a tenth of a percent of the box would show.
void expect_disjoint_sampled(const Split& s) {
  const std::vector<Tow>& m = s.res.base.meshes;
  for (const parallel::ResolvedInterface& ri : s.res.base.interfaces) {
    SCOPED_TRACE("tows " + std::to_string(ri.winner) + ", " + std::to_string(ri.loser));
    const test::CgalSampling after = test::cgal_points_inside_both(m[ri.winner], m[ri.loser], 100000);
    ASSERT_TRUE(after.error.empty()) << after.error;
    ASSERT_GT(after.samples, 50000);
    EXPECT_GT(after.inside_a, 0);
    EXPECT_GT(after.inside_b, 0);
    EXPECT_EQ(after.inside_both, 0);
    const test::CgalSampling before =
        test::cgal_points_inside_both(s.rep.tows[ri.winner].mesh, s.rep.tows[ri.loser].mesh, 100000);
    EXPECT_GT(before.inside_both, 0);
  }
}

TEST(SplitStage, TexGenSetsResolve) {
  for (const char* set : {"plain_weave_2x2", "twill_2_2_4x4", "twill_2_2_4x4/clipped"}) {
    SCOPED_TRACE(set);
    const Split s = run_split(test::read_texgen_stl(set));
    expect_consistent(s);
    int64_t moved = 0;
    double overlap = 0, returned = 0;
    for (const parallel::SplitPair& p : s.res.pairs) {
      moved += p.status == SplitPairStatus::kSplit;
      overlap += p.overlap_volume, returned += p.volume_returned;
    }
    EXPECT_GT(moved, 0);
    // About half back: a meeting halves the moves near it, not the whole
    // interface's (which gave back 23 % of the plain weave's overlap).
    EXPECT_GT(returned, 0.35 * overlap) << returned / overlap;
    std::cout << set << ": split gave back " << 100 * returned / overlap << " % of the overlap\n";
    // CGAL on every resolved pair of the twill (about 0.1 s each; on the
    // plain weave's resolved pairs CGAL 5.5 crashes), and detection on all
    // outputs (touching along the interfaces is contact, not crossing).
    if (std::string(set) == "twill_2_2_4x4") expect_disjoint_cgal(s);
    else expect_disjoint_sampled(s);
    const parallel::DetectResult again = parallel::detect(s.res.base.meshes);
    EXPECT_EQ(again.intersecting_pairs(), 0);
    EXPECT_TRUE(again.self_intersections.empty());
  }
}

// A move makes no sliver (a triangle under 5 degrees that is not one at its
// priority place): such a move is taken back like a fold. On the raw TexGen
// twill the rule acts (4 of its new slivers came from the moves).
TEST(SplitStage, MovesMakeNoNewSliver) {
  const Split s = run_split(test::read_texgen_stl("twill_2_2_4x4"));
  EXPECT_GT(s.res.slivers, 0);
  // The priority step alone, on the same input: the same triangles at their priority places.
  std::vector<Tow> meshes;
  for (const auto& t : s.rep.tows) meshes.push_back(t.mesh);
  parallel::ResolveStageOptions po;
  for (const PairCurves& pc : s.det.pairs) {
    if (!pc.curves.empty() || pc.contacts > 0) po.not_nested.push_back({pc.tow_a, pc.tow_b});
  }
  const parallel::ResolveStageResult pri =
      parallel::resolve_priority_stage(std::move(meshes), s.rep.constraints, std::vector<int32_t>(s.input.size(), 0), po);
  auto smallest = [](const Vec3& a, const Vec3& b, const Vec3& c) { return triangle_quality(a, b, c).min_angle; };
  int64_t moved_triangles = 0, new_slivers = 0;
  ASSERT_EQ(pri.meshes.size(), s.res.base.meshes.size());
  for (size_t t = 0; t < pri.meshes.size(); ++t) {
    const Tow &a = pri.meshes[t], &b = s.res.base.meshes[t];
    ASSERT_EQ(a.triangles, b.triangles) << t;
    std::vector<char> moved(b.vertices.size(), 0);
    for (int32_t v : s.res.moved_vertices[t]) moved[v] = 1;
    for (const Tri& f : b.triangles) {
      if (!moved[f[0]] && !moved[f[1]] && !moved[f[2]]) continue;
      ++moved_triangles;
      const double after = smallest(b.vertices[f[0]], b.vertices[f[1]], b.vertices[f[2]]);
      const double before = smallest(a.vertices[f[0]], a.vertices[f[1]], a.vertices[f[2]]);
      new_slivers += after < kMinAngleThresholds[0] && before >= kMinAngleThresholds[0];
    }
  }
  EXPECT_GT(moved_triangles, 1000);
  EXPECT_EQ(new_slivers, 0);
}

TEST(SplitStage, SmallGeneratedRveCgalOracle) {
  // The default RVE's weave at its 60 000-triangle resolution, cut down to
  // 2 x 2 yarns per layer and 2 layers so CGAL checks every pair in seconds.
  WeaveParams p = scale_to_triangles(default_rve_params(), 60000);
  p.warp_count = 2;
  p.weft_count = 2;
  p.layers = 2;
  const Rve rve = parallel::generate_rve(p);
  const Split s = run_split(rve.tows);
  ASSERT_GT(s.res.pairs.size(), 10u);
  int64_t moved = 0;
  for (const parallel::SplitPair& p : s.res.pairs) moved += p.status == SplitPairStatus::kSplit;
  EXPECT_GT(moved, 0);
  expect_consistent(s);
  expect_disjoint_cgal(s);
  const parallel::DetectResult again = parallel::detect(s.res.base.meshes);
  EXPECT_EQ(again.intersecting_pairs(), 0);
}

// split_violations with twins (parallel/split_stage.h): a flagged copy is
// not scanned, and its meetings are found on its twin instead. Tow 0 a flat
// 2 x 2 grid at z = 1 whose centre vertex moved to z = -0.5 (so the four
// triangles at it dip through tow 2's vertical triangle); tow 1 holds a copy
// of that triangle (own vertices, same coordinates).
TEST(SplitStage, TwinsAreCheckedOnTheirOriginals) {
  Tow grid;
  for (int j = 0; j <= 2; ++j)
    for (int i = 0; i <= 2; ++i) grid.vertices.push_back(Vec3(i, j, 1));
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int32_t a = 3 * j + i, b = a + 1, c = a + 4, d = a + 3;
      grid.triangles.push_back({a, b, c});
      grid.triangles.push_back({a, c, d});
    }
  grid.vertices[4].z() = -0.5;  // the centre, moved
  Tow wall;
  wall.vertices = {Vec3(0.7, 1, -1), Vec3(1.3, 1, -1), Vec3(1, 1, 0.5)};
  wall.triangles = {{0, 1, 2}};
  const std::vector<Tow> meshes = {grid, wall, wall};
  std::vector<parallel::MovedVertices> moved(3);
  moved[0].slot.assign(9, -1);
  moved[0].slot[4] = 0;
  moved[0].base = {Vec3(1, 1, 1)};
  std::vector<std::array<int32_t, 2>> query;
  for (int32_t f = 0; f < 8; ++f) {
    const Tri& t = grid.triangles[f];
    if (t[0] == 4 || t[1] == 4 || t[2] == 4) query.push_back({0, f});
  }
  const auto plain = parallel::split_violations(meshes, moved, query);
  const auto twinned = parallel::split_violations(meshes, moved, query, {}, {{}, {1}, {}});
  // Without twins each dipping triangle meets the wall and its copy.
  std::vector<std::array<int32_t, 2>> on_copy, on_wall, found;
  for (const auto& v : plain) {
    EXPECT_EQ(v.ta, 0);
    (v.tb == 1 ? on_copy : on_wall).push_back({v.fa, v.fb});
  }
  ASSERT_FALSE(on_wall.empty());
  EXPECT_EQ(on_copy, on_wall);
  for (const auto& v : twinned) {
    EXPECT_EQ(v.tb, 2) << "a flagged copy was scanned";
    found.push_back({v.fa, v.fb});
  }
  EXPECT_EQ(found, on_wall);
}

// Two moved (query) triangles of different tows that meet: the pair is
// tested once and listed once (not once from each side), and a pair that
// already met before the moves is not listed.
TEST(SplitStage, TwoQueryTrianglesMeetOnce) {
  Tow a, b;
  a.vertices = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 2, 0)};
  a.triangles = {{0, 1, 2}};
  b.vertices = {Vec3(0.5, 0.5, -1), Vec3(0.5, 0.5, 1), Vec3(0.6, 0.4, 0.3)};  // through a, after the move
  b.triangles = {{0, 1, 2}};
  std::vector<parallel::MovedVertices> moved(2);
  moved[1].slot = {0, 1, -1};
  moved[1].base = {Vec3(0.5, 0.5, 3), Vec3(0.5, 0.5, 5)};  // before: above a
  moved[0].slot = {-1, -1, 0};
  moved[0].base = {Vec3(0, 2, 0)};  // a's corner "moved" in place: a is a query too
  const std::vector<std::array<int32_t, 2>> query = {{0, 0}, {1, 0}};
  const auto v = parallel::split_violations({a, b}, moved, query);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(std::min(v[0].ta, v[0].tb), 0);
  EXPECT_EQ(std::max(v[0].ta, v[0].tb), 1);
  // Met already before the moves: not the split's doing.
  moved[1].base = {Vec3(0.5, 0.5, -2), Vec3(0.5, 0.5, 2)};
  EXPECT_TRUE(parallel::split_violations({a, b}, moved, query).empty());
}

// The fold bound must be an angle in (0, 180): 0 would freeze for ever.
TEST(SplitStage, RefusesAFoldBoundOutsideZeroTo180) {
  const Split s = run_split({grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {2, 2, 2}, "a"),
                             grid_box(Vec3(0.5, 0.2, 0.2), Vec3(1.5, 0.8, 0.8), {2, 2, 2}, "b")});
  std::vector<Tow> meshes;
  for (const auto& t : s.rep.tows) meshes.push_back(t.mesh);
  parallel::SplitStageOptions o;
  for (double bad : {0.0, 180.0, std::nan("")}) {
    o.max_normal_turn_deg = bad;
    EXPECT_THROW(parallel::resolve_split_stage(meshes, s.rep.constraints, {0, 0}, o), Error) << bad;
  }
}

SplitStageResult split_at(int threads, const std::vector<Tow>& meshes, const std::vector<PairConstraints>& c) {
  tbb::task_arena arena(threads);
  SplitStageResult r;
  arena.execute([&] { r = parallel::resolve_split_stage(meshes, c, std::vector<int32_t>(meshes.size(), 0)); });
  return r;
}

TEST(SplitStage, SameBitsAtOneAndTwoThreads) {
  const std::vector<Tow> tows = test::read_texgen_stl("twill_2_2_4x4");
  const parallel::DetectResult det = parallel::detect(tows);
  const parallel::RepairResult rep = parallel::repair(tows, det);
  std::vector<Tow> meshes;
  for (const auto& t : rep.tows) meshes.push_back(t.mesh);
  const SplitStageResult r1 = split_at(1, meshes, rep.constraints), r2 = split_at(2, meshes, rep.constraints);
  ASSERT_EQ(r1.base.meshes.size(), r2.base.meshes.size());
  for (size_t t = 0; t < r1.base.meshes.size(); ++t) {
    EXPECT_TRUE(test::same_bits(r1.base.meshes[t], r2.base.meshes[t])) << "tow " << t;
  }
  ASSERT_EQ(r1.pairs.size(), r2.pairs.size());
  for (size_t i = 0; i < r1.pairs.size(); ++i) {
    EXPECT_EQ(r1.pairs[i].fraction, r2.pairs[i].fraction);
    EXPECT_EQ(r1.pairs[i].volume_returned, r2.pairs[i].volume_returned);
  }
  EXPECT_EQ(r1.violations, r2.violations);
  EXPECT_EQ(r1.rounds, r2.rounds);
}

}  // namespace
}  // namespace rve
