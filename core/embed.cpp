// embed_curves: checks the input, groups the points by edge and triangle,
// copies the untouched triangles and hands each crossed triangle to the
// TriangleMesher (core/embed_cdt.cpp), then numbers and assembles the output.
//
// Notation: V, F, P, S as in core/embed.h; "edge points" are the input points
// with where.dim == 1, "face points" those with where.dim == 2. An edge that
// carries points is a PointEdge; its points are sorted along it once, so every
// triangle at that edge sees the same order.
#include "core/embed.h"

#include "core/embed_cdt.h"
#include "core/error.h"
#include "core/predicates.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <cstdlib>
#include <limits>
#include <new>
#include <numeric>
#include <utility>

namespace rve {
namespace {

using embed_detail::LocalSegment;
using embed_detail::LocalTriangle;

constexpr int64_t kMaxId = std::numeric_limits<int32_t>::max();
constexpr double kMinT = 0x1p-40;  // closest 2D place of an edge point to its edge's ends

// An edge point with its parameter t along its edge, from a to b (a < b).
struct EdgePoint {
  int32_t a, b;
  double t;
  double along;  // coordinate along the edge's dominant axis, increasing from a to b (ties of t)
  int32_t point;
};

// An edge that carries points: edge_points[begin, end), ordered along it;
// `uses` counts the triangles that have the edge.
struct PointEdge {
  int32_t a, b;
  int32_t begin, end;
  int32_t uses;
};

// A crossed triangle: the PointEdge on each of its edges k = (corner k,
// corner k + 1), -1 without points, and its ranges of face points and of
// interior segments.
struct CrossedTriangle {
  int32_t face;
  std::array<int32_t, 3> edge;
  int32_t points_begin, points_end;
  int32_t segments_begin, segments_end;
};

// Thrown inside this file only, caught by embed_curves.
class Refusal : public Error {
 public:
  Refusal(EmbedStatus status, const std::string& message, ErrorContext where)
      : Error(message, std::move(where)), status_(status) {}
  EmbedStatus status() const { return status_; }

 private:
  EmbedStatus status_;
};

}  // namespace

struct EmbedWorkspace::Impl {
  embed_detail::TriangleMesher mesher;
  LocalTriangle local;
  std::vector<int32_t> local_out;  // output vertex of each local vertex
  std::vector<int32_t> order;
  std::vector<EdgePoint> edge_points;
  std::vector<PointEdge> edges;
  std::vector<int32_t> edge_head;  // per vertex: first PointEdge with that a; all -1 between calls
  std::vector<int32_t> rank;       // per point: its index along its edge (edge points)
  std::vector<int32_t> rep;        // per point: the lowest-index point with its simplex and bits
  std::vector<EmbedPoint> pts;     // per point: the input point on its effective simplex
  std::vector<std::pair<int32_t, int32_t>> face_points;    // (triangle, point)
  std::vector<std::pair<int32_t, int32_t>> face_segments;  // (triangle, interior segment)
  std::vector<int32_t> boundary_segments;                  // segments along an edge of their face
  std::vector<CrossedTriangle> crossed;
  std::vector<int32_t> local_of_point;  // per point: local vertex in the triangle being meshed
  std::vector<Tri> sub;
  std::vector<int64_t> chain_begin;
  std::vector<int32_t> chain_length;
  std::vector<int32_t> chain_pool;
  std::string error;

  // Restores the all -1 state of edge_head.
  void release() {
    for (const PointEdge& e : edges) {
      if (e.a >= 0 && static_cast<size_t>(e.a) < edge_head.size()) edge_head[e.a] = -1;
    }
    edges.clear();
  }
};

EmbedWorkspace::EmbedWorkspace() : impl_(std::make_unique<Impl>()) {}
EmbedWorkspace::~EmbedWorkspace() = default;
EmbedWorkspace::EmbedWorkspace(EmbedWorkspace&&) noexcept = default;
EmbedWorkspace& EmbedWorkspace::operator=(EmbedWorkspace&&) noexcept = default;

namespace {

class Embedder {
 public:
  Embedder(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt, EmbedWorkspace::Impl& w,
           EmbedResult& out)
      : tow_(tow), in_(in), opt_(opt), w_(w), out_(out) {}

