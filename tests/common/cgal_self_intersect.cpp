#include "cgal_self_intersect.h"

#include "cgal_surface_mesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <iterator>
#include <stdexcept>

namespace rve::test {

std::vector<std::pair<int32_t, int32_t>> cgal_self_intersecting_pairs(const Tow& t) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
  Mesh m;
  if (const std::string bad = to_surface_mesh(t, m); !bad.empty()) throw std::runtime_error(bad);
  std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> faces;
  CGAL::Polygon_mesh_processing::self_intersections(m, std::back_inserter(faces));
  // Faces were added in triangle order, so a face index is the triangle index.
  std::vector<std::pair<int32_t, int32_t>> out;
  for (const auto& [f, g] : faces) {
    const auto i = static_cast<int32_t>(f.idx()), j = static_cast<int32_t>(g.idx());
    const Tri& a = t.triangles[i];
    const Tri& b = t.triangles[j];
    bool shared = false;
    for (int32_t u : a) shared |= u == b[0] || u == b[1] || u == b[2];
    if (!shared) out.emplace_back(std::min(i, j), std::max(i, j));
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace rve::test
