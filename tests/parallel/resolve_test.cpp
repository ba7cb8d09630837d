// `priority` overlap resolution (core/resolve.h) on conforming input built by
// detect() + repair() (default options: no quality stage): two overlapping
// boxes (exact overlap), two spheres (the polyhedral lens against CGAL's
// corefine_and_compute_intersection of the same polyhedra), a cube pushed into
// a cube (either tow winning); many tows by rank: three tows with disjoint
// overlaps, three tows sharing a region (inclusion-exclusion with CGAL's
// volumes), the TexGen plain weave (parallel tows overlap too).
// split (first step, one pair) on the spheres and the TexGen twill's pairs,
// and its fallback on a coarse flat patch.
// After each resolution: the new tow is closed, manifold and outward; CGAL
// finds no volume shared by the resolved tows; the loser lost exactly the
// overlap.
#include "core/resolve.h"

#include "cgal_boolean.h"
#include "core/validate.h"
#include "parallel/detect.h"
#include "parallel/repair.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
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

// Sources and interface of a result against the input meshes: every vertex
// traced back bit for bit, every interface entry bitwise equal.
void expect_traced(const std::vector<const Tow*>& in, const PriorityResult& r) {
  ASSERT_EQ(r.source_vertex.size(), r.mesh.vertices.size());
  ASSERT_EQ(r.source_triangle.size(), r.mesh.triangles.size());
  for (size_t i = 0; i < r.source_vertex.size(); ++i) {
    const auto [t, v] = r.source_vertex[i];
    EXPECT_EQ(std::memcmp(in[t]->vertices[v].data(), r.mesh.vertices[i].data(), 24), 0) << "vertex " << i;
  }
  int64_t borrowed = 0;
  for (const auto& s : r.source_triangle) borrowed += s[0] != r.loser;
  EXPECT_EQ(borrowed, r.borrowed_triangles);
  EXPECT_EQ(static_cast<int64_t>(in[r.loser]->triangles.size()) - r.removed_triangles + r.borrowed_triangles,
            static_cast<int64_t>(r.mesh.triangles.size()));
  for (const auto& x : r.interface) {
    EXPECT_NE(x[0], r.loser);
    EXPECT_EQ(std::memcmp(in[x[0]]->vertices[x[1]].data(), r.mesh.vertices[x[2]].data(), 24), 0);
  }
}

void expect_valid_tow(const Tow& t) {
  const TowValidation v = validate_tow(t);
  EXPECT_TRUE(v.usable) << (v.reasons.empty() ? "" : v.reasons[0]);
  EXPECT_TRUE(v.closed);
  EXPECT_TRUE(v.manifold);
  EXPECT_TRUE(v.consistently_oriented);
  EXPECT_TRUE(v.outward);
}

