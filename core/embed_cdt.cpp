// Re-triangulation of one crossed triangle (see core/embed_cdt.h for the local
// vertex layout and core/embed.h for the method).
//
// Notation: t the LocalTriangle; nb = t.n_boundary, np = t.n_points; xy the 2D
// place of each local vertex in the triangle's frame; (ix, iy) the kept
// coordinates of the frame; n the parent's 3D normal.
//
// Robustness: every combinatorial decision (frame orientation, inside tests,
// segment crossings, points on segments) is an exact sign of CGAL's filtered
// Epick predicates on the 2D doubles. The only constructions are the crossing
// points (and the small move of an interior point that rounds outside its
// triangle); the triangulation built from them is verified before use.
#include "core/embed_cdt.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <exception>

namespace rve::embed_detail {

void LocalTriangle::clear() {
  face = -1;
  corner = {-1, -1, -1};
  n_boundary = 0;
  n_points = 0;
  pos.clear();
  lerp_from.clear();
  lerp_to.clear();
  lerp_t.clear();
  point.clear();
  segments.clear();
  triangles.clear();
  chain_offsets.clear();
  chain.clear();
  used_cdt = false;
}

int32_t LocalTriangle::add_vertex(const Vec3& p, int32_t input_point) {
  pos.push_back(p);
  lerp_from.push_back(-1);
  lerp_to.push_back(-1);
  lerp_t.push_back(0.0);
  point.push_back(input_point);
  return size() - 1;
}

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point2 = K::Point_2;

struct VertexInfo {
  int32_t local = -1;  // the local vertex (the first one inserted at this place)
};
struct FaceInfo {
  bool outside = false;  // outside the triangle's boundary chain
};

using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, K>;
using Fbb = CGAL::Constrained_triangulation_face_base_2<K>;
using Fb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Crossings are found with exact predicates and inserted as vertices before
// the constraints, so the triangulation never has to construct an
// intersection. If rounding of a crossing point still leaves two sub-segments
// crossing, it throws and the triangle fails, rather than snapping a vertex
// (what Exact_predicates_tag does with a double kernel).
using Itag = CGAL::No_constraint_intersection_requiring_constructions_tag;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, Itag>;
using VertexHandle = Cdt::Vertex_handle;
using FaceHandle = Cdt::Face_handle;

int orient(const Point2& a, const Point2& b, const Point2& c) {
  return static_cast<int>(CGAL::orientation(a, b, c));
}

constexpr double kSliver = 0x1p-40;  // relative area below which a sub-triangle's sign is noise

double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

// A vertex on an interior segment: the segment's crossings and the points
// lying exactly on it, ordered by the parameter t along it.
struct ChainItem {
  int32_t seg;
  double t;
  int32_t v;
};

std::string point_name(const LocalTriangle& t, int32_t v) {
  if (t.point[v] >= 0) return "point " + std::to_string(t.point[v]);
  for (int k = 0; k < 3; ++k) {
    if (t.corner[k] == v) return "corner " + std::to_string(k);
  }
  return "a crossing vertex";
}

}  // namespace

struct TriangleMesher::Impl {
  Cdt cdt;
  std::vector<Point2> xy;
  std::vector<VertexHandle> handle;
  std::vector<int32_t> alias;  // local vertex -> the local vertex kept at its place
  std::vector<int32_t> order;
  std::vector<Point2> places;  // place_points' scratch: the places before any move
  std::vector<ChainItem> items;
  std::vector<FaceHandle> stack;
  Vec3 normal;
  int ix = 0, iy = 1;
  bool relative = false;  // 2D places relative to corner 0 (place_points)
  bool without_cdt = true;  // chains_without_cdt first (set_cdt_only)

  // chains_without_cdt's scratch.
  std::array<uint32_t, 32> constrained{};  // per local vertex: the constrained edges to others (bits)
  std::array<int32_t, 32> degree{}, first{}, second{};
  std::vector<int32_t> path, left, right;
  std::vector<std::vector<int32_t>> polygons;
  std::vector<int32_t> ring;
  std::vector<std::array<int32_t, 3>> tris;

  bool choose_frame(const LocalTriangle& t);
  bool place_points(LocalTriangle& t, std::string& error);
  bool find_crossings(LocalTriangle& t, std::string& error);
  bool insert_vertices(const LocalTriangle& t, std::string& error);
  bool insert_constraints(LocalTriangle& t, std::string& error);
  bool collect_faces(LocalTriangle& t, bool check_orientation, std::string& error);
  bool agrees_with_parent(const LocalTriangle& t) const;
  bool chains_without_cdt(LocalTriangle& t, bool check_orientation);
  bool boundary_is_simple(int32_t nb) const;
  bool clip_ears(const std::vector<int32_t>& polygon);
  bool flip_to_delaunay();
  bool fan(LocalTriangle& t, std::string& error);
  void drop_merged(LocalTriangle& t);
  bool attempt(LocalTriangle& t, bool check_orientation, std::string& error);
  bool run(LocalTriangle& t, bool check_orientation, std::string& error);
};

