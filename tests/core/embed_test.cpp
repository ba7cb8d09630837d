// core/embed.h: exact outcomes on constructed cases, invariants on every
// output (tests/common/embed_checks.h), refusals, and the core-level end to
// end: tow pairs through tri_tri + curves + embed on both sides.
#include "core/embed.h"

#include "embed_checks.h"
#include "mesh_checks.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <set>

namespace rve {
namespace {

using test::edge_point;
using test::face_point;
using test::tetra;
using test::vertex_point;

// Embeds twice (fresh workspace, then a reused one that has seen another
// input first) and checks the bytes agree and every invariant holds.
EmbedResult embed_checked(const Tow& tow, const EmbedInput& in) {
  EmbedResult r1 = embed_curves(tow, in);
  EmbedWorkspace w;
  EmbedResult r2;
  EmbedInput other;
  other.points.push_back(face_point(0, tow.vertices[tow.triangles[0][0]] / 3 +
                                           tow.vertices[tow.triangles[0][1]] / 3 +
                                           tow.vertices[tow.triangles[0][2]] / 3));
  embed_curves(tow, other, {}, w, r2);
  embed_curves(tow, in, {}, w, r2);
  EXPECT_EQ(test::result_bytes(r1), test::result_bytes(r2)) << "not deterministic";
  EXPECT_TRUE(test::embed_output_valid(tow, in, r1));
  return r1;
}

int count_triangles_with(const Tow& m, int32_t v) {
  int n = 0;
  for (const Tri& t : m.triangles) n += std::count(t.begin(), t.end(), v) > 0;
  return n;
}

std::vector<int32_t> chain(const EmbedResult& r, int s) {
  return {r.segment_chain_vertices.begin() + r.segment_chain_offsets[s],
          r.segment_chain_vertices.begin() + r.segment_chain_offsets[s + 1]};
}

// --- Exact outcomes --------------------------------------------------------------

TEST(Embed, NoInputCopiesTheTow) {
  const Tow t = tetra();
  const EmbedResult r = embed_checked(t, {});
  EXPECT_TRUE(test::vertices_bitwise_equal(t, r.mesh));
  EXPECT_EQ(r.mesh.triangles, t.triangles);
  EXPECT_EQ(r.retriangulated_triangles, 0);
}

TEST(Embed, InteriorSegmentInOneTriangle) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.2, 0.2, 0}), face_point(0, {0.4, 0.3, 0})};
  in.segments = {{0, 1, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.vertices.size(), 6u);
  // 3 boundary vertices + 2 interior: 3 - 2 + 2 * 2 = 5 sub-triangles.
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 5u);
  EXPECT_EQ(r.retriangulated_triangles, 1);
  EXPECT_EQ(r.inserted_vertices, 2);
  EXPECT_EQ(r.crossing_vertices, 0);
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{4, 5}));
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 5}));
  // Untouched triangles first, in input order.
  EXPECT_EQ(r.parent_triangle, (std::vector<int32_t>{1, 2, 3, 0, 0, 0, 0, 0}));
}

TEST(Embed, SegmentThroughASharedEdgeSplitsBothTriangles) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.3, 0.2, 0}), edge_point(0, 1, {0.5, 0, 0}),
               face_point(1, {0.4, 0, 0.3})};
  in.segments = {{0, 1, 0}, {1, 2, 1}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.vertices.size(), 7u);
  // Each of faces 0 and 1: 4 boundary + 1 interior vertex -> 4 sub-triangles.
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 8u);
  EXPECT_EQ(r.retriangulated_triangles, 2);
  // The edge node is in 2 sub-triangles of each face: no hanging node.
  EXPECT_EQ(count_triangles_with(r.mesh, r.point_vertex[1]), 4);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 5}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{5, 6}));
}

TEST(Embed, EdgePointAloneSplitsBothTriangles) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(1, 2, {0.5, 0.5, 0})};  // edge of faces 0 and 3
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 4u);
  EXPECT_EQ(r.retriangulated_triangles, 2);
  EXPECT_EQ(count_triangles_with(r.mesh, 4), 4);
}

