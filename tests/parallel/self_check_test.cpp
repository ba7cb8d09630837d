// The self-intersection check refuses only tows that cross themselves:
// transversal crossings, and crossings along an edge lying in another
// triangle's plane (the two triangles at that edge on opposite sides); a tow
// that only touches itself is reported as a self-contact.
//
// The self-check's own traversal (parallel/self_check.h) is compared with the
// narrow phase over broad_phase()'s self candidates (Embree's self collide,
// the former path) hit by hit, and with CGAL's PMP::self_intersections on
// constructed tubes that fold or poke into themselves.
#include "parallel/detect.h"
#include "parallel/generate.h"
#include "parallel/self_check.h"

#include "cgal_self_intersect.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

// `b` appended to `a` as more triangles of the same tow.
Tow merged(Tow a, const Tow& b) {
  const int32_t base = static_cast<int32_t>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Tri f : b.triangles) a.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  return a;
}

// An octahedron centred at c with half-diagonal r (8 outward triangles).
Tow octahedron(const Vec3& c, double r) {
  Tow t;
  t.name = "octa";
  t.vertices = {c + Vec3(r, 0, 0), c + Vec3(-r, 0, 0), c + Vec3(0, r, 0),
                c + Vec3(0, -r, 0), c + Vec3(0, 0, r), c + Vec3(0, 0, -r)};
  t.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return t;
}

TEST(SelfCheck, TransversalCrossingRefuses) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0), test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0));
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 0);
  EXPECT_FALSE(s[0].examples.empty());
}

// The octahedron's four equator edges lie in the cube's top plane z = 1 and
// its faces meet that plane nowhere else: every hit is an on-edge one, and
// the faces at each equator edge lie on opposite sides, so the tow crosses.
TEST(SelfCheck, CrossingAlongEdgesInAPlaneRefuses) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0), octahedron(Vec3(0.5, 0.5, 1.0), 0.25));
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 0);
}

// A box standing on the cube's top face: coplanar faces, no crossing.
TEST(SelfCheck, TouchingItselfIsAContactNotARefusal) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0),
                       test::make_box(Vec3(0.25, 0.25, 1.0), Vec3(0.75, 0.75, 1.5)));
  EXPECT_TRUE(find_self_intersections({t}).empty());
  const DetectResult r = detect({t});
  EXPECT_TRUE(r.self_intersections.empty());
  ASSERT_EQ(r.self_contacts.size(), 1u);
  EXPECT_EQ(r.self_contacts[0].tow, 0);
  EXPECT_GT(r.self_contacts[0].contact_pairs, 0);
}

// --- Tubes swept along a centreline -------------------------------------------

// A closed tube of radius r around the polyline `c` (>= 2 points), `m`
// vertices per ring (parallel-transported frames), flat end caps fanned from
// the end points; outward, consistently oriented.
Tow tube(const std::vector<Vec3>& c, double r, int m, const std::string& name) {
  Tow t;
  t.name = name;
  const int n = static_cast<int>(c.size());
  Vec3 normal;
  for (int i = 0; i < n; ++i) {
    const Vec3 tangent = (c[std::min(i + 1, n - 1)] - c[std::max(i - 1, 0)]).normalized();
    if (i == 0) {
      normal = tangent.unitOrthogonal();
    } else {
      normal = (normal - normal.dot(tangent) * tangent).normalized();
    }
    const Vec3 binormal = tangent.cross(normal);
    for (int j = 0; j < m; ++j) {
      const double phi = 2 * std::numbers::pi * j / m;
      t.vertices.push_back(c[i] + r * (std::cos(phi) * normal + std::sin(phi) * binormal));
    }
  }
  auto at = [m](int i, int j) { return i * m + (j % m); };
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j < m; ++j) {
      t.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      t.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  }
  const int c0 = static_cast<int>(t.vertices.size());
  t.vertices.push_back(c.front());
  t.vertices.push_back(c.back());
  for (int j = 0; j < m; ++j) {
    t.triangles.push_back({c0, at(0, j + 1), at(0, j)});
    t.triangles.push_back({c0 + 1, at(n - 1, j), at(n - 1, j + 1)});
  }
  return t;
}