// One pair: the new loser is valid; the winner and it share no volume (CGAL,
// to 1e-9 of the winner's volume); its volume is the old one minus the
// overlap that CGAL measures on the conforming pair, to 1e-9 relative.
void expect_resolved(const Tow& winner, const Tow& loser, int32_t w, const PriorityResult& r) {
  ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
  EXPECT_TRUE(r.message.empty());
  EXPECT_EQ(r.winners, std::vector<int32_t>{w});
  expect_valid_tow(r.mesh);
  EXPECT_EQ(r.mesh.name, loser.name);
  EXPECT_DOUBLE_EQ(r.volume_before, volume(loser));
  EXPECT_DOUBLE_EQ(r.volume_after, volume(r.mesh));
  const test::CgalBoolean before = test::cgal_intersection_volume(winner, loser);
  ASSERT_TRUE(before.ok()) << before.error;
  EXPECT_GT(before.volume, 0);
  EXPECT_NEAR(r.overlap_volume, before.volume, 1e-9 * before.volume);
  EXPECT_NEAR(r.volume_after, r.volume_before - before.volume, 1e-9 * r.volume_before);
  const test::CgalBoolean after = test::cgal_intersection_volume(winner, r.mesh);
  ASSERT_TRUE(after.ok()) << after.error;
  EXPECT_NEAR(after.volume, 0.0, 1e-9 * volume(winner));
  std::vector<const Tow*> in(2);
  in[w] = &winner;
  in[r.loser] = &loser;
  expect_traced(in, r);
  EXPECT_GT(r.borrowed_triangles, 0);
  EXPECT_FALSE(r.interface.empty());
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
    EXPECT_EQ(r.loser, 1 - winner);
    // One curve: two patches on each tow, one inside the other tow.
    EXPECT_EQ(r.patches_winners, 2);
    EXPECT_EQ(r.patches_loser, 2);
    EXPECT_EQ(r.borrowed_patches, 1);
    EXPECT_EQ(r.inside_loser, 1);
    EXPECT_EQ(r.collapsed_triangles, 0);
    EXPECT_NEAR(r.volume_before, 1.0, 1e-12);
    EXPECT_NEAR(r.overlap_volume, exact, 1e-12);
    EXPECT_NEAR(r.volume_after, 1.0 - exact, 1e-12);
    expect_resolved(cf.mesh(winner), cf.mesh(1 - winner), winner, r);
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
  EXPECT_EQ(r.patches_winners, 2);
  EXPECT_EQ(r.patches_loser, 2);
  expect_resolved(cf.mesh(0), cf.mesh(1), 0, r);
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
    expect_resolved(cf.mesh(winner), cf.mesh(1 - winner), winner, r);
  }
}

std::vector<Tow> meshes_of(const Conforming& cf) {
  std::vector<Tow> m;
  for (const auto& t : cf.rep.tows) m.push_back(t.mesh);
  return m;
}

// Many tows by rank: every result resolved and valid, traced to the inputs;
// the resolved tows pairwise without common volume (CGAL, when `cgal`); each
// tow gave up what it shares with the tows that outrank it, by
// inclusion-exclusion over CGAL's intersection volumes of the inputs (when
// `cgal`).
void expect_all_resolved(const std::vector<Tow>& in, const std::vector<PriorityResult>& res,
                         const std::vector<int32_t>& rank, bool cgal = true) {
  ASSERT_EQ(res.size(), in.size());
  std::vector<const Tow*> ptr;
  for (const Tow& t : in) ptr.push_back(&t);
  for (size_t t = 0; t < in.size(); ++t) {
    SCOPED_TRACE("tow " + std::to_string(t));
    const PriorityResult& r = res[t];
    ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
    EXPECT_EQ(r.loser, static_cast<int32_t>(t));
    expect_valid_tow(r.mesh);
    expect_traced(ptr, r);
    EXPECT_NEAR(r.volume_after, r.volume_before - r.overlap_volume, 1e-12 * r.volume_before);
    if (!cgal) continue;
    for (size_t u = 0; u < t; ++u) {
      const test::CgalBoolean x = test::cgal_intersection_volume(res[u].mesh, r.mesh);
      ASSERT_TRUE(x.ok()) << x.error;
      EXPECT_NEAR(x.volume, 0.0, 1e-9 * std::min(r.volume_after, res[u].volume_after)) << "with tow " << u;
    }
    // vol(l ^ U W) = sum over non-empty S in W of (-1)^(|S|+1) vol(l ^ S).
    const std::vector<int32_t>& w = r.winners;
    ASSERT_LT(w.size(), 8u);
    double expected = 0;
    for (uint32_t m = 1; m < (1u << w.size()); ++m) {
      std::vector<const Tow*> set = {&in[t]};
      for (size_t i = 0; i < w.size(); ++i) {
        if (m >> i & 1) set.push_back(&in[w[i]]);
      }
      const test::CgalBoolean x = test::cgal_intersection_volume(set);
      ASSERT_TRUE(x.ok()) << x.error;
      expected += (set.size() % 2 == 0 ? 1 : -1) * x.volume;
    }
    EXPECT_NEAR(r.overlap_volume, expected, 1e-9 * r.volume_before);
  }
}

