// Triple points (core/triple_points.h) in repair(): where the curves of
// (A,B), (A,C) and (B,C) meet, one point shared by the three tows and listed
// by the constraints of the three pairs. Constructed case (a cube crossed by
// two boxes that cross each other on its top face), the fallback count, and
// the raw TexGen plain weave (four tows meeting at single points there) and
// twill; every output checked with tests/common/repair_checks.h, the same
// bytes at 1 and 2 threads.
#include "core/triple_points.h"

#include "core/predicates.h"
#include "parallel/repair.h"

#include "repair_checks.h"
#include "result_compare.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

using Bits = std::array<uint64_t, 3>;

Bits bits_of(const Vec3& p) {
  Bits b;
  std::memcpy(b.data(), p.data(), sizeof b);
  return b;
}

using test_compare::Outcome;
Outcome run(const std::vector<Tow>& tows, int threads) { return test_compare::detect_and_repair(tows, threads); }

std::vector<int32_t> usable_pairs(const DetectResult& det) {
  std::vector<int32_t> u;
  for (int32_t k = 0; k < static_cast<int32_t>(det.pairs.size()); ++k) {
    if (det.pairs[k].status == PairStatus::kIntersecting) u.push_back(k);
  }
  return u;
}

// Tow 0 (a cube) crossed by tows 1 and 2 through its top face, which also
// cross each other: the square curves of (0,1) and (0,2) cross twice on the
// top face, where the (1,2) curve passes. Tow 3 crosses tow 0 elsewhere.
std::vector<Tow> three_crossing() {
  return {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
          test::make_box(Vec3(0.21, 0.17, 0.8), Vec3(0.63, 0.58, 1.3), "b"),
          test::make_box(Vec3(0.41, 0.29, 0.85), Vec3(0.83, 0.71, 1.25), "c"),
          test::make_box(Vec3(-0.3, 0.4, 0.27), Vec3(0.35, 0.6, 0.52), "d")};
}

// Every output valid; returns the sum of the unshared counts.
int64_t expect_valid(const std::vector<Tow>& tows, const Outcome& r) {
  int64_t unshared = 0;
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowRepair& tr = r.rep.tows[t];
    EXPECT_NE(tr.status, TowRepairStatus::kFailed) << "tow " << t << ": " << tr.message;
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], tr.mesh, tr.parent_triangle)) << "tow " << t;
  }
  EXPECT_EQ(static_cast<int64_t>(r.rep.constraints.size()), r.det.intersecting_pairs());
  for (size_t k = 0; k < r.rep.constraints.size(); ++k) {
    const PairCurves& pc = r.det.pairs[r.rep.constraint_pair[k]];
    const PairConstraints& c = r.rep.constraints[k];
    EXPECT_TRUE(test::constraints_valid(pc, r.rep.tows[pc.tow_a].mesh, r.rep.tows[pc.tow_b].mesh, c))
        << "pair " << pc.tow_a << ", " << pc.tow_b;
    unshared += c.unshared_a + c.unshared_b;
  }
  return unshared;
}

// The vertex pairs of each constraint that are not curve points of its pair
// (the junction points it lists), by bits: pair index -> bits.
std::map<std::array<int32_t, 2>, std::set<Bits>> junction_bits(const Outcome& r) {
  std::map<std::array<int32_t, 2>, std::set<Bits>> out;
  for (size_t k = 0; k < r.rep.constraints.size(); ++k) {
    const PairCurves& pc = r.det.pairs[r.rep.constraint_pair[k]];
    const PairConstraints& c = r.rep.constraints[k];
    std::set<Bits> points;
    for (const Vec3& p : pc.positions) points.insert(bits_of(p));
    auto& mine = out[{c.tow_a, c.tow_b}];
    for (const auto& [a, b] : c.vertex_pairs) {
      const Bits x = bits_of(r.rep.tows[c.tow_a].mesh.vertices[a]);
      if (!points.count(x)) mine.insert(x);
    }
  }
  return out;
}

// Every junction point listed by some pair is a vertex of at least three
// output tows, and every pair of those tows lists it. Returns the number of
// distinct junction points.
size_t expect_junctions_shared(const Outcome& r) {
  const auto by_pair = junction_bits(r);
  std::map<Bits, std::set<int32_t>> tows_of;  // junction -> tows that have it as a vertex
  std::set<Bits> all;
  for (const auto& [p, xs] : by_pair) all.insert(xs.begin(), xs.end());
  for (size_t t = 0; t < r.rep.tows.size(); ++t) {
    for (const Vec3& v : r.rep.tows[t].mesh.vertices) {
      const Bits b = bits_of(v);
      if (all.count(b)) tows_of[b].insert(static_cast<int32_t>(t));
    }
  }
  for (const Bits& x : all) {
    const std::set<int32_t>& ts = tows_of[x];
    EXPECT_GE(ts.size(), 3u);
    for (int32_t a : ts) {
      for (int32_t b : ts) {
        if (a >= b) continue;
        auto it = by_pair.find({a, b});
        EXPECT_TRUE(it != by_pair.end() && it->second.count(x))
            << "pair " << a << ", " << b << " does not list a junction both its tows have";
      }
    }
  }
  return all.size();
}

