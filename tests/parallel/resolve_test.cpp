// `priority` overlap resolution (core/resolve.h) on conforming input built by
// detect() + repair() (default options: no quality stage): two overlapping
// boxes (exact overlap), two spheres (the polyhedral lens against CGAL's
// corefine_and_compute_intersection of the same polyhedra), a cube pushed into
// a cube (either tow winning), three tows with disjoint overlaps resolved one
// pair after another, and three tows sharing a region (where the sequence
// stops with a clear failure).
// After each resolution: the new tow is closed, manifold and outward; CGAL
// finds no volume shared by the winner and the new loser; the loser lost
// exactly the overlap.
#include "core/resolve.h"

#include "cgal_boolean.h"
#include "core/validate.h"
#include "parallel/repair.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>
#include <vector>

namespace rve {
namespace {

struct Conforming {
  parallel::DetectResult det;
  parallel::RepairResult rep;
  const Tow& mesh(int32_t t) const { return rep.tows[t].mesh; }
  const PairConstraints* constraints(int32_t a, int32_t b) const {
    for (const PairConstraints& c : rep.constraints) {
      if (c.tow_a == a && c.tow_b == b) return &c;
    }
    return nullptr;
  }
};

Conforming conform(const std::vector<Tow>& tows) {
  Conforming r;
  r.det = parallel::detect(tows);
  r.rep = parallel::repair(tows, r.det);
  return r;
}

double volume(const Tow& t) { return validate_tow(t).volume; }

// The new loser is valid; the winner and it share no volume (CGAL, to 1e-9 of
// the winner's volume); its volume is the old one minus the overlap that CGAL
// measures on the conforming pair, to 1e-9 relative.
void expect_resolved(const Tow& winner, const Tow& loser, const PriorityResult& r) {
  ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
  EXPECT_TRUE(r.message.empty());
  const TowValidation v = validate_tow(r.mesh);
  EXPECT_TRUE(v.usable) << (v.reasons.empty() ? "" : v.reasons[0]);
  EXPECT_TRUE(v.closed);
  EXPECT_TRUE(v.manifold);
  EXPECT_TRUE(v.consistently_oriented);
  EXPECT_TRUE(v.outward);
  EXPECT_EQ(r.mesh.name, loser.name);
  EXPECT_DOUBLE_EQ(r.volume_before, volume(loser));
  EXPECT_DOUBLE_EQ(r.volume_after, v.volume);

  const test::CgalBoolean before = test::cgal_intersection_volume(winner, loser);
  ASSERT_TRUE(before.ok()) << before.error;
  EXPECT_GT(before.volume, 0);
  EXPECT_NEAR(r.overlap_volume, before.volume, 1e-9 * before.volume);
  EXPECT_NEAR(r.volume_after, r.volume_before - before.volume, 1e-9 * r.volume_before);
  const test::CgalBoolean after = test::cgal_intersection_volume(winner, r.mesh);
  ASSERT_TRUE(after.ok()) << after.error;
  EXPECT_NEAR(after.volume, 0.0, 1e-9 * volume(winner));

  // Sources and the interface: every vertex and triangle traced back, the
  // interface pairs bitwise equal.
  ASSERT_EQ(r.source_vertex.size(), r.mesh.vertices.size());
  ASSERT_EQ(r.source_triangle.size(), r.mesh.triangles.size());
  for (size_t i = 0; i < r.source_vertex.size(); ++i) {
    const int32_t s = r.source_vertex[i];
    const Vec3& p = s >= 0 ? loser.vertices[s] : winner.vertices[-1 - s];
    EXPECT_EQ(std::memcmp(p.data(), r.mesh.vertices[i].data(), 24), 0) << "vertex " << i;
  }
  int64_t borrowed = 0;
  for (int32_t s : r.source_triangle) borrowed += s < 0;
  EXPECT_EQ(borrowed, r.borrowed_triangles);
  EXPECT_GT(r.borrowed_triangles, 0);
  EXPECT_EQ(static_cast<int64_t>(loser.triangles.size()) - r.removed_triangles + r.borrowed_triangles,
            static_cast<int64_t>(r.mesh.triangles.size()));
  EXPECT_FALSE(r.interface_pairs.empty());
  for (const auto& p : r.interface_pairs) {
    EXPECT_EQ(std::memcmp(winner.vertices[p[0]].data(), r.mesh.vertices[p[1]].data(), 24), 0);
  }
}

TEST(ResolvePriority, OverlappingBoxes) {
  const Vec3 lo(0.3, 0.4, 0.5), hi(1.3, 1.4, 1.5);
  const std::vector<Tow> tows = {test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "a"),
                                 test::make_box(lo, hi, "b")};
  const Conforming cf = conform(tows);
  const PairConstraints* c = cf.constraints(0, 1);
  ASSERT_NE(c, nullptr);
  const double exact = 0.7 * 0.6 * 0.5;
  for (int winner = 0; winner < 2; ++winner) {
    SCOPED_TRACE("winner " + std::to_string(winner));
    const PriorityResult r = resolve_priority(cf.mesh(0), cf.mesh(1), *c, winner);
    EXPECT_EQ(r.winner, winner);
    EXPECT_EQ(r.loser, 1 - winner);
    // One curve: two patches on each tow, one inside the other tow.
    EXPECT_EQ(r.patches_winner, 2);
    EXPECT_EQ(r.patches_loser, 2);
    EXPECT_EQ(r.inside_winner, 1);
    EXPECT_EQ(r.inside_loser, 1);
    EXPECT_NEAR(r.volume_before, 1.0, 1e-12);
    EXPECT_NEAR(r.overlap_volume, exact, 1e-12);
    EXPECT_NEAR(r.volume_after, 1.0 - exact, 1e-12);
    expect_resolved(cf.mesh(winner), cf.mesh(1 - winner), r);
  }
}

TEST(ResolvePriority, TwoSpheresLens) {
  const double R = 1.0;
  const Vec3 d(1.1, 0.13, 0.07);
  const std::vector<Tow> tows = {test::make_sphere(Vec3(0, 0, 0), R, 14, 20, "a"),
                                 test::make_sphere(d, R, 12, 18, "b")};
  const Conforming cf = conform(tows);
  const PairConstraints* c = cf.constraints(0, 1);
  ASSERT_NE(c, nullptr);
  ASSERT_EQ(c->num_curves(), 1u);
  const PriorityResult r = resolve_priority(cf.mesh(0), cf.mesh(1), *c, 0);
  EXPECT_EQ(r.patches_winner, 2);
  EXPECT_EQ(r.patches_loser, 2);
  expect_resolved(cf.mesh(0), cf.mesh(1), r);
  // The polyhedral lens is close to the smooth one: pi (4R + d)(2R - d)^2 / 12.
  const double dn = d.norm();
  const double smooth = std::numbers::pi * (4 * R + dn) * (2 * R - dn) * (2 * R - dn) / 12;
  // (the inscribed polyhedra hold ~6 % less here).
  EXPECT_NEAR(r.overlap_volume, smooth, 0.1 * smooth);
  EXPECT_LT(r.overlap_volume, smooth);
  // CGAL on the input polyhedra (not the repaired ones) gives the same lens.
  const test::CgalBoolean in = test::cgal_intersection_volume(tows[0], tows[1]);
  ASSERT_TRUE(in.ok()) << in.error;
  EXPECT_NEAR(r.overlap_volume, in.volume, 1e-9 * in.volume);
}

TEST(ResolvePriority, CubePushedIntoCube) {
  // b's bottom pushed 0.2 deep into a's top face: the curve is a square on
  // a's top face; b's bottom face is wholly inside a.
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 test::make_box(Vec3(0.25, 0.3, 0.8), Vec3(0.75, 0.7, 1.8), "b")};
  const Conforming cf = conform(tows);
  const PairConstraints* c = cf.constraints(0, 1);
  ASSERT_NE(c, nullptr);
  const double exact = 0.5 * 0.4 * 0.2;
  for (int winner = 0; winner < 2; ++winner) {
    SCOPED_TRACE("winner " + std::to_string(winner));
    const PriorityResult r = resolve_priority(cf.mesh(0), cf.mesh(1), *c, winner);
    EXPECT_NEAR(r.overlap_volume, exact, 1e-12);
    EXPECT_NEAR(r.volume_before, winner == 0 ? 0.5 * 0.4 * 1.0 : 1.0, 1e-12);
    expect_resolved(cf.mesh(winner), cf.mesh(1 - winner), r);
  }
}