TEST(Embed, TwoCrossingSegmentsGetACrossingVertex) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.1, 0.1, 0}), face_point(0, {0.5, 0.3, 0}),
               face_point(0, {0.1, 0.4, 0}), face_point(0, {0.4, 0.1, 0})};
  in.segments = {{0, 1, 0}, {2, 3, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.crossing_vertices, 1);
  EXPECT_EQ(r.inserted_vertices, 5);
  ASSERT_EQ(r.mesh.vertices.size(), 9u);
  // 3 boundary + 5 interior vertices: 1 + 10 sub-triangles.
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 11u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 8, 5}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{6, 8, 7}));
  EXPECT_LT((r.mesh.vertices[8] - Vec3(0.3, 0.2, 0)).norm(), 1e-15);
}

TEST(Embed, ThreeSegmentsCrossingPairwise) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.05, 0.1, 0}), face_point(0, {0.6, 0.2, 0}),
               face_point(0, {0.1, 0.5, 0}), face_point(0, {0.4, 0.05, 0}),
               face_point(0, {0.3, 0.6, 0}), face_point(0, {0.2, 0.02, 0})};
  in.segments = {{0, 1, 0}, {2, 3, 0}, {4, 5, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.crossing_vertices, 3);
  EXPECT_EQ(chain(r, 0).size(), 4u);
  EXPECT_EQ(chain(r, 1).size(), 4u);
  EXPECT_EQ(chain(r, 2).size(), 4u);
  // 3 boundary + 9 interior: 1 + 18 sub-triangles.
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 19u);
}

TEST(Embed, PointOnAVertexIsThatVertex) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {vertex_point(t, 3), face_point(3, {0.2, 0.3, 0.5})};
  in.segments = {{0, 1, 3}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{3, 4}));
  EXPECT_EQ(r.mesh.vertices.size(), 5u);
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 3u);
  EXPECT_EQ(r.inserted_vertices, 1);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{3, 4}));
}

TEST(Embed, VertexToOppositeEdgeSplitsTheFaceInTwo) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {vertex_point(t, 0), edge_point(1, 2, {0.5, 0.5, 0})};
  in.segments = {{0, 1, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  // Face 0 and face 3 (the other triangle at edge (1, 2)) split in two each.
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 4u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{0, 4}));
}

TEST(Embed, SegmentAlongAnEdgeIsThePieceOfTheSplitEdge) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.6, 0, 0}), edge_point(0, 1, {0.2, 0, 0}),
               vertex_point(t, 0), vertex_point(t, 1)};
  // Along edge (0, 1) from its face 1 and its face 0, both directions.
  in.segments = {{2, 0, 1}, {0, 1, 0}, {3, 2, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{4, 5, 0, 1}));
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{0, 5, 4}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{4, 5}));
  EXPECT_EQ(chain(r, 2), (std::vector<int32_t>{1, 4, 5, 0}));
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 3u + 3u);
}

TEST(Embed, PointOnASegmentSplitsItsChain) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.125, 0.125, 0}), face_point(0, {0.625, 0.25, 0}),
               face_point(0, {0.375, 0.1875, 0})};  // exactly on segment 0
  in.segments = {{0, 1, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 6, 5}));
}

// Copies of one point (the same simplex and bits, as two tow pairs or a
// zero-length curve segment give them) are one vertex; a segment between
// them is that vertex alone.
TEST(Embed, RepeatedPointsAreOneVertex) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(2, {0, 0.2, 0.2}), face_point(2, {0, 0.4, 0.3}),
               face_point(2, {0, 0.2, 0.2}), vertex_point(t, 3), vertex_point(t, 3),
               edge_point(1, 2, {0.5, 0.5, 0}), edge_point(1, 2, {0.5, 0.5, 0})};
  in.segments = {{0, 1, 2}, {2, 0, 2}, {1, 2, 2}, {3, 4, 1}, {5, 6, 0}, {5, 5, 3}, {4, 2, 2}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{4, 5, 4, 3, 3, 6, 6}));
  EXPECT_EQ(r.mesh.vertices.size(), 7u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 5}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{4}));
  EXPECT_EQ(chain(r, 2), (std::vector<int32_t>{5, 4}));
  EXPECT_EQ(chain(r, 3), (std::vector<int32_t>{3}));
  EXPECT_EQ(chain(r, 4), (std::vector<int32_t>{6}));
  EXPECT_EQ(chain(r, 5), (std::vector<int32_t>{6}));
  EXPECT_EQ(chain(r, 6), (std::vector<int32_t>{3, 4}));
  // Face 2: 3 boundary + 2 interior -> 5; faces 0 and 3 split in two at the edge point.
  EXPECT_EQ(r.mesh.triangles.size(), 1u + 5u + 4u);
}