TriangleMesher::TriangleMesher() : impl_(std::make_unique<Impl>()) {}
TriangleMesher::~TriangleMesher() = default;
TriangleMesher::TriangleMesher(TriangleMesher&&) noexcept = default;
TriangleMesher& TriangleMesher::operator=(TriangleMesher&&) noexcept = default;

void TriangleMesher::set_cdt_only(bool on) { impl_->without_cdt = !on; }

namespace {

// The message of the exception being handled (call from a catch block).
std::string failure_of_current_exception() {
  try {
    throw;
  } catch (const std::exception& e) {
    return std::string("the constrained triangulation failed (") + e.what() + ")";
  } catch (...) {
    return "the constrained triangulation failed (unknown exception)";
  }
}

}  // namespace

bool TriangleMesher::triangulate(LocalTriangle& t, bool check_orientation, std::string& error) {
  try {
    return impl_->run(t, check_orientation, error);
  } catch (...) {  // (outside the attempts: the frame and the fan)
    error = failure_of_current_exception();
  }
  impl_->cdt.clear();
  return false;
}

// Drops the dominant axis of the floating-point normal, and orders the two
// kept axes so that the corners are counter-clockwise (an exact sign). When
// that projection is exactly degenerate (a needle whose float normal points
// the wrong way) the other two axes are tried; false only when the corners
// are collinear in 3D.
bool TriangleMesher::Impl::choose_frame(const LocalTriangle& t) {
  const Vec3& a = t.pos[t.corner[0]];
  const Vec3& b = t.pos[t.corner[1]];
  const Vec3& c = t.pos[t.corner[2]];
  normal = (b - a).cross(c - a);
  int axis = 0;
  normal.cwiseAbs().maxCoeff(&axis);
  for (int r = 0; r < 3; ++r) {
    const int ax = (axis + r) % 3;
    const int x = (ax + 1) % 3, y = (ax + 2) % 3;
    const int o = orient(Point2(a[x], a[y]), Point2(b[x], b[y]), Point2(c[x], c[y]));
    if (o != 0) {
      ix = o > 0 ? x : y;
      iy = o > 0 ? y : x;
      return true;
    }
  }
  return false;
}