TEST(ResolvePriorityMany, ThreeTowsDisjointOverlaps) {
  // Ranks c > b > a: b gives up b ^ c, a gives up a ^ b.
  const std::vector<Tow> tows = {test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "a"),
                                 test::make_box(Vec3(0.8, 0.1, 0.15), Vec3(2.2, 0.9, 0.85), "b"),
                                 test::make_box(Vec3(2.0, 0.2, 0.3), Vec3(3.0, 1.2, 1.3), "c")};
  const Conforming cf = conform(tows);
  EXPECT_EQ(cf.constraints(0, 2), nullptr);
  const std::vector<Tow> in = meshes_of(cf);
  const std::vector<int32_t> rank = {2, 1, 0};
  const std::vector<PriorityResult> res = resolve_priority_all(in, cf.rep.constraints, rank);
  expect_all_resolved(in, res, rank);
  EXPECT_EQ(res[2].winners, std::vector<int32_t>{});
  EXPECT_EQ(res[2].mesh.vertices, in[2].vertices);  // the top rank is never changed
  EXPECT_EQ(res[1].winners, std::vector<int32_t>{2});
  EXPECT_EQ(res[0].winners, std::vector<int32_t>{1});
  EXPECT_NEAR(res[1].overlap_volume, 0.2 * 0.7 * 0.55, 1e-12);
  EXPECT_NEAR(res[0].overlap_volume, 0.2 * 0.8 * 0.7, 1e-12);
}

TEST(ResolvePriorityMany, ThreeTowsSharingARegion) {
  // a > b > c around one corner of a, with a region inside all three: c
  // gives up c ^ (a U b), its new surface borrowing from a and from b, which
  // meet along the curve of (a, b) inside c.
  const std::vector<Tow> tows = {test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "a"),
                                 test::make_box(Vec3(0.6, 0.55, 0.5), Vec3(1.6, 1.5, 1.45), "b"),
                                 test::make_box(Vec3(0.7, 0.3, 0.65), Vec3(1.7, 1.25, 1.6), "c")};
  const Conforming cf = conform(tows);
  ASSERT_EQ(cf.rep.constraints.size(), 3u);
  const std::vector<Tow> in = meshes_of(cf);
  const std::vector<int32_t> rank = {0, 1, 2};
  const std::vector<PriorityResult> res = resolve_priority_all(in, cf.rep.constraints, rank);
  expect_all_resolved(in, res, rank);
  EXPECT_EQ(res[1].winners, std::vector<int32_t>{0});
  EXPECT_EQ(res[2].winners, (std::vector<int32_t>{0, 1}));
  EXPECT_NEAR(res[1].overlap_volume, 0.4 * 0.45 * 0.5, 1e-12);
  // c ^ a = [0.7,1]x[0.3,1]x[0.65,1]; c ^ b = [0.7,1.6]x[0.55,1.25]x[0.65,1.45];
  // c ^ a ^ b = [0.7,1]x[0.55,1]x[0.65,1].
  const double ca = 0.3 * 0.7 * 0.35, cb = 0.9 * 0.7 * 0.8, cab = 0.3 * 0.45 * 0.35;
  EXPECT_NEAR(res[2].overlap_volume, ca + cb - cab, 1e-12);
  // removed_inside: every dropped triangle once, ascending, with a winner
  // containing it; both winners appear for c.
  for (int32_t t = 1; t < 3; ++t) {
    const PriorityResult& r = res[t];
    EXPECT_EQ(static_cast<int64_t>(r.removed_inside.size()), r.removed_triangles - r.collapsed_triangles);
    std::vector<int32_t> seen;
    for (const auto& [f, w] : r.removed_inside) {
      EXPECT_TRUE(std::find(r.winners.begin(), r.winners.end(), w) != r.winners.end());
      EXPECT_TRUE(seen.empty() || seen.back() < f);
      seen.push_back(f);
    }
  }
  EXPECT_TRUE(std::any_of(res[2].removed_inside.begin(), res[2].removed_inside.end(), [](const auto& x) { return x[1] == 0; }));
  EXPECT_TRUE(std::any_of(res[2].removed_inside.begin(), res[2].removed_inside.end(), [](const auto& x) { return x[1] == 1; }));
  int32_t from_a = 0, from_b = 0;
  for (const auto& s : res[2].source_triangle) from_a += s[0] == 0, from_b += s[0] == 1;
  EXPECT_GT(from_a, 0);
  EXPECT_GT(from_b, 0);
}

