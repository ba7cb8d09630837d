#include "cgal_corefine.h"
#include "cgal_surface_mesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>

namespace rve::test {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

Vec3 to_vec(const Point& p) { return {p.x(), p.y(), p.z()}; }

void collect(const Mesh& m, Mesh::Property_map<Mesh::Edge_index, bool> ecm, size_t n_input,
             std::vector<Segment3>& edges, std::vector<Vec3>& inserted) {
  for (Mesh::Edge_index e : m.edges()) {
    if (!ecm[e]) continue;
    const auto h = m.halfedge(e);
    edges.emplace_back(to_vec(m.point(m.source(h))), to_vec(m.point(m.target(h))));
  }
  for (Mesh::Vertex_index v : m.vertices()) {
    if (static_cast<size_t>(v) >= n_input) inserted.push_back(to_vec(m.point(v)));
  }
}

double point_segment_distance(const Vec3& x, const Segment3& s) {
  const Vec3 d = s.second - s.first;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0 ? std::clamp((x - s.first).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (x - (s.first + t * d)).norm();
}

// max over the two endpoints of the distance, in the better of the two pairings.
double endpoint_error(const Segment3& a, const Segment3& b) {
  const double same = std::max((a.first - b.first).norm(), (a.second - b.second).norm());
  const double swapped = std::max((a.first - b.second).norm(), (a.second - b.first).norm());
  return std::min(same, swapped);
}

}  // namespace

CgalCorefine cgal_corefine(const Tow& a, const Tow& b) {
  CgalCorefine out;
  Mesh ma, mb;
  if (std::string e = to_surface_mesh(a, ma); !e.empty()) return out.error = e, out;
  if (std::string e = to_surface_mesh(b, mb); !e.empty()) return out.error = e, out;
  auto ea = ma.add_property_map<Mesh::Edge_index, bool>("e:constrained", false).first;
  auto eb = mb.add_property_map<Mesh::Edge_index, bool>("e:constrained", false).first;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    PMP::corefine(ma, mb, CGAL::parameters::edge_is_constrained_map(ea),
                  CGAL::parameters::edge_is_constrained_map(eb));
  } catch (const std::exception& e) {
    out.error = std::string("PMP::corefine threw: ") + e.what();
    return out;
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  collect(ma, ea, a.vertices.size(), out.constrained_a, out.inserted_a);
  collect(mb, eb, b.vertices.size(), out.constrained_b, out.inserted_b);
  return out;
}

EdgeComparison compare_edges(const std::vector<Segment3>& cgal, const std::vector<Segment3>& ours,
                             double tol) {
  EdgeComparison r;
  r.cgal_edges = static_cast<int64_t>(cgal.size());
  r.our_edges = static_cast<int64_t>(ours.size());
  for (const Segment3& s : cgal) r.cgal_length += (s.second - s.first).norm();
  for (const Segment3& s : ours) r.our_length += (s.second - s.first).norm();
  // Matching endpoints imply midpoints within tol: search a window of the
  // other side sorted by midpoint x.
  auto by_mid_x = [](const std::vector<Segment3>& v) {
    std::vector<std::pair<double, int32_t>> k;
    for (size_t i = 0; i < v.size(); ++i) {
      k.emplace_back(0.5 * (v[i].first.x() + v[i].second.x()), static_cast<int32_t>(i));
    }
    std::sort(k.begin(), k.end());
    return k;
  };
  auto best_match = [tol](const Segment3& s, const std::vector<Segment3>& other,
                          const std::vector<std::pair<double, int32_t>>& keys) {
    const double mx = 0.5 * (s.first.x() + s.second.x());
    double best = std::numeric_limits<double>::infinity();
    auto it = std::lower_bound(keys.begin(), keys.end(), std::make_pair(mx - tol, INT32_MIN));
    for (; it != keys.end() && it->first <= mx + tol; ++it) {
      best = std::min(best, endpoint_error(s, other[it->second]));
    }
    return best;
  };
  const auto ours_keys = by_mid_x(ours), cgal_keys = by_mid_x(cgal);
  for (const Segment3& s : cgal) {
    const double e = best_match(s, ours, ours_keys);
    if (e <= tol) {
      ++r.cgal_matched;
      ++r.cgal_covered;
      r.max_endpoint_error = std::max(r.max_endpoint_error, e);
      continue;
    }
    const Vec3 mid = 0.5 * (s.first + s.second);
    for (const Segment3& o : ours) {
      if (point_segment_distance(mid, o) <= tol) {
        ++r.cgal_covered;
        break;
      }
    }
  }
  for (const Segment3& s : ours) {
    if (best_match(s, cgal, cgal_keys) <= tol) {
      ++r.ours_matched;
      ++r.ours_covered;
      continue;
    }
    const Vec3 mid = 0.5 * (s.first + s.second);
    for (const Segment3& o : cgal) {
      if (point_segment_distance(mid, o) <= tol) {
        ++r.ours_covered;
        break;
      }
    }
  }
  return r;
}

NearestReport nearest_distances(const std::vector<Vec3>& inserted,
                                const std::vector<Vec3>& curve_points, double tol) {
  NearestReport r;
  r.points = static_cast<int64_t>(inserted.size());
  for (const Vec3& x : inserted) {
    double best = std::numeric_limits<double>::infinity();
    for (const Vec3& c : curve_points) best = std::min(best, (x - c).squaredNorm());
    best = std::sqrt(best);
    r.max_distance = std::max(r.max_distance, best);
    r.farther_than_tol += best > tol;
  }
  return r;
}

}  // namespace rve::test