// A centreline in the z = 0 plane from straight pieces and arcs, sampled
// every `step`.
class Path {
 public:
  Path(Vec3 start, double heading, double step) : p_(start), h_(heading), step_(step) { pts_.push_back(p_); }
  Path& straight(double length) {
    const int k = std::max(1, static_cast<int>(std::ceil(length / step_)));
    const Vec3 d(std::cos(h_), std::sin(h_), 0);
    const Vec3 from = p_;
    for (int i = 1; i <= k; ++i) pts_.push_back(p_ = from + (length * i / k) * d);
    return *this;
  }
  // Turns by `angle` (positive: left) on a circle of radius `radius`.
  Path& arc(double radius, double angle) {
    const double side = angle > 0 ? 1 : -1;
    const Vec3 centre = p_ + side * radius * Vec3(-std::sin(h_), std::cos(h_), 0);
    const double a0 = h_ - side * std::numbers::pi / 2;
    const int k = std::max(2, static_cast<int>(std::ceil(radius * std::abs(angle) / step_)));
    for (int i = 1; i <= k; ++i) {
      const double a = a0 + angle * i / k;
      pts_.push_back(p_ = centre + radius * Vec3(std::cos(a), std::sin(a), 0));
    }
    h_ += angle;
    return *this;
  }
  const std::vector<Vec3>& points() const { return pts_; }

 private:
  Vec3 p_;
  double h_, step_;
  std::vector<Vec3> pts_;
};

constexpr double kR = 0.3;  // tube radius
constexpr int kRing = 24;
constexpr double kStep = 0.08;
constexpr double kHalfPi = std::numbers::pi / 2;

// A hairpin whose bend (radius 0.2 < r) folds the inner wall and whose legs,
// 0.4 apart, cut through each other.
Tow folded_tube() {
  Path p(Vec3(0, 0, 0), 0, kStep);
  p.straight(2).arc(0.2, std::numbers::pi).straight(2);
  return tube(p.points(), kR, kRing, "folded");
}

// A smooth loop (bends of radius 1) whose last leg runs down into the side of
// its first one and ends inside it.
Tow poking_tube() {
  Path p(Vec3(0, 0, 0), 0, kStep);
  p.straight(4).arc(1, kHalfPi).straight(1).arc(1, kHalfPi).straight(2).arc(1, kHalfPi).straight(2 - 0.5 * kR);
  return tube(p.points(), kR, kRing, "poking");
}

// The same loop stopped well short of the first leg: no self-intersection.
Tow clear_tube() {
  Path p(Vec3(0, 0, 0), 0, kStep);
  p.straight(4).arc(1, kHalfPi).straight(1).arc(1, kHalfPi).straight(2).arc(1, kHalfPi).straight(1);
  return tube(p.points(), kR, kRing, "clear");
}

// The former path: narrow phase over broad_phase()'s self candidates
// (Embree's self collide), per tow, with the tows that have none as empty.
std::vector<std::vector<PairHit>> reference_hits(const std::vector<Tow>& tows) {
  const BroadPhaseResult bp = broad_phase(tows, {.self_pairs = true});
  std::vector<std::vector<PairHit>> out(tows.size());
  for (const TowPairCandidates& c : bp.pairs) {
    if (c.tow_a == c.tow_b) out[c.tow_a] = narrow_phase(tows, c);
  }
  return out;
}

void expect_same_hits(const std::vector<PairHit>& got, const std::vector<PairHit>& want, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (size_t k = 0; k < got.size(); ++k) {
    const PairHit& x = got[k];
    const PairHit& y = want[k];
    EXPECT_TRUE(x.tri_a == y.tri_a && x.tri_b == y.tri_b && x.result.kind == y.result.kind &&
                x.result.p == y.result.p && x.result.q == y.result.q && x.result.side == y.result.side)
        << what << ": hit " << k << " (" << x.tri_a << ", " << x.tri_b << ") vs (" << y.tri_a << ", " << y.tri_b
        << ")";
  }
}

// self_check equals the former path, hit by hit, at 1 and 2 threads, with
// and without the projection pruning; `pruned` receives the pruning's counts
// (1 thread).
void expect_matches_reference(const std::vector<Tow>& tows, const std::string& what,
                              detail::SelfCheckStats* pruned = nullptr) {
  const std::vector<std::vector<PairHit>> want = reference_hits(tows);
  std::vector<int32_t> ids;
  for (int32_t i = 0; i < static_cast<int32_t>(tows.size()); ++i) ids.push_back(i);
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    for (const bool prune : {true, false}) {
      detail::SelfCheckStats st;
      const std::vector<detail::SelfHits> got = detail::self_check(tows, ids, &st, prune);
      if (threads == 1 && prune && pruned) *pruned = st;
      if (!prune) EXPECT_EQ(st.pruned_nodes, 0);
      ASSERT_EQ(got.size(), tows.size());
      for (size_t i = 0; i < tows.size(); ++i) {
        EXPECT_EQ(got[i].tow, static_cast<int32_t>(i));
        expect_same_hits(got[i].hits, want[i], what + ", tow " + std::to_string(i) + ", " +
                                                   std::to_string(threads) + " threads, pruning " +
                                                   (prune ? "on" : "off"));
      }
    }
  }
}

// --- The projection pruning (parallel/self_check.h) ----------------------------

