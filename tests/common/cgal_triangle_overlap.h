// CGAL oracle for core/shared_contact.h: the exact intersection of two
// triangles (Epeck), compared with the convex hull of their shared corners.
#pragma once

#include "core/types.h"

namespace rve::test {

// True when triangles A and B intersect in more than the convex hull of
// their bitwise-shared corners (empty, a point, an edge, the triangle),
// computed with CGAL::intersection in exact arithmetic. Throws
// std::invalid_argument when either triangle has zero area (CGAL's
// precondition).
bool cgal_meet_beyond_shared(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                             const Vec3& b1, const Vec3& b2);

}  // namespace rve::test
