#include "cgal_boolean.h"
#include "cgal_surface_mesh.h"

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
