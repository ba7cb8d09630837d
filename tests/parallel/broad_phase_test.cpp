// Broad phase against brute force: the candidate set must equal the set of
// all triangle pairs whose double boxes overlap (inclusive), for every tow
// pair, at any thread count and build quality.
#include "parallel/broad_phase.h"

#include "core/error.h"
#include "parallel/tow_bvh.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

using test::make_box;
using test::make_cube;
using test::make_sphere;

// --- Oracles -------------------------------------------------------------------

struct DBox {
  std::array<double, 3> lo, hi;
};

std::vector<DBox> triangle_boxes(const Tow& t) {
  std::vector<DBox> boxes;
  boxes.reserve(t.triangles.size());
  for (const Tri& f : t.triangles) {
    DBox b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = std::min({t.vertices[f[0]][k], t.vertices[f[1]][k], t.vertices[f[2]][k]});
      b.hi[k] = std::max({t.vertices[f[0]][k], t.vertices[f[1]][k], t.vertices[f[2]][k]});
    }
    boxes.push_back(b);
  }
  return boxes;
}

bool overlap(const DBox& a, const DBox& b) {
  for (int k = 0; k < 3; ++k) {
    if (a.lo[k] > b.hi[k] || b.lo[k] > a.hi[k]) return false;
  }
  return true;
}

// Float boxes rounded outward, computed independently of the library.
bool float_outward_overlap(const DBox& a, const DBox& b) {
  auto down = [](double x) {
    float f = static_cast<float>(x);
    return static_cast<double>(f) > x ? std::nextafter(f, -INFINITY) : f;
  };
  auto up = [](double x) {
    float f = static_cast<float>(x);
    return static_cast<double>(f) < x ? std::nextafter(f, INFINITY) : f;
  };
  for (int k = 0; k < 3; ++k) {
    if (down(a.lo[k]) > up(b.hi[k]) || down(b.lo[k]) > up(a.hi[k])) return false;
  }
  return true;
}

bool share_vertex(const Tri& s, const Tri& t) {
  for (int32_t v : s) {
    if (v == t[0] || v == t[1] || v == t[2]) return true;
  }
  return false;
}

// All (i, j) with overlapping double boxes, sorted; for a == b (same tow):
// i < j and no shared vertex index.
std::vector<CandidatePair> brute_force(const Tow& a, const Tow& b, bool self) {
  const std::vector<DBox> ba = triangle_boxes(a);
  const std::vector<DBox> bb = self ? ba : triangle_boxes(b);
  std::vector<CandidatePair> out;
  for (size_t i = 0; i < ba.size(); ++i) {
    for (size_t j = self ? i + 1 : 0; j < bb.size(); ++j) {
      if (self && share_vertex(a.triangles[i], a.triangles[j])) continue;
      if (overlap(ba[i], bb[j])) out.push_back({int32_t(i), int32_t(j)});
    }
  }
  return out;
}

const std::vector<CandidatePair>* find_pair(const BroadPhaseResult& r, int32_t a, int32_t b) {
  for (const TowPairCandidates& c : r.pairs) {
    if (c.tow_a == a && c.tow_b == b) return &c.pairs;
  }
  return nullptr;
}

// The whole result equals brute force over every tow pair (and every tow with
// itself when `self`), and its bookkeeping is consistent.
void expect_brute_force(const std::vector<Tow>& tows, const BroadPhaseResult& r, bool self) {
  for (size_t k = 1; k < r.pairs.size(); ++k) {
    EXPECT_LT(std::tie(r.pairs[k - 1].tow_a, r.pairs[k - 1].tow_b),
              std::tie(r.pairs[k].tow_a, r.pairs[k].tow_b));
  }
  int64_t total = 0;
  for (const TowPairCandidates& c : r.pairs) {
    EXPECT_FALSE(c.pairs.empty());
    total += static_cast<int64_t>(c.pairs.size());
    const std::vector<DBox> ba = triangle_boxes(tows[c.tow_a]);
    const std::vector<DBox> bb = triangle_boxes(tows[c.tow_b]);
    for (const CandidatePair& p : c.pairs) {
      EXPECT_TRUE(float_outward_overlap(ba[p.tri_a], bb[p.tri_b]));
    }
  }
  EXPECT_EQ(r.triangle_pairs, total);
  EXPECT_GE(r.embree_pairs, total);
  for (size_t a = 0; a < tows.size(); ++a) {
    for (size_t b = self ? a : a + 1; b < tows.size(); ++b) {
      const auto expected = brute_force(tows[a], tows[b], a == b);
      const auto* got = find_pair(r, int32_t(a), int32_t(b));
      if (expected.empty()) {
        EXPECT_EQ(got, nullptr) << "tows " << a << ", " << b;
      } else {
        ASSERT_NE(got, nullptr) << "tows " << a << ", " << b;
        EXPECT_EQ(*got, expected) << "tows " << a << ", " << b;
      }
    }
  }
}