// 2D places: the kept coordinates for corners and interior points, the edge
// parameter for edge points. An interior point that is not strictly inside
// the boundary chain (it rounded onto or just outside an edge) is moved
// towards the centroid by the smallest of a few relative steps that brings it
// inside.
bool TriangleMesher::Impl::place_points(LocalTriangle& t, std::string& error) {
  xy.clear();
  // `relative`: relative to corner 0 (run's second attempt).
  const Vec3 o = relative ? t.pos[t.corner[0]] : Vec3::Zero();
  for (int32_t v = 0; v < t.n_points; ++v) xy.emplace_back(t.pos[v][ix] - o[ix], t.pos[v][iy] - o[iy]);
  for (int32_t v = 0; v < t.n_boundary; ++v) {
    if (t.lerp_from[v] < 0) continue;
    const Point2& f = xy[t.lerp_from[v]];
    const Point2& g = xy[t.lerp_to[v]];
    const double s = t.lerp_t[v];
    xy[v] = Point2(f.x() + s * (g.x() - f.x()), f.y() + s * (g.y() - f.y()));
  }
  const Point2& c0 = xy[t.corner[0]];
  const Point2& c1 = xy[t.corner[1]];
  const Point2& c2 = xy[t.corner[2]];
  // Strictly inside the corners and strictly inside the boundary chain (off
  // every link, odd crossing number; exact signs): an edge point's 2D place
  // may round off its edge's line, so a point within rounding of a corner
  // can be inside the corners yet on or across a link next to it (periodic
  // copies make such points).
  const int32_t nb = t.n_boundary;
  auto inside = [&](const Point2& p) {
    if (!(orient(c0, c1, p) > 0 && orient(c1, c2, p) > 0 && orient(c2, c0, p) > 0)) return false;
    bool odd = false;
    for (int32_t k = 0; k < nb; ++k) {
      const Point2& a = xy[k];
      const Point2& b = xy[(k + 1) % nb];
      const int o = orient(a, b, p);
      if (o == 0 && std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
          std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y())) {
        return false;  // on the link
      }
      if ((a.y() > p.y()) != (b.y() > p.y()) && (b.y() > a.y() ? o > 0 : o < 0)) odd = !odd;
    }
    return odd;
  };
  const double gx = (c0.x() + c1.x() + c2.x()) / 3, gy = (c0.y() + c1.y() + c2.y()) / 3;
  for (int32_t v = t.n_boundary; v < t.n_points; ++v) {
    if (inside(xy[v])) continue;
    bool moved = false;
    for (int k = 44; k >= 20 && !moved; k -= 4) {
      const double lambda = std::ldexp(1.0, -k);
      const Point2 q(xy[v].x() + lambda * (gx - xy[v].x()), xy[v].y() + lambda * (gy - xy[v].y()));
      if (inside(q)) {
        xy[v] = q;
        moved = true;
      }
    }
    if (!moved) {
      error = point_name(t, v) + " lies outside its triangle in the triangle's plane";
      return false;
    }
  }
  // An interior point at the place of another vertex (the two differ in 3D
  // only across the plane, e.g. points of two tow pairs 1e-30 apart on an end
  // cap) is moved apart the same way; two boundary points at one place are
  // left to fail in insert_vertices.
  order.resize(t.n_points);
  for (int32_t v = 0; v < t.n_points; ++v) order[v] = v;
  // Sorted by place, then index, for a deterministic choice of which moves.
  std::sort(order.begin(), order.end(), [&](int32_t u, int32_t w) {
    if (xy[u] != xy[w]) return xy[u] < xy[w];
    return u < w;
  });
  // (Groups by the places before any move: of three or more points at one
  // place, each after the first moves, not only the second; comparing
  // neighbours' current places left the third where the first is, and the
  // tow failed. Found on a randomly rotated TexGen plain weave, 2026-12-24.)
  std::vector<Point2>& at = places;
  at.assign(xy.begin(), xy.begin() + t.n_points);
  for (int32_t k = 1; k < t.n_points; ++k) {
    const int32_t u = order[k - 1], v = order[k];
    if (at[u] != at[v]) continue;
    const int32_t w = std::max(u, v) >= t.n_boundary ? std::max(u, v) : -1;
    if (w < 0) continue;
    const Point2 p = xy[w];
    const double tx = p.x() == gx && p.y() == gy ? 0.5 * (gx + c0.x()) : gx;
    const double ty = p.x() == gx && p.y() == gy ? 0.5 * (gy + c0.y()) : gy;
    for (int e = 44; e >= 20; e -= 4) {
      const double lambda = std::ldexp(1.0, -e);
      const Point2 q(p.x() + lambda * (tx - p.x()), p.y() + lambda * (ty - p.y()));
      if (!inside(q)) continue;
      bool taken = false;
      for (int32_t x = 0; x < t.n_points && !taken; ++x) taken = xy[x] == q;
      if (taken) continue;
      xy[w] = q;
      break;
    }
  }
  return true;
}

