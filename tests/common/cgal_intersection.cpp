#include "cgal_intersection.h"
#include "cgal_surface_mesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/intersection.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <chrono>
#include <exception>
#include <numeric>
#include <tuple>

namespace rve::test {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;


// Union-find with path halving; small sets only.
struct DisjointSets {
  std::vector<int32_t> parent;
  explicit DisjointSets(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int32_t find(int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int32_t x, int32_t y) {
    x = find(x), y = find(y);
    if (x != y) parent[std::max(x, y)] = std::min(x, y);
  }
};

double polyline_length(const std::vector<Vec3>& pl) {
  double s = 0;
  for (size_t i = 1; i < pl.size(); ++i) s += (pl[i] - pl[i - 1]).norm();
  return s;
}

}  // namespace

void summarize_polylines(const std::vector<std::vector<Vec3>>& polylines, double tolerance,
                         CgalIntersection& out) {
  out.length = 0;
  out.zero_length_polylines = out.chains = out.closed_loops = out.open_chains =
      out.branch_points = 0;

  // Non-degenerate polylines: their two endpoints, 2k (first) and 2k + 1 (last).
  std::vector<const std::vector<Vec3>*> kept;
  for (const std::vector<Vec3>& pl : polylines) {
    const double len = polyline_length(pl);
    out.length += len;
    if (pl.empty() || len <= tolerance) {
      ++out.zero_length_polylines;
    } else {
      kept.push_back(&pl);
    }
  }
  const int32_t ne = static_cast<int32_t>(2 * kept.size());
  std::vector<Vec3> ends(ne);
  for (size_t k = 0; k < kept.size(); ++k) {
    ends[2 * k] = kept[k]->front();
    ends[2 * k + 1] = kept[k]->back();
  }

  // Endpoints joined by exact equality, then within `tolerance` (a sweep on x
  // over the endpoints sorted by coordinates).
  std::vector<int32_t> order(ne);
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](int32_t i) { return std::make_tuple(ends[i].x(), ends[i].y(), ends[i].z(), i); };
  std::sort(order.begin(), order.end(), [&](int32_t i, int32_t j) { return key(i) < key(j); });
  DisjointSets points(ne);
  for (int32_t u = 0; u < ne; ++u) {
    for (int32_t w = u + 1; w < ne; ++w) {
      const Vec3& p = ends[order[u]];
      const Vec3& q = ends[order[w]];
      if (q.x() - p.x() > tolerance) break;
      if (p == q || (p - q).norm() <= tolerance) points.unite(order[u], order[w]);
    }
  }

  // Degree of each joined endpoint; chains are the components of the graph
  // whose edges are the polylines.
  std::vector<int32_t> degree(ne, 0);
  for (int32_t i = 0; i < ne; ++i) ++degree[points.find(i)];
  DisjointSets chains(ne);
  for (int32_t k = 0; 2 * k < ne; ++k) chains.unite(points.find(2 * k), points.find(2 * k + 1));
  std::vector<char> has_free_end(ne, 0), has_branch(ne, 0), is_chain(ne, 0);
  for (int32_t i = 0; i < ne; ++i) {
    if (points.find(i) != i) continue;  // not a joined endpoint's representative
    const int32_t c = chains.find(i);
    is_chain[c] = 1;
    if (degree[i] == 1) has_free_end[c] = 1;
    if (degree[i] >= 3) has_branch[c] = 1, ++out.branch_points;
  }
  for (int32_t c = 0; c < ne; ++c) {
    if (!is_chain[c]) continue;
    ++out.chains;
    if (has_free_end[c]) {
      ++out.open_chains;
    } else if (!has_branch[c]) {
      ++out.closed_loops;
    }
  }
}

CgalIntersection cgal_surface_intersection(const Tow& a, const Tow& b) {
  CgalIntersection out;
  Mesh ma, mb;
  out.error = to_surface_mesh(a, ma);
  if (out.error.empty()) out.error = to_surface_mesh(b, mb);
  if (!out.error.empty()) return out;

  std::vector<std::vector<Point>> raw;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    CGAL::Polygon_mesh_processing::surface_intersection(ma, mb, std::back_inserter(raw));
  } catch (const std::exception& e) {
    out.error = std::string("CGAL surface_intersection threw: ") + e.what();
  } catch (...) {
    out.error = "CGAL surface_intersection threw a non-standard exception";
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!out.error.empty()) return out;

  out.polylines.reserve(raw.size());
  for (const std::vector<Point>& pl : raw) {
    std::vector<Vec3>& q = out.polylines.emplace_back();
    q.reserve(pl.size());
    for (const Point& p : pl) q.emplace_back(p.x(), p.y(), p.z());
  }
  Box3 box = a.bounds();
  box.extend(b.bounds());
  summarize_polylines(out.polylines, 1e-12 * box.diagonal(), out);
  return out;
}

}  // namespace rve::test