// An edge point within rounding of its edge's end (its parameter rounds to 1)
// stays a vertex of its own; the slivers at the corner are kept.
TEST(Embed, EdgePointWithinRoundingOfAnEnd) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(1, 2, {std::nextafter(1.0, 0.0), 1e-17, 0}),
               edge_point(1, 2, {0.5, 0.5, 0}), face_point(0, {0.25, 0.25, 0})};
  in.segments = {{0, 2, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.vertices.size(), 7u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 6}));
}

TEST(Embed, RepeatedSegmentIsHarmless) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.2, 0.2, 0}), face_point(0, {0.4, 0.3, 0})};
  in.segments = {{0, 1, 0}, {1, 0, 0}};
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 5u);
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{5, 4}));
}

TEST(Embed, ManyPointsOnOneEdgeStayOrderedInBothTriangles) {
  const Tow t = tetra();
  EmbedInput in;
  for (int k : {7, 2, 5, 1, 9, 4}) in.points.push_back(edge_point(1, 2, {1 - k / 10.0, k / 10.0, 0}));
  const EmbedResult r = embed_checked(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 2u * 7u);
}

// --- Refusals --------------------------------------------------------------------

TEST(Embed, InvalidInputNamesTheElement) {
  const Tow t = tetra();
  {
    EmbedInput in;
    in.points = {face_point(0, {0.2, 0.2, 0}), face_point(99, {0.2, 0.2, 0})};
    const EmbedResult r = embed_curves(t, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("tow 'tet'"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("point 1"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("triangle 99"), std::string::npos) << r.message;
    EXPECT_TRUE(r.mesh.triangles.empty());
    EXPECT_TRUE(r.point_vertex.empty());
  }
  {
    EmbedInput in;  // point 1 is on face 1, the segment says face 0
    in.points = {face_point(0, {0.2, 0.2, 0}), face_point(1, {0.2, 0, 0.2})};
    in.segments = {{0, 1, 0}};
    const EmbedResult r = embed_curves(t, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("segment 0"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("point 1"), std::string::npos) << r.message;
  }
  {
    EmbedInput in;
    in.points = {{Simplex::vertex(2), {0, 1, 1e-300}}};
    const EmbedResult r = embed_curves(t, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("vertex 2"), std::string::npos) << r.message;
  }
  {
    EmbedInput in;
    in.points = {edge_point(0, 7, {0.5, 0, 0})};
    const EmbedResult r = embed_curves(t, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("point 0"), std::string::npos) << r.message;
  }
  {
    EmbedInput in;
    in.points = {face_point(0, {0.2, 0.2, 0})};
    in.segments = {{0, 5, 0}};
    const EmbedResult r = embed_curves(t, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("segment 0"), std::string::npos) << r.message;
  }
  {
    Tow open = t;  // edge (0, 1) used by no triangle once faces 0 and 1 are gone
    open.triangles = {{0, 3, 2}, {1, 2, 3}};
    EmbedInput in;
    in.points = {edge_point(0, 1, {0.5, 0, 0})};
    const EmbedResult r = embed_curves(open, in);
    EXPECT_EQ(r.status, EmbedStatus::kInvalidInput);
    EXPECT_NE(r.message.find("no triangle"), std::string::npos) << r.message;
  }
}

TEST(Embed, NearDegenerateInputFailsInsteadOfMeshingWrongly) {
  const Tow t = tetra();
  {
    // Distinct in 3D, the same place in the plane of face 0 (z dropped): moved
    // apart in the plane, kept apart in 3D, a rounding-level sliver between.
    EmbedInput in;
    in.points = {face_point(0, {0.2, 0.2, 0}), face_point(0, {0.2, 0.2, 1e-17}),
                 face_point(0, {0.4, 0.3, 0})};
    in.segments = {{0, 1, 0}, {1, 2, 0}};
    const EmbedResult r = embed_checked(t, in);
    ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
    EXPECT_EQ(r.mesh.vertices.size(), 7u);
    EXPECT_EQ(r.mesh.triangles.size(), 3u + 7u);
  }
  {
    // An edge point with its end's bits is that vertex (more cases in
    // tests/core/embed_degenerate_test.cpp).
    EmbedInput in;
    in.points = {edge_point(0, 1, {0, 0, 0})};
    const EmbedResult r = embed_curves(t, in);
    ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
    EXPECT_EQ(r.point_vertex, std::vector<int32_t>{0});
    EXPECT_EQ(r.mesh.triangles, t.triangles);
  }
  {
    // A zero-area triangle with an interior point.
    Tow flat;
    flat.name = "flat";
    flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    flat.triangles = {{0, 1, 2}};
    EmbedInput in;
    in.points = {face_point(0, {0.5, 0, 0})};
    const EmbedResult r = embed_curves(flat, in);
    EXPECT_EQ(r.status, EmbedStatus::kFailed);
    EXPECT_NE(r.message.find("triangle 0"), std::string::npos) << r.message;
  }
  {
    // A point on a segment's line to within rounding but not exactly on it,
    // right at the segment: the chain goes through it or the call fails.
    EmbedInput in;
    in.points = {face_point(0, {0.1, 0.1, 0}), face_point(0, {0.5, 0.3, 0}),
                 face_point(0, {0.3, std::nextafter(0.2, 1.0), 0})};
    in.segments = {{0, 1, 0}};
    const EmbedResult r = embed_curves(t, in);
    if (r.status == EmbedStatus::kOk) EXPECT_TRUE(test::embed_output_valid(t, in, r));
    else EXPECT_EQ(r.status, EmbedStatus::kFailed);
  }
}

// Three segments through (nearly) one point, at rounding-level offsets: each
// result is either a valid mesh or kFailed, never a wrong mesh.
TEST(Embed, NearConcurrentCrossingsAreValidOrFailed) {
  const Tow t = tetra();
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> ang(0, 3.14159), jit(-1, 1);
  int ok = 0, failed = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 c(0.3, 0.25, 0);
    EmbedInput in;
    const int n = 3 + trial % 3;
    for (int s = 0; s < n; ++s) {
      const double a = ang(rng);
      const Vec3 d(std::cos(a), std::sin(a), 0);
      const double scale = trial < 150 ? 1e-16 : 1e-12;
      const Vec3 off(scale * jit(rng), scale * jit(rng), 0);
      in.points.push_back(face_point(0, c + off + 0.2 * d));
      in.points.push_back(face_point(0, c + off - 0.2 * d));
      in.segments.push_back({2 * s, 2 * s + 1, 0});
    }
    const EmbedResult r = embed_curves(t, in);
    if (r.status == EmbedStatus::kOk) {
      ++ok;
      EXPECT_TRUE(test::embed_output_valid(t, in, r)) << "trial " << trial;
    } else {
      ++failed;
      if (failed <= 3 || trial >= 150) std::cout << "trial " << trial << ": " << r.message << "\n";
      EXPECT_EQ(r.status, EmbedStatus::kFailed) << r.message;
      EXPECT_TRUE(r.mesh.triangles.empty());
    }
  }
  std::cout << "near-concurrent crossings: " << ok << " meshed, " << failed << " kFailed\n";
  EXPECT_GT(ok, 0);
}

// --- End to end: a tow pair through detection and embedding on both sides ------

struct PairRun {
  PairCurves pc;
  EmbedInput in_a, in_b;
  EmbedResult ra, rb;
};

PairRun embed_pair(const Tow& a, const Tow& b) {
  PairRun run;
  run.pc = test::brute_force_curves(a, b);
  run.in_a = test::embed_input_from_pair(run.pc, true);
  run.in_b = test::embed_input_from_pair(run.pc, false);
  run.ra = embed_checked(a, run.in_a);
  run.rb = embed_checked(b, run.in_b);
  EXPECT_TRUE(test::pair_conforms(run.pc, run.ra, run.rb));
  return run;
}

TEST(EmbedPair, OffsetCubes) {
  const Tow a = test::make_cube(Vec3::Zero(), 1.0, "a");
  const Tow b = test::make_cube(Vec3(0.5, 0.3, 0.2), 1.0, "b");
  const PairRun run = embed_pair(a, b);
  ASSERT_EQ(run.pc.curves.size(), 1u);
  EXPECT_GT(run.ra.retriangulated_triangles, 0);
  EXPECT_GT(run.rb.retriangulated_triangles, 0);
  double len_a = 0;
  for (const auto& [u, w] : test::curve_edges(run.ra))
    len_a += (run.ra.mesh.vertices[u] - run.ra.mesh.vertices[w]).norm();
  EXPECT_NEAR(len_a, 4.0, 1e-12);
}

TEST(EmbedPair, BarThroughCube) {
  const Tow a = test::make_cube(Vec3::Zero(), 1.0, "a");
  const Tow b = test::make_box(Vec3(-1, 0.3, 0.3), Vec3(2, 0.7, 0.7), "b");
  const PairRun run = embed_pair(a, b);
  EXPECT_EQ(run.pc.curves.size(), 2u);
}

TEST(EmbedPair, TiltedCubeThroughCube) {
  Tow b = test::make_cube(Vec3(-0.5, -0.5, -0.5), 1.0, "b");
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(0.3, Vec3::UnitZ()) * Eigen::AngleAxisd(0.2, Vec3::UnitX())).matrix();
  for (Vec3& v : b.vertices) v = rot * v + Vec3(0.9, 0.55, 0.45);
  const Tow a = test::make_cube(Vec3::Zero(), 1.0, "a");
  const PairRun run = embed_pair(a, b);
  EXPECT_FALSE(run.pc.curves.empty());
}

TEST(EmbedPair, TwoSpheres) {
  const Tow a = test::make_sphere(Vec3::Zero(), 1.0, 12, 24, "a");
  const Tow b = test::make_sphere(Vec3(1.1, 0.13, 0.07), 0.8, 10, 17, "b");
  const PairRun run = embed_pair(a, b);
  ASSERT_EQ(run.pc.curves.size(), 1u);
  EXPECT_TRUE(run.pc.curves[0].closed);
  EXPECT_GT(run.ra.retriangulated_triangles, 10);
  std::vector<std::pair<int32_t, int32_t>> pairs;
  EXPECT_TRUE(test::pair_conforms(run.pc, run.ra, run.rb, &pairs));
  EXPECT_EQ(pairs.size(), run.pc.points.size());
}

// One tow crossed by two others whose curves cross on its top face z = 1
// (b's along y = 0.3, 0.7, c's along x = 0.2, 0.6): both pairs' points and
// segments embedded into tow a at once give the 4 crossings as vertices.
TEST(EmbedPair, TwoPairsOnOneTowCrossOnItsTriangles) {
  const Tow a = test::make_cube(Vec3::Zero(), 1.0, "a");
  const Tow b = test::make_box(Vec3(-1, 0.3, 0.8), Vec3(2, 0.7, 1.2), "b");
  const Tow c = test::make_box(Vec3(0.2, -1, 0.8), Vec3(0.6, 2, 1.2), "c");
  const PairCurves ab = test::brute_force_curves(a, b, 0, 1);
  const PairCurves ac = test::brute_force_curves(a, c, 0, 2);
  EmbedInput in = test::embed_input_from_pair(ab, true);
  const EmbedInput in_c = test::embed_input_from_pair(ac, true);
  const int32_t off = static_cast<int32_t>(in.points.size());
  in.points.insert(in.points.end(), in_c.points.begin(), in_c.points.end());
  for (EmbedSegment s : in_c.segments) {
    s.p += off;
    s.q += off;
    in.segments.push_back(s);
  }
  const EmbedResult r = embed_checked(a, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_EQ(r.crossing_vertices, 4);
  std::set<std::pair<double, double>> at;
  for (size_t v = r.mesh.vertices.size() - 4; v < r.mesh.vertices.size(); ++v) {
    const Vec3& x = r.mesh.vertices[v];
    EXPECT_EQ(x.z(), 1.0);
    at.insert({std::round(x.x() * 10) / 10, std::round(x.y() * 10) / 10});
    EXPECT_LT(std::abs(x.x() * 10 - std::round(x.x() * 10)), 1e-13);
    EXPECT_LT(std::abs(x.y() * 10 - std::round(x.y() * 10)), 1e-13);
  }
  EXPECT_EQ(at, (std::set<std::pair<double, double>>{{0.2, 0.3}, {0.2, 0.7}, {0.6, 0.3}, {0.6, 0.7}}));
}

}  // namespace
}  // namespace rve
