// The self-intersection check refuses only tows that cross themselves:
// transversal crossings, and crossings along an edge lying in another
// triangle's plane (the two triangles at that edge on opposite sides); a tow
// that only touches itself is reported as a self-contact.
#include "parallel/detect.h"

#include "test_common.h"

#include <gtest/gtest.h>

#include <vector>

namespace rve::parallel {
namespace {

// `b` appended to `a` as more triangles of the same tow.
Tow merged(Tow a, const Tow& b) {
  const int32_t base = static_cast<int32_t>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Tri f : b.triangles) a.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  return a;
}

// An octahedron centred at c with half-diagonal r (8 outward triangles).
Tow octahedron(const Vec3& c, double r) {
  Tow t;
  t.name = "octa";
  t.vertices = {c + Vec3(r, 0, 0), c + Vec3(-r, 0, 0), c + Vec3(0, r, 0),
                c + Vec3(0, -r, 0), c + Vec3(0, 0, r), c + Vec3(0, 0, -r)};
  t.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return t;
}

TEST(SelfCheck, TransversalCrossingRefuses) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0), test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0));
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 0);
  EXPECT_FALSE(s[0].examples.empty());
}

// The octahedron's four equator edges lie in the cube's top plane z = 1 and
// its faces meet that plane nowhere else: every hit is an on-edge one, and
// the faces at each equator edge lie on opposite sides, so the tow crosses.
TEST(SelfCheck, CrossingAlongEdgesInAPlaneRefuses) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0), octahedron(Vec3(0.5, 0.5, 1.0), 0.25));
  const std::vector<SelfIntersection> s = find_self_intersections({t});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_GT(s[0].triangle_pairs, 0);
}

// A box standing on the cube's top face: coplanar faces, no crossing.
TEST(SelfCheck, TouchingItselfIsAContactNotARefusal) {
  const Tow t = merged(test::make_cube(Vec3(0, 0, 0), 1.0),
                       test::make_box(Vec3(0.25, 0.25, 1.0), Vec3(0.75, 0.75, 1.5)));
  EXPECT_TRUE(find_self_intersections({t}).empty());
  const DetectResult r = detect({t});
  EXPECT_TRUE(r.self_intersections.empty());
  ASSERT_EQ(r.self_contacts.size(), 1u);
  EXPECT_EQ(r.self_contacts[0].tow, 0);
  EXPECT_GT(r.self_contacts[0].contact_pairs, 0);
}

}  // namespace
}  // namespace rve::parallel
