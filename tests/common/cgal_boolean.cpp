#include "cgal_boolean.h"
#include "cgal_surface_mesh.h"

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <random>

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

CgalSampling cgal_points_inside_both(const Tow& a, const Tow& b, int64_t n, uint32_t seed) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using M = CGAL::Surface_mesh<K::Point_3>;
  CgalSampling out;
  M ma, mb;
  if (std::string e = to_surface_mesh(a, ma); !e.empty()) return out.error = e, out;
  if (std::string e = to_surface_mesh(b, mb); !e.empty()) return out.error = e, out;
  const Box3 ba = a.bounds(), bb = b.bounds();
  const Vec3 lo = ba.min.cwiseMax(bb.min), hi = ba.max.cwiseMin(bb.max);
  if ((lo.array() >= hi.array()).any() || n <= 0) return out;
  out.box_volume = (hi - lo).prod();
  const CGAL::Side_of_triangle_mesh<M, K> in_a(ma), in_b(mb);
  // A grid of about n cells, one point per cell at a random place in it.
  const double cell = std::cbrt(out.box_volume / static_cast<double>(n));
  int64_t c[3];
  for (int k = 0; k < 3; ++k) c[k] = std::max<int64_t>(1, static_cast<int64_t>(std::ceil((hi[k] - lo[k]) / cell)));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int64_t i = 0; i < c[0]; ++i)
    for (int64_t j = 0; j < c[1]; ++j)
      for (int64_t k = 0; k < c[2]; ++k) {
        const K::Point_3 p(lo[0] + (hi[0] - lo[0]) * (static_cast<double>(i) + u(rng)) / static_cast<double>(c[0]),
                           lo[1] + (hi[1] - lo[1]) * (static_cast<double>(j) + u(rng)) / static_cast<double>(c[1]),
                           lo[2] + (hi[2] - lo[2]) * (static_cast<double>(k) + u(rng)) / static_cast<double>(c[2]));
        ++out.samples;
        const bool ia = in_a(p) == CGAL::ON_BOUNDED_SIDE, ib = in_b(p) == CGAL::ON_BOUNDED_SIDE;
        out.inside_a += ia, out.inside_b += ib, out.inside_both += ia && ib;
      }
  return out;
}

}  // namespace rve::test
