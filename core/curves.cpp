#include "core/curves.h"

#include "core/predicates.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <tuple>

namespace rve {

double PairCurves::length() const {
  double s = 0;
  for (const Curve& c : curves) s += c.length;
  return s;
}

int64_t PairCurves::closed_curves() const {
  return std::count_if(curves.begin(), curves.end(), [](const Curve& c) { return c.closed; });
}

namespace {

struct RawSegment {
  SymPoint p, q;  // p < q after canonicalisation; `forward` keeps the d-order
  bool forward;
  int32_t tri_a, tri_b;
  TriTriKind kind;
  int8_t side;
};

std::string simplex_name(const Simplex& s) {
  switch (s.dim) {
    case 0: return "vertex " + std::to_string(s.a);
    case 1: return "edge (" + std::to_string(s.a) + ", " + std::to_string(s.b) + ")";
    case 2: return "triangle " + std::to_string(s.a);
    default: return "?";
  }
}

// Edges of A and B lying on one line, found as one segment (the overlap of
// the two edges) by the triangle pairs `g[0..n)` at those edges. The surfaces
// cross along it when, around the line, A's two triangles separate B's two
// (their half-planes interleave); otherwise they only touch. Exact signs:
// cr(X, Y) = orient3d(L0, L1, X, Y) orders the half-planes through apexes X
// and Y around the line L0 L1. Anything but two triangles of each tow at the
// two edges, or a half-plane on another's plane, is left as a contact.
bool collinear_edges_cross(const Tow& a, const Tow& b, const RawSegment* g, size_t n) {
  int32_t fa[2] = {-1, -1}, fb[2] = {-1, -1};
  auto add = [](int32_t (&f)[2], int32_t t) {
    if (f[0] == t || f[1] == t) return true;
    if (f[0] < 0) return f[0] = t, true;
    if (f[1] < 0) return f[1] = t, true;
    return false;  // a third triangle: a non-manifold edge
  };
  for (size_t k = 0; k < n; ++k) {
    if (!add(fa, g[k].tri_a) || !add(fb, g[k].tri_b)) return false;
  }
  if (fa[1] < 0 || fb[1] < 0 || n != 4) return false;
  // The common edge of two triangles and their apexes.
  auto hinge = [](const Tow& t, const int32_t (&f)[2], int32_t edge[2], int32_t apex[2]) {
    const Tri &s = t.triangles[f[0]], &u = t.triangles[f[1]];
    int ne = 0;
    apex[0] = apex[1] = -1;
    for (int c = 0; c < 3; ++c) {
      const bool shared = s[c] == u[0] || s[c] == u[1] || s[c] == u[2];
      if (shared) {
        if (ne == 2) return false;
        edge[ne++] = s[c];
      } else {
        apex[0] = s[c];
      }
    }
    for (int c = 0; c < 3; ++c) {
      if (u[c] != edge[0] && u[c] != edge[1]) apex[1] = u[c];
    }
    return ne == 2 && apex[0] >= 0 && apex[1] >= 0;
  };
  int32_t ea[2], aa[2], eb[2], ab[2];
  if (!hinge(a, fa, ea, aa) || !hinge(b, fb, eb, ab)) return false;
  const Vec3 &l0 = a.vertices[ea[0]], &l1 = a.vertices[ea[1]];
  const Vec3 &a1 = a.vertices[aa[0]], &a2 = a.vertices[aa[1]];
  auto cr = [&](const Vec3& x, const Vec3& y) { return orient3d(l0, l1, x, y); };
  // Whether x lies in the open cone swept counter-clockwise from a1 to a2;
  // 0 when x lies on the plane of a1 or a2 (or A folds onto itself).
  auto in_cone = [&](const Vec3& x) -> int {
    const int c12 = cr(a1, a2), c1x = cr(a1, x), cx2 = cr(x, a2);
    if (c1x == 0 || cx2 == 0) return 0;
    if (c12 > 0) return c1x > 0 && cx2 > 0 ? 1 : -1;
    if (c12 < 0) return c1x < 0 && cx2 < 0 ? -1 : 1;
    // A flat across the edge: opposite half-planes give cx2 == c1x.
    if (cx2 != c1x) return 0;
    return c1x > 0 ? 1 : -1;
  };
  const int s1 = in_cone(b.vertices[ab[0]]), s2 = in_cone(b.vertices[ab[1]]);
  return s1 != 0 && s2 != 0 && s1 != s2;
}

void sort_unique(std::vector<int32_t>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

constexpr double kSnap = 0x1p-40;  // relative to the simplices' longest edge: "within rounding"

// The vertices of simplex s of tow t.
int vertices_of(const Tow& t, const Simplex& s, std::array<int32_t, 3>& v) {
  if (s.dim == 0) return v[0] = s.a, 1;
  if (s.dim == 1) return v[0] = s.a, v[1] = s.b, 2;
  v = t.triangles[s.a];
  return 3;
}

// Whether p lies within rounding of vertex x: kSnap of the simplices'
// longest edge h, or coordinate_rounding at their magnitude (1e3 from the
// origin a step is 1.1e-13, above kSnap of a 0.05 edge).
bool within_rounding_of(const Vec3& x, const Vec3& p, double h) {
  return (x - p).norm() <= kSnap * h + coordinate_rounding(std::max(max_abs_coordinate(x), max_abs_coordinate(p)));
}

struct CommonVertices {
  int count;       // vertices every simplex of the points has (0 to 3)
  int32_t vertex;  // the first of them
  double h;        // the longest edge among the simplices
};

// The vertices that the simplices of points `ids` on one side (0: tow a, 1:
// tow b) all have.
CommonVertices common_vertices(const Tow& t, const PairCurves& pc, const std::vector<int32_t>& ids, int side) {
  std::array<int32_t, 3> common{}, v{};
  const Simplex& s0 = side == 0 ? pc.points[ids[0]].on_a : pc.points[ids[0]].on_b;
  int nc = vertices_of(t, s0, common);
  double h = 0;
  for (int32_t u : ids) {
    const Simplex& s = side == 0 ? pc.points[u].on_a : pc.points[u].on_b;
    const int m = vertices_of(t, s, v);
    for (int x = 0; x < m; ++x) {
      for (int y = x + 1; y < m; ++y) h = std::max(h, (t.vertices[v[x]] - t.vertices[v[y]]).norm());
    }
    int kept = 0;
    for (int c = 0; c < nc; ++c) {
      if (std::find(v.begin(), v.begin() + m, common[c]) != v.begin() + m) common[kept++] = common[c];
    }
    nc = kept;
  }
  return {nc, nc > 0 ? common[0] : -1, h};
}

// Points of the pair whose coordinates round to the same bits are one vertex
// on each tow after the embedding (core/embed.h merges them onto the largest
// face their simplices share). Where on one tow they share only a vertex
// (a curve's ulp-sized zig-zag around it, as exact periodic copies make) and
// lie within rounding of it, their position becomes that vertex's bits, on
// both tows alike, so the embedding can make them that vertex.
void snap_coinciding(const Tow& a, const Tow& b, PairCurves& pc) {
  const int32_t n = static_cast<int32_t>(pc.positions.size());
  std::vector<int32_t> order(n);
  for (int32_t i = 0; i < n; ++i) order[i] = i;
  // Points within coordinate_rounding (at the curves' magnitude)
  // of each other first take the bits of the smallest index among them:
  // near a zero coordinate two points can lie 1e-17 apart, far below the
  // precision of the rest of the model, and then stayed two vertices. On the
  // TexGen plain weave turned by random rotations (8 seeds and one more) new
  // triangles under 5 degrees went 85 -> 2, 62 -> 0 and 30 -> 4 (16 and 1
  // zero-area triangles and a tow unresolved -> none), the others unchanged;
  // on the standard sets the clipped plain weave 874 -> 858, the jittered
  // interlock 24 -> 32, the rest unchanged.
  {
    double largest = 0;
    for (const Vec3& p : pc.positions) largest = std::max(largest, max_abs_coordinate(p));
    const double delta = coordinate_rounding(largest);
    std::sort(order.begin(), order.end(), [&](int32_t x, int32_t y) {
      const double px = pc.positions[x].x(), py = pc.positions[y].x();
      return px != py ? px < py : x < y;
    });
    std::vector<int32_t> root(n);
    for (int32_t i = 0; i < n; ++i) root[i] = i;
    auto find = [&](int32_t x) {
      while (root[x] != x) x = root[x] = root[root[x]];
      return x;
    };
    bool joined = false;  // (most pairs have no such points)
    for (int32_t k = 0; k < n; ++k) {
      const Vec3& p = pc.positions[order[k]];
      for (int32_t j = k + 1; j < n && pc.positions[order[j]].x() - p.x() <= delta; ++j) {
        if ((pc.positions[order[j]] - p).cwiseAbs().maxCoeff() > delta) continue;
        const int32_t x = find(order[k]), y = find(order[j]);
        if (x != y) root[std::max(x, y)] = std::min(x, y), joined = true;
      }
    }
    // A cluster is joined only where the embedding can make it one vertex on
    // both tows: on each, its simplices share an edge or a triangle, or only
    // a vertex within rounding (the grouping below then snaps it there).
    // Elsewhere (exact periodic copies: a curve's ulp-sized zig-zag across
    // an edge) its points keep their bits, as before.
    std::vector<std::vector<int32_t>> members(joined ? n : 0);
    for (int32_t i = 0; i < n && joined; ++i) members[find(i)].push_back(i);
    for (int32_t r = 0; r < static_cast<int32_t>(members.size()); ++r) {
      if (members[r].size() < 2) continue;
      // (Only a vertex on both sides: snapped to one tow's, the points would
      // stay two vertices on the other.)
      int at_vertex = 0;
      bool ok = true;
      for (int side = 0; side < 2 && ok; ++side) {
        const Tow& t = side == 0 ? a : b;
        const CommonVertices c = common_vertices(t, pc, members[r], side);
        if (c.count >= 2) continue;
        if (c.count == 0) {
          ok = false;
          break;
        }
        ok = within_rounding_of(t.vertices[c.vertex], pc.positions[r], c.h);
        ++at_vertex;
      }
      if (!ok || at_vertex == 2) continue;
      for (int32_t i : members[r]) pc.positions[i] = pc.positions[r];  // (r: the smallest index)
    }
    for (int32_t i = 0; i < n; ++i) order[i] = i;
  }
  auto bits = [&](int32_t i) {
    std::array<uint64_t, 3> k;
    std::memcpy(k.data(), pc.positions[i].data(), sizeof(k));
    return k;
  };
  // Sorted by (bits, index) for a deterministic grouping.
  std::sort(order.begin(), order.end(), [&](int32_t x, int32_t y) {
    const auto bx = bits(x), by = bits(y);
    return bx != by ? bx < by : x < y;
  });
  for (int32_t k = 0; k < n;) {
    int32_t j = k + 1;
    while (j < n && bits(order[j]) == bits(order[k])) ++j;
    if (j > k + 1) {
      const std::vector<int32_t> ids(order.begin() + k, order.begin() + j);
      for (int side = 0; side < 2; ++side) {
        const Tow& t = side == 0 ? a : b;
        const CommonVertices c = common_vertices(t, pc, ids, side);
        if (c.count != 1) continue;
        const Vec3& x = t.vertices[c.vertex];
        if (x == pc.positions[order[k]] || !within_rounding_of(x, pc.positions[order[k]], c.h)) continue;
        for (int32_t u : ids) pc.positions[u] = x;
        break;
      }
    }
    k = j;
  }
}

}  // namespace

PairCurves build_curves(int32_t tow_a, int32_t tow_b, const Tow& a, const Tow& b,
                        std::vector<PairHit> hits, const CurveOptions& opt) {
  PairCurves pc;
  pc.tow_a = tow_a;
  pc.tow_b = tow_b;

  // 1. Segments with a canonical key; contacts counted.
  std::vector<RawSegment> raw, collinear;
  raw.reserve(hits.size());
  for (const PairHit& h : hits) {
    const TriTriResult& r = h.result;
    switch (r.kind) {
      case TriTriKind::kDisjoint: break;
      case TriTriKind::kTouching:
        if (r.p == r.q) {
          ++pc.contacts;
          ++pc.point_contacts;
        } else {
          // Edges of both tows on one line: decided below from the four
          // triangles at the two edges.
          const bool fwd = r.p < r.q;
          collinear.push_back({fwd ? r.p : r.q, fwd ? r.q : r.p, fwd, h.tri_a, h.tri_b, r.kind, r.side});
        }
        break;
      case TriTriKind::kCoplanar: ++pc.contacts; break;
      case TriTriKind::kDegenerate: ++pc.degenerate; break;
      case TriTriKind::kCrossing:
      case TriTriKind::kOnEdgeA:
      case TriTriKind::kOnEdgeB: {
        if (r.p == r.q) break;  // cannot happen for proper segments; guards the chaining
        const bool fwd = r.p < r.q;
        raw.push_back({fwd ? r.p : r.q, fwd ? r.q : r.p, fwd, h.tri_a, h.tri_b, r.kind, r.side});
        break;
      }
    }
  }
  // Sorted for determinism: nothing below depends on the order of `hits`.
  auto by_key = [](const RawSegment& x, const RawSegment& y) {
    return std::tie(x.p, x.q, x.tri_a, x.tri_b) < std::tie(y.p, y.q, y.tri_a, y.tri_b);
  };
  std::sort(collinear.begin(), collinear.end(), by_key);
  for (size_t i = 0; i < collinear.size();) {
    size_t j = i;
    while (j < collinear.size() && collinear[j].p == collinear[i].p && collinear[j].q == collinear[i].q) ++j;
    if (collinear_edges_cross(a, b, collinear.data() + i, j - i)) {
      RawSegment seg = collinear[i];  // the smallest triangle pair, its orientation
      seg.kind = TriTriKind::kCrossing;
      raw.push_back(seg);
    } else {
      pc.contacts += static_cast<int64_t>(j - i);
    }
    i = j;
  }
  std::sort(raw.begin(), raw.end(), by_key);

  // 2. Merge duplicates (the same piece found from two triangle pairs). A piece
  // along an edge of one tow is a crossing only when that tow's two triangles
  // at the edge lie on opposite sides of the other surface; otherwise the
  // surfaces only touch there.
  std::vector<RawSegment> kept;
  for (size_t i = 0; i < raw.size();) {
    size_t j = i;
    bool crossing = false, pos = false, neg = false;
    while (j < raw.size() && raw[j].p == raw[i].p && raw[j].q == raw[i].q) {
      if (raw[j].kind == TriTriKind::kCrossing) crossing = true;
      if (raw[j].side > 0) pos = true;
      if (raw[j].side < 0) neg = true;
      ++j;
    }
    if (crossing || (pos && neg)) {
      kept.push_back(raw[i]);
    } else {
      ++pc.touching_edge_segments;
    }
    i = j;
  }

  // 3. Points: unique, sorted by key; canonical coordinates.
  pc.points.reserve(kept.size() * 2);
  for (const RawSegment& s : kept) {
    pc.points.push_back(s.p);
    pc.points.push_back(s.q);
  }
  std::sort(pc.points.begin(), pc.points.end());
  pc.points.erase(std::unique(pc.points.begin(), pc.points.end()), pc.points.end());
  auto index_of = [&](const SymPoint& p) {
    return static_cast<int32_t>(std::lower_bound(pc.points.begin(), pc.points.end(), p) -
                                pc.points.begin());
  };
  pc.positions.reserve(pc.points.size());
  for (const SymPoint& p : pc.points) {
    pc.positions.push_back(construct_point(p, a.vertices.data(), a.triangles.data(),
                                           b.vertices.data(), b.triangles.data()));
  }
  snap_coinciding(a, b, pc);
  pc.segments.reserve(kept.size());
  for (const RawSegment& s : kept) {
    int32_t ip = index_of(s.p), iq = index_of(s.q);
    if (!s.forward) std::swap(ip, iq);
    pc.segments.push_back({ip, iq, s.tri_a, s.tri_b});
  }

  // 4. Chain. Adjacency in CSR form; each segment used once. Walks follow the
  // segments' orientation where they can, so curves come out consistently
  // oriented; they start at odd-degree points (open curves) first, then at the
  // smallest unused point (closed curves).
  const int32_t np = static_cast<int32_t>(pc.points.size());
  const int32_t ns = static_cast<int32_t>(pc.segments.size());
  std::vector<int32_t> offset(np + 1, 0), incident(2 * ns);
  for (const CurveSegment& s : pc.segments) ++offset[s.p + 1], ++offset[s.q + 1];
  for (int32_t i = 0; i < np; ++i) offset[i + 1] += offset[i];
  {
    std::vector<int32_t> fill(offset.begin(), offset.end() - 1);
    for (int32_t k = 0; k < ns; ++k) {
      incident[fill[pc.segments[k].p]++] = k;
      incident[fill[pc.segments[k].q]++] = k;
    }
  }
  std::vector<char> used(ns, 0);
  auto next_segment = [&](int32_t node) {
    int32_t backward = -1;
    for (int32_t i = offset[node]; i < offset[node + 1]; ++i) {
      int32_t k = incident[i];
      if (used[k]) continue;
      if (pc.segments[k].p == node) return k;  // follows the orientation
      if (backward < 0) backward = k;
    }
    return backward;
  };
  auto walk = [&](int32_t start) {
    Curve c;
    int32_t node = start;
    c.points.push_back(node);
    for (int32_t k = next_segment(node); k >= 0; k = next_segment(node)) {
      used[k] = 1;
      c.segments.push_back(k);
      const CurveSegment& s = pc.segments[k];
      node = s.p == node ? s.q : s.p;
      if (node == start) {
        c.closed = true;
        break;
      }
      c.points.push_back(node);
    }
    return c;
  };
  auto degree = [&](int32_t n) { return offset[n + 1] - offset[n]; };
  for (int32_t n = 0; n < np; ++n) {
    while (degree(n) % 2 == 1 && next_segment(n) >= 0) pc.curves.push_back(walk(n));
  }
  for (int32_t n = 0; n < np; ++n) {
    while (next_segment(n) >= 0) pc.curves.push_back(walk(n));
  }

  // 5. Per-curve figures.
  for (Curve& c : pc.curves) {
    for (int32_t p : c.points) c.box.extend(pc.positions[p]);
    for (int32_t k : c.segments) {
      const CurveSegment& s = pc.segments[k];
      c.length += (pc.positions[s.q] - pc.positions[s.p]).norm();
      c.crossed_a.push_back(s.tri_a);
      c.crossed_b.push_back(s.tri_b);
    }
    sort_unique(c.crossed_a);
    sort_unique(c.crossed_b);
    pc.crossed_a.insert(pc.crossed_a.end(), c.crossed_a.begin(), c.crossed_a.end());
    pc.crossed_b.insert(pc.crossed_b.end(), c.crossed_b.begin(), c.crossed_b.end());
    if (!c.closed) {
      const SymPoint& e = pc.points[c.points.back()];
      std::string where = "point (" + simplex_name(e.on_a) + " of tow " + std::to_string(tow_a) +
                          ", " + simplex_name(e.on_b) + " of tow " + std::to_string(tow_b) + ")";
      if (!opt.tow_a_closed || !opt.tow_b_closed) {
        c.open_reason = "runs into an open or non-manifold edge at " + where;
      } else if (pc.contacts > 0 || pc.touching_edge_segments > 0) {
        c.open_reason = "runs into a contact region (touching or coplanar faces) at " + where;
      } else if (pc.degenerate > 0) {
        c.open_reason = "ends at a zero-area triangle at " + where;
      } else {
        c.open_reason = "ends at " + where;
      }
    }
  }
  sort_unique(pc.crossed_a);
  sort_unique(pc.crossed_b);
  pc.status = !pc.curves.empty() ? PairStatus::kIntersecting
              : (pc.contacts > 0 || pc.touching_edge_segments > 0) ? PairStatus::kContact
                                                                    : PairStatus::kDisjoint;
  return pc;
}

namespace {

// Do segments (p0, p1) and (q0, q1), lying in one triangle's plane, meet?
// Exact signs on the (rounded) coordinates, in the projection dropping `axis`.
bool segments_meet(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1, int axis) {
  int o1 = orient2d_drop(p0, p1, q0, axis), o2 = orient2d_drop(p0, p1, q1, axis);
  int o3 = orient2d_drop(q0, q1, p0, axis), o4 = orient2d_drop(q0, q1, p1, axis);
  if (o1 * o2 > 0 || o3 * o4 > 0) return false;
  if (o1 == 0 && o2 == 0) {  // collinear in projection: overlap of ranges
    auto lo = [](double a, double b) { return std::min(a, b); };
    auto hi = [](double a, double b) { return std::max(a, b); };
    int c = (axis + 1) % 3;
    return !(hi(p0[c], p1[c]) < lo(q0[c], q1[c]) || hi(q0[c], q1[c]) < lo(p0[c], p1[c]));
  }
  return true;
}

}  // namespace

std::vector<Junction> find_junctions(const std::vector<PairCurves>& pairs) {
  // Every segment, filed under the triangle of each of its two tows.
  struct Entry {
    int32_t tow, tri, pair, seg;
  };
  std::vector<Entry> entries;
  for (int32_t i = 0; i < static_cast<int32_t>(pairs.size()); ++i) {
    const PairCurves& pc = pairs[i];
    for (int32_t k = 0; k < static_cast<int32_t>(pc.segments.size()); ++k) {
      entries.push_back({pc.tow_a, pc.segments[k].tri_a, i, k});
      entries.push_back({pc.tow_b, pc.segments[k].tri_b, i, k});
    }
  }
  // Sorted by (tow, tri, pair, seg): entries are appended in (pair, seg)
  // order, so two stable counting sorts, by triangle and then by tow, give
  // that order in linear time (a comparison sort of the ~2 entries per
  // segment was half the curve stage's time on 5 M triangles, serially).
  // (A range far above the entry count, a few segments on a huge tow, takes
  // the comparison sort instead: the counts would cost more than the sort.)
  auto counting_sort = [&entries](auto key) {
    int32_t range = 0;
    for (const Entry& e : entries) range = std::max(range, key(e) + 1);
    if (static_cast<size_t>(range) > 4 * entries.size() + 4096) {
      std::stable_sort(entries.begin(), entries.end(),
                       [&key](const Entry& x, const Entry& y) { return key(x) < key(y); });
      return;
    }
    std::vector<int64_t> start(static_cast<size_t>(range) + 1, 0);
    for (const Entry& e : entries) ++start[key(e) + 1];
    for (int32_t v = 0; v < range; ++v) start[v + 1] += start[v];
    std::vector<Entry> sorted(entries.size());
    for (const Entry& e : entries) sorted[start[key(e)]++] = e;
    entries.swap(sorted);
  };
  counting_sort([](const Entry& e) { return e.tri; });
  counting_sort([](const Entry& e) { return e.tow; });
  std::vector<Junction> out;
  for (size_t i = 0; i < entries.size();) {
    size_t j = i;
    while (j < entries.size() && entries[j].tow == entries[i].tow && entries[j].tri == entries[i].tri) ++j;
    if (entries[i].pair != entries[j - 1].pair) {
      // Segments of different pairs on one triangle: test them against each other.
      std::map<std::pair<int32_t, int32_t>, Vec3> met;
      for (size_t u = i; u < j; ++u) {
        for (size_t w = u + 1; w < j; ++w) {
          if (entries[u].pair == entries[w].pair) continue;
          const PairCurves& pu = pairs[entries[u].pair];
          const PairCurves& pw = pairs[entries[w].pair];
          const CurveSegment& su = pu.segments[entries[u].seg];
          const CurveSegment& sw = pw.segments[entries[w].seg];
          const Vec3 &a0 = pu.positions[su.p], &a1 = pu.positions[su.q];
          const Vec3 &b0 = pw.positions[sw.p], &b1 = pw.positions[sw.q];
          Vec3 n = (a1 - a0).cross(b1 - b0);
          if (n.squaredNorm() == 0) n = (a1 - a0).cross(b0 - a0);
          int axis = 2;
          n.cwiseAbs().maxCoeff(&axis);
          if (!segments_meet(a0, a1, b0, b1, axis)) continue;
          auto key = std::make_pair(entries[u].pair, entries[w].pair);
          if (!met.count(key)) met[key] = 0.25 * (a0 + a1 + b0 + b1);
        }
      }
      for (const auto& [key, pos] : met) {
        out.push_back({entries[i].tow, entries[i].tri, key.first, key.second, pos});
      }
    }
    i = j;
  }
  return out;
}

}  // namespace rve