  void run() {
    const int64_t nv = static_cast<int64_t>(tow_.vertices.size());
    if (nv + static_cast<int64_t>(in_.points.size()) >= kMaxId ||
        static_cast<int64_t>(tow_.triangles.size()) >= kMaxId ||
        static_cast<int64_t>(in_.segments.size()) >= kMaxId) {
      refuse(EmbedStatus::kInvalidInput, "", -1, "too large for 32-bit indices");
    }
    V_ = static_cast<int32_t>(nv);
    F_ = static_cast<int32_t>(tow_.triangles.size());
    P_ = static_cast<int32_t>(in_.points.size());
    S_ = static_cast<int32_t>(in_.segments.size());
    check_points();
    number_points();
    group_edge_points();
    check_segments();
    scan_triangles();
    copy_vertices();
    mesh_crossed();
    chain_boundary_segments();
    finish();
  }

 private:
  [[noreturn]] void refuse(EmbedStatus status, const char* kind, int64_t index,
                           const std::string& message) const {
    ErrorContext where;
    where.tow = tow_.name;
    if (index >= 0) {
      where.element = index;
      where.element_kind = kind;
    }
    throw Refusal(status, message, std::move(where));
  }

  // The point on its effective simplex (after merge_coinciding).
  const EmbedPoint& point(int32_t i) const { return w_.pts[i]; }

  void check_points() {
    for (int32_t i = 0; i < P_; ++i) {
      const EmbedPoint& pt = in_.points[i];
      const Simplex& s = pt.where;
      if (!pt.position.allFinite()) {
        refuse(EmbedStatus::kInvalidInput, "point", i, "its position is not finite");
      }
      if (s.dim == 0) {
        if (s.a < 0 || s.a >= V_) {
          refuse(EmbedStatus::kInvalidInput, "point", i,
                 "names vertex " + std::to_string(s.a) + ", which the tow does not have");
        }
        if (tow_.vertices[s.a] != pt.position) {
          refuse(EmbedStatus::kInvalidInput, "point", i,
                 "names vertex " + std::to_string(s.a) + " but its position differs from the vertex's");
        }
      } else if (s.dim == 1) {
        if (s.a < 0 || s.a >= s.b || s.b >= V_) {
          refuse(EmbedStatus::kInvalidInput, "point", i,
                 "names edge (" + std::to_string(s.a) + ", " + std::to_string(s.b) +
                     "), which is not a vertex pair a < b of the tow");
        }
      } else if (s.dim == 2) {
        if (s.a < 0 || s.a >= F_) {
          refuse(EmbedStatus::kInvalidInput, "point", i,
                 "names triangle " + std::to_string(s.a) + ", which the tow does not have");
        }
      } else {
        refuse(EmbedStatus::kInvalidInput, "point", i, "names no simplex");
      }
    }
    merge_coinciding();
    // Sorted by (simplex, position, index) so a repeated point is next to its
    // first occurrence, which represents it.
    auto& order = w_.order;
    order.resize(P_);
    std::iota(order.begin(), order.end(), 0);
    auto key_less = [&](int32_t x, int32_t y) {
      const EmbedPoint& px = point(x);
      const EmbedPoint& py = point(y);
      if (px.where != py.where) return px.where < py.where;
      for (int k = 0; k < 3; ++k) {
        if (px.position[k] != py.position[k]) return px.position[k] < py.position[k];
      }
      return x < y;
    };
    std::sort(order.begin(), order.end(), key_less);
    auto& rep = w_.rep;
    rep.resize(P_);
    for (int32_t k = 0; k < P_; ++k) {
      rep[order[k]] = order[k];
      if (k == 0) continue;
      const EmbedPoint& x = point(order[k - 1]);
      const EmbedPoint& y = point(order[k]);
      if (x.where == y.where && (x.where.dim == 0 || x.position == y.position)) {
        rep[order[k]] = rep[order[k - 1]];
      }
    }
  }

  bool is_rep(int32_t i) const { return w_.rep[i] == i; }

  // The vertices of simplex s (ascending for edges; a triangle's in its order).
  int vertices_of(const Simplex& s, std::array<int32_t, 3>& v) const {
    if (s.dim == 0) return v[0] = s.a, 1;
    if (s.dim == 1) return v[0] = s.a, v[1] = s.b, 2;
    v = tow_.triangles[s.a];
    return 3;
  }

