// CGAL oracle for overlap resolution (core/resolve.h): the volume of the
// intersection of two tows by PMP::corefine_and_compute_intersection.
//
// CGAL-free header; tests/common/cgal_boolean.cpp works on
// CGAL::Surface_mesh<Epeck::Point_3> copies (exact constructions, so two
// surfaces that share triangles, as a resolved pair does, are cut exactly),
// and measures the result's volume with PMP::volume in the exact kernel,
// rounded to double at the end.
//
// Where corefinement cannot run (CGAL 5.5 segfaults in
// Intersect_coplanar_faces_3 on the TexGen plain weave's resolved pairs),
// cgal_points_inside_both samples the pair instead: points in the common box,
// each classified against both tows by CGAL::Side_of_triangle_mesh (an AABB
// tree, exact predicates); a point strictly inside both is overlap.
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

struct CgalSampling {
  std::string error;
  int64_t samples = 0;      // points in the common box (0 when the boxes do not meet)
  int64_t inside_both = 0;  // strictly inside a and b
  int64_t inside_a = 0, inside_b = 0;  // strictly inside each
  double box_volume = 0;    // of the common box
};

// `n` points on a regular jittered grid over the common box of a and b
// (deterministic for a seed), classified against both.
CgalSampling cgal_points_inside_both(const Tow& a, const Tow& b, int64_t n, uint32_t seed = 1);

}  // namespace rve::test