// A flat n x n grid of unit squares in z = 0, two counterclockwise triangles each.
Tow flat_grid(int n) {
  Tow t;
  t.name = "grid";
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) t.vertices.emplace_back(i, j, 0);
  }
  auto at = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      t.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      t.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  }
  return t;
}

// A disc that winds twice about its centre: a fan of 2 x 96 triangles about
// vertex 0 spanning two turns, ringed by a band out to radius 2, at height
// h sin(phi / 2) (phi over two turns). Every triangle projects
// counterclockwise on z = 0 and the boundary (the outer circle, twice) is
// star-shaped about the centre, but winds about it twice; the two turns swap
// heights where sin(phi / 2) changes sign, so the band crosses itself there.
Tow double_cover() {
  constexpr int kSteps = 192;
  const double step = 4 * std::numbers::pi / kSteps, h = 1.0;
  Tow t;
  t.name = "double_cover";
  t.vertices.emplace_back(0, 0, 0);
  for (int i = 0; i < kSteps; ++i) {
    const double phi = (i + 0.5) * step;  // (no vertex where the turns swap)
    for (const double r : {1.0, 2.0}) t.vertices.emplace_back(r * std::cos(phi), r * std::sin(phi), h * std::sin(phi / 2));
  }
  auto q = [&](int i) { return 1 + 2 * (i % kSteps); };  // inner ring
  auto p = [&](int i) { return 2 + 2 * (i % kSteps); };  // outer ring
  for (int i = 0; i < kSteps; ++i) {
    t.triangles.push_back({0, q(i), q(i + 1)});
    t.triangles.push_back({q(i), p(i), p(i + 1)});
    t.triangles.push_back({q(i), p(i + 1), q(i + 1)});
  }
  return t;
}

// An annular strip over the angles [a0, a1] (more than one turn) at height
// h sin(theta / 2 - shift): it projects counterclockwise on z = 0
// everywhere, covers the angles from a0 to a1 - 2 pi twice, and the two
// layers there swap heights where theta = 2 shift (mod 2 pi), crossing.
Tow spiral_strip(double a0, double a1, double shift) {
  constexpr int kSteps = 84;
  const double h = 0.3;
  Tow t;
  t.name = "spiral";
  for (int i = 0; i <= kSteps; ++i) {
    const double th = a0 + (a1 - a0) * (i + (i == 0 || i == kSteps ? 0.0 : 0.37)) / kSteps;
    for (const double r : {1.0, 1.5, 2.0}) t.vertices.emplace_back(r * std::cos(th), r * std::sin(th), h * std::sin(th / 2 - shift));
  }
  for (int i = 0; i < kSteps; ++i) {
    for (int k = 0; k < 2; ++k) {
      const int a = 3 * i + k, b = 3 * (i + 1) + k;
      t.triangles.push_back({a, b, b + 1});
      t.triangles.push_back({a, b + 1, a + 1});
    }
  }
  return t;
}

// The boundary test on constructed polygons in the plane z = 0 (and the same
// points seen along y, where the plane is edge-on).
TEST(SelfCheckPruning, StarShapedOnceOnConstructedPolygons) {
  auto check = [](const std::vector<Vec3>& pts, const std::vector<int32_t>& loop, const Vec3& c, int axis, int sign) {
    return detail::star_shaped_once(pts.data(), loop, c, axis, sign);
  };
  const std::vector<Vec3> square = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
  const Vec3 mid(0.5, 0.5, 0);
  EXPECT_TRUE(check(square, {0, 1, 2, 3}, mid, 2, 1));
  EXPECT_FALSE(check(square, {0, 1, 2, 3}, mid, 2, -1));      // it turns counterclockwise
  EXPECT_TRUE(check(square, {3, 2, 1, 0}, mid, 2, -1));
  EXPECT_FALSE(check(square, {0, 1, 2, 3, 0, 1, 2, 3}, mid, 2, 1));  // twice round
  EXPECT_FALSE(check(square, {0, 1, 2, 3}, Vec3(0.5, 0, 0), 2, 1));  // c on an edge
  EXPECT_FALSE(check(square, {0, 1, 2, 3}, Vec3(2, 0.5, 0), 2, 1));  // c outside
  EXPECT_FALSE(check(square, {0, 1, 2, 3}, mid, 1, 1));       // edge-on along y
  // A pentagram: every edge turns counterclockwise about the centre, twice round.
  std::vector<Vec3> star;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * std::numbers::pi * i / 5;
    star.emplace_back(std::cos(a), std::sin(a), 0);
  }
  EXPECT_FALSE(check(star, {0, 2, 4, 1, 3}, Vec3(0, 0, 0), 2, 1));
  EXPECT_TRUE(check(star, {0, 1, 2, 3, 4}, Vec3(0, 0, 0), 2, 1));
  // Simple polygons that are not star-shaped about c (an edge turns back
  // about it) while crossing the ray from c once: refused all the same (the
  // test is a sufficient condition). A square with a slot cut down from the
  // top, seen from below the slot; a V-notch, seen from beside it and from
  // below it (star-shaped there).
  const std::vector<Vec3> slot = {Vec3(0, 0, 0), Vec3(4, 0, 0), Vec3(4, 4, 0), Vec3(2.2, 4, 0),
                                  Vec3(2.2, 1, 0), Vec3(1.8, 1, 0), Vec3(1.8, 4, 0), Vec3(0, 4, 0)};
  EXPECT_FALSE(check(slot, {0, 1, 2, 3, 4, 5, 6, 7}, Vec3(2, 0.5, 0), 2, 1));
  const std::vector<Vec3> vee = {Vec3(0, 0, 0), Vec3(4, 0, 0), Vec3(4, 4, 0), Vec3(2.5, 4, 0),
                                 Vec3(2, 3, 0), Vec3(1.5, 4, 0), Vec3(0, 4, 0)};
  EXPECT_FALSE(check(vee, {0, 1, 2, 3, 4, 5, 6}, Vec3(3.5, 3.5, 0), 2, 1));
  EXPECT_TRUE(check(vee, {0, 1, 2, 3, 4, 5, 6}, Vec3(2, 0.5, 0), 2, 1));
}

