// repair() on constructed cases: offset cubes, a bar through a cube, a tow
// crossed by three others with curves of two pairs crossing on one triangle,
// a self-intersecting tow, a contact pair, and an embed failure. Every output
// is checked against the invariants of tests/common/repair_checks.h, and the
// result is the same, byte for byte, at 1 and 2 threads.
//
// The TexGen sets (which need the mesh reader) are in
// tests/drivers/repair_cli_test.cpp.
#include "parallel/repair.h"

#include "core/error.h"

#include "repair_checks.h"
#include "result_compare.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

struct Outcome {
  DetectResult det;
  RepairResult rep;
};

Outcome run(const std::vector<Tow>& tows, int threads = 2) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  Outcome r;
  r.det = detect(tows);
  r.rep = repair(tows, r.det);
  return r;
}

const PairConstraints* find_constraints(const RepairResult& rep, int32_t a, int32_t b) {
  for (const PairConstraints& c : rep.constraints) {
    if (c.tow_a == a && c.tow_b == b) return &c;
  }
  return nullptr;
}

// Every invariant on every output tow and every constraint pair.
void expect_valid(const std::vector<Tow>& tows, const Outcome& r) {
  ASSERT_EQ(r.rep.tows.size(), tows.size());
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowRepair& tr = r.rep.tows[t];
    EXPECT_NE(tr.status, TowRepairStatus::kFailed) << "tow " << t << ": " << tr.message;
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], tr.mesh, tr.parent_triangle)) << "tow " << t;
    EXPECT_EQ(tr.mesh.name, tows[t].name);
    if (tr.status != TowRepairStatus::kRepaired) {
      EXPECT_EQ(tr.mesh.vertices.size(), tows[t].vertices.size());
      EXPECT_EQ(tr.mesh.triangles, tows[t].triangles);
    } else {
      EXPECT_EQ(static_cast<int64_t>(tr.mesh.vertices.size() - tows[t].vertices.size()), tr.inserted_vertices);
    }
  }
  ASSERT_EQ(r.rep.constraints.size(), r.rep.constraint_pair.size());
  for (size_t k = 0; k < r.rep.constraints.size(); ++k) {
    const PairCurves& pc = r.det.pairs[r.rep.constraint_pair[k]];
    const PairConstraints& c = r.rep.constraints[k];
    EXPECT_TRUE(test::constraints_valid(pc, r.rep.tows[pc.tow_a].mesh, r.rep.tows[pc.tow_b].mesh, c))
        << "pair " << pc.tow_a << ", " << pc.tow_b;
  }
}

TEST(Repair, OffsetCubes) {
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 test::make_cube(Vec3(0.31, 0.42, 0.55), 1.0, "b")};
  const Outcome r = run(tows);
  ASSERT_EQ(r.det.intersecting_pairs(), 1);
  expect_valid(tows, r);
  EXPECT_EQ(r.rep.tows[0].status, TowRepairStatus::kRepaired);
  EXPECT_EQ(r.rep.tows[1].status, TowRepairStatus::kRepaired);
  ASSERT_EQ(r.rep.constraints.size(), 1u);
  const PairConstraints& c = r.rep.constraints[0];
  EXPECT_EQ(c.num_curves(), 1u);
  EXPECT_EQ(c.chain_closed[0], 1);
  // No other pair crosses these curves: every chain vertex is shared, so the
  // two chains are the same list of coordinates.
  EXPECT_EQ(c.unshared_a, 0);
  EXPECT_EQ(c.unshared_b, 0);
  ASSERT_EQ(c.chain_a.size(), c.chain_b.size());
  for (size_t i = 0; i < c.chain_a.size(); ++i) {
    EXPECT_EQ(r.rep.tows[0].mesh.vertices[c.chain_a[i]], r.rep.tows[1].mesh.vertices[c.chain_b[i]]);
  }
  // Each input point not at a vertex becomes one new vertex on each side.
  const PairCurves& pc = r.det.pairs[0];
  int64_t new_a = 0, new_b = 0;
  for (const SymPoint& p : pc.points) new_a += p.on_a.dim != 0, new_b += p.on_b.dim != 0;
  EXPECT_EQ(r.rep.tows[0].inserted_vertices, new_a);
  EXPECT_EQ(r.rep.tows[1].inserted_vertices, new_b);
  EXPECT_GT(r.rep.min_angle_deg(), 0.0);
}

