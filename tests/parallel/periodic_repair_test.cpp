// repair() on generated RVEs with exact periodic copies (WeaveParams::
// periodic_copies = 1): the copies meet their originals end to end, so curve
// points fall within rounding of mesh vertices and of each other (edges that
// meet the other tow at their ends, ulp-sized zig-zags along coinciding
// section rings). Before the embedding merged coinciding points, every tow of
// these RVEs failed ("lies on edge ... but not strictly between its ends").
//
// Checked: no tow fails; every output tow is closed, 2-manifold, oriented
// outward (core/validate.h) and keeps area and volume; every constraint
// pair is bitwise equal and its chains are chains of mesh edges through the
// curve points in order; the same result at 1 and 2 threads.
#include "core/generator.h"
#include "core/validate.h"
#include "parallel/detect.h"
#include "parallel/generate.h"
#include "parallel/repair.h"

#include "repair_checks.h"
#include "result_compare.h"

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

Rve plain_with_copies(int yarns) {
  WeaveParams p;
  p.weave = WeaveKind::kPlain;
  p.warp_count = yarns;
  p.weft_count = yarns;
  p.periodic_copies = 1;
  return generate_rve(p);
}

using test_compare::Outcome;
Outcome run(const std::vector<Tow>& tows, int threads) { return test_compare::detect_and_repair(tows, threads); }

using Bits = std::array<uint64_t, 3>;
Bits bits_of(const Vec3& p) {
  Bits b;
  std::memcpy(b.data(), p.data(), sizeof(b));
  return b;
}

// No two vertex pairs at the same bits: curve points that coincide are one
// vertex on both tows.
::testing::AssertionResult coinciding_points_merged(const Tow& a, const PairConstraints& c) {
  std::set<Bits> seen;
  for (const auto& [va, vb] : c.vertex_pairs) {
    if (!seen.insert(bits_of(a.vertices[va])).second) {
      return ::testing::AssertionFailure() << "two vertex pairs at the bits of (" << va << ", " << vb << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

int64_t unshared(const RepairResult& rep) {
  int64_t n = 0;
  for (const PairConstraints& c : rep.constraints) n += c.unshared_a + c.unshared_b;
  return n;
}

void expect_repaired(const std::vector<Tow>& tows, const Outcome& r) {
  ASSERT_EQ(r.rep.tows.size(), tows.size());
  EXPECT_EQ(r.rep.failed_tows(), 0);
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowRepair& tr = r.rep.tows[t];
    EXPECT_NE(tr.status, TowRepairStatus::kFailed) << tows[t].name << ": " << tr.message;
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], tr.mesh, tr.parent_triangle)) << tows[t].name;
    const TowValidation v = validate_tow(tr.mesh);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward && v.usable) << tows[t].name;
  }
  ASSERT_EQ(r.rep.constraints.size(), r.rep.constraint_pair.size());
  for (size_t k = 0; k < r.rep.constraints.size(); ++k) {
    const PairCurves& pc = r.det.pairs[r.rep.constraint_pair[k]];
    const PairConstraints& c = r.rep.constraints[k];
    const Tow& a = r.rep.tows[pc.tow_a].mesh;
    const Tow& b = r.rep.tows[pc.tow_b].mesh;
    EXPECT_TRUE(test::constraints_valid(pc, a, b, c)) << a.name << ", " << b.name;
    EXPECT_TRUE(coinciding_points_merged(a, c)) << a.name << ", " << b.name;
  }
}


// How many of the pair's curve points have the bits of a vertex of their
// simplex (an edge's end, a triangle's corner) on either tow while the
// symbolic simplex is an edge or a triangle, or share their bits with
// another point of the pair.
int64_t coinciding_points(const std::vector<Tow>& tows, const PairCurves& pc) {
  int64_t n = 0;
  std::map<Bits, int> seen;
  for (const Vec3& p : pc.positions) ++seen[bits_of(p)];
  for (size_t i = 0; i < pc.points.size(); ++i) {
    bool hit = seen[bits_of(pc.positions[i])] > 1;
    for (int side = 0; side < 2 && !hit; ++side) {
      const Simplex& s = side ? pc.points[i].on_b : pc.points[i].on_a;
      const Tow& t = tows[side ? pc.tow_b : pc.tow_a];
      if (s.dim == 1) hit = t.vertices[s.a] == pc.positions[i] || t.vertices[s.b] == pc.positions[i];
      for (int c = 0; c < 3 && s.dim == 2 && !hit; ++c) hit = t.vertices[t.triangles[s.a][c]] == pc.positions[i];
    }
    n += hit;
  }
  return n;
}

// The smallest case: one weft and its exact translate by the period (a
// float-exact offset), so their end sections coincide to within rounding.
TEST(PeriodicRepair, TowAndItsTranslateByThePeriod) {
  WeaveParams p;
  p.weave = WeaveKind::kPlain;
  p.warp_count = 2;
  p.weft_count = 2;
  const Tow weft = generate_tow(p, 3);
  ASSERT_EQ(weft.name, "weft_1");
  Tow copy = weft;
  copy.name = "weft_1@0,-1";
  const Vec3 shift(0, -2.0 * p.spacing, 0);
  for (Vec3& v : copy.vertices) v += shift;
  const std::vector<Tow> tows = {weft, copy};
  const Outcome r1 = run(tows, 1);
  const Outcome r = run(tows, 2);
  ASSERT_EQ(r.det.pairs.size(), 1u);
  ASSERT_EQ(r.det.intersecting_pairs(), 1);
  EXPECT_GT(coinciding_points(tows, r.det.pairs[0]), 0);
  expect_repaired(tows, r);
  ASSERT_EQ(r.rep.constraints.size(), 1u);
  EXPECT_EQ(unshared(r.rep), 0);
  EXPECT_TRUE(test_compare::equal(r1.rep, r.rep));
}

TEST(PeriodicRepair, PlainWeave2x2WithCopiesRepairsEveryTow) {
  const Rve rve = plain_with_copies(2);
  ASSERT_EQ(rve.tows.size(), 36u);
  const Outcome r1 = run(rve.tows, 1);
  const Outcome r2 = run(rve.tows, 2);
  ASSERT_GT(r2.det.intersecting_pairs(), 0);
  expect_repaired(rve.tows, r2);
  // Every pair with a curve is constrained (its two tows were repaired).
  EXPECT_EQ(static_cast<int64_t>(r2.rep.constraints.size()), r2.det.intersecting_pairs());
  std::printf("2x2 with copies: %lld intersecting pairs, %lld unshared chain vertices\n",
              static_cast<long long>(r2.det.intersecting_pairs()), static_cast<long long>(unshared(r2.rep)));
  EXPECT_TRUE(test_compare::equal(r1.rep, r2.rep));
}

TEST(PeriodicRepair, PlainWeave4x4WithCopiesRepairsEveryTow) {
  const Rve rve = plain_with_copies(4);
  ASSERT_EQ(rve.tows.size(), 72u);
  const Outcome r = run(rve.tows, 2);
  expect_repaired(rve.tows, r);
  EXPECT_EQ(static_cast<int64_t>(r.rep.constraints.size()), r.det.intersecting_pairs());
  std::printf("4x4 with copies: %lld intersecting pairs, %lld unshared chain vertices\n",
              static_cast<long long>(r.det.intersecting_pairs()), static_cast<long long>(unshared(r.rep)));
}

}  // namespace
}  // namespace rve::parallel
