#include "repair_checks.h"

#include "embed_checks.h"
#include "mesh_checks.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

namespace rve::test {
namespace {

using Edge = std::pair<int32_t, int32_t>;
Edge undirected(int32_t u, int32_t w) { return u < w ? Edge{u, w} : Edge{w, u}; }
bool same_bits(const Vec3& x, const Vec3& y) { return std::memcmp(x.data(), y.data(), 24) == 0; }

double tri_area(const Tow& t, const Tri& f) {
  return 0.5 * (t.vertices[f[1]] - t.vertices[f[0]]).cross(t.vertices[f[2]] - t.vertices[f[0]]).norm();
}

std::set<Edge> edges_of(const Tow& t) {
  std::set<Edge> e;
  for (const Tri& f : t.triangles) {
    for (int k = 0; k < 3; ++k) e.insert(undirected(f[k], f[(k + 1) % 3]));
  }
  return e;
}

// One side's chain of curve c: edges, and the curve points in order.
::testing::AssertionResult chain_valid(const PairCurves& pc, const Curve& c, const Tow& mesh,
                                       const std::set<Edge>& edges, const int32_t* b, const int32_t* e,
                                       const std::map<int32_t, int32_t>& point_vertex, const char* side) {
  const size_t n = static_cast<size_t>(e - b);
  if (n == 0) return ::testing::AssertionFailure() << "side " << side << ": empty chain";
  for (size_t k = 0; k + 1 < n; ++k) {
    if (!edges.count(undirected(b[k], b[k + 1]))) {
      return ::testing::AssertionFailure() << "side " << side << ": chain link (" << b[k] << ", " << b[k + 1]
                                           << ") is not an edge of '" << mesh.name << "'";
    }
  }
  if (c.closed && n > 1 && !edges.count(undirected(b[n - 1], b[0]))) {
    return ::testing::AssertionFailure() << "side " << side << ": closing link (" << b[n - 1] << ", " << b[0]
                                         << ") is not an edge";
  }
  // The curve's points appear in order along the chain.
  size_t at = 0;
  for (int32_t p : c.points) {
    const int32_t v = point_vertex.at(p);
    while (at < n && b[at] != v) ++at;
    if (at == n) {
      return ::testing::AssertionFailure() << "side " << side << ": curve point " << p << " (vertex " << v
                                           << ") missing or out of order in the chain";
    }
    if (!same_bits(mesh.vertices[v], pc.positions[p])) {
      return ::testing::AssertionFailure() << "side " << side << ": vertex " << v
                                           << " does not carry curve point " << p << "'s bits";
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace

::testing::AssertionResult repaired_tow_valid(const Tow& in, const Tow& out, const std::vector<int32_t>& parent,
                                              double rel) {
  const bool in_ok = is_closed_manifold_outward(in);
  if (in_ok) {
    if (auto r = is_closed_manifold_outward(out); !r) return r;
  }
  if (auto r = keeps_vertices_bitwise(in, out); !r) return r;
  if (parent.size() != out.triangles.size()) {
    return ::testing::AssertionFailure() << "'" << out.name << "': " << parent.size() << " parents for "
                                         << out.triangles.size() << " triangles";
  }
  std::vector<double> area(in.triangles.size(), 0.0);
  for (size_t f = 0; f < parent.size(); ++f) {
    if (parent[f] < 0 || static_cast<size_t>(parent[f]) >= in.triangles.size()) {
      return ::testing::AssertionFailure() << "'" << out.name << "': triangle " << f << " has parent "
                                           << parent[f] << " out of range";
    }
    area[parent[f]] += tri_area(out, out.triangles[f]);
  }
  const double a_in = surface_area(in), a_out = surface_area(out);
  for (size_t f = 0; f < in.triangles.size(); ++f) {
    if (std::abs(area[f] - tri_area(in, in.triangles[f])) > rel * a_in) {
      return ::testing::AssertionFailure() << "'" << out.name << "': sub-triangles of parent " << f
                                           << " have area " << area[f] << ", the parent "
                                           << tri_area(in, in.triangles[f]);
    }
  }
  if (std::abs(a_out - a_in) > rel * a_in) {
    return ::testing::AssertionFailure() << "'" << out.name << "': area " << a_out << " vs input " << a_in;
  }
  const double v_in = signed_volume(in), v_out = signed_volume(out);
  if (std::abs(v_out - v_in) > rel * std::abs(v_in)) {
    return ::testing::AssertionFailure() << "'" << out.name << "': volume " << v_out << " vs input " << v_in;
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult constraints_valid(const PairCurves& pc, const Tow& out_a, const Tow& out_b,
                                             const PairConstraints& c) {
  if (c.tow_a != pc.tow_a || c.tow_b != pc.tow_b) {
    return ::testing::AssertionFailure() << "constraints of " << c.tow_a << "," << c.tow_b << " for pair "
                                         << pc.tow_a << "," << pc.tow_b;
  }
  if (!std::is_sorted(c.vertex_pairs.begin(), c.vertex_pairs.end()) ||
      std::adjacent_find(c.vertex_pairs.begin(), c.vertex_pairs.end()) != c.vertex_pairs.end()) {
    return ::testing::AssertionFailure() << "vertex pairs not sorted and unique";
  }
  // Curve points with the same bits are one vertex on each tow (the
  // embedding merges them), so one vertex pair per distinct position.
  std::set<std::array<uint64_t, 3>> point_bits;
  for (const Vec3& p : pc.positions) {
    std::array<uint64_t, 3> key;
    std::memcpy(key.data(), p.data(), 24);
    point_bits.insert(key);
  }
  if (c.vertex_pairs.size() < point_bits.size()) {
    return ::testing::AssertionFailure() << c.vertex_pairs.size() << " vertex pairs for " << point_bits.size()
                                         << " curve point positions";
  }
  // Each curve point's vertex on each side: the vertex pair at its bits.
  std::map<std::array<uint64_t, 3>, std::array<int32_t, 2>> by_bits;
  for (const auto& [a, b] : c.vertex_pairs) {
    if (a < 0 || static_cast<size_t>(a) >= out_a.vertices.size() || b < 0 ||
        static_cast<size_t>(b) >= out_b.vertices.size()) {
      return ::testing::AssertionFailure() << "vertex pair (" << a << ", " << b << ") out of range";
    }
    if (!same_bits(out_a.vertices[a], out_b.vertices[b])) {
      return ::testing::AssertionFailure() << "vertex pair (" << a << ", " << b << ") differs in its bits";
    }
    std::array<uint64_t, 3> key;
    std::memcpy(key.data(), out_a.vertices[a].data(), 24);
    by_bits[key] = {a, b};
  }
  std::map<int32_t, int32_t> pv_a, pv_b;
  for (size_t i = 0; i < pc.points.size(); ++i) {
    std::array<uint64_t, 3> key;
    std::memcpy(key.data(), pc.positions[i].data(), 24);
    auto it = by_bits.find(key);
    if (it == by_bits.end()) return ::testing::AssertionFailure() << "curve point " << i << " has no vertex pair";
    pv_a[int32_t(i)] = it->second[0];
    pv_b[int32_t(i)] = it->second[1];
  }
  if (c.num_curves() != pc.curves.size() || c.chain_offsets_a.size() != pc.curves.size() + 1 ||
      c.chain_offsets_b.size() != pc.curves.size() + 1) {
    return ::testing::AssertionFailure() << c.num_curves() << " chains for " << pc.curves.size() << " curves";
  }
  const std::set<Edge> ea = edges_of(out_a), eb = edges_of(out_b);
  std::set<int32_t> shared_a, shared_b;
  for (const auto& [a, b] : c.vertex_pairs) shared_a.insert(a), shared_b.insert(b);
  int64_t unshared_a = 0, unshared_b = 0;
  for (size_t k = 0; k < pc.curves.size(); ++k) {
    if (c.chain_closed[k] != (pc.curves[k].closed ? 1 : 0)) return ::testing::AssertionFailure() << "closed flag";
    const int32_t* ba = c.chain_a.data() + c.chain_offsets_a[k];
    const int32_t* bb = c.chain_b.data() + c.chain_offsets_b[k];
    if (auto r = chain_valid(pc, pc.curves[k], out_a, ea, ba, c.chain_a.data() + c.chain_offsets_a[k + 1], pv_a, "a"); !r)
      return r << " (curve " << k << ")";
    if (auto r = chain_valid(pc, pc.curves[k], out_b, eb, bb, c.chain_b.data() + c.chain_offsets_b[k + 1], pv_b, "b"); !r)
      return r << " (curve " << k << ")";
  }
  // Vertex pairs beyond the curve points (triple points, where a curve of
  // another pair crosses this one) lie on both chains.
  std::set<int32_t> on_a(c.chain_a.begin(), c.chain_a.end()), on_b(c.chain_b.begin(), c.chain_b.end());
  size_t extra = 0;
  for (const auto& [a, b] : c.vertex_pairs) {
    std::array<uint64_t, 3> key;
    std::memcpy(key.data(), out_a.vertices[a].data(), 24);
    if (point_bits.count(key)) continue;
    ++extra;
    if (!on_a.count(a) || !on_b.count(b)) {
      return ::testing::AssertionFailure() << "vertex pair (" << a << ", " << b
                                           << ") is neither at a curve point nor on both chains";
    }
  }
  if (c.vertex_pairs.size() - extra != point_bits.size()) {
    return ::testing::AssertionFailure() << c.vertex_pairs.size() - extra << " vertex pairs at "
                                         << point_bits.size() << " curve point positions";
  }
  for (int32_t v : c.chain_a) unshared_a += !shared_a.count(v);
  for (int32_t v : c.chain_b) unshared_b += !shared_b.count(v);
  if (unshared_a != c.unshared_a || unshared_b != c.unshared_b) {
    return ::testing::AssertionFailure() << "unshared counts " << c.unshared_a << "/" << c.unshared_b
                                         << ", the chains have " << unshared_a << "/" << unshared_b;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace rve::test