// A flat grid is one patch: its root is pruned and no pair is tested.
TEST(SelfCheckPruning, FlatGridIsOnePatch) {
  const Tow t = flat_grid(12);
  detail::SelfCheckStats st;
  EXPECT_TRUE(detail::self_check({t}, {0}, &st)[0].hits.empty());
  EXPECT_EQ(st.pruned_nodes, 1);
  EXPECT_EQ(st.pruned_triangles, 288);
  EXPECT_EQ(st.box_pairs, 0);
  detail::SelfCheckStats off;
  EXPECT_TRUE(detail::self_check({t}, {0}, &off, false)[0].hits.empty());
  EXPECT_GT(off.box_pairs, 100);  // (what the root's pruning spared)
  expect_matches_reference({t}, "grid");
}

// Every triangle positive, the boundary star-shaped, but winding twice: no
// pruning where the turns overlap, and the crossings are found.
TEST(SelfCheckPruning, DiscWindingTwiceIsNotOnePatch) {
  const Tow t = double_cover();
  const auto want = reference_hits({t});
  ASSERT_FALSE(want[0].empty());
  detail::SelfCheckStats st;
  expect_matches_reference({t}, "double cover", &st);
  EXPECT_GT(st.pruned_triangles, 0);  // single-turn pieces are
}

// Every triangle positive, a single boundary loop that overlaps itself, over
// 1.75 and 1.1 turns: the loop winds about its mean twice, or not at all (the
// mean lies in the strip's hole). (The star test's turning rule is exercised
// by StarShapedOnceOnConstructedPolygons and by the tents below.)
TEST(SelfCheckPruning, SpiralStripIsNotOnePatch) {
  const double pi = std::numbers::pi;
  for (const Tow& t : {spiral_strip(-pi / 2, 3 * pi, 0.0), spiral_strip(0.1, 2 * pi + 0.5, 0.15)}) {
    const auto want = reference_hits({t});
    ASSERT_FALSE(want[0].empty());
    detail::SelfCheckStats st;
    expect_matches_reference({t}, "spiral", &st);
    EXPECT_GT(st.pruned_triangles, 0);
  }
}

// Two six-triangle tents over the same hexagon, apexes apart (each hexagon
// edge has two triangles running the same way: no mate), beside a flat 2 x 2
// grid: the tents cross each other and must not be pruned as one patch.
Tow two_tents() {
  Tow t;
  t.name = "tents";
  auto add = [&](double x, double y, double z) {
    t.vertices.emplace_back(x, y, z);
    return static_cast<int32_t>(t.vertices.size()) - 1;
  };
  int32_t h[6];
  for (int i = 0; i < 6; ++i) h[i] = add(std::cos(std::numbers::pi / 3 * i), std::sin(std::numbers::pi / 3 * i), 0);
  const int32_t pa = add(0.5, 0.1, 1.0), pb = add(-0.5, -0.1, 1.0);
  for (const int32_t apex : {pa, pb}) {
    for (int i = 0; i < 6; ++i) t.triangles.push_back({h[i], h[(i + 1) % 6], apex});
  }
  int32_t g[3][3];
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) g[j][i] = add(3 + i, j, 0);
  }
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      t.triangles.push_back({g[j][i], g[j][i + 1], g[j + 1][i + 1]});
      t.triangles.push_back({g[j][i], g[j + 1][i + 1], g[j + 1][i]});
    }
  }
  return t;
}