// Proper crossings of interior segments (exact signs), each a new vertex at
// the mean of the two segments' points at the crossing's parameters (in 2D
// and in 3D, so it is deterministic and symmetric in the pair); and the
// points lying exactly on a segment's interior (T-junctions, overlaps).
bool TriangleMesher::Impl::find_crossings(LocalTriangle& t, std::string& error) {
  items.clear();
  const int32_t m = static_cast<int32_t>(t.segments.size());
  for (int32_t i = 0; i < m; ++i) {
    const int32_t a = t.segments[i].p, b = t.segments[i].q;
    for (int32_t j = i + 1; j < m; ++j) {
      const int32_t c = t.segments[j].p, d = t.segments[j].q;
      if (a == c || a == d || b == c || b == d) continue;
      const int o1 = orient(xy[a], xy[b], xy[c]), o2 = orient(xy[a], xy[b], xy[d]);
      if (o1 == 0 || o2 == 0 || o1 == o2) continue;
      const int o3 = orient(xy[c], xy[d], xy[a]), o4 = orient(xy[c], xy[d], xy[b]);
      if (o3 == 0 || o4 == 0 || o3 == o4) continue;
      const double ux = xy[b].x() - xy[a].x(), uy = xy[b].y() - xy[a].y();
      const double wx = xy[d].x() - xy[c].x(), wy = xy[d].y() - xy[c].y();
      const double ex = xy[c].x() - xy[a].x(), ey = xy[c].y() - xy[a].y();
      const double den = cross2(ux, uy, wx, wy);
      double ti = cross2(ex, ey, wx, wy) / den;
      double tj = cross2(ex, ey, ux, uy) / den;
      if (!std::isfinite(ti) || !std::isfinite(tj)) {
        error = "segments " + std::to_string(t.segments[i].input) + " and " +
                std::to_string(t.segments[j].input) + " cross at a grazing angle";
        return false;
      }
      ti = std::clamp(ti, 0.0, 1.0);
      tj = std::clamp(tj, 0.0, 1.0);
      const Point2 x2(0.5 * ((xy[a].x() + ti * ux) + (xy[c].x() + tj * wx)),
                      0.5 * ((xy[a].y() + ti * uy) + (xy[c].y() + tj * wy)));
      const Vec3 pa = t.pos[a], pc = t.pos[c];
      const Vec3 x3 = 0.5 * ((pa + ti * (t.pos[b] - pa)) + (pc + tj * (t.pos[d] - pc)));
      const int32_t v = t.add_vertex(x3, -1);
      xy.push_back(x2);
      items.push_back({i, ti, v});
      items.push_back({j, tj, v});
    }
  }
  for (int32_t s = 0; s < m; ++s) {
    const int32_t a = t.segments[s].p, b = t.segments[s].q;
    const double ux = xy[b].x() - xy[a].x(), uy = xy[b].y() - xy[a].y();
    for (int32_t w = 0; w < t.n_points; ++w) {
      if (w == a || w == b || orient(xy[a], xy[b], xy[w]) != 0) continue;
      if (!CGAL::collinear_are_strictly_ordered_along_line(xy[a], xy[w], xy[b])) continue;
      const double ts = ((xy[w].x() - xy[a].x()) * ux + (xy[w].y() - xy[a].y()) * uy) /
                        (ux * ux + uy * uy);
      items.push_back({s, ts, w});
    }
  }
  // Sorted for a deterministic chain order: by segment, then along it.
  std::sort(items.begin(), items.end(), [](const ChainItem& x, const ChainItem& y) {
    if (x.seg != y.seg) return x.seg < y.seg;
    if (x.t != y.t) return x.t < y.t;
    return x.v < y.v;
  });
  return true;
}

// Corners first (so the triangulation is 2D at once), then the other local
// vertices in order. A crossing that rounds onto an existing place is merged
// with it; two input points at one place are an error.
bool TriangleMesher::Impl::insert_vertices(const LocalTriangle& t, std::string& error) {
  cdt.clear();
  const int32_t n = t.size();
  handle.assign(n, VertexHandle());
  alias.assign(n, -1);
  FaceHandle hint;
  auto insert = [&](int32_t v) {
    const VertexHandle h = cdt.insert(xy[v], hint);
    hint = h->face();
    handle[v] = h;
    if (h->info().local < 0) {
      h->info().local = v;
      alias[v] = v;
      return true;
    }
    alias[v] = h->info().local;
    if (v >= t.n_points) return true;
    error = point_name(t, v) + " and " + point_name(t, h->info().local) +
            " coincide in the triangle's plane";
    return false;
  };
  for (int k = 0; k < 3; ++k) {
    if (!insert(t.corner[k])) return false;
  }
  for (int32_t v = 0; v < n; ++v) {
    if (alias[v] < 0 && !insert(v)) return false;
  }
  return true;
}

// The boundary chain, then each interior segment as the chain through its
// items (with merged vertices resolved), each consecutive pair a constraint.
bool TriangleMesher::Impl::insert_constraints(LocalTriangle& t, std::string& error) {
  const int32_t nb = t.n_boundary;
  for (int32_t k = 0; k < nb; ++k) cdt.insert_constraint(handle[k], handle[(k + 1) % nb]);
  t.chain_offsets.assign(1, 0);
  t.chain.clear();
  size_t it = 0;
  const int32_t m = static_cast<int32_t>(t.segments.size());
  for (int32_t s = 0; s < m; ++s) {
    const size_t begin = t.chain.size();
    auto push = [&](int32_t v) {
      v = alias[v];
      if (t.chain.size() > begin && t.chain.back() == v) return;
      t.chain.push_back(v);
    };
    push(t.segments[s].p);
    for (; it < items.size() && items[it].seg == s; ++it) push(items[it].v);
    push(t.segments[s].q);
    for (size_t i = begin; i < t.chain.size(); ++i) {
      for (size_t j = i + 1; j < t.chain.size(); ++j) {
        if (t.chain[i] == t.chain[j]) {
          error = "segment " + std::to_string(t.segments[s].input) +
                  " folds back on itself after rounding of its crossings";
          return false;
        }
      }
    }
    for (size_t i = begin + 1; i < t.chain.size(); ++i) {
      cdt.insert_constraint(handle[t.chain[i - 1]], handle[t.chain[i]]);
    }
    t.chain_offsets.push_back(static_cast<int32_t>(t.chain.size()));
  }
  return true;
}

