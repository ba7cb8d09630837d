// Exact geometric predicates on double coordinates.
//
// The signs are exact (CGAL's filtered Epick predicates: a floating-point
// filter with an exact fallback), so the topology built on them is exact even
// where the float computation is close to zero. CGAL stays in predicates.cpp.
#pragma once

#include "core/types.h"

namespace rve {

// Sign of det[b - a, c - a, d - a]: +1 when d lies on the side of plane (a, b, c)
// that the normal (b - a) x (c - a) points to, -1 on the other side, 0 when
// the four points are coplanar.
int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// Sign of the 2D orientation of (a, b, c) after dropping coordinate `axis`
// (0, 1 or 2): the points are projected to the other two coordinates in
// cyclic order (axis 2 -> (x, y), axis 0 -> (y, z), axis 1 -> (z, x)).
int orient2d_drop(const Vec3& a, const Vec3& b, const Vec3& c, int axis);

// True when a, b, c are exactly collinear (or coincide).
bool collinear3d(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace rve