bool same_result(const BroadPhaseResult& x, const BroadPhaseResult& y) {
  if (x.pairs.size() != y.pairs.size() || x.candidate_tow_pairs != y.candidate_tow_pairs ||
      x.self_tows != y.self_tows || x.triangle_pairs != y.triangle_pairs ||
      x.embree_pairs != y.embree_pairs) {
    return false;
  }
  for (size_t k = 0; k < x.pairs.size(); ++k) {
    if (x.pairs[k].tow_a != y.pairs[k].tow_a || x.pairs[k].tow_b != y.pairs[k].tow_b ||
        x.pairs[k].pairs != y.pairs[k].pairs) {
      return false;
    }
  }
  return true;
}

// --- Generated geometry ----------------------------------------------------------

// n small triangles around random points of the box [lo, hi]; about a quarter
// reuse a vertex of an earlier triangle, so self pairs have neighbours to skip.
Tow make_soup(std::mt19937& rng, int n, const Vec3& lo, const Vec3& hi, double size,
              const std::string& name) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Tow t;
  t.name = name;
  for (int i = 0; i < n; ++i) {
    const Vec3 c = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    Tri f;
    for (int k = 0; k < 3; ++k) {
      if (k == 0 && !t.vertices.empty() && u(rng) < 0.25) {
        f[k] = static_cast<int32_t>(
            std::uniform_int_distribution<size_t>(0, t.vertices.size() - 1)(rng));
        continue;
      }
      t.vertices.push_back(c + size * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5));
      f[k] = static_cast<int32_t>(t.vertices.size() - 1);
    }
    t.triangles.push_back(f);
  }
  return t;
}

std::vector<Tow> soups(uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Tow> tows;
  for (int i = 0; i < 6; ++i) {
    const Vec3 lo(0.4 * i, 0.0, 0.0);
    tows.push_back(
        make_soup(rng, 250, lo, lo + Vec3(1.0, 1.0, 1.0), 0.08, "soup" + std::to_string(i)));
  }
  return tows;
}

// Binary STL (80-byte header, uint32 count, 50-byte records), vertices welded
// by exact coordinate equality.
Tow read_stl(const std::string& path) { return test::read_binary_stl(path); }

std::vector<Tow> read_texgen(const std::string& set, int count) {
  std::vector<Tow> tows = test::read_texgen_stl(set);
  EXPECT_EQ(tows.size(), size_t(count)) << set;
  return tows;
}

// --- Tests ---------------------------------------------------------------------------

TEST(FloatRounding, IsTightAndOutward) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> xs = {0.0, -0.0, 0.1, -0.1, 1.0, 1e-45, -1e-45, 1e-300, 3e38, -3e38};
  for (int i = 0; i < 10000; ++i) xs.push_back(u(rng) * std::pow(10.0, (i % 40) - 20));
  for (double x : xs) {
    const float d = float_down(x), p = float_up(x);
    EXPECT_LE(static_cast<double>(d), x);
    EXPECT_GE(static_cast<double>(p), x);
    if (static_cast<double>(static_cast<float>(x)) == x) {
      EXPECT_EQ(d, static_cast<float>(x));
      EXPECT_EQ(p, static_cast<float>(x));
    } else {
      EXPECT_EQ(std::nextafter(d, INFINITY), p) << x;  // adjacent floats around x
    }
  }
  EXPECT_EQ(float_down(1e300), std::numeric_limits<float>::max());
  EXPECT_EQ(float_up(1e300), INFINITY);
  EXPECT_EQ(float_up(-1e300), -std::numeric_limits<float>::max());
}