TEST(SelfCheckPruning, TentsOverOneHexagonAreNotOnePatch) {
  const Tow t = two_tents();
  const auto want = reference_hits({t});
  EXPECT_EQ(want[0].size(), 3u);
  expect_matches_reference({t}, "tents");
}

// A soup found by fuzzing (tests/data/self_check/mask_axes.txt): one of its
// nodes passes the boundary test along an axis that is not one of the node's.
TEST(SelfCheckPruning, BoundaryTestOnlyAlongTheNodesAxes) {
  std::ifstream in(test::data_path("self_check/mask_axes.txt"));
  ASSERT_TRUE(in.good());
  Tow t;
  t.name = "mask_axes";
  for (std::string line; std::getline(in, line);) {
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind == "v") {
      double x, y, z;
      ls >> x >> y >> z;
      t.vertices.emplace_back(x, y, z);
    } else if (kind == "f") {
      Tri f;
      ls >> f[0] >> f[1] >> f[2];
      t.triangles.push_back(f);
    }
  }
  ASSERT_EQ(t.vertices.size(), 65u);
  ASSERT_EQ(t.triangles.size(), 98u);
  const auto want = reference_hits({t});
  EXPECT_EQ(want[0].size(), 6u);
  detail::SelfCheckStats st;
  expect_matches_reference({t}, "mask axes", &st);
  EXPECT_GT(st.pruned_nodes, 0);
}

// One tow large enough for the parallel traversal (kParallelTriangles): a
// 130 x 130 grid whose second half is folded back over the first in an arch
// (up to 10 above it) that comes down through it near x = 5.25, pruned while
// the traversal is expanded into tasks and inside them.
TEST(SelfCheckPruning, LargeFoldedGridInTasks) {
  Tow t = flat_grid(130);
  for (Vec3& v : t.vertices) {
    if (v.x() > 65) v = Vec3(130 - v.x() + 0.25, v.y(), 10 * std::sin(std::numbers::pi * (v.x() - 65) / 60));
  }
  ASSERT_GE(t.triangles.size(), size_t{1} << 15);
  const auto want = reference_hits({t});
  EXPECT_FALSE(want[0].empty());
  detail::SelfCheckStats st;
  expect_matches_reference({t}, "large fold", &st);
  EXPECT_GT(st.pruned_triangles, static_cast<int64_t>(t.triangles.size() / 2));
}

// Random small grids (jittered, with heights, or on a half-unit lattice where
// many points are exactly coplanar), then damaged at random: vertex indices
// merged (bow-ties, edges of three or more triangles), triangles repeated,
// rotated or reversed, removed or added, vertices moved in and out of the
// plane, onto an edge's midpoint or onto another's position (under another
// index); mirrored and scaled. The pruning must change no hit, and both
// sides of the comparison must come up often.
TEST(SelfCheckPruning, RandomDamagedGridsMatch) {
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> u(-1, 1);
  int64_t pruned = 0, with_hits = 0;
  for (int run = 0; run < 3000; ++run) {
    const int nx = 2 + static_cast<int>(rng() % 6), ny = 2 + static_cast<int>(rng() % 6);
    const double jitter = 0.2 * static_cast<double>(rng() % 3), height = 0.5 * static_cast<double>(rng() % 4);
    const bool lattice = rng() % 3 == 0;
    Tow t;
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        Vec3 p(i + jitter * u(rng), j + jitter * u(rng), height * u(rng));
        if (lattice) p = Vec3(std::round(2 * p.x()) / 2, std::round(2 * p.y()) / 2, std::round(2 * p.z()) / 2);
        t.vertices.push_back(p);
      }
    }
    auto at = [&](int i, int j) { return j * (nx + 1) + i; };
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        if (rng() & 1) {
          t.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
          t.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        } else {
          t.triangles.push_back({at(i, j), at(i + 1, j), at(i, j + 1)});
          t.triangles.push_back({at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
        }
      }
    }
    for (int m = static_cast<int>(rng() % 5); m > 0 && t.triangles.size() > 2; --m) {
      const auto nv = static_cast<int32_t>(t.vertices.size());
      const Tri f = t.triangles[rng() % t.triangles.size()];
      const auto a = static_cast<int32_t>(rng() % static_cast<uint64_t>(nv));
      const auto b = static_cast<int32_t>(rng() % static_cast<uint64_t>(nv));
      switch (rng() % 9) {
        case 0: for (Tri& x : t.triangles) for (int32_t& k : x) k = k == a ? b : k; break;
        case 1: t.triangles.push_back(f); break;
        case 2: t.triangles.push_back({f[1], f[2], f[0]}); break;
        case 3: t.triangles.push_back({f[0], f[2], f[1]}); break;
        case 4: t.vertices[a] += Vec3(1.5 * u(rng), 1.5 * u(rng), 0); break;
        case 5: t.vertices[a] += Vec3(0, 0, 2 * u(rng)); break;
        case 6: t.vertices[a] = 0.5 * (t.vertices[f[0]] + t.vertices[f[1]]); break;
        case 7: t.vertices[a] = t.vertices[b]; break;
        case 8: t.triangles.erase(t.triangles.begin() + static_cast<std::ptrdiff_t>(rng() % t.triangles.size())); break;
      }
    }
    const double scale = std::ldexp(1.0, static_cast<int>(rng() % 20) - 10);
    const bool mirror = rng() & 1;
    for (Vec3& p : t.vertices) p = scale * Vec3(mirror ? -p.z() : p.x(), p.y(), mirror ? p.x() : p.z());
    detail::SelfCheckStats on, off;
    const auto a = detail::self_check({t}, {0}, &on, true);
    const auto b = detail::self_check({t}, {0}, &off, false);
    expect_same_hits(a[0].hits, b[0].hits, "random grid " + std::to_string(run));
    if (::testing::Test::HasFailure()) return;
    pruned += on.pruned_nodes > 0;
    with_hits += !b[0].hits.empty();
  }
  EXPECT_GT(pruned, 300);
  EXPECT_GT(with_hits, 300);
}

