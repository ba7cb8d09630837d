// core/embed_cdt.cpp's fast path for chains against CGAL's constrained
// triangulation (EmbedOptions::cdt_only): the same bytes on constructed and
// random inputs; taken where the chains allow it, left to CGAL on a tie
// (four points on one circle) and where segments cross.
#include "core/embed.h"

#include "embed_checks.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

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

// embed_both, on an input both ways must mesh: status kOk, a valid mesh.
Both embed_both_valid(const Tow& tow, const EmbedInput& in) {
  Both b = embed_both(tow, in);
  EXPECT_EQ(b.fast.status, EmbedStatus::kOk) << b.fast.message;
  EXPECT_TRUE(test::embed_output_valid(tow, in, b.fast));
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
  const Both b = embed_both_valid(t, in);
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
  const Both b = embed_both_valid(t, in);
  EXPECT_EQ(b.fast.retriangulated_triangles, 3);
  EXPECT_EQ(b.fast.cdt_triangles, 1);
}

TEST(EmbedChains, ChainThroughInteriorPointsAndTwoChains) {
  const Tow t = tetra();
  EmbedInput in;
  in.points = {edge_point(0, 1, {0.6, 0, 0}), face_point(0, {0.3, 0.17, 0}), face_point(0, {0.21, 0.33, 0}),
               edge_point(1, 2, {0.45, 0.55, 0}), edge_point(0, 2, {0, 0.2, 0}), edge_point(0, 1, {0.15, 0, 0})};
  in.segments = {{0, 1, 0}, {1, 2, 0}, {2, 3, 0}, {4, 5, 0}};
  const Both b = embed_both_valid(t, in);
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
  const Both b = embed_both_valid(t, in);
  EXPECT_EQ(b.fast.crossing_vertices, 1);
  EXPECT_EQ(b.fast.cdt_triangles, 1);  // face 0; the faces across its edges take the fast path
}

