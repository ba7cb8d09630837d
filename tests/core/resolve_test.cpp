// Patches, classification and the failure statuses of core/resolve.h on
// constructed meshes and constraints (no repair: tests/parallel/resolve_test.cpp
// runs the whole pipeline on conforming input).
#include "core/resolve.h"

#include "core/error.h"
#include "core/validate.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace rve {
namespace {

constexpr int kRings = 8, kSegments = 12;

// Vertex j of latitude ring i (1 <= i < kRings) of test::make_sphere.
int32_t ring_vertex(int i, int j) { return 1 + (i - 1) * kSegments + (j % kSegments); }

// A closed chain along latitude ring i, as one curve of side 0 (and side 1
// the same indices, for a tow paired with a copy of itself).
PairConstraints ring_constraints(const std::vector<int>& rings) {
  PairConstraints c;
  c.tow_a = 0;
  c.tow_b = 1;
  for (int i : rings) {
    for (int j = 0; j < kSegments; ++j) {
      c.chain_a.push_back(ring_vertex(i, j));
      c.chain_b.push_back(ring_vertex(i, j));
      c.vertex_pairs.push_back({ring_vertex(i, j), ring_vertex(i, j)});
    }
    c.chain_offsets_a.push_back(static_cast<int64_t>(c.chain_a.size()));
    c.chain_offsets_b.push_back(static_cast<int64_t>(c.chain_b.size()));
    c.chain_closed.push_back(1);
  }
  std::sort(c.vertex_pairs.begin(), c.vertex_pairs.end());
  return c;
}

TEST(ResolvePatches, ChainEdgesClosedAndOpen) {
  PairConstraints c;
  c.chain_a = {5, 2, 9, 7, 1};
  c.chain_offsets_a = {0, 3, 5};
  c.chain_b = {0, 1, 2, 3, 4};
  c.chain_offsets_b = {0, 3, 5};
  c.chain_closed = {1, 0};
  using E = std::array<int32_t, 2>;
  EXPECT_EQ(chain_edges(c, 0), (std::vector<E>{{1, 7}, {2, 5}, {2, 9}, {5, 9}}));
  EXPECT_EQ(chain_edges(c, 1), (std::vector<E>{{0, 1}, {0, 2}, {1, 2}, {3, 4}}));
  EXPECT_EQ(chain_vertices(c, 0), (std::vector<int32_t>{1, 2, 5, 7, 9}));
}

TEST(ResolvePatches, SphereCutByRings) {
  const Tow s = test::make_sphere(Vec3(0, 0, 0), 1.0, kRings, kSegments);
  const int32_t nf = static_cast<int32_t>(s.triangles.size());
  {
    const Patches p = compute_patches(s, {});
    EXPECT_EQ(p.count, 1);
    EXPECT_EQ(p.has_cut_edge[0], 0);
  }
  {
    const Patches p = compute_patches(s, chain_edges(ring_constraints({4}), 0));
    ASSERT_EQ(p.count, 2);
    EXPECT_EQ(p.missing_cut_edges, 0);
    EXPECT_EQ(p.first_triangle, (std::vector<int32_t>{0, kSegments + 2 * kSegments * 3}));
    // The caps above and below the equator: 12 + 3 bands of 24 each.
    int32_t n0 = 0;
    for (int32_t f = 0; f < nf; ++f) n0 += p.patch[f] == 0;
    EXPECT_EQ(n0, kSegments + 3 * 2 * kSegments);
    EXPECT_EQ(nf - n0, kSegments + 3 * 2 * kSegments);
    EXPECT_EQ(p.has_cut_edge, (std::vector<uint8_t>{1, 1}));
  }
  {
    const Patches p = compute_patches(s, chain_edges(ring_constraints({2, 6}), 0));
    EXPECT_EQ(p.count, 3);
  }
  {
    // Half a ring separates nothing; a non-edge is counted.
    auto e = chain_edges(ring_constraints({4}), 0);
    e.resize(e.size() / 2);
    e.push_back({0, ring_vertex(3, 0)});
    std::sort(e.begin(), e.end());
    const Patches p = compute_patches(s, e);
    EXPECT_EQ(p.count, 1);
    EXPECT_EQ(p.missing_cut_edges, 1);
  }
}

TEST(ResolvePatches, ClassifyAgainstBoxes) {
  const Tow s = test::make_sphere(Vec3(0, 0, 0), 1.0, kRings, kSegments);
  const PairConstraints c = ring_constraints({4});
  const Patches p = compute_patches(s, chain_edges(c, 0));
  std::vector<uint8_t> on(s.vertices.size(), 0);
  for (int32_t v : c.chain_a) on[v] = 1;
  // A box holding the upper cap's free vertices but none of the lower's
  // (the lower ring next to the equator is at z = -sin(pi / 8) = -0.383).
  const Tow up = test::make_box(Vec3(-2, -2, -0.2), Vec3(2, 2, 2));
  const PatchClassification k = classify_patches(s, p, on, up, build_triangle_tree(up));
  ASSERT_EQ(k.side.size(), 2u);
  EXPECT_EQ(k.side[0], PatchSide::kInside);
  EXPECT_EQ(k.side[1], PatchSide::kOutside);
  EXPECT_EQ(k.ray_tests, 2);
  EXPECT_EQ(k.box_outside, 0);
  EXPECT_EQ(k.centroid_tests, 0);
  // A box far away: both outside by boxes alone.
  const Tow far = test::make_box(Vec3(5, 5, 5), Vec3(6, 6, 6));
  const PatchClassification kf = classify_patches(s, p, on, far, build_triangle_tree(far));
  EXPECT_EQ(kf.side, (std::vector<PatchSide>{PatchSide::kOutside, PatchSide::kOutside}));
  EXPECT_EQ(kf.box_outside, 2);
  EXPECT_EQ(kf.ray_tests, 0);
}

TEST(ResolvePatches, PatchOfChainVerticesOnlyUsesCentroid) {
  // Cut the three edges of triangle 0 of a cube: that triangle is a patch of
  // chain vertices only.
  const Tow cube = test::make_cube(Vec3(0, 0, 0), 1.0);
  const Tri t = cube.triangles[0];
  std::vector<std::array<int32_t, 2>> e;
  for (int k = 0; k < 3; ++k) e.push_back({std::min(t[k], t[(k + 1) % 3]), std::max(t[k], t[(k + 1) % 3])});
  std::sort(e.begin(), e.end());
  const Patches p = compute_patches(cube, e);
  ASSERT_EQ(p.count, 2);
  std::vector<uint8_t> on(cube.vertices.size(), 0);
  for (int32_t v : t) on[v] = 1;
  const Tow big = test::make_box(Vec3(-1, -1, -1), Vec3(2, 2, 2));
  const PatchClassification k = classify_patches(cube, p, on, big, build_triangle_tree(big));
  EXPECT_EQ(k.side, (std::vector<PatchSide>{PatchSide::kInside, PatchSide::kInside}));
  EXPECT_EQ(k.centroid_tests, 1);
}

TEST(ResolvePriority, NoCurvesCavityAndDisjoint) {
  const Tow big = test::make_cube(Vec3(0, 0, 0), 2.0, "big");
  const Tow small = test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0, "small");
  const Tow far = test::make_cube(Vec3(5, 0, 0), 1.0, "far");
  PairConstraints none;
  none.tow_a = 0;
  none.tow_b = 1;
  // The small cube wins inside the big one: a cavity.
  const PriorityResult r = resolve_priority(small, big, none, 0);
  ASSERT_EQ(r.status, ResolveStatus::kResolved) << r.message;
  EXPECT_EQ(r.mesh.triangles.size(), 24u);
  EXPECT_DOUBLE_EQ(r.overlap_volume, 1.0);
  EXPECT_DOUBLE_EQ(r.volume_after, 7.0);
  EXPECT_TRUE(validate_tow(r.mesh).closed);
  // Disjoint: the loser is unchanged.
  const PriorityResult d = resolve_priority(far, big, none, 0);
  ASSERT_EQ(d.status, ResolveStatus::kResolved) << d.message;
  EXPECT_EQ(d.mesh.triangles, big.triangles);
  EXPECT_EQ(d.mesh.vertices, big.vertices);
  EXPECT_EQ(d.overlap_volume, 0.0);
  // The big cube loses to... nothing left of the small one: refused.
  const PriorityResult g = resolve_priority(small, big, none, 1);
  EXPECT_EQ(g.status, ResolveStatus::kInvalidResult);
  EXPECT_NE(g.message.find("pair (0 'small', 1 'big')"), std::string::npos) << g.message;
}