  // The largest common face of the simplices of points order[k, j) (the
  // simplex spanned by the vertices they all have), or dim -1 when they have
  // no vertex in common.
  Simplex common_face(int32_t k, int32_t j) const {
    std::array<int32_t, 3> common{}, v{};
    int n = vertices_of(w_.pts[w_.order[k]].where, common);
    if (n == 3 && j > k + 1) std::sort(common.begin(), common.end());
    for (int32_t u = k + 1; u < j && n > 0; ++u) {
      const int m = vertices_of(w_.pts[w_.order[u]].where, v);
      int kept = 0;
      for (int c = 0; c < n; ++c) {
        if (std::find(v.begin(), v.begin() + m, common[c]) != v.begin() + m) common[kept++] = common[c];
      }
      n = kept;
    }
    if (n == 1) return Simplex::vertex(common[0]);
    if (n == 2) return Simplex::edge(common[0], common[1]);
    if (n == 3) return w_.pts[w_.order[k]].where;  // all on one triangle
    return {};
  }

  // Whether p lies exactly on the segment (a, b), strictly between its ends
  // (exact collinearity; the order along the dominant axis of b - a).
  static bool on_edge(const Vec3& a, const Vec3& b, const Vec3& p) {
    if (p == a || p == b || !collinear3d(a, b, p)) return false;
    int axis = 0;
    (b - a).cwiseAbs().maxCoeff(&axis);
    return std::min(a[axis], b[axis]) < p[axis] && p[axis] < std::max(a[axis], b[axis]);
  }

  // Coinciding points become one (their simplices are effective from here
  // on, in w_.pts): a point on an edge or in a triangle whose bits are those
  // of one of its corners is that vertex, a point in a triangle exactly on
  // one of its edges (collinear in 3D) is on that edge; points with equal
  // bits move to the largest face their simplices have in common (a vertex
  // only when the bits are the vertex's): the smallest of simplices that nest (a vertex of an
  // edge, an edge of a triangle), or the edge between two triangles. Exact
  // periodic copies make such points: an edge that meets the other tow
  // within rounding of its end, a curve's ulp-sized zig-zag across an edge.
  // Points with equal bits and nothing in common stay apart (the mesher
  // separates their 2D places or refuses).
  void merge_coinciding() {
    auto& pts = w_.pts;
    pts.assign(in_.points.begin(), in_.points.end());
    for (EmbedPoint& pt : pts) {
      Simplex& s = pt.where;
      if (s.dim == 1) {
        if (tow_.vertices[s.a] == pt.position) s = Simplex::vertex(s.a);
        else if (tow_.vertices[s.b] == pt.position) s = Simplex::vertex(s.b);
      } else if (s.dim == 2) {
        const Tri& t = tow_.triangles[s.a];
        bool valid = true;
        for (int k = 0; k < 3; ++k) valid = valid && t[k] >= 0 && t[k] < V_;
        if (!valid) continue;  // refused with the triangle later
        for (int k = 0; k < 3 && s.dim == 2; ++k) {
          if (tow_.vertices[t[k]] == pt.position) s = Simplex::vertex(t[k]);
        }
        // (A zero-area triangle keeps its points: it is refused when it has
        // interior points.)
        const bool flat = collinear3d(tow_.vertices[t[0]], tow_.vertices[t[1]], tow_.vertices[t[2]]);
        for (int k = 0; k < 3 && s.dim == 2 && !flat; ++k) {
          if (on_edge(tow_.vertices[t[k]], tow_.vertices[t[(k + 1) % 3]], pt.position)) {
            s = Simplex::edge(t[k], t[(k + 1) % 3]);
          }
        }
      }
    }
    // Sorted by (bits, simplex, index) so equal bits are contiguous.
    auto& order = w_.order;
    order.resize(P_);
    std::iota(order.begin(), order.end(), 0);
    auto bits_less = [&](int32_t x, int32_t y) {
      const EmbedPoint& px = pts[x];
      const EmbedPoint& py = pts[y];
      for (int k = 0; k < 3; ++k) {
        const uint64_t bx = std::bit_cast<uint64_t>(px.position[k]);
        const uint64_t by = std::bit_cast<uint64_t>(py.position[k]);
        if (bx != by) return bx < by;
      }
      if (px.where != py.where) return px.where < py.where;
      return x < y;
    };
    std::sort(order.begin(), order.end(), bits_less);
    for (int32_t k = 0; k < P_;) {
      int32_t j = k + 1;
      while (j < P_ && std::memcmp(pts[order[j]].position.data(), pts[order[k]].position.data(),
                                   sizeof(Vec3)) == 0) {
        ++j;
      }
      if (j > k + 1) {
        const Simplex c = common_face(k, j);
        const bool usable = c.dim > 0 || (c.dim == 0 && tow_.vertices[c.a] == pts[order[k]].position);
        for (int32_t u = k; u < j && usable; ++u) pts[order[u]].where = c;
      }
      k = j;
    }
  }