TEST(OverlappingBoxPairs, MatchesBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  std::vector<Box3> boxes(300);
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (i % 17 == 0) continue;                                            // empty
    Vec3 lo(std::round(u(rng)), std::round(u(rng)), std::round(u(rng)));  // many exact touches
    boxes[i].extend(lo);
    boxes[i].extend(lo + Vec3(std::round(u(rng) / 4), std::round(u(rng) / 4), 1.0));
  }
  std::vector<TowPair> expected;
  for (int32_t a = 0; a < int32_t(boxes.size()); ++a) {
    for (int32_t b = a + 1; b < int32_t(boxes.size()); ++b) {
      if (!boxes[a].empty() && !boxes[b].empty() && boxes[a].overlaps(boxes[b])) {
        expected.push_back({a, b});
      }
    }
  }
  EXPECT_GT(expected.size(), 100u);
  EXPECT_EQ(overlapping_box_pairs(boxes), expected);
  boxes[5].min.y() = NAN;
  EXPECT_THROW(overlapping_box_pairs(boxes), Error);
}

TEST(BroadPhase, OverlappingCubesMatchBruteForce) {
  const std::vector<Tow> tows = {make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 make_cube(Vec3(0.5, 0.5, 0.5), 1.0, "b")};
  const BroadPhaseResult r = broad_phase(tows);
  EXPECT_EQ(r.candidate_tow_pairs, 1);
  EXPECT_EQ(r.self_tows, 0);
  ASSERT_EQ(r.pairs.size(), 1u);
  EXPECT_EQ(r.pairs[0].tow_a, 0);
  EXPECT_EQ(r.pairs[0].tow_b, 1);
  expect_brute_force(tows, r, false);
}

TEST(BroadPhase, FarApartCubesGiveNoTowPair) {
  const std::vector<Tow> tows = {make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 make_cube(Vec3(3, 0, 0), 1.0, "b"),
                                 make_cube(Vec3(0, 0, 1.5), 1.0, "c")};
  const BroadPhaseResult r = broad_phase(tows);
  EXPECT_EQ(r.candidate_tow_pairs, 0);
  EXPECT_TRUE(r.pairs.empty());
  EXPECT_EQ(r.embree_pairs, 0);
  EXPECT_EQ(r.triangle_pairs, 0);
}

TEST(BroadPhase, SphereAndCubeMatchBruteForce) {
  const std::vector<Tow> tows = {make_sphere(Vec3(0.5, 0.5, 0.5), 0.7, 24, 48, "sphere"),
                                 make_cube(Vec3(0, 0, 0), 1.0, "cube")};
  const BroadPhaseResult r = broad_phase(tows);
  EXPECT_EQ(r.candidate_tow_pairs, 1);
  expect_brute_force(tows, r, false);
  EXPECT_GT(r.triangle_pairs, 100);
}

TEST(BroadPhase, RandomSoupsMatchBruteForceAtEveryQuality) {
  const std::vector<Tow> tows = soups(11);
  for (BvhQuality q : {BvhQuality::kLow, BvhQuality::kMedium, BvhQuality::kHigh}) {
    SCOPED_TRACE(static_cast<int>(q));
    const BroadPhaseResult r = broad_phase(tows, {.quality = q, .self_pairs = true});
    EXPECT_EQ(r.candidate_tow_pairs, 9);  // neighbours 1 and 2 apart along x overlap
    EXPECT_EQ(r.self_tows, 6);
    expect_brute_force(tows, r, true);
  }
}