// A grid with a vertex pushed across its neighbours (triangles folded over
// others in the plane, some of them flipped), or lifted through the plane:
// whatever the pruning keeps, the hits are the reference's.
TEST(SelfCheckPruning, FoldedGridsMatch) {
  std::vector<Tow> tows;
  for (const Vec3& d : {Vec3(1.6, 0.3, 0), Vec3(0.4, 1.3, 0), Vec3(0, 0, 0.7), Vec3(2.5, 0, 0)}) {
    Tow t = flat_grid(10);
    t.vertices[5 * 11 + 5] += d;
    tows.push_back(std::move(t));
  }
  // A grid bent up along x = 5 and folded back down over itself.
  Tow fold = flat_grid(10);
  for (Vec3& v : fold.vertices) {
    if (v.x() > 5) v = Vec3(10 - v.x() + 0.25, v.y(), 0.4 * (v.x() - 5) * (10 - v.x()) / 5);
  }
  tows.push_back(fold);
  int64_t hits = 0;
  for (const auto& h : reference_hits(tows)) hits += static_cast<int64_t>(h.size());
  EXPECT_GT(hits, 0);
  expect_matches_reference(tows, "folded grids");
}

std::vector<std::pair<int32_t, int32_t>> pairs_of(const std::vector<PairHit>& hits) {
  std::vector<std::pair<int32_t, int32_t>> out;
  for (const PairHit& h : hits) out.emplace_back(h.tri_a, h.tri_b);
  return out;
}

TEST(SelfCheckTubes, FoldedTubeIsRefusedAndAgreesWithCgal) {
  const Tow t = folded_tube();
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 100);
  const auto hits = detail::self_check({t}, {0});
  const auto cgal = test::cgal_self_intersecting_pairs(t);
  EXPECT_FALSE(cgal.empty());
  EXPECT_EQ(pairs_of(hits[0].hits), cgal);
  expect_matches_reference({t}, "folded");
}

TEST(SelfCheckTubes, EndPokingIntoItsOwnSideIsRefusedAndAgreesWithCgal) {
  const Tow t = poking_tube();
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 10);
  const auto hits = detail::self_check({t}, {0});
  const auto cgal = test::cgal_self_intersecting_pairs(t);
  EXPECT_FALSE(cgal.empty());
  EXPECT_EQ(pairs_of(hits[0].hits), cgal);
  // Only the last leg's end meets the first leg: every pair has one triangle
  // among the first leg's and one among the last leg's (caps included).
  const int32_t first_leg = 2 * kRing * 50;  // the first 4 units, 50 samples
  for (const PairHit& h : hits[0].hits) EXPECT_LT(h.tri_a, first_leg);
  expect_matches_reference({t}, "poking");
}

TEST(SelfCheckTubes, SmoothLoopIsClearAndAgreesWithCgal) {
  const Tow t = clear_tube();
  EXPECT_TRUE(find_self_intersections({t}).empty());
  EXPECT_TRUE(detail::self_check({t}, {0})[0].hits.empty());
  EXPECT_TRUE(test::cgal_self_intersecting_pairs(t).empty());
  const DetectResult r = detect({t});
  EXPECT_TRUE(r.self_intersections.empty());
  EXPECT_TRUE(r.self_contacts.empty());
}