  void number_points() {
    out_.point_vertex.resize(P_);
    int32_t next = V_;
    for (int32_t i = 0; i < P_; ++i) {
      if (point(i).where.dim == 0) {
        out_.point_vertex[i] = point(i).where.a;
      } else {
        out_.point_vertex[i] = is_rep(i) ? next++ : out_.point_vertex[w_.rep[i]];
      }
    }
    new_points_ = next - V_;
  }

  // Sorts the edge points along their edges (by parameter, then by their
  // coordinate along the edge's dominant axis, then index) and indexes the
  // edges by their smaller vertex.
  void group_edge_points() {
    auto& ep = w_.edge_points;
    ep.clear();
    for (int32_t i = 0; i < P_; ++i) {
      const Simplex& s = point(i).where;
      if (s.dim != 1 || !is_rep(i)) continue;
      const Vec3& a = tow_.vertices[s.a];
      const Vec3& b = tow_.vertices[s.b];
      const Vec3 d = b - a;
      double t = (point(i).position - a).dot(d) / d.squaredNorm();
      if (!std::isfinite(t) || point(i).position == a || point(i).position == b) {
        refuse(EmbedStatus::kFailed, "point", i,
               "lies on edge (" + std::to_string(s.a) + ", " + std::to_string(s.b) +
                   ") but not strictly between its ends");
      }
      // A point within rounding of an end (its parameter rounds to 0 or 1, or
      // beyond) keeps its bits in 3D; only its place in the triangles' planes
      // is moved to kMinT from the end, so it stays apart from the corner.
      t = std::clamp(t, kMinT, 1 - kMinT);
      int axis = 0;
      d.cwiseAbs().maxCoeff(&axis);
      const double along = d[axis] < 0 ? -point(i).position[axis] : point(i).position[axis];
      ep.push_back({s.a, s.b, t, along, i});
    }
    // Sorted for determinism and so each edge's points are contiguous, in order.
    std::sort(ep.begin(), ep.end(), [](const EdgePoint& x, const EdgePoint& y) {
      if (x.a != y.a) return x.a < y.a;
      if (x.b != y.b) return x.b < y.b;
      if (x.t != y.t) return x.t < y.t;
      if (x.along != y.along) return x.along < y.along;
      return x.point < y.point;
    });
    w_.rank.resize(P_);
    auto& edges = w_.edges;
    edges.clear();
    for (int32_t k = 0; k < static_cast<int32_t>(ep.size()); ++k) {
      if (k == 0 || ep[k].a != ep[k - 1].a || ep[k].b != ep[k - 1].b) {
        edges.push_back({ep[k].a, ep[k].b, k, k, 0});
      }
      w_.rank[ep[k].point] = k - edges.back().begin;
      edges.back().end = k + 1;
    }
    for (const PointEdge& e : edges) spread(e);
    if (w_.edge_head.size() < static_cast<size_t>(V_)) w_.edge_head.resize(V_, -1);
    for (int32_t e = static_cast<int32_t>(edges.size()) - 1; e >= 0; --e) {
      w_.edge_head[edges[e].a] = e;
    }
  }