TEST(TriplePoints, FoundOnThePlanesOfTheirTriangles) {
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  const TriplePointSet set = find_triple_points(tows, det.pairs, usable_pairs(det));
  EXPECT_EQ(set.candidates, 2);
  EXPECT_EQ(set.rejected, 0);
  ASSERT_EQ(set.points.size(), 2u);
  for (const TriplePoint& tp : set.points) {
    EXPECT_EQ(tp.tow, (std::vector<int32_t>{0, 1, 2}));
    ASSERT_EQ(tp.seg.size(), 3u);
    // The top face of the cube is z = 1, the boxes' faces there are planes
    // of constant x or y: the point lies exactly on one of each.
    EXPECT_EQ(tp.position.z(), 1.0);
    for (size_t j = 0; j < 3; ++j) {
      const Tri& f = tows[tp.tow[j]].triangles[tp.tri[j]];
      const auto& v = tows[tp.tow[j]].vertices;
      EXPECT_EQ(orient3d(v[f[0]], v[f[1]], v[f[2]], tp.position), 0) << "tow " << tp.tow[j];
    }
    // Each segment is one of the pairs of its tows, on the recorded triangles.
    for (const auto& [k, s] : tp.seg) {
      const PairCurves& pc = det.pairs[k];
      const CurveSegment& cs = pc.segments[s];
      for (size_t j = 0; j < 3; ++j) {
        if (tp.tow[j] == pc.tow_a) EXPECT_EQ(cs.tri_a, tp.tri[j]);
        if (tp.tow[j] == pc.tow_b) EXPECT_EQ(cs.tri_b, tp.tri[j]);
      }
    }
  }
}

// Without the (1,2) pair the crossings on tow 0 have no third segment: both
// candidates are counted and rejected, and none is accepted.
TEST(TriplePoints, MissingThirdPairRejectedAndCounted) {
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  std::vector<int32_t> usable;
  for (int32_t k : usable_pairs(det)) {
    if (!(det.pairs[k].tow_a == 1 && det.pairs[k].tow_b == 2)) usable.push_back(k);
  }
  const TriplePointSet set = find_triple_points(tows, det.pairs, usable);
  EXPECT_EQ(set.candidates, 2);
  EXPECT_EQ(set.rejected, 2);
  EXPECT_TRUE(set.points.empty());
}

TEST(TriplePoints, ConstructedCaseSharedByAllThreeTows) {
  const std::vector<Tow> tows = three_crossing();
  const Outcome r = run(tows, 2);
  ASSERT_EQ(r.det.intersecting_pairs(), 4);  // (0,1) (0,2) (0,3) (1,2)
  EXPECT_EQ(expect_valid(tows, r), 0);
  for (const TowRepair& tr : r.rep.tows) EXPECT_EQ(tr.crossing_vertices, 0);
  // Both points are listed by (0,1), (0,2) and (1,2), with the same bits, and
  // are vertices of tows 0, 1 and 2.
  const auto by_pair = junction_bits(r);
  ASSERT_EQ(by_pair.at({0, 1}).size(), 2u);
  EXPECT_EQ(by_pair.at({0, 1}), by_pair.at({0, 2}));
  EXPECT_EQ(by_pair.at({0, 1}), by_pair.at({1, 2}));
  EXPECT_TRUE(by_pair.at({0, 3}).empty());
  EXPECT_EQ(expect_junctions_shared(r), 2u);
  // Each chain of the three pairs passes through both points on both sides.
  for (const PairConstraints& c : r.rep.constraints) {
    if (c.tow_a == 0 && c.tow_b == 3) continue;
    for (const Bits& x : by_pair.at({c.tow_a, c.tow_b})) {
      int on_a = 0, on_b = 0;
      for (int32_t v : c.chain_a) on_a += bits_of(r.rep.tows[c.tow_a].mesh.vertices[v]) == x;
      for (int32_t v : c.chain_b) on_b += bits_of(r.rep.tows[c.tow_b].mesh.vertices[v]) == x;
      EXPECT_EQ(on_a, 1);
      EXPECT_EQ(on_b, 1);
    }
  }
}

