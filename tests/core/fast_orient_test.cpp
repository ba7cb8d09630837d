// core/fast_orient.h against core/predicates.h (CGAL's exact predicates) on
// random, exactly coplanar, nearly coplanar and extreme-magnitude inputs.
#include "core/fast_orient.h"

#include "core/predicates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace rve {
namespace {

// Checks fast_orient3d and OrientPlane against orient3d on every 4-subset
// order of `pts` drawn at random; returns how many exact zeros it saw.
int64_t compare3(const std::vector<Vec3>& pts, std::mt19937_64& rng, int draws) {
  std::uniform_int_distribution<size_t> pick(0, pts.size() - 1);
  int64_t zeros = 0;
  for (int k = 0; k < draws; ++k) {
    const Vec3 &a = pts[pick(rng)], &b = pts[pick(rng)], &c = pts[pick(rng)], &d = pts[pick(rng)];
    const int want = orient3d(a, b, c, d);
    EXPECT_EQ(fast_orient3d(a, b, c, d), want) << a.transpose() << " | " << b.transpose() << " | "
                                               << c.transpose() << " | " << d.transpose();
    EXPECT_EQ(OrientPlane(a, b, c).side(d), want);
    zeros += want == 0;
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_EQ(fast_orient2d_drop(a, b, c, axis), orient2d_drop(a, b, c, axis)) << axis;
    }
  }
  return zeros;
}

TEST(FastOrient, RandomPoints) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> pts;
  for (int i = 0; i < 200; ++i) pts.push_back({u(rng), u(rng), u(rng)});
  compare3(pts, rng, 20000);
}

TEST(FastOrient, StructuredGridsAreExactlyCoplanar) {
  // A swept section: the same (y, z) pairs at several x, as on the straight
  // parts of a generated tow, and a grid in a plane x = const.
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> pts;
  std::vector<std::pair<double, double>> section;
  for (int i = 0; i < 6; ++i) section.push_back({0.3 * u(rng), 0.1 * u(rng)});
  for (int k = 0; k < 8; ++k) {
    const double x = 1.0 + 0.0123456789 * k;
    for (auto [y, z] : section) pts.push_back({x, y, z});
  }
  for (int i = 0; i < 6; ++i) pts.push_back({0.75, u(rng), u(rng)});
  const int64_t zeros = compare3(pts, rng, 40000);
  EXPECT_GT(zeros, 2000);
}

TEST(FastOrient, NearlyCoplanarAndUlpPerturbed) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const Vec3 o{0.2, -0.4, 0.9}, v{0.31, 0.77, -0.12}, w{-0.5, 0.13, 0.41};
  std::vector<Vec3> pts;
  for (int i = 0; i < 60; ++i) {
    Vec3 p = o + u(rng) * v + u(rng) * w;  // rounded: on the plane to within rounding
    if (i % 3 == 1) p.x() = std::nextafter(p.x(), 2.0);
    if (i % 3 == 2) p.z() = std::nextafter(p.z(), -2.0);
    pts.push_back(p);
  }
  // Points on axis-aligned lines and planes with ulp steps.
  for (int i = 0; i < 20; ++i) {
    double x = 0.5;
    for (int s = 0; s < i; ++s) x = std::nextafter(x, 1.0);
    pts.push_back({x, 0.25, 0.125});
    pts.push_back({0.5, x, 0.125});
  }
  const int64_t zeros = compare3(pts, rng, 60000);
  EXPECT_GT(zeros, 100);
}

TEST(FastOrient, ExtremeMagnitudesFallBack) {
  std::mt19937_64 rng(4);
  std::vector<Vec3> pts;
  const double mags[] = {1e-300, 1e-160, 1e-40, 1.0, 1e40, 3e38};
  for (double m : mags) {
    pts.push_back({m, 0, 0});
    pts.push_back({0, m, 0});
    pts.push_back({m, m, m});
    pts.push_back({-m, 2 * m, 0.5 * m});
    pts.push_back({std::numeric_limits<double>::denorm_min(), m, -m});
  }
  compare3(pts, rng, 40000);
}