  // Distinct points of one edge whose parameters are equal or closer than
  // kMinT (within rounding of each other or of an end: periodic copies make
  // them) get parameters kMinT apart, in their sorted order, inside
  // [kMinT, 1 - kMinT]. Only their 2D places change.
  void spread(const PointEdge& e) {
    auto& ep = w_.edge_points;
    for (int32_t k = e.begin + 1; k < e.end; ++k) ep[k].t = std::max(ep[k].t, ep[k - 1].t + kMinT);
    ep[e.end - 1].t = std::min(ep[e.end - 1].t, 1 - kMinT);
    for (int32_t k = e.end - 2; k >= e.begin; --k) ep[k].t = std::min(ep[k].t, ep[k + 1].t - kMinT);
    for (int32_t k = e.begin; k < e.end; ++k) {
      if (ep[k].t < kMinT || (k > e.begin && !(ep[k].t > ep[k - 1].t))) {
        refuse(EmbedStatus::kFailed, "point", ep[k].point,
               "is one of too many points within rounding of each other on edge (" +
                   std::to_string(e.a) + ", " + std::to_string(e.b) + ")");
      }
    }
  }

  // The edges of triangle `tri` (bit k: edge (corner k, corner k + 1)) that
  // contain point i; 0 for a point inside `face`, -1 when not on it.
  int edge_mask(int32_t i, const Tri& tri, int32_t face) const {
    const Simplex& s = point(i).where;
    if (s.dim == 2) return s.a == face ? 0 : -1;
    for (int k = 0; k < 3; ++k) {
      const int32_t u = tri[k], v = tri[(k + 1) % 3];
      if (s.dim == 0 && u == s.a) return (1 << k) | (1 << ((k + 2) % 3));
      if (s.dim == 1 && std::min(u, v) == s.a && std::max(u, v) == s.b) return 1 << k;
    }
    return -1;
  }

  void check_triangle(int32_t f) const {
    const Tri& t = tow_.triangles[f];
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || t[k] >= V_) {
        refuse(EmbedStatus::kInvalidInput, "triangle", f,
               "vertex index " + std::to_string(t[k]) + " is outside the tow's vertices");
      }
    }
  }

