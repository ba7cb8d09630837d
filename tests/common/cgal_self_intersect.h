// CGAL oracle for self-intersections of one tow: PMP::self_intersections on
// a CGAL::Surface_mesh<Epick::Point_3> copy (exact predicates), restricted to
// the pairs our self-check considers: triangles that share no vertex index.
// Touching counts as meeting.
//
// CGAL-free header; the CGAL work is in cgal_self_intersect.cpp.
// Thread-safety: reentrant (each call copies its tow).
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <utility>
#include <vector>

namespace rve::test {

// Every pair (i, j), i < j, of triangles of `t` sharing no vertex index whose
// triangles meet, sorted. Throws std::runtime_error naming the tow when it is
// not a valid Surface_mesh (index out of range, repeated index, non-manifold
// or misoriented).
std::vector<std::pair<int32_t, int32_t>> cgal_self_intersecting_pairs(const Tow& t);

}  // namespace rve::test
