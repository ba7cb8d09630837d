#include "core/curves.h"

#include "test_common.h"

#include <gtest/gtest.h>

namespace rve {
namespace {

// All triangle pairs of two small tows through the narrow phase, then curves.
PairCurves brute_force_curves(const Tow& a, const Tow& b, int32_t ia = 0, int32_t ib = 1) {
  std::vector<int32_t> ta, tb;
  for (int32_t i = 0; i < static_cast<int32_t>(a.triangles.size()); ++i) {
    for (int32_t j = 0; j < static_cast<int32_t>(b.triangles.size()); ++j) {
      ta.push_back(i);
      tb.push_back(j);
    }
  }
  std::vector<PairHit> hits;
  intersect_candidates(a, b, ta.data(), tb.data(), ta.size(), hits);
  return build_curves(ia, ib, a, b, std::move(hits));
}

TEST(Curves, OffsetCubesGiveOneClosedCurveOfKnownLength) {
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_cube(Vec3(0.5, 0.3, 0.2), 1.0);
  PairCurves pc = brute_force_curves(a, b);
  ASSERT_EQ(pc.curves.size(), 1u);
  EXPECT_TRUE(pc.curves[0].closed);
  // (x=1)^(y=.3): .8, (x=1)^(z=.2): .7, (y=1)^(x=.5): .8, (y=1)^(z=.2): .5,
  // (z=1)^(x=.5): .7, (z=1)^(y=.3): .5.
  EXPECT_NEAR(pc.length(), 4.0, 1e-12);
  EXPECT_EQ(pc.status, PairStatus::kIntersecting);
  EXPECT_EQ(pc.curves[0].points.size(), pc.curves[0].segments.size());
}

TEST(Curves, BarThroughCubeGivesTwoClosedCurves) {
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_box(Vec3(-1, 0.3, 0.3), Vec3(2, 0.7, 0.7));
  PairCurves pc = brute_force_curves(a, b);
  ASSERT_EQ(pc.curves.size(), 2u);
  EXPECT_TRUE(pc.curves[0].closed);
  EXPECT_TRUE(pc.curves[1].closed);
  EXPECT_NEAR(pc.curves[0].length, 1.6, 1e-12);
  EXPECT_NEAR(pc.curves[1].length, 1.6, 1e-12);
}

TEST(Curves, FaceSharingCubesAreContactWithoutCurves) {
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_cube(Vec3(1, 0, 0), 1.0);
  PairCurves pc = brute_force_curves(a, b);
  EXPECT_TRUE(pc.curves.empty());
  EXPECT_EQ(pc.status, PairStatus::kContact);
  EXPECT_GT(pc.contacts, 0);
}

TEST(Curves, VertexOnFaceIsContact) {
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  // An octahedron whose bottom vertex touches the cube's top face.
  Tow b;
  b.vertices = {{0.5, 0.5, 1.0}, {0.5, 0.5, 2.0}, {0.1, 0.5, 1.5},
                {0.9, 0.5, 1.5}, {0.5, 0.1, 1.5}, {0.5, 0.9, 1.5}};
  b.triangles = {{0, 3, 4}, {0, 5, 3}, {0, 2, 5}, {0, 4, 2},
                 {1, 4, 3}, {1, 3, 5}, {1, 5, 2}, {1, 2, 4}};
  PairCurves pc = brute_force_curves(a, b);
  EXPECT_TRUE(pc.curves.empty());
  EXPECT_EQ(pc.status, PairStatus::kContact);
}

TEST(Curves, CoplanarCapsAreContactAndCurvesReportWhyTheyAreOpen) {
  // b's top face lies in a's top face plane z = 1 and overlaps it.
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_box(Vec3(0.5, 0.3, 0.2), Vec3(1.5, 0.7, 1.0));
  PairCurves pc = brute_force_curves(a, b);
  EXPECT_GT(pc.contacts, 0);
  for (const Curve& c : pc.curves) {
    if (!c.closed) EXPECT_NE(c.open_reason.find("contact"), std::string::npos) << c.open_reason;
  }
}

TEST(Curves, CurveThroughMeshVerticesStaysClosed) {
  // b's faces pass exactly through a's face diagonals and corners' edges:
  // offset (0.5, 0.5, 0.5) puts curve points on a's diagonal edges and b's.
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0);
  PairCurves pc = brute_force_curves(a, b);
  ASSERT_EQ(pc.curves.size(), 1u);
  EXPECT_TRUE(pc.curves[0].closed);
  EXPECT_NEAR(pc.length(), 3.0, 1e-12);
}

TEST(Curves, SphereThroughSphereLengthMatchesCircle) {
  // Two unit spheres at distance 1: the intersection circle has radius sqrt(3)/2.
  Tow a = test::make_sphere(Vec3::Zero(), 1.0, 24, 48);
  Tow b = test::make_sphere(Vec3(1.0, 0.013, 0.021), 1.0, 24, 48);
  PairCurves pc = brute_force_curves(a, b);
  ASSERT_EQ(pc.curves.size(), 1u);
  EXPECT_TRUE(pc.curves[0].closed);
  EXPECT_NEAR(pc.length(), 2 * 3.14159265358979 * std::sqrt(3.0) / 2, 0.1);
}

TEST(Curves, ResultDoesNotDependOnHitOrder) {
  Tow a = test::make_sphere(Vec3::Zero(), 1.0, 12, 24);
  Tow b = test::make_sphere(Vec3(0.9, 0.1, 0.05), 0.8, 12, 24);
  std::vector<int32_t> ta, tb;
  for (int32_t i = 0; i < static_cast<int32_t>(a.triangles.size()); ++i)
    for (int32_t j = 0; j < static_cast<int32_t>(b.triangles.size()); ++j) ta.push_back(i), tb.push_back(j);
  std::vector<PairHit> hits;
  intersect_candidates(a, b, ta.data(), tb.data(), ta.size(), hits);
  PairCurves x = build_curves(0, 1, a, b, hits);
  std::reverse(hits.begin(), hits.end());
  PairCurves y = build_curves(0, 1, a, b, hits);
  ASSERT_EQ(x.points, y.points);
  ASSERT_EQ(x.curves.size(), y.curves.size());
  for (size_t i = 0; i < x.curves.size(); ++i) EXPECT_EQ(x.curves[i].points, y.curves[i].points);
}

TEST(Junctions, TowCrossedByTwoOthersAtOnePlace) {
  // Two posts stick out of the cube's top face; their squares on z = 1 cross twice.
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_box(Vec3(0.2, 0.2, 0.5), Vec3(0.6, 0.6, 1.5));
  Tow c = test::make_box(Vec3(0.4, 0.4, 0.45), Vec3(0.8, 0.8, 1.55));
  std::vector<PairCurves> pairs = {brute_force_curves(a, b, 0, 1), brute_force_curves(a, c, 0, 2),
                                   brute_force_curves(b, c, 1, 2)};
  for (const PairCurves& pc : pairs) {
    ASSERT_FALSE(pc.curves.empty());
    for (const Curve& cv : pc.curves) EXPECT_TRUE(cv.closed) << cv.open_reason;
  }
  std::vector<Junction> j = find_junctions(pairs);
  // On the cube (tow 0): the two squares cross at (0.6, 0.4, 1) and (0.4, 0.6, 1).
  int on_cube = 0;
  for (const Junction& x : j) on_cube += x.tow == 0 && x.pair_1 == 0 && x.pair_2 == 1;
  EXPECT_GE(on_cube, 2);
}

}  // namespace
}  // namespace rve