TEST(ResolvePriority, FailureStatuses) {
  const Tow s = test::make_sphere(Vec3(0, 0, 0), 1.0, kRings, kSegments, "s");
  Tow t = s;
  t.name = "t";
  {
    PairConstraints c = ring_constraints({4});
    c.unshared_b = 2;
    const PriorityResult r = resolve_priority(s, t, c, 0);
    EXPECT_EQ(r.status, ResolveStatus::kUnsharedChain);
    EXPECT_NE(r.message.find("pair (0 's', 1 't')"), std::string::npos) << r.message;
    EXPECT_STREQ(resolve_status_name(r.status), "unshared_chain");
  }
  {
    PairConstraints c = ring_constraints({4});
    t.vertices[ring_vertex(4, 3)].x() += 1e-12;
    const PriorityResult r = resolve_priority(s, t, c, 0);
    EXPECT_EQ(r.status, ResolveStatus::kBadConstraints);
    EXPECT_NE(r.message.find("different coordinates"), std::string::npos) << r.message;
    t.vertices = s.vertices;
  }
  {
    PairConstraints c = ring_constraints({4});
    std::swap(c.chain_a[1], c.chain_a[5]);  // consecutive chain vertices without an edge
    const PriorityResult r = resolve_priority(s, t, c, 0);
    EXPECT_EQ(r.status, ResolveStatus::kBadConstraints);
    EXPECT_NE(r.message.find("no mesh edges"), std::string::npos) << r.message;
  }
  {
    PairConstraints c = ring_constraints({4});
    c.chain_b[0] = 100000;
    const PriorityResult r = resolve_priority(s, t, c, 0);
    EXPECT_EQ(r.status, ResolveStatus::kBadConstraints);
  }
}