TEST(Repair, BarThroughCube) {
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "cube"),
                                 test::make_box(Vec3(-0.5, 0.31, 0.27), Vec3(1.5, 0.62, 0.71), "bar")};
  const Outcome r = run(tows);
  ASSERT_EQ(r.det.intersecting_pairs(), 1);
  expect_valid(tows, r);
  ASSERT_EQ(r.rep.constraints.size(), 1u);
  const PairConstraints& c = r.rep.constraints[0];
  EXPECT_EQ(c.num_curves(), 2u);  // one loop around the bar at each face it passes
  EXPECT_EQ(std::count(c.chain_closed.begin(), c.chain_closed.end(), 1), 2);
  EXPECT_EQ(c.unshared_a + c.unshared_b, 0);
}

// Tow 0 (a cube) is crossed by tows 1, 2 (two boxes through its top face that
// also cross each other) and 3 (a box through its side); tow 4 is far away.
// On the top face the square curves of (0,1) and (0,2) cross twice, inside
// triangles, where the (1,2) curve meets them too: two triple points
// (core/triple_points.h), each one vertex shared by tows 0, 1 and 2, so no
// tow computes a crossing vertex of its own.
std::vector<Tow> three_crossing() {
  return {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
          test::make_box(Vec3(0.21, 0.17, 0.8), Vec3(0.63, 0.58, 1.3), "b"),
          test::make_box(Vec3(0.41, 0.29, 0.85), Vec3(0.83, 0.71, 1.25), "c"),
          test::make_box(Vec3(-0.3, 0.4, 0.27), Vec3(0.35, 0.6, 0.52), "d"),
          test::make_cube(Vec3(5, 5, 5), 1.0, "far")};
}

TEST(Repair, TowCrossedByThreeCurvesCrossingOnOneTriangle) {
  const std::vector<Tow> tows = three_crossing();
  const Outcome r = run(tows);
  ASSERT_EQ(r.det.intersecting_pairs(), 4);  // (0,1) (0,2) (0,3) (1,2)
  expect_valid(tows, r);
  EXPECT_EQ(r.rep.tows[4].status, TowRepairStatus::kUntouched);
  for (int t = 0; t < 4; ++t) EXPECT_EQ(r.rep.tows[t].crossing_vertices, 0) << "tow " << t;
  ASSERT_EQ(r.rep.constraints.size(), 4u);
  const PairConstraints* c01 = find_constraints(r.rep, 0, 1);
  const PairConstraints* c02 = find_constraints(r.rep, 0, 2);
  const PairConstraints* c03 = find_constraints(r.rep, 0, 3);
  const PairConstraints* c12 = find_constraints(r.rep, 1, 2);
  ASSERT_TRUE(c01 && c02 && c03 && c12);
  // Both triple points are vertex pairs of (0,1), (0,2) and (1,2), beyond
  // their curve points; every chain vertex is shared.
  for (const PairConstraints* c : {c01, c02, c12}) {
    const PairCurves* pc = nullptr;
    for (const PairCurves& p : r.det.pairs) {
      if (p.tow_a == c->tow_a && p.tow_b == c->tow_b) pc = &p;
    }
    ASSERT_NE(pc, nullptr);
    EXPECT_EQ(c->vertex_pairs.size(), pc->points.size() + 2);
    EXPECT_EQ(c->unshared_a + c->unshared_b, 0);
  }
  EXPECT_EQ(c03->unshared_a + c03->unshared_b, 0);
  EXPECT_EQ(c03->vertex_pairs.size(), r.det.pairs[r.rep.constraint_pair[c03 - r.rep.constraints.data()]].points.size());
}

TEST(Repair, SameBytesAtOneAndTwoThreads) {
  const std::vector<Tow> tows = three_crossing();
  const Outcome r1 = run(tows, 1);
  const Outcome r2 = run(tows, 2);
  EXPECT_TRUE(test_compare::equal(r1.rep, r2.rep));
}

