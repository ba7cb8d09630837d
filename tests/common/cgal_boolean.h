// CGAL oracle for overlap resolution (core/resolve.h): the volume of the
// intersection of two tows by PMP::corefine_and_compute_intersection.
//
// CGAL-free header; tests/common/cgal_boolean.cpp works on
// CGAL::Surface_mesh<Epeck::Point_3> copies (exact constructions, so two
// surfaces that share triangles, as a resolved pair does, are cut exactly),
// and measures the result's volume with PMP::volume in the exact kernel,
// rounded to double at the end.
//
// Thread-safety: reentrant; each call copies its tows.
#pragma once

#include "core/rve.h"

#include <string>
#include <vector>

namespace rve::test {

struct CgalBoolean {
  std::string error;       // empty on success; else CGAL's exception or the refused input
  double volume = 0;       // volume of a intersected with b
  int64_t triangles = 0;   // of the result
  double seconds = 0;      // corefine_and_compute_intersection alone
  bool ok() const { return error.empty(); }
};

// Volume of a ^ b (both closed, outward, without self-intersections).
CgalBoolean cgal_intersection_volume(const Tow& a, const Tow& b);

// Volume of the intersection of all `tows` (at least one), intersected in
// order; seconds sums the boolean calls.
CgalBoolean cgal_intersection_volume(const std::vector<const Tow*>& tows);

}  // namespace rve::test