TEST(ResolvePriority, ThreeTowsDisjointOverlapsInOrder) {
  // a > b > c; a overlaps b, b overlaps c, a and c apart: b -= a, then
  // c -= (new b) through remapped constraints.
  const std::vector<Tow> tows = {test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "a"),
                                 test::make_box(Vec3(0.8, 0.1, 0.15), Vec3(2.2, 0.9, 0.85), "b"),
                                 test::make_box(Vec3(2.0, 0.2, 0.3), Vec3(3.0, 1.2, 1.3), "c")};
  const Conforming cf = conform(tows);
  const PairConstraints* ab = cf.constraints(0, 1);
  const PairConstraints* bc = cf.constraints(1, 2);
  ASSERT_NE(ab, nullptr);
  ASSERT_NE(bc, nullptr);
  EXPECT_EQ(cf.constraints(0, 2), nullptr);
  const PriorityResult r1 = resolve_priority(cf.mesh(0), cf.mesh(1), *ab, 0);
  expect_resolved(cf.mesh(0), cf.mesh(1), r1);
  EXPECT_NEAR(r1.overlap_volume, 0.2 * 0.8 * 0.7, 1e-12);
  PairConstraints bc2 = *bc;
  std::string why;
  ASSERT_TRUE(remap_constraints(bc2, 0, r1.source_vertex, &why)) << why;
  const PriorityResult r2 = resolve_priority(r1.mesh, cf.mesh(2), bc2, 0);
  expect_resolved(r1.mesh, cf.mesh(2), r2);
  EXPECT_NEAR(r2.overlap_volume, 0.2 * 0.7 * 0.55, 1e-12);
  // a and the new c still apart, a and the new b touch without overlap.
  const test::CgalBoolean ac = test::cgal_intersection_volume(cf.mesh(0), r2.mesh);
  ASSERT_TRUE(ac.ok()) << ac.error;
  EXPECT_EQ(ac.volume, 0.0);
}