  void check_crossed_triangle(int32_t f) const {
    const Tri& t = tow_.triangles[f];
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) {
      refuse(EmbedStatus::kInvalidInput, "triangle", f,
             "has a repeated vertex index and carries curve points or segments");
    }
  }

  void check_segments() {
    w_.face_segments.clear();
    w_.boundary_segments.clear();
    for (int32_t s = 0; s < S_; ++s) {
      const EmbedSegment& g = in_.segments[s];
      if (g.p < 0 || g.p >= P_ || g.q < 0 || g.q >= P_) {
        refuse(EmbedStatus::kInvalidInput, "segment", s,
               "its points (" + std::to_string(g.p) + ", " + std::to_string(g.q) +
                   ") are not input points");
      }
      if (g.face < 0 || g.face >= F_) {
        refuse(EmbedStatus::kInvalidInput, "segment", s,
               "its face " + std::to_string(g.face) + " is not a triangle of the tow");
      }
      check_triangle(g.face);
      check_crossed_triangle(g.face);
      const Tri& tri = tow_.triangles[g.face];
      const int mp = edge_mask(g.p, tri, g.face), mq = edge_mask(g.q, tri, g.face);
      if (mp < 0 || mq < 0) {
        refuse(EmbedStatus::kInvalidInput, "segment", s,
               "its face " + std::to_string(g.face) + " does not contain point " +
                   std::to_string(mp < 0 ? g.p : g.q));
      }
      // A segment between two copies of one point (a zero-length segment) is
      // that point's vertex alone, chained with the boundary segments.
      if ((mp & mq) || w_.rep[g.p] == w_.rep[g.q]) {
        w_.boundary_segments.push_back(s);
      } else {
        w_.face_segments.emplace_back(g.face, s);
      }
    }
    w_.face_points.clear();
    for (int32_t i = 0; i < P_; ++i) {
      if (point(i).where.dim == 2 && is_rep(i)) w_.face_points.emplace_back(point(i).where.a, i);
    }
    // Sorted by (triangle, input index): each triangle's items contiguous, in input order.
    std::sort(w_.face_points.begin(), w_.face_points.end());
    std::sort(w_.face_segments.begin(), w_.face_segments.end());
  }

  // The PointEdge (a, b), or -1.
  int32_t find_edge(int32_t u, int32_t v) const {
    const int32_t lo = std::min(u, v), hi = std::max(u, v);
    const auto& edges = w_.edges;
    for (int32_t e = w_.edge_head[lo]; e >= 0 && e < static_cast<int32_t>(edges.size()) &&
                                       edges[e].a == lo;
         ++e) {
      if (edges[e].b == hi) return e;
    }
    return -1;
  }

  // One pass over the triangles: finds the crossed ones, copies the others.
  void scan_triangles() {
    auto& tris = out_.mesh.triangles;
    tris.clear();
    out_.parent_triangle.clear();
    const size_t extra = 4 * w_.edge_points.size() + 2 * w_.face_points.size() +
                         2 * static_cast<size_t>(S_) + 16;
    tris.reserve(tow_.triangles.size() + extra);
    out_.parent_triangle.reserve(tow_.triangles.size() + extra);
    w_.crossed.clear();
    const auto& fp = w_.face_points;
    const auto& fs = w_.face_segments;
    int32_t ip = 0, is = 0;
    const bool any_edge = !w_.edges.empty();
    for (int32_t f = 0; f < F_; ++f) {
      const Tri& t = tow_.triangles[f];
      check_triangle(f);
      std::array<int32_t, 3> e = {-1, -1, -1};
      bool crossed = false;
      if (any_edge) {
        for (int k = 0; k < 3; ++k) {
          e[k] = find_edge(t[k], t[(k + 1) % 3]);
          if (e[k] >= 0) {
            ++w_.edges[e[k]].uses;
            crossed = true;
          }
        }
      }
      const int32_t pb = ip, sb = is;
      while (ip < static_cast<int32_t>(fp.size()) && fp[ip].first == f) ++ip;
      while (is < static_cast<int32_t>(fs.size()) && fs[is].first == f) ++is;
      if (crossed || ip > pb || is > sb) {
        check_crossed_triangle(f);
        w_.crossed.push_back({f, e, pb, ip, sb, is});
      } else {
        tris.push_back(t);
        out_.parent_triangle.push_back(f);
      }
    }
    for (const PointEdge& e : w_.edges) {
      if (e.uses == 0) {
        refuse(EmbedStatus::kInvalidInput, "point", w_.edge_points[e.begin].point,
               "lies on edge (" + std::to_string(e.a) + ", " + std::to_string(e.b) +
                   "), which no triangle of the tow has");
      }
    }
  }

  void copy_vertices() {
    auto& verts = out_.mesh.vertices;
    verts.clear();
    verts.reserve(tow_.vertices.size() + new_points_ + S_ / 4 + 16);
    verts.insert(verts.end(), tow_.vertices.begin(), tow_.vertices.end());
    for (int32_t i = 0; i < P_; ++i) {
      if (point(i).where.dim != 0 && is_rep(i)) verts.push_back(point(i).position);
    }
  }

  // Builds the local problem of crossed triangle ct (layout in core/embed_cdt.h).
  void build_local(const CrossedTriangle& ct) {
    LocalTriangle& L = w_.local;
    auto& out_id = w_.local_out;
    L.clear();
    out_id.clear();
    L.face = ct.face;
    const Tri& tri = tow_.triangles[ct.face];
    for (int k = 0; k < 3; ++k) {
      L.corner[k] = L.add_vertex(tow_.vertices[tri[k]], -1);
      out_id.push_back(tri[k]);
      if (ct.edge[k] < 0) continue;
      const PointEdge& e = w_.edges[ct.edge[k]];
      const bool forward = tri[k] == e.a;
      for (int32_t r = 0; r < e.end - e.begin; ++r) {
        const EdgePoint& ep = w_.edge_points[forward ? e.begin + r : e.end - 1 - r];
        const int32_t v = L.add_vertex(point(ep.point).position, ep.point);
        L.lerp_t[v] = ep.t;
        w_.local_of_point[ep.point] = v;
        out_id.push_back(out_.point_vertex[ep.point]);
      }
    }
    L.n_boundary = L.size();
    for (int k = 0; k < 3; ++k) {
      const int32_t end = k < 2 ? L.corner[k + 1] : L.n_boundary;
      const int32_t ca = L.corner[k], cb = L.corner[(k + 1) % 3];
      const bool forward = tri[k] < tri[(k + 1) % 3];
      for (int32_t v = ca + 1; v < end; ++v) {
        L.lerp_from[v] = forward ? ca : cb;
        L.lerp_to[v] = forward ? cb : ca;
      }
    }
    for (int32_t k = ct.points_begin; k < ct.points_end; ++k) {
      const int32_t i = w_.face_points[k].second;
      w_.local_of_point[i] = L.add_vertex(point(i).position, i);
      out_id.push_back(out_.point_vertex[i]);
    }
    L.n_points = L.size();
    auto local = [&](int32_t i) {
      const Simplex& s = point(i).where;
      if (s.dim != 0) return w_.local_of_point[i];
      for (int k = 0; k < 3; ++k) {
        if (tri[k] == s.a) return L.corner[k];
      }
      return -1;  // unreachable: check_segments verified the face has the vertex
    };
    for (int32_t k = ct.segments_begin; k < ct.segments_end; ++k) {
      const int32_t s = w_.face_segments[k].second;
      L.segments.push_back({local(w_.rep[in_.segments[s].p]), local(w_.rep[in_.segments[s].q]), s});
    }
  }

  void mesh_crossed() {
    w_.mesher.set_cdt_only(opt_.cdt_only);
    w_.local_of_point.assign(P_, -1);
    w_.chain_begin.assign(S_, -1);
    w_.chain_length.assign(S_, 0);
    w_.chain_pool.clear();
    auto& verts = out_.mesh.vertices;
    for (const CrossedTriangle& ct : w_.crossed) {
      build_local(ct);
      LocalTriangle& L = w_.local;
      if (!w_.mesher.triangulate(L, opt_.check_orientation, w_.error)) {
        refuse(EmbedStatus::kFailed, "triangle", ct.face, w_.error);
      }
      cdt_triangles_ += L.used_cdt;
      for (int32_t v = L.n_points; v < L.size(); ++v) {
        if (static_cast<int64_t>(verts.size()) >= kMaxId) {
          refuse(EmbedStatus::kFailed, "triangle", ct.face, "too many vertices for 32-bit indices");
        }
        w_.local_out.push_back(static_cast<int32_t>(verts.size()));
        verts.push_back(L.pos[v]);
        ++crossings_;
      }
      // Rotated to the smallest id and sorted, so the order does not depend on
      // the triangulation's storage.
      auto& sub = w_.sub;
      sub.clear();
      for (const auto& lt : L.triangles) {
        Tri t = {w_.local_out[lt[0]], w_.local_out[lt[1]], w_.local_out[lt[2]]};
        const int m = static_cast<int>(std::min_element(t.begin(), t.end()) - t.begin());
        std::rotate(t.begin(), t.begin() + m, t.end());
        sub.push_back(t);
      }
      std::sort(sub.begin(), sub.end());
      for (const Tri& t : sub) {
        out_.mesh.triangles.push_back(t);
        out_.parent_triangle.push_back(ct.face);
      }
      for (size_t j = 0; j < L.segments.size(); ++j) {
        const int32_t s = L.segments[j].input;
        w_.chain_begin[s] = static_cast<int64_t>(w_.chain_pool.size());
        w_.chain_length[s] = L.chain_offsets[j + 1] - L.chain_offsets[j];
        for (int32_t k = L.chain_offsets[j]; k < L.chain_offsets[j + 1]; ++k) {
          w_.chain_pool.push_back(w_.local_out[L.chain[k]]);
        }
      }
      for (int32_t v = L.n_boundary; v < L.n_points; ++v) w_.local_of_point[L.point[v]] = -1;
      for (int32_t v = 0; v < L.n_boundary; ++v) {
        if (L.point[v] >= 0) w_.local_of_point[L.point[v]] = -1;
      }
    }
  }

  // A segment along an edge of its face is the piece of the split edge
  // between its two points.
  void chain_boundary_segments() {
    for (int32_t s : w_.boundary_segments) {
      const EmbedSegment& g = in_.segments[s];
      if (w_.rep[g.p] == w_.rep[g.q]) {
        w_.chain_begin[s] = static_cast<int64_t>(w_.chain_pool.size());
        w_.chain_length[s] = 1;
        w_.chain_pool.push_back(out_.point_vertex[g.p]);
        continue;
      }
      const Tri& tri = tow_.triangles[g.face];
      const int common = edge_mask(g.p, tri, g.face) & edge_mask(g.q, tri, g.face);
      const int k = common & 1 ? 0 : common & 2 ? 1 : 2;
      const int32_t a = std::min(tri[k], tri[(k + 1) % 3]), b = std::max(tri[k], tri[(k + 1) % 3]);
      const int32_t e = find_edge(a, b);
      const int32_t n = e < 0 ? 0 : w_.edges[e].end - w_.edges[e].begin;
      auto place = [&](int32_t i) {
        const Simplex& sp = point(i).where;
        if (sp.dim == 1) return w_.rank[w_.rep[i]];
        return sp.a == a ? -1 : n;
      };
      auto vertex_at = [&](int32_t r) {
        if (r < 0) return a;
        if (r >= n) return b;
        return out_.point_vertex[w_.edge_points[w_.edges[e].begin + r].point];
      };
      const int32_t from = place(g.p), to = place(g.q);
      const int32_t step = to > from ? 1 : -1;
      w_.chain_begin[s] = static_cast<int64_t>(w_.chain_pool.size());
      w_.chain_length[s] = std::abs(to - from) + 1;
      for (int32_t r = from;; r += step) {
        w_.chain_pool.push_back(vertex_at(r));
        if (r == to) break;
      }
    }
  }

  void finish() {
    out_.mesh.name = tow_.name;
    out_.segment_chain_offsets.assign(1, 0);
    out_.segment_chain_vertices.clear();
    out_.segment_chain_vertices.reserve(w_.chain_pool.size());
    for (int32_t s = 0; s < S_; ++s) {
      const int32_t* c = w_.chain_pool.data() + w_.chain_begin[s];
      out_.segment_chain_vertices.insert(out_.segment_chain_vertices.end(), c,
                                         c + w_.chain_length[s]);
      out_.segment_chain_offsets.push_back(
          static_cast<int64_t>(out_.segment_chain_vertices.size()));
    }
    out_.crossing_vertices = crossings_;
    out_.inserted_vertices = new_points_ + crossings_;
    out_.retriangulated_triangles = static_cast<int64_t>(w_.crossed.size());
    out_.cdt_triangles = cdt_triangles_;
  }

  const Tow& tow_;
  const EmbedInput& in_;
  const EmbedOptions& opt_;
  EmbedWorkspace::Impl& w_;
  EmbedResult& out_;
  int32_t V_ = 0, F_ = 0, P_ = 0, S_ = 0;
  int32_t new_points_ = 0;
  int64_t crossings_ = 0;
  int64_t cdt_triangles_ = 0;
};