// A tow that intersects itself (two overlapping cubes in one tow) is refused:
// copied unchanged, its pairs skipped with the reason; the others repaired.
TEST(Repair, SelfIntersectingTowRefused) {
  Tow twin = test::make_cube(Vec3(0, 0, 0), 1.0, "twin");
  const Tow second = test::make_cube(Vec3(0.37, 0.29, 0.43), 1.0);
  const int32_t off = static_cast<int32_t>(twin.vertices.size());
  twin.vertices.insert(twin.vertices.end(), second.vertices.begin(), second.vertices.end());
  for (Tri f : second.triangles) twin.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  const std::vector<Tow> tows = {twin, test::make_box(Vec3(-0.5, 0.11, 0.13), Vec3(0.5, 0.23, 0.19), "bar"),
                                 test::make_cube(Vec3(3, 0.1, 0.2), 1.0, "x"),
                                 test::make_box(Vec3(3.5, 0.31, 0.27), Vec3(4.7, 0.62, 0.71), "y")};
  const Outcome r = run(tows);
  ASSERT_EQ(r.det.self_intersections.size(), 1u);
  EXPECT_EQ(r.rep.tows[0].status, TowRepairStatus::kRefused);
  EXPECT_EQ(r.rep.tows[1].status, TowRepairStatus::kUntouched);
  EXPECT_EQ(r.rep.tows[2].status, TowRepairStatus::kRepaired);
  EXPECT_EQ(r.rep.tows[3].status, TowRepairStatus::kRepaired);
  ASSERT_EQ(r.rep.skipped_pairs.size(), 1u);
  EXPECT_EQ(r.det.pairs[r.rep.skipped_pairs[0].pair].tow_a, 0);
  EXPECT_NE(r.rep.skipped_pairs[0].reason.find("intersects itself"), std::string::npos);
  EXPECT_EQ(r.rep.tows[0].mesh.triangles, twin.triangles);
  ASSERT_EQ(r.rep.constraints.size(), 1u);
  EXPECT_EQ(r.rep.constraints[0].tow_a, 2);
  for (size_t t = 1; t < tows.size(); ++t) {
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], r.rep.tows[t].mesh, r.rep.tows[t].parent_triangle));
  }
}

// Two cubes sharing part of a face touch only: the pair is skipped as contact.
TEST(Repair, ContactPairSkipped) {
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 test::make_cube(Vec3(1, 0.3, 0.2), 1.0, "b")};
  const Outcome r = run(tows);
  ASSERT_EQ(r.det.contact_pairs(), 1);
  EXPECT_EQ(r.rep.contact_pairs, 1);
  ASSERT_EQ(r.rep.skipped_pairs.size(), 1u);
  EXPECT_TRUE(r.rep.constraints.empty());
  EXPECT_EQ(r.rep.tows[0].status, TowRepairStatus::kUntouched);
  EXPECT_EQ(r.rep.tows[1].status, TowRepairStatus::kUntouched);
}

// An embedding that fails (here: a curve point on a triangle the tow does not
// have) marks that tow failed with embed_curves' message, outputs it
// unchanged, skips its pairs, and repairs the other tows.
TEST(Repair, EmbedFailureReportedOthersRepaired) {
  std::vector<Tow> tows = three_crossing();
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
  DetectResult det = detect(tows);
  int32_t k03 = -1;
  for (size_t k = 0; k < det.pairs.size(); ++k) {
    if (det.pairs[k].tow_a == 0 && det.pairs[k].tow_b == 3) k03 = static_cast<int32_t>(k);
  }
  ASSERT_GE(k03, 0);
  // Break tow 3's side of one point of pair (0,3).
  det.pairs[k03].points[0].on_b = Simplex::face(1000);
  const RepairResult rep = repair(tows, det);
  EXPECT_EQ(rep.tows[3].status, TowRepairStatus::kFailed);
  EXPECT_FALSE(rep.tows[3].message.empty());
  EXPECT_EQ(rep.tows[3].mesh.triangles, tows[3].triangles);
  EXPECT_EQ(rep.failed_tows(), 1);
  ASSERT_EQ(rep.skipped_pairs.size(), 1u);
  EXPECT_EQ(rep.skipped_pairs[0].pair, k03);
  EXPECT_EQ(rep.constraints.size(), 3u);
  EXPECT_EQ(find_constraints(rep, 0, 3), nullptr);
  EXPECT_EQ(rep.tows[0].status, TowRepairStatus::kRepaired);
}

