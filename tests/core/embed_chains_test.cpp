// core/embed_cdt.cpp's fast path for chains against CGAL's constrained
// triangulation (EmbedOptions::cdt_only): the same bytes on constructed and
// random inputs; taken where the chains allow it, left to CGAL on a tie
// (four points on one circle) and where segments cross.
#include "core/embed.h"

#include "embed_checks.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>

namespace rve {
namespace {

using test::edge_point;
using test::face_point;
using test::tetra;

struct Both {
  EmbedResult fast, cdt;
};

// Embeds with the fast path and without it; both must give the same bytes.
Both embed_both(const Tow& tow, const EmbedInput& in) {
  Both b;
  b.fast = embed_curves(tow, in);
  EmbedOptions only;
  only.cdt_only = true;
  b.cdt = embed_curves(tow, in, only);
  EXPECT_EQ(test::result_bytes(b.fast), test::result_bytes(b.cdt));
  EXPECT_EQ(b.cdt.cdt_triangles, b.cdt.retriangulated_triangles);  // (no zero-area face here)
  return b;
}

// Face 0 of the tetrahedron is z = 0 with corners 0 (0,0,0), 2 (0,1,0), 1 (1,0,0).
EmbedInput chord(double q_on_y) {
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.5, 0, 0}), edge_point(0, 2, {0, q_on_y, 0})};
  in.segments = {{0, 1, 0}};
  return in;
}

TEST(EmbedChains, ChordAcrossACornerTakesTheFastPath) {
  const Tow t = tetra();
  const EmbedInput in = chord(0.4);
  const Both b = embed_both(t, in);
  ASSERT_EQ(b.fast.status, EmbedStatus::kOk) << b.fast.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, b.fast));
  // Face 0 (a corner cut off, a quadrilateral split) and the faces across
  // edges (0, 1) and (0, 2), one point each on their boundary.
  EXPECT_EQ(b.fast.retriangulated_triangles, 3);
  EXPECT_EQ(b.fast.cdt_triangles, 0);
  EXPECT_EQ(b.fast.mesh.triangles.size(), 1u + 3u + 2u + 2u);
}

// (0.5, 0), (1, 0), (0, 1), (0, 0.5) lie on the circle about (0.75, 0.75):
// either diagonal of that quadrilateral is Delaunay, and CGAL's choice is kept.
TEST(EmbedChains, CocircularQuadrilateralIsLeftToCgal) {
  const Tow t = tetra();
  const EmbedInput in = chord(0.5);
  const Both b = embed_both(t, in);
  ASSERT_EQ(b.fast.status, EmbedStatus::kOk) << b.fast.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, b.fast));
  EXPECT_EQ(b.fast.retriangulated_triangles, 3);
  EXPECT_EQ(b.fast.cdt_triangles, 1);
}

TEST(EmbedChains, ChainThroughInteriorPointsAndTwoChains) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.6, 0, 0}), face_point(0, {0.3, 0.17, 0}), face_point(0, {0.21, 0.33, 0}),
               edge_point(1, 2, {0.45, 0.55, 0}), edge_point(0, 2, {0, 0.2, 0}), edge_point(0, 1, {0.15, 0, 0})};
  in.segments = {{0, 1, 0}, {1, 2, 0}, {2, 3, 0}, {4, 5, 0}};
  const Both b = embed_both(t, in);
  ASSERT_EQ(b.fast.status, EmbedStatus::kOk) << b.fast.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, b.fast));
  EXPECT_EQ(b.fast.cdt_triangles, 0);
  // Face 0: 7 boundary vertices and 2 interior ones: 7 - 2 + 2 * 2 = 9 sub-triangles.
  const int64_t on_face_0 = std::count(b.fast.parent_triangle.begin(), b.fast.parent_triangle.end(), 0);
  EXPECT_EQ(on_face_0, 9);
}

TEST(EmbedChains, CrossingChainsAreLeftToCgal) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.6, 0, 0}), edge_point(0, 2, {0, 0.6, 0}), edge_point(0, 1, {0.2, 0, 0}),
               edge_point(1, 2, {0.5, 0.5, 0})};
  in.segments = {{0, 1, 0}, {2, 3, 0}};
  const Both b = embed_both(t, in);
  ASSERT_EQ(b.fast.status, EmbedStatus::kOk) << b.fast.message;
  EXPECT_TRUE(test::embed_output_valid(t, in, b.fast));
  EXPECT_EQ(b.fast.crossing_vertices, 1);
  EXPECT_EQ(b.fast.cdt_triangles, 1);  // face 0; the faces across its edges take the fast path
}

// Random chains on face 0: one or two, 0-5 interior points each, half of
// the inputs on a grid of 1/8 (ties on circles, points on segments, points
// at one place), the others anywhere. Both ways give the same bytes, the
// valid results are valid meshes, and both ways are exercised.
TEST(EmbedChains, RandomChainsGiveCgalsTriangles) {
  const Tow t = tetra();
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> u01(0, 1);
  std::uniform_int_distribution<int> pick(0, 2), count(0, 5), grid(1, 7);
  int64_t fast = 0, cdt = 0, ok = 0;
  for (int round = 0; round < 3000; ++round) {
    const bool on_grid = round % 2 == 0;
    auto param = [&] { return on_grid ? grid(rng) / 8.0 : 0.02 + 0.96 * u01(rng); };
    auto boundary = [&](int edge) {
      const double s = param();
      if (edge == 0) return edge_point(0, 1, {s, 0, 0});
      if (edge == 1) return edge_point(0, 2, {0, s, 0});
      return edge_point(1, 2, {1 - s, s, 0});
    };
    auto interior = [&] {
      if (on_grid) {
        for (;;) {
          const int i = grid(rng), j = grid(rng);
          if (i + j < 8) return face_point(0, {i / 8.0, j / 8.0, 0});
        }
      }
      double a = 0.01 + 0.98 * u01(rng), c = 0.01 + 0.98 * u01(rng);
      if (a + c > 0.99) a = 1 - a, c = 1 - c;
      return face_point(0, {a, c, 0});
    };
    EmbedInput in;
    const int chains = 1 + round % 3 / 2;
    for (int k = 0; k < chains; ++k) {
      const int e0 = pick(rng), e1 = (e0 + 1 + pick(rng) % 2) % 3;
      const auto first = static_cast<int32_t>(in.points.size());
      in.points.push_back(boundary(e0));
      for (int i = count(rng); i > 0; --i) in.points.push_back(interior());
      in.points.push_back(boundary(e1));
      for (auto p = first; p + 1 < static_cast<int32_t>(in.points.size()); ++p) in.segments.push_back({p, p + 1, 0});
    }
    const Both b = embed_both(t, in);
    if (b.fast.status != EmbedStatus::kOk) continue;
    ++ok;
    fast += b.fast.retriangulated_triangles - b.fast.cdt_triangles;
    cdt += b.fast.cdt_triangles;
    ASSERT_TRUE(test::embed_output_valid(t, in, b.fast)) << "round " << round;
  }
  EXPECT_GT(ok, 2500);
  EXPECT_GT(fast, 3 * cdt);  // most go the fast way,
  EXPECT_GT(cdt, 200);       // and the crossings and ties CGAL's
}

}  // namespace
}  // namespace rve