TEST(BroadPhase, BoxesTouchingAtNonFloatCoordinate) {
  // 0.1 is not a float. The boxes share the plane x = 0.1 exactly: touching
  // counts, so the face triangles pair up.
  const std::vector<Tow> touch = {make_box(Vec3(-1, 0, 0), Vec3(0.1, 1, 1), "left"),
                                  make_box(Vec3(0.1, 0, 0), Vec3(1, 1, 1), "right")};
  const BroadPhaseResult r = broad_phase(touch);
  expect_brute_force(touch, r, false);
  ASSERT_EQ(r.pairs.size(), 1u);
  // make_box: triangles 10, 11 are the +x face, 8, 9 the -x face.
  for (int32_t a : {10, 11}) {
    for (int32_t b : {8, 9}) {
      EXPECT_TRUE(
          std::count(r.pairs[0].pairs.begin(), r.pairs[0].pairs.end(), CandidatePair{a, b}));
    }
  }
  // Two doubles between the same adjacent floats, on either side of their
  // midpoint: round-to-nearest would give disjoint float boxes. Outward
  // rounding makes Embree report the near miss; the double check drops it.
  const double lo_f = static_cast<float>(0.1) < 0.1
                          ? double(static_cast<float>(0.1))
                          : double(std::nextafter(static_cast<float>(0.1), 0.0f));
  const double hi_f = double(std::nextafter(float(lo_f), 1.0f));
  const double gap = hi_f - lo_f;
  const double left_x = lo_f + 0.25 * gap, right_x = lo_f + 0.75 * gap;
  ASSERT_LT(double(static_cast<float>(left_x)), double(static_cast<float>(right_x)));
  const std::vector<Tow> near = {make_box(Vec3(-1, 0, 0), Vec3(left_x, 1, 1), "left"),
                                 make_box(Vec3(right_x, 0, 0), Vec3(1, 1, 1), "right")};
  const BroadPhaseResult n = broad_phase_for_pairs(near, std::vector<TowPair>{{0, 1}});
  EXPECT_GT(n.embree_pairs, 0);
  EXPECT_EQ(n.triangle_pairs, 0);
  EXPECT_TRUE(n.pairs.empty());
}

TEST(BroadPhase, SameResultAtOneAndTwoThreadsAndOnRepeat) {
  std::vector<Tow> tows = soups(5);
  tows.push_back(make_sphere(Vec3(1.2, 0.5, 0.5), 0.5, 32, 64, "sphere"));
  tows.push_back(make_cube(Vec3(0.8, 0.2, 0.2), 0.6, "cube"));
  const BroadPhaseOptions opt{.self_pairs = true};
  BroadPhaseResult one;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = broad_phase(tows, opt);
  }
  expect_brute_force(tows, one, true);
  tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
  for (int rep = 0; rep < 3; ++rep) {
    EXPECT_TRUE(same_result(one, broad_phase(tows, opt))) << "run " << rep;
  }
}

TEST(BroadPhase, SelfPairsFindCrossingAndSkipAdjacent) {
  Tow t;
  t.name = "self";
  t.vertices = {{0, 0, 0},        {1, 0, 0},       {0, 1, 0},      {1, 1, 0},
                {0.2, 0.2, -0.5}, {0.3, 0.2, 0.5}, {0.2, 0.3, 0.5}};
  t.triangles = {{0, 1, 2}, {1, 3, 2}, {4, 5, 6}};  // 0-1 share an edge; 2 pierces 0
  const BroadPhaseResult r = broad_phase({t}, {.self_pairs = true});
  EXPECT_EQ(r.self_tows, 1);
  ASSERT_EQ(r.pairs.size(), 1u);
  EXPECT_EQ(r.pairs[0].tow_a, 0);
  EXPECT_EQ(r.pairs[0].tow_b, 0);
  EXPECT_EQ(r.pairs[0].pairs, (std::vector<CandidatePair>{{0, 2}, {1, 2}}));
}