void clear_result(EmbedResult& out) {
  out.status = EmbedStatus::kOk;
  out.message.clear();
  out.mesh.name.clear();
  out.mesh.vertices.clear();
  out.mesh.triangles.clear();
  out.parent_triangle.clear();
  out.point_vertex.clear();
  out.segment_chain_offsets.clear();
  out.segment_chain_vertices.clear();
  out.inserted_vertices = 0;
  out.crossing_vertices = 0;
  out.retriangulated_triangles = 0;
  out.cdt_triangles = 0;
}

void fail(EmbedResult& out, EmbedStatus status, const std::string& message) {
  clear_result(out);
  out.status = status;
  out.message = message;
}

}  // namespace

void embed_curves(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt,
                  EmbedWorkspace& workspace, EmbedResult& out) {
  clear_result(out);
  EmbedWorkspace::Impl& w = workspace.impl();
  try {
    Embedder(tow, in, opt, w, out).run();
  } catch (const Refusal& r) {
    fail(out, r.status(), r.what());
  } catch (const std::bad_alloc&) {
    fail(out, EmbedStatus::kFailed, format_error("out of memory", {.tow = tow.name}));
  } catch (const std::exception& e) {
    fail(out, EmbedStatus::kFailed, format_error(e.what(), {.tow = tow.name}));
  }
  w.release();
}

EmbedResult embed_curves(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt) {
  EmbedWorkspace workspace;
  EmbedResult out;
  embed_curves(tow, in, opt, workspace, out);
  return out;
}

}  // namespace rve
