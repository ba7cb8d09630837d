// Edges of two tows lying on one line (the vertex-on-edge symmetric
// configuration of periodic copies): the surfaces cross along the common
// piece when the two tows' triangles at those edges interleave around the
// line, and only touch otherwise. Before the fix the crossing piece was
// counted as a contact and the curve through it came out open.
#include "core/curves.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rve {
namespace {

// A prism over a convex counter-clockwise polygon, z in [z0, z1], outward
// orientation; side quads split so each vertical edge belongs to one
// triangle of each side face.
Tow prism(const std::vector<std::pair<double, double>>& poly, double z0, double z1) {
  Tow t;
  const auto n = static_cast<int32_t>(poly.size());
  for (auto [x, y] : poly) t.vertices.push_back({x, y, z0});
  for (auto [x, y] : poly) t.vertices.push_back({x, y, z1});
  for (int32_t i = 1; i + 1 < n; ++i) {
    t.triangles.push_back({0, i + 1, i});          // bottom, normal -z
    t.triangles.push_back({n, n + i, n + i + 1});  // top, normal +z
  }
  for (int32_t i = 0; i < n; ++i) {
    const int32_t j = (i + 1) % n;
    t.triangles.push_back({i, j, n + j});
    t.triangles.push_back({i, n + j, n + i});
  }
  return t;
}

PairCurves all_pairs(const Tow& a, const Tow& b) {
  std::vector<int32_t> ta, tb;
  for (int32_t i = 0; i < static_cast<int32_t>(a.triangles.size()); ++i) {
    for (int32_t j = 0; j < static_cast<int32_t>(b.triangles.size()); ++j) ta.push_back(i), tb.push_back(j);
  }
  std::vector<PairHit> hits;
  intersect_candidates(a, b, ta.data(), tb.data(), ta.size(), hits);
  return build_curves(0, 1, a, b, std::move(hits));
}

const Tow kCube = prism({{0, 0}, {2, 0}, {2, 2}, {0, 2}}, 0, 2);

TEST(CurvesCollinear, InterleavedEdgesCrossAndTheCurveCloses) {
  // B's vertical edge (0, 0, z), z in [-1, 3], covers A's edge (0, 0, z),
  // z in [0, 2]; B's faces there go to angles -45 and ~50 degrees, A's to 0
  // and 90: interleaved, so B enters A along that edge.
  const Tow b = prism({{0, 0}, {1, -1}, {1.7, 0.3}, {1, 1.2}}, -1, 3);
  const PairCurves pc = all_pairs(kCube, b);
  ASSERT_EQ(pc.curves.size(), 1u);
  EXPECT_TRUE(pc.curves[0].closed) << pc.curves[0].open_reason;
  EXPECT_EQ(pc.closed_curves(), 1);
  EXPECT_EQ(pc.status, PairStatus::kIntersecting);
  // The curve: along B's outline inside A's square at z = 0 and at z = 2
  // (from (0, 0) via (1, 1.2) and (1.7, 0.3) to where edge (1.7, 0.3)-(1, -1)
  // leaves through y = 0, at t = 3/13), up that exit line (2) and down the
  // common edge (2).
  const double outline = std::hypot(1.0, 1.2) + std::hypot(0.7, 0.9) + 3.0 / 13.0 * std::hypot(0.7, 1.3);
  EXPECT_NEAR(pc.length(), 2 * outline + 4, 1e-12);
}

TEST(CurvesCollinear, SeparatedEdgesOnlyTouch) {
  // B's faces at the common edge go to ~107 and 225 degrees: B lies outside
  // A's quadrant and the surfaces touch along the edge only.
  const Tow b = prism({{0, 0}, {-0.3, 1}, {-1.5, 0}, {-1, -1}}, -1, 3);
  const PairCurves pc = all_pairs(kCube, b);
  EXPECT_TRUE(pc.curves.empty());
  EXPECT_EQ(pc.status, PairStatus::kContact);
  // The common piece from A's 2 x B's 2 triangles at the edges, and point
  // touches at A's two corners on B's edge.
  EXPECT_GE(pc.contacts, 4);
}

}  // namespace
}  // namespace rve