// DetectOptions::skip_touching_corners leaves out only pairs that cannot
// cross: a tetrahedron whose apex is a corner of a cube and which pokes into
// the cube from there crosses it along curves through that shared corner;
// with the option the same curves are found. A box touching the cube only
// at that corner is no crossing either way.
TEST(ResolvePriorityMany, SkippingTouchingCornersKeepsCrossingsThroughThem) {
  const Tow cube = test::make_cube(Vec3(0, 0, 0), 1.0, "cube");
  Tow tet;
  tet.name = "tet";
  tet.vertices = {Vec3(1, 1, 1), Vec3(0.2, 0.2, 1.6), Vec3(1.6, 0.2, 0.2), Vec3(0.2, 1.6, 0.2)};
  tet.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {1, 3, 2}};
  if (tow_volume(tet) < 0) {
    for (Tri& t : tet.triangles) std::swap(t[1], t[2]);
  }
  const Tow corner = test::make_box(Vec3(1, 1, 1), Vec3(2, 2, 2), "corner");
  parallel::DetectOptions quick;
  quick.skip_touching_corners = true;
  for (const Tow* other : {static_cast<const Tow*>(&tet), &corner}) {
    SCOPED_TRACE(other->name);
    const std::vector<Tow> tows = {cube, *other};
    const parallel::DetectResult full = parallel::detect(tows), fast = parallel::detect(tows, quick);
    EXPECT_EQ(full.intersecting_pairs(), other == &tet ? 1 : 0);
    EXPECT_EQ(fast.intersecting_pairs(), full.intersecting_pairs());
    EXPECT_EQ(fast.curve_length(), full.curve_length());
    if (other == &tet) {
      EXPECT_GT(full.curve_length(), 0.5);
      EXPECT_EQ(fast.closed_curves(), full.closed_curves());
    }
  }
}

TEST(ResolvePriorityMany, TexGenSets) {
  // Every crossing pair of the TexGen sets, parallel neighbours included;
  // curves may run along zero-area triangles of the input (coincident chain
  // vertices, merged; how many depends on the sub-meshing). CGAL's exact booleans take minutes on these meshes, so
  // the check that no overlap is left is our own: detection on the resolved
  // tows finds no crossing pair (touching along the interfaces is contact).
  for (const char* set : {"plain_weave_2x2", "twill_2_2_4x4"}) {
    SCOPED_TRACE(set);
    const std::vector<Tow> tows = test::read_texgen_stl(set);
    ASSERT_GE(tows.size(), 4u);
    const Conforming cf = conform(tows);
    ASSERT_GT(cf.det.intersecting_pairs(), 0);
    const std::vector<Tow> in = meshes_of(cf);
    std::vector<int32_t> rank(in.size());
    for (size_t t = 0; t < in.size(); ++t) rank[t] = static_cast<int32_t>(t);
    const std::vector<PriorityResult> res = resolve_priority_all(in, cf.rep.constraints, rank);
    expect_all_resolved(in, res, rank, false);
    std::vector<Tow> out;
    double before = 0, after = 0;
    for (const PriorityResult& r : res) {
      out.push_back(r.mesh);
      before += r.volume_before;
      after += r.volume_after;
    }
    EXPECT_LT(after, before);
    const parallel::DetectResult again = parallel::detect(out);
    EXPECT_EQ(again.intersecting_pairs(), 0);
    EXPECT_TRUE(again.self_intersections.empty());
    // The CLI's verification leaves out the triangle pairs that can only
    // touch by their shared corners: the same answer on the resolved tows,
    // with fewer exact tests; and on the conforming (unresolved) meshes,
    // which cross along their shared curve edges, the same crossings.
    parallel::DetectOptions quick;
    quick.skip_touching_corners = true;
    const parallel::DetectResult again_quick = parallel::detect(out, quick);
    EXPECT_EQ(again_quick.intersecting_pairs(), 0);
    EXPECT_TRUE(again_quick.self_intersections.empty());
    const parallel::DetectResult conforming = parallel::detect(in), conforming_quick = parallel::detect(in, quick);
    ASSERT_EQ(conforming.pairs.size(), conforming_quick.pairs.size());
    EXPECT_GT(conforming.intersecting_pairs(), 0);
    for (size_t k = 0; k < conforming.pairs.size(); ++k) {
      const PairCurves& x = conforming.pairs[k];
      const PairCurves& y = conforming_quick.pairs[k];
      EXPECT_EQ(x.status, y.status) << x.tow_a << " " << x.tow_b;
      EXPECT_EQ(x.length(), y.length()) << x.tow_a << " " << x.tow_b;
    }
  }
}