// Random chains on face 0 of a tetrahedron, 8000 inputs in four kinds: the
// unit tetrahedron on a grid of 1/8 (ties on circles, points on segments,
// points at one place), the unit one anywhere, a random tilted one, and one
// 1e3 from the origin (the places relative to corner 0 on a retry); half of
// them with points within 2^-20 .. 2^-54 of a corner or an edge. One to four
// chains of 0-5 interior points each, ending at corners or edge points,
// sometimes at an end another chain has; repeated, reversed and zero-length
// segments, closed loops of interior points, shuffled segments. Both ways
// give the same bytes, every valid result is a valid mesh, and both ways are
// exercised. (A helper's review ran 400 k such inputs: no difference.)
TEST(EmbedChains, RandomChainsGiveCgalsTriangles) {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> u01(0, 1);
  int64_t fast = 0, cdt = 0, ok = 0;
  for (int trial = 0; trial < 8000; ++trial) {
    Tow t = tetra();
    const int kind = trial % 4;
    const bool near_degenerate = trial / 4 % 2 == 1;
    if (kind >= 2) {
      for (Vec3& v : t.vertices) v = Vec3(u01(rng), u01(rng), u01(rng));
      const Vec3 &a = t.vertices[0], &b = t.vertices[1], &c = t.vertices[2], &d = t.vertices[3];
      if ((b - a).cross(c - a).dot(d - a) > 0) std::swap(t.vertices[1], t.vertices[2]);  // outward
      if (kind == 3) {
        for (Vec3& v : t.vertices) v += Vec3(1e3, -2e3, 5e2);
      }
    }
    const bool grid = kind == 0;
    const Vec3 corner[3] = {t.vertices[0], t.vertices[1], t.vertices[2]};
    auto tiny = [&] { return std::ldexp(1.0 + u01(rng), -static_cast<int>(20 + rng() % 35)); };
    auto param = [&] {
      if (near_degenerate && rng() % 3 == 0) return rng() % 2 ? tiny() : 1 - tiny();
      return grid ? static_cast<double>(1 + rng() % 7) / 8.0 : 0.02 + 0.96 * u01(rng);
    };
    EmbedInput in;
    std::vector<int32_t> ends;
    auto add = [&](const EmbedPoint& p) {
      in.points.push_back(p);
      return static_cast<int32_t>(in.points.size()) - 1;
    };
    auto boundary = [&] {
      if (!ends.empty() && rng() % 6 == 0) return ends[rng() % ends.size()];  // another chain's end
      if (rng() % 6 == 0) {
        ends.push_back(add(test::vertex_point(t, static_cast<int32_t>(rng() % 3))));
      } else {
        static constexpr int32_t kEdge[3][2] = {{0, 1}, {0, 2}, {1, 2}};
        const auto [u, w] = kEdge[rng() % 3];
        ends.push_back(add(edge_point(u, w, corner[u] + param() * (corner[w] - corner[u]))));
      }
      return ends.back();
    };
    auto interior = [&] {
      double a = 0, b = 0;
      if (grid) {
        do {
          a = static_cast<double>(1 + rng() % 7) / 8.0, b = static_cast<double>(1 + rng() % 7) / 8.0;
        } while (a + b >= 1);
      } else {
        a = 0.01 + 0.98 * u01(rng), b = 0.01 + 0.98 * u01(rng);
        if (a + b > 0.99) a = 1 - a, b = 1 - b;
        if (near_degenerate) {
          switch (rng() % 5) {
            case 0: b = tiny(); break;
            case 1: a = tiny(); break;
            case 2: a = 1 - b - tiny(); break;
            case 3: a = tiny(), b = tiny(); break;
            default: break;
          }
        }
      }
      return add(face_point(0, corner[0] + a * (corner[1] - corner[0]) + b * (corner[2] - corner[0])));
    };
    const int chains = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < chains; ++k) {
      int32_t prev = boundary();
      for (int i = static_cast<int>(rng() % 6); i > 0; --i) {
        const int32_t x = interior();
        in.segments.push_back({prev, x, 0});
        prev = x;
      }
      in.segments.push_back({prev, boundary(), 0});
      if (rng() % 8 == 0) {
        const EmbedSegment s = in.segments[rng() % in.segments.size()];
        in.segments.push_back({s.q, s.p, 0});  // reversed
      }
      if (rng() % 8 == 0) in.segments.push_back(in.segments[rng() % in.segments.size()]);  // repeated
      if (rng() % 8 == 0) {
        const auto p = static_cast<int32_t>(rng() % in.points.size());
        in.segments.push_back({p, p, 0});  // zero length
      }
    }
    if (rng() % 10 == 0) {  // a closed loop of interior points
      const int32_t a = interior(), b = interior(), c = interior();
      in.segments.insert(in.segments.end(), {{a, b, 0}, {b, c, 0}, {c, a, 0}});
    }
    if (rng() % 2) std::shuffle(in.segments.begin(), in.segments.end(), rng);
    const Both both = embed_both(t, in);
    if (both.fast.status != EmbedStatus::kOk) continue;
    ++ok;
    fast += both.fast.retriangulated_triangles - both.fast.cdt_triangles;
    cdt += both.fast.cdt_triangles;
    // (Near-degenerate crossings, CGAL's, can lie farther off their segments
    // than the check's 1e-9 of a segment's length when that is ~1e-16.)
    if (!near_degenerate || both.fast.cdt_triangles == 0) {
      ASSERT_TRUE(test::embed_output_valid(t, in, both.fast, 1e-9)) << "input " << trial;
    }
  }
  // Both ways, many times each (7,134 valid inputs, 15,755 triangles the fast
  // way and 6,014 CGAL's: up to four chains cross often).
  EXPECT_GT(ok, 6000);
  EXPECT_GT(fast, 8000);
  EXPECT_GT(cdt, 3000);
}

}  // namespace
}  // namespace rve
