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

#include <cmath>
#include <numbers>
#include <random>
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

// self_check equals the former path, hit by hit, at 1 and 2 threads.
void expect_matches_reference(const std::vector<Tow>& tows, const std::string& what) {
  const std::vector<std::vector<PairHit>> want = reference_hits(tows);
  std::vector<int32_t> ids;
  for (int32_t i = 0; i < static_cast<int32_t>(tows.size()); ++i) ids.push_back(i);
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    const std::vector<detail::SelfHits> got = detail::self_check(tows, ids);
    ASSERT_EQ(got.size(), tows.size());
    for (size_t i = 0; i < tows.size(); ++i) {
      EXPECT_EQ(got[i].tow, static_cast<int32_t>(i));
      expect_same_hits(got[i].hits, want[i], what + ", tow " + std::to_string(i) + ", " +
                                                 std::to_string(threads) + " threads");
    }
  }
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
    expect_matches_reference(tows, set);
  }
  // The clipped twill touches itself (coplanar cut-face fills): hits to compare.
  int64_t hits = 0;
  for (const auto& h : reference_hits(test::read_texgen_stl("twill_2_2_4x4/clipped"))) hits += h.size();
  EXPECT_GT(hits, 0);
}

TEST(SelfCheckReference, GeneratedRveMatches) {
  const Rve rve = generate_rve(scale_to_triangles(default_rve_params(), 150000));
  expect_matches_reference(rve.tows, "generated");
}

// The trees the self-check keeps carry the depth stage's tree
// (TowTree::slots, from the rounded triangle boxes it computed anyway): it
// must be the tree core/inside.h builds from the vertices over the same
// order, box for box and bit for bit, on tows of every size (one leaf,
// partial leaves and levels).
TEST(SelfCheckTrees, DepthTreesEqualTheTreesBuiltFromTheVertices) {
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
    const TriangleTree& got = trees[i].slots;
    const TriangleTree want = build_triangle_tree(tows[i], got.order);
    ASSERT_EQ(got.num_triangles, static_cast<int32_t>(tows[i].triangles.size())) << i;
    EXPECT_EQ(got.order, want.order) << i;
    EXPECT_EQ(got.level_begin, want.level_begin) << i;
    ASSERT_EQ(got.boxes.size(), want.boxes.size()) << i;
    for (size_t b = 0; b < got.boxes.size(); ++b) {
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(got.boxes[b].lo[k], want.boxes[b].lo[k]) << "tow " << i << " box " << b;
        ASSERT_EQ(got.boxes[b].hi[k], want.boxes[b].hi[k]) << "tow " << i << " box " << b;
      }
    }
  }
}

}  // namespace
}  // namespace rve::parallel