TEST(ResolvePriority, ThreeTowsSharingARegionFailClearly) {
  // a > b > c around one corner of a, with a region inside all three. Repair
  // shares the triple points, so b -= a and c -= a resolve; but part of the
  // curve of (b, c) lies inside a, so its chain on b lost vertices with b's
  // inside patch: the constraints of (b, c) no longer fit the new b.
  const std::vector<Tow> tows = {test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "a"),
                                 test::make_box(Vec3(0.6, 0.55, 0.5), Vec3(1.6, 1.5, 1.45), "b"),
                                 test::make_box(Vec3(0.7, 0.3, 0.65), Vec3(1.7, 1.25, 1.6), "c")};
  const Conforming cf = conform(tows);
  const PairConstraints* ab = cf.constraints(0, 1);
  const PairConstraints* ac = cf.constraints(0, 2);
  const PairConstraints* bc = cf.constraints(1, 2);
  ASSERT_NE(ab, nullptr);
  ASSERT_NE(ac, nullptr);
  ASSERT_NE(bc, nullptr);
  const PriorityResult rb = resolve_priority(cf.mesh(0), cf.mesh(1), *ab, 0);
  expect_resolved(cf.mesh(0), cf.mesh(1), rb);
  EXPECT_NEAR(rb.overlap_volume, 0.4 * 0.45 * 0.5, 1e-12);
  const PriorityResult rc = resolve_priority(cf.mesh(0), cf.mesh(2), *ac, 0);
  expect_resolved(cf.mesh(0), cf.mesh(2), rc);
  EXPECT_NEAR(rc.overlap_volume, 0.3 * 0.7 * 0.35, 1e-12);
  PairConstraints bc2 = *bc;
  std::string why;
  EXPECT_FALSE(remap_constraints(bc2, 0, rb.source_vertex, &why));
  EXPECT_NE(why.find("pair (1, 2)"), std::string::npos) << why;
  EXPECT_NE(why.find("three tows"), std::string::npos) << why;
  EXPECT_EQ(bc2.chain_a, bc->chain_a);
}

}  // namespace
}  // namespace rve
