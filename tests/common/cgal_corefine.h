// CGAL oracle for embedding: what PMP::corefine does to two tow surfaces, and
// how that compares with our curve edges.
//
// CGAL-free header; tests/common/cgal_corefine.cpp does the CGAL work on
// CGAL::Surface_mesh<Epick::Point_3> copies of the tows (Epick: corefine
// decides with exact predicates and rounds its new points to double).
//
// Thread-safety: reentrant; each call copies its tows.
#pragma once

#include "core/rve.h"
#include "core/types.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace rve::test {

using Segment3 = std::pair<Vec3, Vec3>;

struct CgalCorefine {
  std::string error;  // empty on success; else CGAL's exception or the tow it refused
  // Edges PMP::corefine marked in its edge_is_constrained_map: the edges along
  // the intersection of the two surfaces, in each corefined mesh.
  std::vector<Segment3> constrained_a, constrained_b;
  // Vertices corefine added to each mesh (those past the input's count).
  std::vector<Vec3> inserted_a, inserted_b;
  double seconds = 0;  // PMP::corefine alone
  bool ok() const { return error.empty(); }
};

// Corefines copies of `a` and `b`. Preconditions as for cgal_surface_intersection
// (valid Surface_mesh triangles), else `error` names the tow and triangle.
CgalCorefine cgal_corefine(const Tow& a, const Tow& b);

// How a set of CGAL constrained edges compares with our curve edges (both as
// 3D segments). An edge "matches" one of the other side when both endpoints
// agree within `tol` (absolute); an edge that matches none is still
// "covered" when its midpoint lies within `tol` of an edge of the other side
// (one side splits an edge the other does not, e.g. where curves of two pairs
// cross on a tow).
struct EdgeComparison {
  int64_t cgal_edges = 0, our_edges = 0;
  int64_t cgal_matched = 0;   // CGAL edges with an endpoint match among ours
  int64_t cgal_covered = 0;   // CGAL edges matched or with their midpoint on one of ours
  int64_t ours_matched = 0;   // our edges with an endpoint match among CGAL's
  int64_t ours_covered = 0;   // our edges matched or with their midpoint on one of CGAL's
  double cgal_length = 0, our_length = 0;
  double max_endpoint_error = 0;  // over matched CGAL edges
};
EdgeComparison compare_edges(const std::vector<Segment3>& cgal, const std::vector<Segment3>& ours,
                             double tol);

// For each point of `inserted`, the distance to the nearest of `curve_points`
// (brute force): the largest such distance and how many exceed `tol`.
struct NearestReport {
  int64_t points = 0;
  int64_t farther_than_tol = 0;
  double max_distance = 0;
};
NearestReport nearest_distances(const std::vector<Vec3>& inserted,
                                const std::vector<Vec3>& curve_points, double tol);

}  // namespace rve::test
