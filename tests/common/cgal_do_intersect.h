// CGAL oracle for "do two tow surfaces meet": PMP::do_intersect on
// CGAL::Surface_mesh<Epick::Point_3> copies (exact predicates), surfaces
// only (no test of one volume inside the other). Touching counts as meeting.
//
// CGAL-free header; the CGAL work is in cgal_do_intersect.cpp.
// Thread-safety: reentrant (each call copies its tows).
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <utility>
#include <vector>

namespace rve::test {

// True when the surfaces of `a` and `b` share a point. Throws
// std::runtime_error naming the tow when a tow is not a valid Surface_mesh
// (index out of range, repeated index, non-manifold or misoriented).
bool cgal_do_intersect(const Tow& a, const Tow& b);

// Every pair (i, j), i < j, of `tows` whose surfaces meet, sorted; pairs
// whose bounding boxes are disjoint are skipped without calling CGAL.
std::vector<std::pair<int32_t, int32_t>> cgal_intersecting_pairs(const std::vector<Tow>& tows);

}  // namespace rve::test
