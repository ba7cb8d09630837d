#include "core/rve.h"
#include "test_common.h"

#include <gtest/gtest.h>

namespace rve {
namespace {

TEST(Shells, CubeIsOneShell) {
  Tow cube = test::make_cube(Vec3::Zero(), 1.0);
  Shells s = compute_shells(cube);
  EXPECT_EQ(s.count, 1);
}

TEST(Shells, TwoDisjointCubesAreTwoShellsNumberedByFirstTriangle) {
  Tow a = test::make_cube(Vec3::Zero(), 1.0);
  Tow b = test::make_cube(Vec3(3, 0, 0), 1.0);
  // Interleave: b's triangles first, then a's, in one tow.
  Tow t;
  t.vertices = b.vertices;
  t.vertices.insert(t.vertices.end(), a.vertices.begin(), a.vertices.end());
  t.triangles = b.triangles;
  for (Tri f : a.triangles) t.triangles.push_back({f[0] + 8, f[1] + 8, f[2] + 8});
  Shells s = compute_shells(t);
  ASSERT_EQ(s.count, 2);
  EXPECT_EQ(s.shell.front(), 0);
  EXPECT_EQ(s.shell.back(), 1);
}

TEST(Rve, CountsAndBounds) {
  Rve r;
  r.tows.push_back(test::make_cube(Vec3::Zero(), 1.0));
  r.tows.push_back(test::make_cube(Vec3(2, 0, 0), 1.0));
  EXPECT_EQ(r.num_triangles(), 24u);
  EXPECT_EQ(r.num_vertices(), 16u);
  EXPECT_DOUBLE_EQ(r.bounds().max.x(), 3.0);
}

}  // namespace
}  // namespace rve
