#include "cgal_do_intersect.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/intersection.h>
#include <CGAL/Surface_mesh.h>

#include <stdexcept>
#include <string>

namespace rve::test {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;

Mesh to_mesh(const Tow& t) {
  Mesh m;
  std::vector<Mesh::Vertex_index> vi;
  vi.reserve(t.vertices.size());
  for (const Vec3& p : t.vertices) vi.push_back(m.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z())));
  const int64_t nv = static_cast<int64_t>(t.vertices.size());
  for (size_t f = 0; f < t.triangles.size(); ++f) {
    const Tri& tri = t.triangles[f];
    const std::string where = "tow '" + t.name + "': triangle " + std::to_string(f);
    for (int32_t v : tri) {
      if (v < 0 || v >= nv) throw std::runtime_error(where + ": vertex index out of range");
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
      throw std::runtime_error(where + ": repeated vertex index");
    }
    if (m.add_face(vi[tri[0]], vi[tri[1]], vi[tri[2]]) == Mesh::null_face()) {
      throw std::runtime_error(where + ": not addable to a Surface_mesh");
    }
  }
  return m;
}

}  // namespace

bool cgal_do_intersect(const Tow& a, const Tow& b) {
  const Mesh ma = to_mesh(a), mb = to_mesh(b);
  return CGAL::Polygon_mesh_processing::do_intersect(ma, mb);
}

std::vector<std::pair<int32_t, int32_t>> cgal_intersecting_pairs(const std::vector<Tow>& tows) {
  std::vector<Mesh> meshes;
  std::vector<Box3> boxes;
  meshes.reserve(tows.size());
  for (const Tow& t : tows) {
    meshes.push_back(to_mesh(t));
    boxes.push_back(t.bounds());
  }
  std::vector<std::pair<int32_t, int32_t>> out;
  for (size_t i = 0; i < tows.size(); ++i) {
    for (size_t j = i + 1; j < tows.size(); ++j) {
      if (!boxes[i].overlaps(boxes[j])) continue;
      if (CGAL::Polygon_mesh_processing::do_intersect(meshes[i], meshes[j])) {
        out.emplace_back(static_cast<int32_t>(i), static_cast<int32_t>(j));
      }
    }
  }
  return out;
}

}  // namespace rve::test