// Marks the faces outside the boundary chain (a flood from the infinite faces
// that stops only at boundary edges), then keeps the others after checking
// that they triangulate the disk exactly: nb - 2 + 2 (interior vertices)
// faces, every chain link an edge, orientation as the parent's.
bool TriangleMesher::Impl::collect_faces(LocalTriangle& t, bool check_orientation,
                                         std::string& error) {
  const int32_t nb = t.n_boundary;
  auto is_boundary = [nb](int32_t u, int32_t w) {
    if (u < 0 || w < 0 || u >= nb || w >= nb) return false;
    return (u + 1) % nb == w || (w + 1) % nb == u;
  };
  stack.clear();
  auto around = cdt.incident_faces(cdt.infinite_vertex()), done = around;
  do {
    around->info().outside = true;
    stack.push_back(around);
  } while (++around != done);
  while (!stack.empty()) {
    const FaceHandle f = stack.back();
    stack.pop_back();
    for (int i = 0; i < 3; ++i) {
      const FaceHandle g = f->neighbor(i);
      if (g->info().outside) continue;
      if (is_boundary(f->vertex(Cdt::cw(i))->info().local, f->vertex(Cdt::ccw(i))->info().local))
        continue;
      g->info().outside = true;
      stack.push_back(g);
    }
  }
  t.triangles.clear();
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (f->info().outside) continue;
    t.triangles.push_back(
        {f->vertex(0)->info().local, f->vertex(1)->info().local, f->vertex(2)->info().local});
  }
  const int64_t interior = static_cast<int64_t>(cdt.number_of_vertices()) - nb;
  if (static_cast<int64_t>(t.triangles.size()) != nb - 2 + 2 * interior) {
    error = "the sub-triangulation does not cover the triangle exactly (a point or segment "
            "lies on or across its boundary after rounding)";
    return false;
  }
  for (int32_t s = 0; s + 1 < static_cast<int32_t>(t.chain_offsets.size()); ++s) {
    for (int32_t i = t.chain_offsets[s] + 1; i < t.chain_offsets[s + 1]; ++i) {
      if (!cdt.is_edge(handle[t.chain[i - 1]], handle[t.chain[i]])) {
        error = "segment " + std::to_string(t.segments[s].input) +
                " is split by a vertex lying on it after rounding";
        return false;
      }
    }
  }
  if (check_orientation && !agrees_with_parent(t)) {
    error = "a sub-triangle's normal disagrees with its parent's (a sliver at rounding level)";
    return false;
  }
  return true;
}

// Each sub-triangle's 3D normal agrees in sign with the parent's, up to
// rounding level: kSliver of the parent's area, or a height within
// coordinate_rounding at the corners' magnitude along the parent's longest
// edge (the points' own rounding: the TexGen twill moved by 1e6 failed a tow).
// A sliver whose area is at rounding level (two inputs at one place, a point
// within rounding of a corner) may have any sign; it is combinatorially sound
// and kept.
bool TriangleMesher::Impl::agrees_with_parent(const LocalTriangle& t) const {
  double largest = 0, longest = 0;
  for (int k = 0; k < 3; ++k) {
    const Vec3& p = t.pos[t.corner[k]];
    largest = std::max(largest, max_abs_coordinate(p));
    longest = std::max(longest, (t.pos[t.corner[(k + 1) % 3]] - p).norm());
  }
  const double rounding_area = kSliver * normal.norm() + coordinate_rounding(largest) * longest;
  for (const auto& tri : t.triangles) {
    const Vec3 ns = (t.pos[tri[1]] - t.pos[tri[0]]).cross(t.pos[tri[2]] - t.pos[tri[0]]);
    if (!(ns.dot(normal) > 0) && !(ns.norm() <= rounding_area)) return false;
  }
  return true;
}

// The boundary chain [0, nb) is a simple polygon, counter-clockwise: links
// that are not neighbours share no point, neighbours only their common vertex
// (a straight corner, as an edge point on its edge's line, goes on forward),
// and the turn at the lowest vertex (a convex one) is to the left.
bool TriangleMesher::Impl::boundary_is_simple(int32_t nb) const {
  for (int32_t k = 0; k < nb; ++k) {
    const Point2& a = xy[(k + nb - 1) % nb];
    const Point2& b = xy[k];
    const Point2& c = xy[(k + 1) % nb];
    if (orient(a, b, c) == 0 && !CGAL::collinear_are_strictly_ordered_along_line(a, b, c)) return false;
    for (int32_t j = k + 2; j < nb; ++j) {
      if (k == 0 && j == nb - 1) continue;  // neighbours across the chain's start
      if (CGAL::do_intersect(K::Segment_2(b, c), K::Segment_2(xy[j], xy[(j + 1) % nb]))) return false;
    }
  }
  int32_t low = 0;
  for (int32_t k = 1; k < nb; ++k) {
    if (xy[k] < xy[low]) low = k;
  }
  return orient(xy[(low + nb - 1) % nb], xy[low], xy[(low + 1) % nb]) > 0;
}