TEST(ResolvePriority, ManyTowsRanksTiesAndErrors) {
  // A pair without curves (constraints with no chains) still makes the
  // higher-ranked tow a winner: the small cube inside the big one.
  const std::vector<Tow> tows = {test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0, "small"),
                                 test::make_cube(Vec3(0, 0, 0), 2.0, "big"),
                                 test::make_cube(Vec3(5, 0, 0), 1.0, "far")};
  PairConstraints c01;
  c01.tow_a = 0;
  c01.tow_b = 1;
  const std::vector<PairConstraints> cs = {c01};
  {
    const std::vector<int32_t> rank = {0, 0, 0};  // ties: the lower index wins
    const std::vector<PriorityResult> res = resolve_priority_all(tows, cs, rank);
    ASSERT_EQ(res.size(), 3u);
    EXPECT_EQ(res[0].winners, std::vector<int32_t>{});
    EXPECT_EQ(res[0].mesh.triangles, tows[0].triangles);
    EXPECT_EQ(res[1].winners, std::vector<int32_t>{0});
    ASSERT_EQ(res[1].status, ResolveStatus::kResolved) << res[1].message;
    EXPECT_DOUBLE_EQ(res[1].volume_after, 7.0);
    EXPECT_EQ(res[1].interface.size(), 8u);  // every corner of the cavity
    EXPECT_EQ(res[2].winners, std::vector<int32_t>{});
    EXPECT_EQ(res[2].source_vertex.size(), 8u);
  }
  {
    const std::vector<int32_t> rank = {1, 0, 0};  // big wins: small has nothing left
    const PriorityResult r = resolve_priority_tow(tows, cs, rank, 0);
    EXPECT_EQ(r.winners, std::vector<int32_t>{1});
    EXPECT_EQ(r.status, ResolveStatus::kInvalidResult);
    EXPECT_NE(r.message.find("pair (0 'small', 1 'big')"), std::string::npos) << r.message;
  }
  const std::vector<int32_t> short_rank = {0, 1};
  EXPECT_THROW(resolve_priority_tow(tows, cs, short_rank, 0), Error);
  const std::vector<int32_t> rank = {0, 1, 2};
  EXPECT_THROW(resolve_priority_tow(tows, cs, rank, 3), Error);
  PairConstraints bad;
  bad.tow_a = 0;
  bad.tow_b = 7;
  EXPECT_THROW(resolve_priority_tow(tows, {bad}, rank, 0), Error);
}

}  // namespace
}  // namespace rve
