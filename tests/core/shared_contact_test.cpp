// meet_beyond_shared (core/shared_contact.h): constructed cases with known
// answers, and random triangles on a small integer grid (exact in double)
// against CGAL's exact intersection.
#include "core/shared_contact.h"

#include "cgal_triangle_overlap.h"
#include "core/predicates.h"

#include <gtest/gtest.h>

#include <random>

namespace rve {
namespace {

const Vec3 kC(0, 0, 0), kB1(1, 0, 0), kB2(0, 1, 0);  // B in z = 0, wedge = first quadrant

TEST(SharedContact, OneCornerPlaneCutOutsideTheWedge) {
  EXPECT_FALSE(meet_beyond_shared(kC, Vec3(-1, -1, 1), Vec3(-1, -1, -1), kC, kB1, kB2));
}

TEST(SharedContact, OneCornerPlaneCutInsideTheWedge) {
  EXPECT_TRUE(meet_beyond_shared(kC, Vec3(1, 1, 1), Vec3(1, 1, -1), kC, kB1, kB2));
}

TEST(SharedContact, OneCornerOtherCornersOnOneSide) {
  EXPECT_FALSE(meet_beyond_shared(kC, Vec3(1, 1, 1), Vec3(1, 0.5, 2), kC, kB1, kB2));
}

TEST(SharedContact, OneCornerCutAlongAnEdgeOfTheOther) {
  // plane(B) cuts A along c -> (1, 0, 0), B's edge: they share a segment.
  EXPECT_TRUE(meet_beyond_shared(kC, Vec3(1, 0, 1), Vec3(1, 0, -1), kC, kB1, kB2));
}

TEST(SharedContact, OneCornerOtherCornerInThePlane) {
  EXPECT_TRUE(meet_beyond_shared(kC, Vec3(0.2, 0.3, 0), Vec3(-1, -1, 1), kC, kB1, kB2));
  EXPECT_FALSE(meet_beyond_shared(kC, Vec3(-0.2, -0.3, 0), Vec3(-1, -1, 1), kC, kB1, kB2));
}

TEST(SharedContact, SharedEdge) {
  EXPECT_FALSE(meet_beyond_shared(kC, kB1, Vec3(0, 0, 1), kB1, kC, kB2));  // a fold of 90 degrees
  // Coplanar on one side of the edge: overlap (and conservatively on the other side too).
  EXPECT_TRUE(meet_beyond_shared(kC, kB1, Vec3(0.5, 0.5, 0), kB1, kC, kB2));
}

TEST(SharedContact, SameTriangleIsACoincidentPatch) {
  EXPECT_FALSE(meet_beyond_shared(kC, kB1, kB2, kB2, kB1, kC));
}

TEST(SharedContact, NoSharedCorner) {
  EXPECT_FALSE(meet_beyond_shared(Vec3(0, 0, 1), Vec3(1, 0, 1), Vec3(0, 1, 1), kC, kB1, kB2));
  EXPECT_TRUE(meet_beyond_shared(Vec3(0.1, 0.1, -1), Vec3(0.1, 0.1, 1), Vec3(0.5, 0.1, 0), kC, kB1, kB2));
}

// Random pairs sharing 0, 1 or 2 corners on the grid {-2..2}^3. The function
// is conservative on coplanar and zero-area cases (documented), so those are
// left out of the comparison; every other answer must be CGAL's.
TEST(SharedContact, MatchesCgalOnRandomGridTriangles) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> d(-2, 2);
  auto rp = [&] { return Vec3(d(rng), d(rng), d(rng)); };
  auto flat = [](const Vec3& p, const Vec3& q, const Vec3& r) { return collinear3d(p, q, r); };
  int compared = 0, beyond = 0;
  for (int it = 0; it < 20000; ++it) {
    const int shared = it % 3;
    Vec3 a[3] = {rp(), rp(), rp()}, b[3] = {rp(), rp(), rp()};
    for (int k = 0; k < shared; ++k) b[k] = a[k];
    std::swap(b[0], b[2]);  // shared corners at other positions in B
    if (flat(a[0], a[1], a[2]) || flat(b[0], b[1], b[2])) continue;
    bool coplanar = true;
    for (const Vec3& p : a) coplanar = coplanar && orient3d(b[0], b[1], b[2], p) == 0;
    if (coplanar) continue;
    const bool ours = meet_beyond_shared(a[0], a[1], a[2], b[0], b[1], b[2]);
    const bool cgal = test::cgal_meet_beyond_shared(a[0], a[1], a[2], b[0], b[1], b[2]);
    ASSERT_EQ(ours, cgal) << "case " << it << ": A (" << a[0].transpose() << " | " << a[1].transpose() << " | "
                          << a[2].transpose() << ") B (" << b[0].transpose() << " | " << b[1].transpose()
                          << " | " << b[2].transpose() << ")";
    ++compared;
    beyond += ours;
  }
  EXPECT_GT(compared, 10000);
  EXPECT_GT(beyond, 1000);
  EXPECT_GT(compared - beyond, 1000);
}

}  // namespace
}  // namespace rve