// A point at the coordinates of a corner of the plane's own triangle (as
// triangles of two tows sharing corners give it): zero, as the exact
// predicate says, whatever the magnitudes (the slow path answers it without
// the exact sum), with -0 for 0 and on degenerate triangles too; and in 2D,
// two of the three points the same in the projection.
TEST(FastOrient, ACornerOfThePlaneIsOnIt) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const double mags[] = {1e-300, 1e-40, 1.0, 1e40};
  int64_t checked = 0;
  for (double m : mags) {
    for (int n = 0; n < 500; ++n) {
      Vec3 p[3] = {m * Vec3(u(rng), u(rng), u(rng)), m * Vec3(u(rng), u(rng), u(rng)), m * Vec3(u(rng), u(rng), u(rng))};
      if (n % 5 == 1) p[1] = p[0];                              // a repeated corner
      if (n % 5 == 2) p[2] = p[0] + 0.5 * (p[1] - p[0]);        // collinear up to rounding
      if (n % 5 == 3) p[0].x() = 0.0, p[1].x() = 0.0;           // zeros, the copy below -0
      for (int k = 0; k < 3; ++k) {
        Vec3 d = p[k];
        if (n % 5 == 3 && d.x() == 0.0) d.x() = -0.0;
        const int want = orient3d(p[0], p[1], p[2], d);
        EXPECT_EQ(want, 0);
        EXPECT_EQ(OrientPlane(p[0], p[1], p[2]).side(d), want) << m << " " << n << " " << k;
        EXPECT_EQ(fast_orient3d(p[0], p[1], p[2], d), want);
        // Two equal corners of the plane (the interval comparisons' tetrahedra on shared points).
        const Vec3 q = m * Vec3(u(rng), u(rng), u(rng));
        EXPECT_EQ(fast_orient3d(d, p[(k + 1) % 3], d, q), orient3d(d, p[(k + 1) % 3], d, q));
        EXPECT_EQ(fast_orient3d(p[(k + 1) % 3], d, d, q), orient3d(p[(k + 1) % 3], d, d, q));
        EXPECT_EQ(fast_orient3d(d, d, p[(k + 1) % 3], q), orient3d(d, d, p[(k + 1) % 3], q));
        for (int axis = 0; axis < 3; ++axis) {
          // c at a, at b, and a at b (projected), against the exact 2D predicate.
          EXPECT_EQ(fast_orient2d_drop(p[0], p[1], p[0], axis), orient2d_drop(p[0], p[1], p[0], axis));
          EXPECT_EQ(fast_orient2d_drop(p[0], p[1], p[1], axis), orient2d_drop(p[0], p[1], p[1], axis));
          EXPECT_EQ(fast_orient2d_drop(p[0], p[0], p[2], axis), orient2d_drop(p[0], p[0], p[2], axis));
        }
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 4 * 500 * 3);
}

// The filter alone: a sign only where it is the exact one, 0 on exactly
// collinear points and on ulp-close ones it cannot settle, and for coordinates
// too small to bound.
TEST(FastOrient, FilteredOrient2dDropIsExactWhereItAnswers) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int64_t answered = 0, undecided = 0;
  for (int n = 0; n < 20000; ++n) {
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    // Every fourth c on the segment ab, up to rounding: the hard cases.
    const double t = u(rng);
    const Vec3 c = n % 4 == 0 ? Vec3(a + t * (b - a)) : Vec3(u(rng), u(rng), u(rng));
    for (int axis = 0; axis < 3; ++axis) {
      const int f = filtered_orient2d_drop(a, b, c, axis);
      if (f != 0) {
        EXPECT_EQ(f, orient2d_drop(a, b, c, axis));
        ++answered;
      } else {
        ++undecided;
      }
      EXPECT_EQ(fast_orient2d_drop(a, b, c, axis), orient2d_drop(a, b, c, axis));
    }
  }
  EXPECT_GT(answered, 40000);
  EXPECT_GT(undecided, 0);
  EXPECT_EQ(filtered_orient2d_drop(Vec3(0, 0, 0), Vec3(1, 1, 1), Vec3(2, 2, 2), 2), 0);
  EXPECT_EQ(filtered_orient2d_drop(Vec3(0, 0, 0), Vec3(1e-300, 0, 0), Vec3(0, 1e-300, 0), 2), 0);
  EXPECT_EQ(filtered_orient2d_drop(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), 2), 1);
  EXPECT_EQ(filtered_orient2d_drop(Vec3(0, 0, 0), Vec3(0, 1, 0), Vec3(1, 0, 0), 2), -1);
}

}  // namespace
}  // namespace rve