TEST(BroadPhase, SelfPairsOfTwoMergedShellsContainTheirCrossPairs) {
  const std::vector<Tow> two = {make_sphere(Vec3(0, 0, 0), 1.0, 16, 32, "a"),
                                make_sphere(Vec3(1.2, 0, 0), 1.0, 16, 32, "b")};
  Tow merged = two[0];
  const auto offset = static_cast<int32_t>(merged.vertices.size());
  const auto nf = static_cast<int32_t>(merged.triangles.size());
  merged.vertices.insert(merged.vertices.end(), two[1].vertices.begin(), two[1].vertices.end());
  for (Tri f : two[1].triangles)
    merged.triangles.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  const BroadPhaseResult m = broad_phase({merged}, {.self_pairs = true});
  expect_brute_force({merged}, m, true);
  const BroadPhaseResult s = broad_phase(two, {.self_pairs = true});
  expect_brute_force(two, s, true);
  std::set<std::pair<int32_t, int32_t>> expected;
  for (const TowPairCandidates& c : s.pairs) {
    const int32_t sa = c.tow_a == 0 ? 0 : nf, sb = c.tow_b == 0 ? 0 : nf;
    for (const CandidatePair& p : c.pairs) expected.insert({p.tri_a + sa, p.tri_b + sb});
  }
  ASSERT_EQ(m.pairs.size(), 1u);
  const std::set<std::pair<int32_t, int32_t>> got = [&] {
    std::set<std::pair<int32_t, int32_t>> g;
    for (const CandidatePair& p : m.pairs[0].pairs) g.insert({p.tri_a, p.tri_b});
    return g;
  }();
  EXPECT_EQ(got, expected);
  EXPECT_GT(s.pairs.size(), 2u);  // the spheres' cross pairs are among them
}

TEST(BroadPhase, EmptyTowAndOneTriangleTow) {
  Tow empty;
  empty.name = "empty";
  empty.vertices = {{0.5, 0.5, 0.5}};  // a vertex but no triangle: still an empty box
  Tow one;
  one.name = "one";
  one.vertices = {{-0.5, 0.5, 0.5}, {1.5, 0.5, 0.5}, {0.5, 1.5, 0.5}};
  one.triangles = {{0, 1, 2}};
  const std::vector<Tow> tows = {empty, one, make_cube(Vec3(0, 0, 0), 1.0, "cube"), Tow{}};
  const BroadPhaseResult r = broad_phase(tows, {.self_pairs = true});
  EXPECT_EQ(r.candidate_tow_pairs, 1);
  EXPECT_EQ(r.self_tows, 1);  // only the cube has >= 2 triangles
  expect_brute_force(tows, r, true);
  ASSERT_NE(find_pair(r, 1, 2), nullptr);
  EXPECT_EQ(find_pair(r, 1, 1), nullptr);
  EXPECT_TRUE(broad_phase(std::vector<Tow>{}).pairs.empty());
  EXPECT_TRUE(broad_phase({empty, Tow{}}, {.self_pairs = true}).pairs.empty());
}

TEST(BroadPhase, ListedPairsGiveTheSameCandidates) {
  const std::vector<Tow> tows = soups(17);
  const BroadPhaseResult all = broad_phase(tows, {.self_pairs = true});
  const std::vector<TowPair> listed = {{2, 3}, {0, 0}, {0, 1}, {0, 5}};  // (0, 5): disjoint boxes
  const BroadPhaseResult some = broad_phase_for_pairs(tows, listed);
  EXPECT_EQ(some.candidate_tow_pairs, 3);
  EXPECT_EQ(some.self_tows, 1);
  ASSERT_EQ(some.pairs.size(), 3u);
  for (const TowPairCandidates& c : some.pairs) {
    const auto* full = find_pair(all, c.tow_a, c.tow_b);
    ASSERT_NE(full, nullptr);
    EXPECT_EQ(c.pairs, *full);
  }
  EXPECT_EQ(some.pairs[0].tow_a, 0);
  EXPECT_EQ(some.pairs[0].tow_b, 0);
  EXPECT_THROW(broad_phase_for_pairs(tows, std::vector<TowPair>{{3, 2}}), Error);
  EXPECT_THROW(broad_phase_for_pairs(tows, std::vector<TowPair>{{0, 6}}), Error);
  EXPECT_THROW(broad_phase_for_pairs(tows, std::vector<TowPair>{{-1, 2}}), Error);
  EXPECT_THROW(broad_phase_for_pairs(tows, std::vector<TowPair>{{1, 2}, {1, 2}}), Error);
}