// The --quality modes switch exactly their remedies on (one mapping for the
// CLI, the batch jobs and bench_repair) and leave the other options alone.
TEST(Repair, QualityModesSetTheirRemedies) {
  struct Want {
    const char* mode;
    bool improve, coarsen, snap, rest;  // rest: refine, flip and smooth
  };
  for (const Want& w : {Want{"none", false, false, false, false}, Want{"coarsen", true, true, false, false},
                        Want{"snap", true, true, true, false}, Want{"improve", true, true, false, true},
                        Want{"all", true, true, true, true}}) {
    RepairOptions o;
    o.quality.improve.snap_tolerance = 0.25;
    set_quality_mode(w.mode, o);
    const ImproveOptions& im = o.quality.improve;
    EXPECT_EQ(o.improve, w.improve) << w.mode;
    EXPECT_EQ(im.coarsen, w.coarsen) << w.mode;
    EXPECT_EQ(im.snap, w.snap) << w.mode;
    EXPECT_EQ(im.refine, w.rest) << w.mode;
    EXPECT_EQ(im.flip, w.rest) << w.mode;
    EXPECT_EQ(im.smooth, w.rest) << w.mode;
    EXPECT_EQ(im.snap_tolerance, 0.25) << w.mode;
  }
  EXPECT_EQ(kQualityModes.size(), 5u);
  RepairOptions o;
  EXPECT_THROW(set_quality_mode("best", o), Error);
  EXPECT_THROW(set_quality_mode("", o), Error);
}
// The TexGen plain weave turned by random rotations (double coordinates):
// its once coplanar or axis-parallel faces meet at grazing angles, where the
// double construction of a curve point (an edge through a plane, or two
// nearly parallel edges) put some 1e-4 outside their triangle, and three
// points at one 2D place left the third on the first; 8 of 20 rotations
// failed a tow's embedding (2026-12-24, geometry fuzz). Now such points are
// constructed in quad precision and every point of a group is moved apart:
// every tow repairs under each of these ten rotations (the first ten seeds
// of the fuzz's failures), conforming as always. The same turned and moved
// by 1e3 and 1e6 (double steps of 1.1e-13 and 1.2e-10 there): a curve passing
// within rounding of a corner put its two points on the corner's edges at
// one 2D place, not the corner's, and one or two tows failed. Now such points
// snap to the corner (build_curves: within rounding also by the coordinates'
// magnitude), and a triangle whose 2D placement still fails is retried
// relative to its corner (0.4.12); each alone leaves failures or two
// vertices at one curve point (both checked).
TEST(Repair, RandomlyRotatedTexGenPlainWeaveRepairsEveryTow) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> base = test::read_texgen_stl("plain_weave_2x2");
  ASSERT_EQ(base.size(), 4u);
  const std::array<double, 4> quats[] = {
      {0.07449520394891201, -0.20598548088715687, -0.16276489009038167, -0.9620436771821552},
      {-0.49397787494037915, -0.8157855169621357, -0.1529870789894313, 0.258988036492981},
      {0.32040385782981945, 0.5404863280404446, -0.7768230146796324, -0.04197500390915061},
      {-0.4077112819744429, 0.12332846497818092, -0.8411555163753681, 0.3331951343404791},
      {-0.7084464626932998, -0.4655336195178206, -0.501992085502955, 0.17142346597937513},
      {0.017995102771955096, 0.7156132333662547, 0.6445509809996788, -0.2685663966315829},
      {-0.004635891856002778, 0.710409192114262, 0.5035937573026994, 0.49162039814475866},
      {0.4928923424945689, -0.8305902710039557, 0.2585031894236869, 0.018789398116315335},
      {0.19692412025581194, -0.27732078544187355, -0.4455059552509161, -0.828153679373186},
      {-0.7812596404807988, -0.5113569970611642, 0.21509116049340132, -0.2861523866578842},
  };
  for (const auto& q : quats) {
   for (const double offset : {0.0, 1e3, 1e6}) {
    std::vector<Tow> tows = base;
    for (Tow& t : tows) {
      test::rotate(t, q);
      for (Vec3& p : t.vertices) p += Vec3(offset, -2 * offset, 0.5 * offset);
    }
    const std::string where = "rotation " + std::to_string(q[0]) + ", offset " + std::to_string(offset);
    Outcome r;
    r.det = detect(tows);
    EXPECT_EQ(r.det.intersecting_pairs(), 6) << where;
    r.rep = repair(tows, r.det);
    EXPECT_EQ(r.rep.failed_tows(), 0) << where;
    for (size_t t = 0; t < tows.size(); ++t) {
      EXPECT_EQ(r.rep.tows[t].status, TowRepairStatus::kRepaired) << where << " tow " << t << ": " << r.rep.tows[t].message;
    }
    SCOPED_TRACE(where);
    expect_valid(tows, r);
   }
  }
}