// Ear clipping of one counter-clockwise polygon of local vertices into tris:
// an ear turns strictly left and its closed triangle holds no other vertex of
// the polygon. False when no ear is found (the polygon is not simple, or not
// in general enough position for this test).
bool TriangleMesher::Impl::clip_ears(const std::vector<int32_t>& polygon) {
  ring = polygon;
  while (ring.size() > 3) {
    const auto m = static_cast<int32_t>(ring.size());
    bool clipped = false;
    for (int32_t i = 0; i < m && !clipped; ++i) {
      const int32_t a = ring[(i + m - 1) % m], b = ring[i], c = ring[(i + 1) % m];
      if (orient(xy[a], xy[b], xy[c]) <= 0) continue;
      bool empty = true;
      for (int32_t j = 0; j < m && empty; ++j) {
        const int32_t x = ring[j];
        if (x == a || x == b || x == c) continue;
        empty = !(orient(xy[a], xy[b], xy[x]) >= 0 && orient(xy[b], xy[c], xy[x]) >= 0 &&
                  orient(xy[c], xy[a], xy[x]) >= 0);
      }
      if (!empty) continue;
      tris.push_back({a, b, c});
      ring.erase(ring.begin() + i);
      clipped = true;
    }
    if (!clipped) return false;
  }
  if (orient(xy[ring[0]], xy[ring[1]], xy[ring[2]]) <= 0) return false;
  tris.push_back({ring[0], ring[1], ring[2]});
  return true;
}

// Lawson flips of tris to the constrained Delaunay triangulation: an edge that
// is not constrained, whose opposite vertex lies strictly inside the other
// triangle's circle, is flipped (its quadrilateral is then strictly convex).
// False on a tie (a vertex on the circle: the triangulation is not unique,
// and CGAL's choice is kept by running CGAL) or anything unexpected.
bool TriangleMesher::Impl::flip_to_delaunay() {
  const auto nt = static_cast<int32_t>(tris.size());
  for (int32_t pass = 0; pass < 4 * nt * nt + 8; ++pass) {  // (Lawson: at most ~n^2 / 2 flips)
    bool flipped = false;
    for (int32_t i = 0; i < nt; ++i) {
      for (int k = 0; k < 3; ++k) {
        const int32_t a = tris[i][k], b = tris[i][(k + 1) % 3], c = tris[i][(k + 2) % 3];
        if (constrained[a] >> b & 1) continue;
        int32_t j = -1, d = -1;
        for (int32_t u = 0; u < nt && j < 0; ++u) {
          if (u == i) continue;
          for (int r = 0; r < 3; ++r) {
            if (tris[u][r] == b && tris[u][(r + 1) % 3] == a) j = u, d = tris[u][(r + 2) % 3];
          }
        }
        if (j < 0) return false;  // an inner edge with one triangle: not a disk
        const CGAL::Oriented_side side = CGAL::side_of_oriented_circle(xy[a], xy[b], xy[c], xy[d]);
        if (side == CGAL::ON_ORIENTED_BOUNDARY) return false;
        if (side == CGAL::ON_NEGATIVE_SIDE) continue;
        if (orient(xy[c], xy[a], xy[d]) <= 0 || orient(xy[d], xy[b], xy[c]) <= 0) return false;
        tris[i] = {c, a, d};
        tris[j] = {d, b, c};
        flipped = true;
        break;
      }
    }
    if (!flipped) return true;
  }
  return false;
}

