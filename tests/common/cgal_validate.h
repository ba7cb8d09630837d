// CGAL oracles for validation: facts about a tow computed by CGAL alone, so
// that validate_tow's counts can be checked against an independent code.
//
// CGAL-free header; tests/common/cgal_validate.cpp does the CGAL work.
// Thread-safety: reentrant; each call copies the tow.
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve::test {

// The tow as a CGAL::Surface_mesh (Epick) and what CGAL's PMP says about it.
struct CgalSurfaceFacts {
  std::string error;           // empty when Surface_mesh accepted every triangle
  int64_t components = 0;      // PMP::connected_components (through edges)
  int64_t border_edges = 0;    // edges with a border halfedge
  bool closed = false;         // CGAL::is_closed
  // Per component, in CGAL's component order; only when closed.
  std::vector<double> component_volumes;  // PMP::volume, signed
  std::vector<bool> component_outward;    // PMP::is_outward_oriented
  double area = 0;             // PMP::area of the whole mesh
};
CgalSurfaceFacts cgal_surface_facts(const Tow& tow);

// Number of triangles whose corners are collinear or coincide, decided with
// CGAL::Exact_rational arithmetic on the cross product (no filter).
int64_t cgal_count_zero_area_exact(const Tow& tow);

// The same test for one triangle.
bool cgal_zero_area_exact(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace rve::test