TEST(ResolvePriorityMany, ClippedPlainWeaveUnsharedChainsReported) {
  // The clipped weave's cut faces lie in the cell's planes: there curves of
  // different pairs cross on triangles away from any triple point, so the
  // pairs of yarn_0 have unshared chain vertices. Every tow yarn_0 outranks
  // fails with a status naming the pair; yarn_0 itself is unchanged.
  const std::vector<Tow> tows = test::read_texgen_stl("plain_weave_2x2/clipped");
  ASSERT_EQ(tows.size(), 4u);
  const Conforming cf = conform(tows);
  const std::vector<Tow> in = meshes_of(cf);
  const std::vector<int32_t> rank = {0, 1, 2, 3};
  const std::vector<PriorityResult> res = resolve_priority_all(in, cf.rep.constraints, rank);
  EXPECT_EQ(res[0].status, ResolveStatus::kResolved);
  EXPECT_EQ(res[0].mesh.triangles, in[0].triangles);
  for (int32_t t = 1; t < 4; ++t) {
    SCOPED_TRACE("tow " + std::to_string(t));
    const PairConstraints* c = cf.constraints(0, t);
    ASSERT_NE(c, nullptr);
    ASSERT_GT(c->unshared_a + c->unshared_b, 0);
    EXPECT_EQ(res[t].status, ResolveStatus::kUnsharedChain);
    EXPECT_NE(res[t].message.find("pair (0 'yarn_0', " + std::to_string(t) + " 'yarn_" + std::to_string(t) + "')"),
              std::string::npos)
        << res[t].message;
    EXPECT_TRUE(res[t].mesh.triangles.empty());
  }
}

// split: both new tows valid, CGAL finds no common volume, the two volumes
// sum to the union's, the interface bitwise shared.
void expect_split_valid(const Tow& a, const Tow& b, const SplitResult& r) {
  ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
  expect_valid_tow(r.mesh_a);
  expect_valid_tow(r.mesh_b);
  const test::CgalBoolean x = test::cgal_intersection_volume(r.mesh_a, r.mesh_b);
  ASSERT_TRUE(x.ok()) << x.error;
  EXPECT_NEAR(x.volume, 0.0, 1e-9 * std::min(volume(a), volume(b)));
  const test::CgalBoolean o = test::cgal_intersection_volume(a, b);
  ASSERT_TRUE(o.ok()) << o.error;
  EXPECT_NEAR(r.overlap_volume, o.volume, 1e-9 * o.volume);
  EXPECT_NEAR(r.volume_a_after + r.volume_b_after, volume(a) + volume(b) - o.volume,
              1e-9 * (volume(a) + volume(b)));
  EXPECT_DOUBLE_EQ(r.volume_a_after, volume(r.mesh_a));
  EXPECT_DOUBLE_EQ(r.volume_b_after, volume(r.mesh_b));
  ASSERT_FALSE(r.interface.empty());
  for (const auto& p : r.interface) {
    EXPECT_EQ(std::memcmp(r.mesh_a.vertices[p[0]].data(), r.mesh_b.vertices[p[1]].data(), 24), 0);
  }
}

