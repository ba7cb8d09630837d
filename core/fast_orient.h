// Exact orientation signs, fast on the inputs the narrow phase sees most:
// a floating-point filter with a static error bound (Shewchuk's bounds,
// doubled), then, where the filter cannot decide, an exact evaluation by
// expansion arithmetic when the coordinate differences are exact doubles
// (the common case for near-coplanar or exactly coplanar pieces of a
// structured tow surface, where CGAL's filter would go to multi-precision),
// and otherwise core/predicates.h (CGAL's filtered exact predicates).
//
// Every answer is the exact sign, identical to core/predicates.h for every
// input (tests/core/fast_orient_test.cpp compares them).
//
// Thread-safety: pure functions.
#pragma once

#include "core/predicates.h"
#include "core/types.h"

#include <cmath>

namespace rve {

namespace fast_orient_detail {
inline constexpr double kEps = 1.1102230246251565e-16;  // 2^-53
// Shewchuk's o3derrboundA and ccwerrboundA, doubled as a margin.
inline constexpr double kO3dBound = 2 * (7.0 + 56.0 * kEps) * kEps;
inline constexpr double kO2dBound = 2 * (3.0 + 16.0 * kEps) * kEps;
// Bounds below this may hide underflow in the filter: decided exactly instead.
inline constexpr double kMinBound = 1e-280;

// Exact sign of det[v; w; u] (rows) of exact-difference rows, or 2 when the
// magnitudes are outside the range where the expansion stays exact.
int det3_sign_exact(const double v[3], const double w[3], const double u[3]);
// Exact sign of v0 * w1 - v1 * w0, or 2 as above.
int det2_sign_exact(double v0, double v1, double w0, double w1);
// Whether x - y is exactly representable (computed as d).
inline bool exact_diff(double x, double y, double d) {
  const double bv = x - d, av = d + bv, br = bv - y, ar = x - av;
  return ar + br == 0.0;
}
}  // namespace fast_orient_detail

// The plane through (a, b, c), prepared for many orient3d(a, b, c, d) calls.
class OrientPlane {
 public:
  OrientPlane(const Vec3& a, const Vec3& b, const Vec3& c) : a_(&a), b_(&b), c_(&c) {
    for (int k = 0; k < 3; ++k) v_[k] = b[k] - a[k], w_[k] = c[k] - a[k];
    const double p1 = v_[1] * w_[2], p2 = v_[2] * w_[1];
    const double q1 = v_[2] * w_[0], q2 = v_[0] * w_[2];
    const double r1 = v_[0] * w_[1], r2 = v_[1] * w_[0];
    m_[0] = p1 - p2, m_[1] = q1 - q2, m_[2] = r1 - r2;
    perm_[0] = std::abs(p1) + std::abs(p2);
    perm_[1] = std::abs(q1) + std::abs(q2);
    perm_[2] = std::abs(r1) + std::abs(r2);
  }

  // The sign of orient3d(a, b, c, d) (core/predicates.h), exact.
  int side(const Vec3& d) const {
    double u[3];
    const int s = filtered_side(d, u);
    return s != 0 ? s : slow_side(d, u);
  }

  // The sign when the floating-point filter certifies it, else 0 (unknown,
  // not "on the plane"). u receives d - a.
  int filtered_side(const Vec3& d, double u[3]) const {
    for (int k = 0; k < 3; ++k) u[k] = d[k] - (*a_)[k];
    const double det = u[0] * m_[0] + u[1] * m_[1] + u[2] * m_[2];
    const double bound = fast_orient_detail::kO3dBound *
                         (std::abs(u[0]) * perm_[0] + std::abs(u[1]) * perm_[1] + std::abs(u[2]) * perm_[2]);
    if (bound >= fast_orient_detail::kMinBound) {
      if (det > bound) return 1;
      if (-det > bound) return -1;
    }
    return 0;
  }

  // The floating-point normal (b - a) x (c - a), as the filter uses it.
  const double* normal() const { return m_; }

 private:
  int slow_side(const Vec3& d, const double u[3]) const;

  const Vec3 *a_, *b_, *c_;
  double v_[3], w_[3], m_[3], perm_[3];
};

// orient3d (core/predicates.h), exact, usually without multi-precision.
inline int fast_orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return OrientPlane(a, b, c).side(d);
}

namespace fast_orient_detail {
int orient2d_slow(const Vec3& a, const Vec3& b, const Vec3& c, int axis, int i, int j);
}

// orient2d_drop's floating-point filter alone: +1 or -1 where the double
// evaluation certainly has orient2d_drop's sign, 0 where it cannot tell (the
// exact sign may then be anything, 0 included).
inline int filtered_orient2d_drop(const Vec3& a, const Vec3& b, const Vec3& c, int axis) {
  // The projected coordinates in cyclic order after `axis`.
  const int i = axis == 0 ? 1 : (axis == 1 ? 2 : 0);
  const int j = axis == 0 ? 2 : (axis == 1 ? 0 : 1);
  const double l = (b[i] - a[i]) * (c[j] - a[j]);
  const double r = (b[j] - a[j]) * (c[i] - a[i]);
  const double det = l - r;
  const double bound = fast_orient_detail::kO2dBound * (std::abs(l) + std::abs(r));
  if (bound >= fast_orient_detail::kMinBound) {
    if (det > bound) return 1;
    if (-det > bound) return -1;
  }
  return 0;
}

// orient2d_drop (core/predicates.h), exact, usually without multi-precision.
inline int fast_orient2d_drop(const Vec3& a, const Vec3& b, const Vec3& c, int axis) {
  if (const int s = filtered_orient2d_drop(a, b, c, axis)) return s;
  const int i = axis == 0 ? 1 : (axis == 1 ? 2 : 0);
  const int j = axis == 0 ? 2 : (axis == 1 ? 0 : 1);
  return fast_orient_detail::orient2d_slow(a, b, c, axis, i, j);
}

}  // namespace rve
