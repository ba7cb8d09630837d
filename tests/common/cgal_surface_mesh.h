// A tow as a CGAL Surface_mesh, for the CGAL oracles (any kernel). Include
// only from the oracles' .cpp files: it pulls in no CGAL header itself, but
// it is only meant for translation units that already include CGAL.
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve::test {

// Adds the vertices and triangles of `t` to `m` (a CGAL::Surface_mesh).
// Returns an empty string, or what stops the tow from being a Surface_mesh,
// naming the tow and the triangle.
template <class Mesh>
std::string to_surface_mesh(const Tow& t, Mesh& m) {
  using Point = typename Mesh::Point;
  const auto nv = static_cast<int64_t>(t.vertices.size());
  std::vector<typename Mesh::Vertex_index> vi;
  vi.reserve(t.vertices.size());
  using Size = typename Mesh::size_type;
  m.reserve(static_cast<Size>(nv), static_cast<Size>(3 * t.triangles.size()), static_cast<Size>(t.triangles.size()));
  for (const Vec3& p : t.vertices) vi.push_back(m.add_vertex(Point(p.x(), p.y(), p.z())));
  for (size_t f = 0; f < t.triangles.size(); ++f) {
    const Tri& tri = t.triangles[f];
    const std::string where = "tow '" + t.name + "': triangle " + std::to_string(f);
    for (int32_t v : tri) {
      if (v < 0 || v >= nv) return where + ": vertex index out of range";
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) return where + ": repeated index";
    if (m.add_face(vi[tri[0]], vi[tri[1]], vi[tri[2]]) == Mesh::null_face()) {
      return where + ": not addable to a Surface_mesh (non-manifold or misoriented)";
    }
  }
  return {};
}

}  // namespace rve::test
