#include "cgal_validate.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Exact_rational.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>


namespace rve::test {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

// Builds a mesh from the triangles of `tow` whose index is in `keep` (all when empty).
bool build(const Tow& tow, const std::vector<int32_t>& keep, Mesh& m, std::string& error) {
  std::vector<Mesh::Vertex_index> vid(tow.vertices.size());
  for (size_t v = 0; v < tow.vertices.size(); ++v) {
    const Vec3& p = tow.vertices[v];
    vid[v] = m.add_vertex(K::Point_3(p.x(), p.y(), p.z()));
  }
  auto add = [&](size_t f) {
    const Tri& t = tow.triangles[f];
    if (m.add_face(vid[t[0]], vid[t[1]], vid[t[2]]) == Mesh::null_face()) {
      error = "Surface_mesh refused triangle " + std::to_string(f);
      return false;
    }
    return true;
  };
  if (keep.empty()) {
    for (size_t f = 0; f < tow.triangles.size(); ++f) {
      if (!add(f)) return false;
    }
  } else {
    for (const int32_t f : keep) {
      if (!add(f)) return false;
    }
  }
  return true;
}

}  // namespace

CgalSurfaceFacts cgal_surface_facts(const Tow& tow) {
  CgalSurfaceFacts r;
  Mesh m;
  if (!build(tow, {}, m, r.error)) return r;
  auto fcc = m.add_property_map<Mesh::Face_index, std::size_t>("f:cc", 0).first;
  r.components = static_cast<int64_t>(PMP::connected_components(m, fcc));
  for (const auto h : m.halfedges()) r.border_edges += m.is_border(h);
  r.closed = CGAL::is_closed(m);
  r.area = PMP::area(m);
  if (!r.closed) return r;
  // One mesh per component, triangles in tow order.
  std::vector<std::vector<int32_t>> faces(r.components);
  int32_t f = 0;
  for (const auto fi : m.faces()) faces[fcc[fi]].push_back(f++);
  for (const auto& keep : faces) {
    Mesh c;
    std::string err;
    build(tow, keep, c, err);
    r.component_volumes.push_back(PMP::volume(c));
    r.component_outward.push_back(PMP::is_outward_oriented(c));
  }
  return r;
}

bool cgal_zero_area_exact(const Vec3& a, const Vec3& b, const Vec3& c) {
  using Q = CGAL::Exact_rational;
  const Q ux = Q(b.x()) - Q(a.x()), uy = Q(b.y()) - Q(a.y()), uz = Q(b.z()) - Q(a.z());
  const Q vx = Q(c.x()) - Q(a.x()), vy = Q(c.y()) - Q(a.y()), vz = Q(c.z()) - Q(a.z());
  return uy * vz - uz * vy == 0 && uz * vx - ux * vz == 0 && ux * vy - uy * vx == 0;
}

int64_t cgal_count_zero_area_exact(const Tow& tow) {
  int64_t n = 0;
  for (const Tri& t : tow.triangles) {
    n += cgal_zero_area_exact(tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
  }
  return n;
}

}  // namespace rve::test