// The triangles most crossed triangles need, without CGAL's triangulation
// (which costs most of the embedding): where no two segments cross and no
// point lies on a segment (no items), the segments form chains through
// interior points (each on exactly two segments), from one boundary vertex
// to another (each the end of at most one chain), and the boundary chain is
// a simple polygon, the chains cut it into polygons, each is ear-clipped, and
// Lawson flips (exact incircle signs) make the result constrained Delaunay.
//
// The result is CGAL's (collect_faces' triangles as a set, the same chains).
// Validity rests on the strict left turns and the edge sums alone, not on the
// ears' emptiness: each cut and each ear splits one polygon into two whose
// edges add up to it, so the triangles' edges add up to the boundary chain;
// every triangle turns strictly left and the chain is simple and counter-
// clockwise, so by a winding-number argument they cover its inside exactly
// once (a cut piece that is not simple, or a chain that leaves the polygon,
// fails a strict left turn and goes to CGAL). With every unconstrained inner
// edge strictly Delaunay it is the unique constrained Delaunay triangulation
// of the chain and the segments, which is what CGAL keeps inside the chain
// (no vertex lies outside it); CGAL's first attempt would also have
// succeeded there (no places coincide, nothing crosses or lies on a
// constraint), so its retry never changes the result. Anything else (a tie
// on a circle, an ear not found, places that coincide, more than 32
// vertices) returns false having changed nothing in `t`, and the caller runs
// CGAL.
bool TriangleMesher::Impl::chains_without_cdt(LocalTriangle& t, bool check_orientation) {
  const int32_t n = t.n_points, nb = t.n_boundary;
  if (!items.empty() || t.size() != n || n > 32 || nb < 3) return false;
  for (int32_t u = 0; u < n; ++u) {
    for (int32_t w = u + 1; w < n; ++w) {
      if (xy[u] == xy[w]) return false;
    }
  }
  if (!boundary_is_simple(nb)) return false;
  for (int32_t v = 0; v < n; ++v) constrained[v] = 0, degree[v] = 0;
  for (int32_t k = 0; k < nb; ++k) {
    const int32_t u = k, w = (k + 1) % nb;
    constrained[u] |= 1u << w, constrained[w] |= 1u << u;
  }
  for (const LocalSegment& s : t.segments) {
    const int32_t p = s.p, q = s.q;
    // (embed.cpp sends zero-length segments and those along an edge to its
    // boundary segments: the first two tests are defensive.)
    if (p == q) continue;  // a one-vertex chain
    if (p < 0 || q < 0 || p >= n || q >= n) return false;
    if (constrained[p] >> q & 1) {
      if (p < nb && q < nb) return false;  // along the boundary chain
      continue;                            // a repeated segment
    }
    constrained[p] |= 1u << q, constrained[q] |= 1u << p;
    for (const int32_t v : {p, q}) {
      const int32_t other = v == p ? q : p;
      if (degree[v] >= (v < nb ? 1 : 2)) return false;
      (degree[v] == 0 ? first[v] : second[v]) = other;
      ++degree[v];
    }
  }
  for (int32_t v = nb; v < n; ++v) {
    if (degree[v] != 2) return false;  // a chain's end inside the triangle
  }
  // Trace each chain from its smaller end and cut the polygon holding both ends.
  polygons.assign(1, std::vector<int32_t>());
  for (int32_t v = 0; v < nb; ++v) polygons[0].push_back(v);
  int32_t traced = 0;
  for (int32_t u = 0; u < nb; ++u) {
    if (degree[u] != 1) continue;
    path.assign(1, u);
    int32_t prev = u, cur = first[u];
    while (cur >= nb) {
      if (static_cast<int32_t>(path.size()) > n) return false;
      path.push_back(cur);
      const int32_t next = first[cur] == prev ? second[cur] : first[cur];
      prev = cur, cur = next;
    }
    if (cur < u) continue;  // traced from its other end
    path.push_back(cur);
    traced += static_cast<int32_t>(path.size()) - 2;
    const int32_t w = cur;
    size_t which = polygons.size();
    size_t iu = 0, iw = 0;
    for (size_t g = 0; g < polygons.size() && which == polygons.size(); ++g) {
      const auto& poly = polygons[g];
      const auto fu = std::find(poly.begin(), poly.end(), u), fw = std::find(poly.begin(), poly.end(), w);
      if (fu != poly.end() && fw != poly.end()) which = g, iu = fu - poly.begin(), iw = fw - poly.begin();
    }
    if (which == polygons.size()) return false;  // chains whose ends interleave
    const std::vector<int32_t>& poly = polygons[which];
    // The polygon's vertices from slot `from` on to slot `to`, into `out`.
    auto arc = [&poly](size_t from, size_t to, std::vector<int32_t>& out) {
      out.clear();
      for (size_t i = from;; i = (i + 1) % poly.size()) {
        out.push_back(poly[i]);
        if (i == to) break;
      }
    };
    arc(iu, iw, left);  // u .. w along the polygon, back along the chain
    left.insert(left.end(), path.rbegin() + 1, path.rend() - 1);
    arc(iw, iu, right);  // w .. u along the polygon, on along the chain
    right.insert(right.end(), path.begin() + 1, path.end() - 1);
    polygons[which] = left;
    polygons.push_back(right);
  }
  if (traced != n - nb) return false;  // a closed chain of interior points only
  tris.clear();
  for (const auto& poly : polygons) {
    if (!clip_ears(poly)) return false;
  }
  if (!flip_to_delaunay()) return false;
  // The outputs, as insert_constraints and collect_faces give them.
  t.triangles.assign(tris.begin(), tris.end());
  if (check_orientation && !agrees_with_parent(t)) {
    t.triangles.clear();
    return false;  // (CGAL gives the same triangles, and the message)
  }
  t.chain_offsets.assign(1, 0);
  t.chain.clear();
  for (const LocalSegment& s : t.segments) {
    t.chain.push_back(s.p);
    if (s.q != s.p) t.chain.push_back(s.q);
    t.chain_offsets.push_back(static_cast<int32_t>(t.chain.size()));
  }
  return true;
}

