#include "embed_checks.h"

#include "core/tri_tri.h"
#include "mesh_checks.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <tuple>
#include <sstream>

namespace rve::test {
namespace {

using Edge = std::pair<int32_t, int32_t>;

Edge undirected(int32_t u, int32_t w) { return u < w ? Edge{u, w} : Edge{w, u}; }

Vec3 tri_normal(const Tow& t, const Tri& f) {
  const Vec3& a = t.vertices[f[0]];
  return (t.vertices[f[1]] - a).cross(t.vertices[f[2]] - a);
}

bool same_bits(const Vec3& x, const Vec3& y) { return std::memcmp(x.data(), y.data(), 24) == 0; }

template <class T>
void append(std::string& s, const T* p, size_t n) {
  s.append(reinterpret_cast<const char*>(p), n * sizeof(T));
}

}  // namespace

double surface_area(const Tow& tow) {
  double s = 0;
  for (const Tri& f : tow.triangles) s += 0.5 * tri_normal(tow, f).norm();
  return s;
}

double signed_volume(const Tow& tow) {
  if (tow.vertices.empty()) return 0;
  Vec3 o = tow.vertices[0];
  for (const Vec3& v : tow.vertices) o = o.cwiseMin(v);
  double s = 0;
  for (const Tri& f : tow.triangles) {
    const Vec3 a = tow.vertices[f[0]] - o, b = tow.vertices[f[1]] - o, c = tow.vertices[f[2]] - o;
    s += a.dot(b.cross(c));
  }
  return s / 6;
}

::testing::AssertionResult embed_output_valid(const Tow& tow, const EmbedInput& in,
                                              const EmbedResult& r, double area_rel,
                                              double volume_rel) {
  auto fail = [&]() { return ::testing::AssertionFailure() << "tow '" << tow.name << "': "; };
  if (r.status != EmbedStatus::kOk) return fail() << "status not kOk: " << r.message;
  const Tow& m = r.mesh;
  const size_t V = tow.vertices.size(), F = tow.triangles.size();
  const size_t P = in.points.size(), S = in.segments.size();
  if (r.parent_triangle.size() != m.triangles.size()) return fail() << "#parent != #triangles";
  if (r.point_vertex.size() != P) return fail() << "#point_vertex != #points";
  if (r.segment_chain_offsets.size() != S + 1) return fail() << "#chain offsets != #S + 1";
  if (r.segment_chain_offsets.front() != 0 ||
      r.segment_chain_offsets.back() != static_cast<int64_t>(r.segment_chain_vertices.size()))
    return fail() << "chain offsets do not span the chain vertices";
  if (auto k = keeps_vertices_bitwise(tow, m); !k) return k;
  int64_t new_points = 0;
  std::map<std::tuple<Simplex, double, double, double>, int32_t> first;  // copies share a vertex
  for (size_t i = 0; i < P; ++i) {
    const int32_t v = r.point_vertex[i];
    if (v < 0 || static_cast<size_t>(v) >= m.vertices.size())
      return fail() << "point " << i << " has no vertex";
    const EmbedPoint& pt = in.points[i];
    if (pt.where.dim == 0) {
      if (v != pt.where.a) return fail() << "vertex point " << i << " moved";
    } else {
      // Copies share a vertex. A point that coincides with a corner of its
      // simplex (its bits) is that vertex, and one with the bits of an
      // earlier point may share its vertex (embed merges coinciding points).
      const auto key = std::make_tuple(pt.where, pt.position.x(), pt.position.y(), pt.position.z());
      const auto [it, fresh] = first.emplace(key, v);
      if (!fresh && v != it->second)
        return fail() << "point " << i << " is a copy of an earlier point but not its vertex";
      if (fresh && v < static_cast<int32_t>(V)) {
        const bool corner = pt.where.dim == 1 ? v == pt.where.a || v == pt.where.b
                                              : std::count(tow.triangles[pt.where.a].begin(),
                                                           tow.triangles[pt.where.a].end(), v) > 0;
        if (!corner) return fail() << "point " << i << " is an input vertex that is not on its simplex";
      } else if (fresh && v == static_cast<int32_t>(V + new_points)) {
        ++new_points;
      } else if (fresh && v > static_cast<int32_t>(V + new_points)) {
        return fail() << "point " << i << " is not numbered in input order";
      }
    }
    if (!same_bits(m.vertices[v], in.points[i].position))
      return fail() << "point " << i << "'s vertex does not have the point's bits";
  }
  if (r.inserted_vertices != static_cast<int64_t>(m.vertices.size() - V) ||
      r.inserted_vertices != new_points + r.crossing_vertices)
    return fail() << "vertex counters inconsistent: inserted " << r.inserted_vertices
                  << ", crossings " << r.crossing_vertices << ", new points " << new_points;

  // Parents: valid, each input triangle covered, untouched ones verbatim.
  std::vector<int32_t> uses(F, 0);
  for (int32_t p : r.parent_triangle) {
    if (p < 0 || static_cast<size_t>(p) >= F) return fail() << "parent index " << p << " invalid";
    ++uses[p];
  }
  int64_t crossed = 0;
  for (size_t f = 0; f < F; ++f) {
    if (uses[f] == 0) return fail() << "triangle " << f << " lost";
    crossed += uses[f] > 1;
  }
  if (crossed != r.retriangulated_triangles)
    return fail() << crossed << " triangles split, counter says " << r.retriangulated_triangles;
  std::vector<double> area(F, 0);
  for (size_t k = 0; k < m.triangles.size(); ++k) {
    const Tri& t = m.triangles[k];
    const int32_t p = r.parent_triangle[k];
    for (int32_t v : t) {
      if (v < 0 || static_cast<size_t>(v) >= m.vertices.size())
        return fail() << "output triangle " << k << " has index " << v;
    }
    if (uses[p] == 1 && t != tow.triangles[p])
      return fail() << "untouched triangle " << p << " changed";
    const Vec3 np = tri_normal(tow, tow.triangles[p]);
    const Vec3 nk = tri_normal(m, t);
    area[p] += 0.5 * nk.norm();
    if (np.norm() > 0 && !(nk.dot(np) > 0) && !(nk.norm() <= 0x1p-40 * np.norm()))
      return fail() << "sub-triangle " << k << " of triangle " << p
                    << " is not oriented as its parent (dot " << nk.dot(np) << ")";
  }
  for (size_t f = 0; f < F; ++f) {
    const double a0 = 0.5 * tri_normal(tow, tow.triangles[f]).norm();
    if (std::abs(area[f] - a0) > area_rel * a0)
      return fail() << "triangle " << f << ": area " << a0 << " became " << area[f];
  }
  if (is_closed(tow)) {
    if (auto c = is_closed(m); !c) return c;
    if (auto c = is_manifold(m); !c) return c;
    if (auto c = is_consistently_oriented(m); !c) return c;
    const double v0 = signed_volume(tow), v1 = signed_volume(m);
    if (std::abs(v1 - v0) > volume_rel * std::abs(v0))
      return fail() << "volume " << v0 << " became " << v1;
  }

  // Chains.
  std::set<Edge> edges;
  for (const Tri& t : m.triangles) {
    for (int k = 0; k < 3; ++k) edges.insert(undirected(t[k], t[(k + 1) % 3]));
  }
  for (size_t s = 0; s < S; ++s) {
    const int64_t b = r.segment_chain_offsets[s], e = r.segment_chain_offsets[s + 1];
    const EmbedSegment& g = in.segments[s];
    const bool zero_length = r.point_vertex[g.p] == r.point_vertex[g.q];
    if (e - b < (zero_length ? 1 : 2) || (zero_length && e - b != 1))
      return fail() << "segment " << s << "'s chain has " << e - b << " vertices";
    const int32_t* c = r.segment_chain_vertices.data();
    if (c[b] != r.point_vertex[g.p] || c[e - 1] != r.point_vertex[g.q])
      return fail() << "segment " << s << "'s chain does not run from p to q";
    const Vec3 p = in.points[g.p].position, d = in.points[g.q].position - p;
    const double tol = 1e-9 * d.norm() + 1e-14 * (p.cwiseAbs().maxCoeff() + d.norm());
    for (int64_t k = b; k < e; ++k) {
      if (k > b && !edges.count(undirected(c[k - 1], c[k])))
        return fail() << "segment " << s << ": link (" << c[k - 1] << ", " << c[k]
                      << ") is not a mesh edge";
      const Vec3 x = m.vertices[c[k]] - p;
      const double dist = zero_length ? x.norm() : (x - d * (x.dot(d) / d.squaredNorm())).norm();
      if (dist > tol)
        return fail() << "segment " << s << ": chain vertex " << c[k] << " lies " << dist
                      << " off the segment";
    }
  }
  return ::testing::AssertionSuccess();
}

std::string result_bytes(const EmbedResult& r) {
  std::string s;
  const int32_t st = static_cast<int32_t>(r.status);
  append(s, &st, 1);
  s += r.message;
  s += r.mesh.name;
  append(s, r.mesh.vertices.data(), r.mesh.vertices.size());
  append(s, r.mesh.triangles.data(), r.mesh.triangles.size());
  append(s, r.parent_triangle.data(), r.parent_triangle.size());
  append(s, r.point_vertex.data(), r.point_vertex.size());
  append(s, r.segment_chain_offsets.data(), r.segment_chain_offsets.size());
  append(s, r.segment_chain_vertices.data(), r.segment_chain_vertices.size());
  const int64_t counters[3] = {r.inserted_vertices, r.crossing_vertices,
                               r.retriangulated_triangles};
  append(s, counters, 3);
  return s;
}

EmbedInput embed_input_from_pair(const PairCurves& pc, bool side_a) {
  EmbedInput in;
  for (size_t i = 0; i < pc.points.size(); ++i) {
    in.points.push_back({side_a ? pc.points[i].on_a : pc.points[i].on_b, pc.positions[i]});
  }
  for (const CurveSegment& s : pc.segments) {
    in.segments.push_back({s.p, s.q, side_a ? s.tri_a : s.tri_b});
  }
  return in;
}

PairCurves brute_force_curves(const Tow& a, const Tow& b, int32_t ia, int32_t ib) {
  auto box = [](const Tow& t, const Tri& f) {
    Box3 x;
    for (int32_t v : f) x.extend(t.vertices[v]);
    return x;
  };
  std::vector<int32_t> ta, tb;
  for (int32_t i = 0; i < static_cast<int32_t>(a.triangles.size()); ++i) {
    const Box3 bi = box(a, a.triangles[i]);
    for (int32_t j = 0; j < static_cast<int32_t>(b.triangles.size()); ++j) {
      if (!bi.overlaps(box(b, b.triangles[j]))) continue;
      ta.push_back(i);
      tb.push_back(j);
    }
  }
  std::vector<PairHit> hits;
  intersect_candidates(a, b, ta.data(), tb.data(), ta.size(), hits);
  return build_curves(ia, ib, a, b, std::move(hits));
}

::testing::AssertionResult pair_conforms(const PairCurves& pc, const EmbedResult& ra,
                                         const EmbedResult& rb,
                                         std::vector<std::pair<int32_t, int32_t>>* pairs) {
  if (ra.status != EmbedStatus::kOk || rb.status != EmbedStatus::kOk)
    return ::testing::AssertionFailure() << "embedding failed: " << ra.message << " / "
                                         << rb.message;
  if (pairs) pairs->clear();
  for (size_t i = 0; i < pc.points.size(); ++i) {
    const int32_t va = ra.point_vertex[i], vb = rb.point_vertex[i];
    if (!same_bits(ra.mesh.vertices[va], rb.mesh.vertices[vb]))
      return ::testing::AssertionFailure() << "curve point " << i << ": vertex " << va
                                           << " of A and " << vb << " of B differ";
    if (pairs) pairs->emplace_back(va, vb);
  }
  for (size_t s = 0; s < pc.segments.size(); ++s) {
    const std::vector<Vec3> ca = chain_coordinates(ra, static_cast<int32_t>(s));
    const std::vector<Vec3> cb = chain_coordinates(rb, static_cast<int32_t>(s));
    if (ca.size() != cb.size())
      return ::testing::AssertionFailure() << "segment " << s << ": chain of " << ca.size()
                                           << " places in A, " << cb.size() << " in B";
    for (size_t k = 0; k < ca.size(); ++k) {
      if (!same_bits(ca[k], cb[k]))
        return ::testing::AssertionFailure() << "segment " << s << ": chain vertex " << k
                                             << " differs between A and B";
    }
  }
  return ::testing::AssertionSuccess();
}

std::vector<Vec3> chain_coordinates(const EmbedResult& r, int32_t s) {
  std::vector<Vec3> c;
  for (int64_t k = r.segment_chain_offsets[s]; k < r.segment_chain_offsets[s + 1]; ++k) {
    const Vec3& x = r.mesh.vertices[r.segment_chain_vertices[k]];
    if (c.empty() || !same_bits(c.back(), x)) c.push_back(x);
  }
  return c;
}

std::vector<std::pair<int32_t, int32_t>> curve_edges(const EmbedResult& r) {
  std::vector<Edge> e;
  for (size_t s = 0; s + 1 < r.segment_chain_offsets.size(); ++s) {
    for (int64_t k = r.segment_chain_offsets[s] + 1; k < r.segment_chain_offsets[s + 1]; ++k) {
      const int32_t u = r.segment_chain_vertices[k - 1], w = r.segment_chain_vertices[k];
      if (!same_bits(r.mesh.vertices[u], r.mesh.vertices[w])) e.push_back(undirected(u, w));
    }
  }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

}  // namespace rve::test