TEST(SelfCheckTubes, DetectRefusesTheFoldedTowAndKeepsTheOthers) {
  Tow poking = poking_tube();
  for (Vec3& v : poking.vertices) v.z() += 5;  // far from the others
  const std::vector<Tow> tows = {clear_tube(), folded_tube(), poking};
  const DetectResult r = detect(tows);
  ASSERT_EQ(r.self_intersections.size(), 2u);
  EXPECT_EQ(r.self_intersections[0].tow, 1);
  EXPECT_EQ(r.self_intersections[1].tow, 2);
}

// --- The former path as the oracle on real and generated data ----------------

TEST(SelfCheckReference, ConstructedCasesMatch) {
  expect_matches_reference({merged(test::make_cube(Vec3(0, 0, 0), 1.0), test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0)),
                            merged(test::make_cube(Vec3(0, 0, 0), 1.0), octahedron(Vec3(0.5, 0.5, 1.0), 0.25)),
                            merged(test::make_cube(Vec3(0, 0, 0), 1.0),
                                   test::make_box(Vec3(0.25, 0.25, 1.0), Vec3(0.75, 0.75, 1.5))),
                            test::make_sphere(Vec3(0, 0, 0), 1.0, 40, 60), Tow{}, folded_tube()},
                           "constructed");
}

// Random soups with repeated coordinates, zero-area triangles (collinear and
// coincident corners) and exactly coplanar pieces: the degenerate answers of
// intersect_triangles must come out the same.
TEST(SelfCheckReference, DegenerateSoupsMatch) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> grid(0, 6);
  std::vector<Tow> tows;
  for (int s = 0; s < 6; ++s) {
    Tow t;
    for (int v = 0; v < 60; ++v) t.vertices.emplace_back(0.5 * grid(rng), 0.5 * grid(rng), s % 2 ? 0.0 : 0.5 * grid(rng));
    // Collinear triples on a grid line and repeated positions.
    for (int v = 0; v < 10; ++v) t.vertices.emplace_back(0.25 * v, 0.5, 0.5);
    std::uniform_int_distribution<int> pick(0, static_cast<int>(t.vertices.size()) - 1);
    for (int f = 0; f < 300; ++f) {
      const int a = pick(rng), b = pick(rng), c = pick(rng);
      if (a == b || b == c || a == c) continue;
      t.triangles.push_back({a, b, c});
    }
    for (int v = 0; v + 2 < 10; ++v) t.triangles.push_back({60 + v, 61 + v, 62 + v});
    tows.push_back(std::move(t));
  }
  // The soups do hold the cases meant: zero-area pairs and coplanar contacts.
  int64_t degenerate = 0, coplanar = 0, crossing = 0;
  for (const auto& hits : reference_hits(tows)) {
    for (const PairHit& h : hits) {
      degenerate += h.result.kind == TriTriKind::kDegenerate;
      coplanar += h.result.kind == TriTriKind::kCoplanar;
      crossing += h.result.kind == TriTriKind::kCrossing;
    }
  }
  EXPECT_GT(degenerate, 0);
  EXPECT_GT(coplanar, 0);
  EXPECT_GT(crossing, 0);
  expect_matches_reference(tows, "soups");
}

TEST(SelfCheckReference, TexGenRawAndClippedMatch) {
  for (const char* set : {"plain_weave_2x2", "plain_weave_2x2/clipped", "twill_2_2_4x4/clipped"}) {
    const std::vector<Tow> tows = test::read_texgen_stl(set);
    ASSERT_FALSE(tows.empty()) << set;
    detail::SelfCheckStats st;
    expect_matches_reference(tows, set, &st);
    EXPECT_GT(st.pruned_triangles, 0) << set;
  }
  // The clipped twill touches itself (coplanar cut-face fills): hits to compare.
  int64_t hits = 0;
  for (const auto& h : reference_hits(test::read_texgen_stl("twill_2_2_4x4/clipped"))) hits += h.size();
  EXPECT_GT(hits, 0);
}

TEST(SelfCheckReference, GeneratedRveMatches) {
  const Rve rve = generate_rve(scale_to_triangles(default_rve_params(), 150000));
  detail::SelfCheckStats st;
  expect_matches_reference(rve.tows, "generated", &st);
  // Most triangles lie in pruned patches (the smooth tubes' walls).
  int64_t triangles = 0;
  for (const Tow& t : rve.tows) triangles += static_cast<int64_t>(t.triangles.size());
  EXPECT_GT(st.pruned_triangles, triangles / 2);
}