TEST(BroadPhase, BadInputThrowsNamingTowAndElement) {
  std::vector<Tow> tows = {make_cube(Vec3(0, 0, 0), 1.0, "good"),
                           make_cube(Vec3(0, 0, 0), 1.0, "bad_index"),
                           make_cube(Vec3(0, 0, 0), 1.0, "bad_coordinate")};
  tows[1].triangles[4][1] = 8;
  tows[2].vertices[3].y() = NAN;
  try {
    broad_phase(tows);
    FAIL() << "no error";
  } catch (const Error& e) {
    // Both bad tows fail; the first by index is reported, at any schedule.
    EXPECT_EQ(e.where().tow, "bad_index");
    EXPECT_EQ(e.where().element, 4);
    EXPECT_EQ(e.where().element_kind, "triangle");
  }
  tows[1] = tows[0];
  try {
    broad_phase(tows);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().tow, "bad_coordinate");
    EXPECT_EQ(e.where().element, 3);
    EXPECT_EQ(e.where().element_kind, "vertex");
  }
  tows[2].vertices[3].y() = 1e39;  // finite, but no float box holds it
  EXPECT_THROW(broad_phase(tows), Error);
  tows[2].vertices[3].y() = -INFINITY;
  EXPECT_THROW(broad_phase(tows), Error);
}

TEST(BroadPhaseTexGen, RawAndClippedSetsMatchBruteForce) {
  for (const auto& [set, count] : std::vector<std::pair<std::string, int>>{
           {"plain_weave_2x2", 4}, {"plain_weave_2x2/clipped", 4}, {"twill_2_2_4x4", 8}}) {
    SCOPED_TRACE(set);
    const std::vector<Tow> tows = read_texgen(set, count);
    const BroadPhaseResult r = broad_phase(tows, {.self_pairs = true});
    EXPECT_EQ(r.self_tows, count);
    expect_brute_force(tows, r, true);
    // Every warp crosses every weft in these weaves.
    int64_t crossing = 0;
    for (const TowPairCandidates& c : r.pairs) crossing += c.tow_a != c.tow_b;
    EXPECT_GE(crossing, count * count / 4);
  }
}

// detect()'s broad phase (detail::broad_phase_self_narrow: the
// self-check's trees instead of Embree scenes, parallel/self_check.h) gives
// the same candidates of distinct tows as brute force, and as broad_phase.
void expect_tree_path_matches(const std::vector<Tow>& tows) {
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    std::vector<detail::SelfHits> self;
    const BroadPhaseResult r = detail::broad_phase_self_narrow(tows, nullptr, {.self_pairs = true}, self);
    expect_brute_force(tows, r, false);
    const BroadPhaseResult e = broad_phase(tows);
    EXPECT_EQ(r.candidate_tow_pairs, e.candidate_tow_pairs);
    EXPECT_EQ(r.triangle_pairs, e.triangle_pairs);
    ASSERT_EQ(r.pairs.size(), e.pairs.size());
    for (size_t k = 0; k < r.pairs.size(); ++k) {
      EXPECT_EQ(r.pairs[k].tow_a, e.pairs[k].tow_a);
      EXPECT_EQ(r.pairs[k].tow_b, e.pairs[k].tow_b);
      EXPECT_EQ(r.pairs[k].pairs, e.pairs[k].pairs);
    }
    size_t checked = 0;
    for (const Tow& t : tows) checked += t.triangles.size() >= 2;
    EXPECT_EQ(self.size(), checked);
  }
}

TEST(BroadPhaseTrees, ConstructedAndRandomCasesMatch) {
  expect_tree_path_matches({make_sphere(Vec3(0.5, 0.5, 0.5), 0.7, 24, 48, "sphere"), make_cube(Vec3(0, 0, 0), 1.0),
                            make_box(Vec3(1, 0, 0), Vec3(2, 1, 1)), Tow{}, make_cube(Vec3(5, 5, 5), 1.0)});
  expect_tree_path_matches(soups(11));
  expect_tree_path_matches(soups(12));
}

TEST(BroadPhaseTrees, TexGenRawAndClippedSetsMatch) {
  for (const auto& [set, count] : std::vector<std::pair<std::string, int>>{
           {"plain_weave_2x2", 4}, {"plain_weave_2x2/clipped", 4}, {"twill_2_2_4x4", 8}}) {
    SCOPED_TRACE(set);
    expect_tree_path_matches(read_texgen(set, count));
  }
}

}  // namespace
}  // namespace rve::parallel
