// core/embed.h on coinciding points (what exact periodic copies of tows
// make): a point whose bits are those of a corner of its simplex is that
// vertex, one in a triangle exactly on its edge is on that edge; points with
// equal bits on nested or neighbouring simplices are one vertex on the
// largest face they share; distinct points of one edge at one
// parameter (or within rounding of an end) are kept in order. Each case
// failed before ("lies on edge ... but not strictly between its ends", "has
// the same parameter on edge"). Oracle: the result is byte for byte the one
// of the input that names the merged simplex directly, which is checked
// against every invariant of tests/common/embed_checks.h.
#include "core/embed.h"

#include "embed_checks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rve {
namespace {

using test::edge_point;
using test::face_point;
using test::tetra;
using test::vertex_point;

std::vector<int32_t> chain(const EmbedResult& r, int s) {
  return {r.segment_chain_vertices.begin() + r.segment_chain_offsets[s],
          r.segment_chain_vertices.begin() + r.segment_chain_offsets[s + 1]};
}

// `in` with coinciding points gives the bytes of `named` (the same points on
// the simplices they merge to), which is a valid embedding.
EmbedResult expect_same_as(const Tow& t, const EmbedInput& in, const EmbedInput& named) {
  const EmbedResult r = embed_curves(t, in);
  const EmbedResult n = embed_curves(t, named);
  EXPECT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_TRUE(test::embed_output_valid(t, named, n));
  EXPECT_EQ(test::result_bytes(r), test::result_bytes(n));
  return r;
}

TEST(EmbedDegenerate, EdgePointWithItsEndsBitsIsThatVertex) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0, 0, 0}), face_point(0, {0.2, 0.3, 0})};
  in.segments = {{0, 1, 0}};
  EmbedInput named = in;
  named.points[0] = vertex_point(t, 0);
  const EmbedResult r = expect_same_as(t, in, named);
  ASSERT_EQ(r.status, EmbedStatus::kOk);
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{0, 4}));
  EXPECT_EQ(r.inserted_vertices, 1);
  EXPECT_EQ(r.mesh.triangles.size(), 3u + 3u);  // face 0 fanned around the interior point
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{0, 4}));
}

TEST(EmbedDegenerate, FacePointWithACornersBitsIsThatVertex) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(3, {0, 1, 0}), edge_point(1, 3, {0.5, 0, 0.5})};
  in.segments = {{0, 1, 3}};
  EmbedInput named = in;
  named.points[0] = vertex_point(t, 2);
  const EmbedResult r = expect_same_as(t, in, named);
  ASSERT_EQ(r.status, EmbedStatus::kOk);
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{2, 4}));
  EXPECT_EQ(r.inserted_vertices, 1);
  // Edge (1, 3) split in faces 1 and 3; the segment from corner 2 to it is
  // the new edge of face 3's split.
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 2u + 2u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{2, 4}));
}

TEST(EmbedDegenerate, FacePointExactlyOnAnEdgeIsOnThatEdge) {
  // Without this the point would be moved inside face 0 in its plane only,
  // leaving a zero-area sub-triangle (0, point, 1) in 3D and face 1 unsplit.
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.375, 0, 0}), face_point(0, {0.2, 0.3, 0})};
  in.segments = {{0, 1, 0}};
  EmbedInput named = in;
  named.points[0] = edge_point(0, 1, {0.375, 0, 0});
  const EmbedResult r = expect_same_as(t, in, named);
  ASSERT_EQ(r.status, EmbedStatus::kOk);
  EXPECT_EQ(r.inserted_vertices, 2);
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 2u + 4u);  // face 1 in 2, face 0 in 4
}

TEST(EmbedDegenerate, EqualBitsOnAnEdgeAndItsTriangleAreOnePoint) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.5, 0, 0}), face_point(0, {0.5, 0, 0}), face_point(0, {0.2, 0.3, 0})};
  in.segments = {{1, 2, 0}, {0, 1, 0}};
  EmbedInput named = in;
  named.points[1] = in.points[0];
  const EmbedResult r = expect_same_as(t, in, named);
  ASSERT_EQ(r.status, EmbedStatus::kOk);
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{4, 4, 5}));
  EXPECT_EQ(r.inserted_vertices, 2);
  // Faces 2, 3 untouched; face 1 split in 2; face 0: 4 boundary vertices and
  // one interior point, 4 triangles.
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 2u + 4u);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 5}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{4}));  // zero length: one vertex
}

TEST(EmbedDegenerate, EqualBitsInTwoTrianglesAreOnTheirCommonEdge) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {face_point(0, {0.25, 0, 0}), face_point(1, {0.25, 0, 0}), face_point(1, {0.5, 0, 0.25})};
  in.segments = {{1, 2, 1}};
  EmbedInput named = in;
  named.points[0] = named.points[1] = edge_point(0, 1, {0.25, 0, 0});
  const EmbedResult r = expect_same_as(t, in, named);
  ASSERT_EQ(r.status, EmbedStatus::kOk);
  EXPECT_EQ(r.point_vertex, (std::vector<int32_t>{4, 4, 5}));
  EXPECT_EQ(r.inserted_vertices, 2);
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 2u + 4u);
}

TEST(EmbedDegenerate, DistinctPointsAtOneParameterOfAnEdgeKeepTheirOrder) {
  const Tow t = tetra();
  // Parameter 0.5 on edge (0, 1) for both: they differ across face 0's plane.
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.5, 0, 0x1p-60}), edge_point(0, 1, {0.5, 0, 0})};
  const EmbedResult r = embed_curves(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, r));
  EXPECT_EQ(r.inserted_vertices, 2);
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 3u + 3u);  // faces 0 and 1 in 3 each
}

TEST(EmbedDegenerate, PointsWithinRoundingOfAnEdgesEndKeepTheirOrder) {
  const Tow t = tetra();
  // Both parameters round below 2^-40: both are placed near vertex 0, in
  // order along the edge, and a segment from each to an interior point.
  EmbedInput in;
  in.points = {edge_point(0, 1, {0x1p-70, 0, 0}), edge_point(0, 1, {0x1p-69, 0, 0}),
               face_point(0, {0.2, 0.3, 0})};
  in.segments = {{0, 2, 0}, {1, 2, 0}};
  const EmbedResult r = embed_curves(t, in);
  ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, r));
  EXPECT_EQ(r.inserted_vertices, 3);
  EXPECT_EQ(chain(r, 0), (std::vector<int32_t>{4, 6}));
  EXPECT_EQ(chain(r, 1), (std::vector<int32_t>{5, 6}));
  // Face 1 in 3; face 0: 5 boundary vertices and one interior point, 5.
  EXPECT_EQ(r.mesh.triangles.size(), 2u + 3u + 5u);
}

}  // namespace
}  // namespace rve