// The float box of a triangle range, rounded outward from the doubles
// (nextafter: independent of the build's rounding code).
TriangleTree::FBox outward_box(const Tow& t, const TriangleTree& tree, int32_t begin, int32_t end) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int32_t s = begin; s < end; ++s) {
    for (int32_t v : t.triangles[static_cast<size_t>(tree.order[static_cast<size_t>(s)])]) {
      for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], t.vertices[v][k]), hi[k] = std::max(hi[k], t.vertices[v][k]);
    }
  }
  TriangleTree::FBox b;
  for (int k = 0; k < 3; ++k) {
    float l = static_cast<float>(lo[k]), h = static_cast<float>(hi[k]);
    if (double{l} > lo[k]) l = std::nextafter(l, -INFINITY);
    if (double{h} < hi[k]) h = std::nextafter(h, INFINITY);
    b.lo[k] = l, b.hi[k] = h;
  }
  return b;
}

// The trees the self-check keeps serve the pairs' collisions and the depth
// stage: each must be the tree core/inside.h builds from the vertices, node
// for node and bit for bit, on tows of every size (one leaf, partial
// leaves; both come from detail::build_morton_tree, so this half guards the
// hand-over through the self-check's workspace, padding and reuse), and a
// valid tree: the order a permutation, every node's box the outward-rounded
// box of its triangles, children splitting their parent's range in two (the
// left one right after it), leaves of 1 to 8 triangles covering every slot
// once. (The split rule itself is not checked here; a midpoint split shows
// in the pruning counts of SelfCheckPruning.)
TEST(SelfCheckTrees, KeptTreesEqualTheTreesBuiltFromTheVertices) {
  std::vector<Tow> tows = test::read_texgen_stl("plain_weave_2x2/clipped");
  ASSERT_FALSE(tows.empty());
  const Rve rve = generate_rve(scale_to_triangles(default_rve_params(), 20000));
  tows.insert(tows.end(), rve.tows.begin(), rve.tows.end());
  tows.push_back(octahedron(Vec3(0.1, 0.2, 0.3), 0.7));
  Tow single;
  single.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0.3)};
  single.triangles = {{0, 1, 2}};
  tows.push_back(single);
  std::vector<int32_t> ids;
  for (size_t i = 0; i < tows.size(); ++i) ids.push_back(static_cast<int32_t>(i));
  std::vector<detail::TowTree> trees;
  detail::self_check(tows, ids, std::vector<char>(tows.size(), 1), trees);
  ASSERT_EQ(trees.size(), tows.size());
  for (size_t i = 0; i < tows.size(); ++i) {
    const TriangleTree& got = trees[i];
    const TriangleTree want = build_triangle_tree(tows[i]);
    const auto nf = static_cast<int32_t>(tows[i].triangles.size());
    ASSERT_EQ(got.num_triangles, nf) << i;
    EXPECT_EQ(got.order, want.order) << i;
    ASSERT_EQ(got.nodes.size(), want.nodes.size()) << i;
    std::vector<int32_t> sorted = got.order;
    std::sort(sorted.begin(), sorted.end());
    for (int32_t f = 0; f < nf; ++f) ASSERT_EQ(sorted[static_cast<size_t>(f)], f) << i;
    std::vector<int32_t> covered(static_cast<size_t>(nf), 0);
    for (size_t id = 0; id < got.nodes.size(); ++id) {
      const TriangleTree::Node& n = got.nodes[id];
      const TriangleTree::Node& w = want.nodes[id];
      ASSERT_EQ(n.begin, w.begin) << "tow " << i << " node " << id;
      ASSERT_EQ(n.end, w.end) << "tow " << i << " node " << id;
      ASSERT_EQ(n.right, w.right) << "tow " << i << " node " << id;
      const TriangleTree::FBox b = outward_box(tows[i], got, n.begin, n.end);
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(n.lo[k], w.lo[k]) << "tow " << i << " node " << id;
        ASSERT_EQ(n.hi[k], w.hi[k]) << "tow " << i << " node " << id;
        ASSERT_EQ(n.lo[k], b.lo[k]) << "tow " << i << " node " << id;
        ASSERT_EQ(n.hi[k], b.hi[k]) << "tow " << i << " node " << id;
      }
      ASSERT_LT(n.begin, n.end);
      if (n.right < 0) {
        ASSERT_LE(n.end - n.begin, TriangleTree::kLeaf);
        for (int32_t sl = n.begin; sl < n.end; ++sl) ++covered[static_cast<size_t>(sl)];
      } else {
        ASSERT_GT(n.end - n.begin, TriangleTree::kLeaf);
        const TriangleTree::Node& l = got.nodes[id + 1];
        const TriangleTree::Node& r = got.nodes[static_cast<size_t>(n.right)];
        ASSERT_EQ(l.begin, n.begin);
        ASSERT_EQ(l.end, r.begin);
        ASSERT_EQ(r.end, n.end);
      }
    }
    EXPECT_EQ(got.nodes[0].begin, 0);
    EXPECT_EQ(got.nodes[0].end, nf);
    for (int32_t c : covered) ASSERT_EQ(c, 1) << i;
  }
}

}  // namespace
}  // namespace rve::parallel