// The raw plain weave: four tows meet at single points, so every crossing of
// two curves on a tow is part of a junction of three or four tows. Before
// triple points its chains had 72 unshared vertices (36 per side); now none.
TEST(TriplePoints, PlainWeaveFullyConforming) {
  const std::vector<Tow> tows = test::read_texgen_stl("plain_weave_2x2");
  ASSERT_EQ(tows.size(), 4u);
  const Outcome r = run(tows, 2);
  ASSERT_GT(r.det.intersecting_pairs(), 0);
  EXPECT_EQ(expect_valid(tows, r), 0);
  int64_t crossings = 0;
  for (const TowRepair& tr : r.rep.tows) crossings += tr.crossing_vertices;
  EXPECT_EQ(crossings, 0);
  EXPECT_GT(expect_junctions_shared(r), 0u);
}

// The same weave moved far from the origin in double precision (1e6, -2e6,
// 3e5: double steps of 2.3e-10 there, above kMargin of its 0.01-0.03
// segments): the junctions' tests allow for the rounding at that magnitude,
// so it stays fully conforming with as many junction points (before 0.4.12
// none was found: 3 tows left unresolved by the default pipeline).
TEST(TriplePoints, PlainWeaveFarFromTheOriginFullyConforming) {
  std::vector<Tow> tows = test::read_texgen_stl("plain_weave_2x2");
  const Outcome near = run(tows, 2);
  for (Tow& t : tows) {
    for (Vec3& p : t.vertices) p += Vec3(1e6, -2e6, 3e5);
  }
  const Outcome r = run(tows, 2);
  ASSERT_EQ(r.det.intersecting_pairs(), near.det.intersecting_pairs());
  EXPECT_EQ(expect_valid(tows, r), 0);
  int64_t crossings = 0;
  for (const TowRepair& tr : r.rep.tows) crossings += tr.crossing_vertices;
  EXPECT_EQ(crossings, 0);
  EXPECT_EQ(expect_junctions_shared(r), expect_junctions_shared(near));
}

// The clipped plain weave: four-tow junctions whose triples differ by the
// float rounding of the input (up to 2.5e-9 apart) are one point: of its 6
// four-tow junctions (24 triples) 4 are shared, and the 2 that lie within
// rounding of a segment's end (on the cut faces) fall back to per-tow
// crossings: 24 crossing vertices, 48 unshared chain vertices (96 when
// triples were clustered only where they coincide within 1e-9).
TEST(TriplePoints, ClippedPlainWeaveMostlyConforming) {
  const std::vector<Tow> tows = test::read_texgen_stl("plain_weave_2x2/clipped");
  ASSERT_EQ(tows.size(), 4u);
  const Outcome r = run(tows, 2);
  const TriplePointSet set = find_triple_points(tows, r.det.pairs, usable_pairs(r.det));
  EXPECT_EQ(set.candidates, 24);
  EXPECT_EQ(set.rejected, 8);
  size_t four = 0;
  for (const TriplePoint& tp : set.points) four += tp.tow.size() == 4;
  EXPECT_EQ(set.points.size(), 4u);
  EXPECT_EQ(four, 4u);
  for (const TowRepair& tr : r.rep.tows) EXPECT_EQ(tr.status, TowRepairStatus::kRepaired) << tr.message;
  for (size_t t = 0; t < tows.size(); ++t) {
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], r.rep.tows[t].mesh, r.rep.tows[t].parent_triangle)) << "tow " << t;
  }
  int64_t unshared = 0;
  for (size_t k = 0; k < r.rep.constraints.size(); ++k) {
    const PairCurves& pc = r.det.pairs[r.rep.constraint_pair[k]];
    const PairConstraints& c = r.rep.constraints[k];
    EXPECT_TRUE(test::constraints_valid(pc, r.rep.tows[pc.tow_a].mesh, r.rep.tows[pc.tow_b].mesh, c));
    unshared += c.unshared_a + c.unshared_b;
  }
  EXPECT_LE(unshared, 48);
  EXPECT_EQ(expect_junctions_shared(r), set.points.size());
}

TEST(TriplePoints, TwillFullyConforming) {
  const std::vector<Tow> tows = test::read_texgen_stl("twill_2_2_4x4");
  ASSERT_FALSE(tows.empty());
  const Outcome r = run(tows, 2);
  ASSERT_GT(r.det.intersecting_pairs(), 0);
  EXPECT_EQ(expect_valid(tows, r), 0);
  expect_junctions_shared(r);
}

TEST(TriplePoints, SameBytesAtOneAndTwoThreads) {
  for (const std::vector<Tow>& tows : {three_crossing(), test::read_texgen_stl("plain_weave_2x2")}) {
    EXPECT_TRUE(test_compare::equal(run(tows, 1).rep, run(tows, 2).rep));
  }
}

}  // namespace
}  // namespace rve::parallel
