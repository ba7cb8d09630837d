#include "cgal_boolean.h"

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Surface_mesh.h>

#include <chrono>
#include <exception>

namespace rve::test {
namespace {

using Kernel = CGAL::Exact_predicates_exact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

std::string to_surface_mesh(const Tow& t, Mesh& m) {
  const auto nv = static_cast<int64_t>(t.vertices.size());
  std::vector<Mesh::Vertex_index> vi;
  vi.reserve(t.vertices.size());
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

}  // namespace

CgalBoolean cgal_intersection_volume(const std::vector<const Tow*>& tows) {
  CgalBoolean out;
  if (tows.empty()) return out.error = "no tows", out;
  Mesh acc;
  if (std::string e = to_surface_mesh(*tows[0], acc); !e.empty()) return out.error = e, out;
  for (size_t i = 1; i < tows.size() && acc.number_of_faces() > 0; ++i) {
    Mesh next, res;
    if (std::string e = to_surface_mesh(*tows[i], next); !e.empty()) return out.error = e, out;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      if (!PMP::corefine_and_compute_intersection(acc, next, res)) {
        out.error = "PMP::corefine_and_compute_intersection: result not representable";
        return out;
      }
    } catch (const std::exception& e) {
      out.error = std::string("PMP::corefine_and_compute_intersection threw: ") + e.what();
      return out;
    }
    out.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    acc = std::move(res);
  }
  out.triangles = static_cast<int64_t>(acc.number_of_faces());
  if (acc.number_of_faces() == 0) return out;
  if (!CGAL::is_closed(acc)) {
    out.error = "intersection is not closed";
    return out;
  }
  out.volume = CGAL::to_double(PMP::volume(acc));
  return out;
}

CgalBoolean cgal_intersection_volume(const Tow& a, const Tow& b) {
  return cgal_intersection_volume(std::vector<const Tow*>{&a, &b});
}

}  // namespace rve::test