// The clipped TexGen twill (coplanar cut faces, zero-area triangles) moved far
// from the origin in double precision: a double step there (1.2e-10 at 1e6)
// is above the relative area under which a sub-triangle's sign is taken for
// rounding (2^-40 of its parent's), and tow 3 failed its embedding ("a
// sub-triangle's normal disagrees with its parent's"). The allowance now also
// covers the points' rounding at the corners' magnitude: every tow repairs,
// with the crossing pairs and the curve length of the unmoved twill.
TEST(Repair, ClippedTwillFarFromTheOriginRepairsEveryTow) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  std::vector<Tow> tows = test::read_texgen_stl("twill_2_2_4x4/clipped");
  ASSERT_EQ(tows.size(), 8u);
  const DetectResult near = detect(tows);
  for (Tow& t : tows) {
    for (Vec3& p : t.vertices) p += Vec3(1e6, -2e6, 3e5);
  }
  Outcome r;
  r.det = detect(tows);
  EXPECT_EQ(r.det.intersecting_pairs(), near.intersecting_pairs());
  EXPECT_NEAR(r.det.curve_length(), near.curve_length(), 1e-9 * near.curve_length());
  r.rep = repair(tows, r.det);
  EXPECT_EQ(r.rep.failed_tows(), 0);
  for (size_t t = 0; t < tows.size(); ++t) {
    EXPECT_EQ(r.rep.tows[t].status, TowRepairStatus::kRepaired) << "tow " << t << ": " << r.rep.tows[t].message;
  }
  expect_valid(tows, r);
}

// The embedding's fast path for chains (core/embed_cdt.cpp) against CGAL's
// constrained triangulation for every crossed triangle (EmbedOptions::cdt_only)
// on real input: the TexGen plain weave raw, clipped (coplanar cut faces,
// zero-area triangles) and turned far from the origin, and the clipped twill.
// Every field of the two repairs is the same.
TEST(Repair, FastPathForChainsGivesCgalsMeshes) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  std::vector<Tow> turned = test::read_texgen_stl("plain_weave_2x2");
  for (Tow& t : turned) {
    test::rotate(t, {0.32040385782981945, 0.5404863280404446, -0.7768230146796324, -0.04197500390915061});
    for (Vec3& p : t.vertices) p += Vec3(1e3, -2e3, 5e2);
  }
  const std::pair<std::string, std::vector<Tow>> sets[] = {
      {"plain", test::read_texgen_stl("plain_weave_2x2")},
      {"plain clipped", test::read_texgen_stl("plain_weave_2x2/clipped")},
      {"plain turned", turned},
      {"twill clipped", test::read_texgen_stl("twill_2_2_4x4/clipped")},
  };
  for (const auto& [name, tows] : sets) {
    const DetectResult det = detect(tows);
    const RepairResult fast = repair(tows, det);
    RepairOptions only;
    only.embed.cdt_only = true;
    const RepairResult cdt = repair(tows, det, only);
    EXPECT_GT(fast.retriangulated_triangles(), 500) << name;
    EXPECT_EQ(fast.failed_tows(), 0) << name;
    EXPECT_TRUE(test_compare::equal(fast, cdt, name));
  }
}

}  // namespace
}  // namespace rve::parallel