TEST(ResolveSplit, TwoSpheresShareTheLens) {
  const std::vector<Tow> tows = {test::make_sphere(Vec3(0, 0, 0), 1.0, 14, 20, "a"),
                                 test::make_sphere(Vec3(1.1, 0.13, 0.07), 1.0, 12, 18, "b")};
  const Conforming cf = conform(tows);
  const PairConstraints* c = cf.constraints(0, 1);
  ASSERT_NE(c, nullptr);
  const SplitResult r = resolve_split(cf.mesh(0), cf.mesh(1), *c);
  expect_split_valid(cf.mesh(0), cf.mesh(1), r);
  EXPECT_EQ(r.fraction, 0.5) << r.violations << " violations, " << r.halvings << " halvings";
  EXPECT_GT(r.moved_vertices, 0);
  EXPECT_GT(r.max_displacement, 0);
  // Each gives up about half of the lens (measured: 0.515 and 0.478 of it).
  const double lost_a = r.volume_a_before - r.volume_a_after;
  const double lost_b = r.volume_b_before - r.volume_b_after;
  EXPECT_GT(lost_a, 0.4 * r.overlap_volume);
  EXPECT_GT(lost_b, 0.4 * r.overlap_volume);
}

TEST(ResolveSplit, TexGenTwillPairs) {
  // Every crossing pair of the twill split on its own: both tows valid, the
  // interface shared, the union's volume kept, each tow giving up a part;
  // detection on the two new tows finds no crossing (CGAL's exact booleans
  // take minutes on these meshes).
  const std::vector<Tow> tows = test::read_texgen_stl("twill_2_2_4x4");
  const Conforming cf = conform(tows);
  ASSERT_EQ(cf.rep.constraints.size(), 16u);
  for (const PairConstraints& c : cf.rep.constraints) {
    SCOPED_TRACE("pair " + std::to_string(c.tow_a) + ", " + std::to_string(c.tow_b));
    const Tow& a = cf.mesh(c.tow_a);
    const Tow& b = cf.mesh(c.tow_b);
    const SplitResult r = resolve_split(a, b, c);
    ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
    expect_valid_tow(r.mesh_a);
    expect_valid_tow(r.mesh_b);
    EXPECT_GT(r.fraction, 0);
    EXPECT_NEAR(r.volume_a_after + r.volume_b_after, volume(a) + volume(b) - r.overlap_volume,
                1e-9 * (volume(a) + volume(b)));
    EXPECT_GT(r.volume_a_before - r.volume_a_after, 0.1 * r.overlap_volume);
    EXPECT_GT(r.volume_b_before - r.volume_b_after, 0.1 * r.overlap_volume);
    for (const auto& p : r.interface) {
      EXPECT_EQ(std::memcmp(r.mesh_a.vertices[p[0]].data(), r.mesh_b.vertices[p[1]].data(), 24), 0);
    }
    const parallel::DetectResult again = parallel::detect({r.mesh_a, r.mesh_b});
    EXPECT_EQ(again.intersecting_pairs(), 0);
  }
}

TEST(ResolveSplit, CoarseFlatPatchFallsBackToPriority) {
  // The inside patch of a (part of its top face) has no free vertex: the
  // interface cannot move, and b gives up the whole overlap.
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                 test::make_box(Vec3(0.25, 0.3, 0.8), Vec3(0.75, 0.7, 1.8), "b")};
  const Conforming cf = conform(tows);
  const PairConstraints* c = cf.constraints(0, 1);
  ASSERT_NE(c, nullptr);
  const SplitResult r = resolve_split(cf.mesh(0), cf.mesh(1), *c);
  expect_split_valid(cf.mesh(0), cf.mesh(1), r);
  EXPECT_EQ(r.moved_vertices, 0);
  EXPECT_EQ(r.fraction, 0.0);
  EXPECT_EQ(r.mesh_a.vertices, cf.mesh(0).vertices);
  EXPECT_NEAR(r.volume_b_before - r.volume_b_after, 0.5 * 0.4 * 0.2, 1e-12);
}

}  // namespace
}  // namespace rve