// A zero-area triangle (collinear corners) cannot be triangulated in a plane;
// with points on its edges only, its boundary chain is fanned from corner 0,
// which is combinatorially sound (and every sub-triangle has zero area too).
bool TriangleMesher::Impl::fan(LocalTriangle& t, std::string& error) {
  if (t.n_points > t.n_boundary || !t.segments.empty()) {
    error = "the triangle has zero area (collinear corners) and carries interior points or "
            "segments";
    return false;
  }
  t.triangles.clear();
  for (int32_t i = 1; i + 1 < t.n_boundary; ++i) t.triangles.push_back({0, i, i + 1});
  t.chain_offsets.assign(1, 0);
  t.chain.clear();
  return true;
}

bool TriangleMesher::Impl::attempt(LocalTriangle& t, bool check_orientation, std::string& error) {
  try {
    if (!place_points(t, error) || !find_crossings(t, error)) {
      cdt.clear();
      return false;
    }
    if (without_cdt && chains_without_cdt(t, check_orientation)) return true;
    t.used_cdt = true;
    if (insert_vertices(t, error) && insert_constraints(t, error) &&
        collect_faces(t, check_orientation, error)) {
      drop_merged(t);
      return true;
    }
  } catch (...) {
    error = failure_of_current_exception();
  }
  cdt.clear();
  return false;
}

// The 2D places in the kept coordinates first; where that fails, once more
// relative to corner 0, where the coordinates are small. Far from the origin
// a double step is large (1.1e-13 at 1e3): a curve passing within 3e-14 of a
// corner, across both edges there, put its two points at one place and
// failed the tow (the TexGen plain weave turned and moved by 1e3 to 1e7: one
// or two of its four tows). Relative to the corner they are apart (the
// differences are exact near it, Sterbenz). Not the first choice: the places
// of the edge points round differently, which changed the bytes of half the
// test sets (and on the jittered interlock 24 new slivers became 34).
bool TriangleMesher::Impl::run(LocalTriangle& t, bool check_orientation, std::string& error) {
  t.used_cdt = false;
  if (!choose_frame(t)) return fan(t, error);
  relative = false;
  if (attempt(t, check_orientation, error)) return true;
  // Back to the caller's triangle (the attempt appended crossing vertices).
  const auto n = static_cast<size_t>(t.n_points);
  t.pos.resize(n), t.lerp_from.resize(n), t.lerp_to.resize(n), t.lerp_t.resize(n), t.point.resize(n);
  t.triangles.clear(), t.chain.clear(), t.chain_offsets.clear();
  relative = true;
  std::string second;  // (a failure keeps the first attempt's error)
  return attempt(t, check_orientation, second);
}

// Removes the crossing vertices that were merged with another vertex (none
// of the outputs refers to them) and renumbers the rest, keeping their order.
void TriangleMesher::Impl::drop_merged(LocalTriangle& t) {
  const int32_t n = t.size();
  int32_t next = t.n_points;
  for (int32_t v = t.n_points; v < n; ++v) {
    if (alias[v] != v) continue;  // merged: alias[v] < v, never in the outputs
    alias[v] = next;
    t.pos[next++] = t.pos[v];
  }
  if (next == n) return;
  auto remap = [&](int32_t v) { return v < t.n_points ? v : alias[v]; };
  for (auto& tri : t.triangles) {
    for (int32_t& v : tri) v = remap(v);
  }
  for (int32_t& v : t.chain) v = remap(v);
  t.pos.resize(next);
  t.lerp_from.resize(next);
  t.lerp_to.resize(next);
  t.lerp_t.resize(next);
  t.point.resize(next);
}

}  // namespace rve::embed_detail
