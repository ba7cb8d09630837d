// `split` resolution of one pair (core/resolve.h): priority first, then the
// free vertices of a's inside patches move part of the way towards b's inside
// patches, checked exactly.
#include "core/resolve.h"

#include "core/inside.h"

#include "core/shared_contact.h"
#include "core/validate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace rve {

namespace {

Box3 tri_box(const Tow& t, const Tri& f) {
  Box3 b;
  for (int32_t v : f) b.extend(t.vertices[v]);
  return b;
}

// Triangle pairs (m in moved, g any other) of `t` meeting beyond their
// shared corners, as (min, max), sorted; box-filtered brute force (the moved
// set is one overlap's patch).
std::vector<std::array<int32_t, 2>> meetings(const Tow& t, const std::vector<int32_t>& moved,
                                             const std::vector<uint8_t>& is_moved) {
  Box3 all;
  std::vector<Box3> mb;
  for (int32_t m : moved) mb.push_back(tri_box(t, t.triangles[m])), all.extend(mb.back());
  std::vector<std::array<int32_t, 2>> out;
  for (int32_t g = 0; g < static_cast<int32_t>(t.triangles.size()); ++g) {
    const Box3 gb = tri_box(t, t.triangles[g]);
    if (!gb.overlaps(all)) continue;
    const Tri& G = t.triangles[g];
    for (size_t i = 0; i < moved.size(); ++i) {
      const int32_t m = moved[i];
      if (m == g || (is_moved[g] && g < m) || !mb[i].overlaps(gb)) continue;  // moved pairs once
      const Tri& M = t.triangles[m];
      if (meet_beyond_shared(t.vertices[M[0]], t.vertices[M[1]], t.vertices[M[2]], t.vertices[G[0]],
                             t.vertices[G[1]], t.vertices[G[2]])) {
        out.push_back({std::min(m, g), std::max(m, g)});
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Pairs of `now` not in `base` (both sorted).
int64_t count_new(const std::vector<std::array<int32_t, 2>>& now, const std::vector<std::array<int32_t, 2>>& base) {
  int64_t n = 0;
  for (const auto& x : now) n += !std::binary_search(base.begin(), base.end(), x);
  return n;
}

// Distance along the ray x + s d (s > 0) to triangle (a, b, c), or +inf
// (Moeller-Trumbore, floating point: it only sizes a move that is checked).
double ray_triangle(const Vec3& x, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (det == 0) return std::numeric_limits<double>::infinity();
  const Vec3 q = x - a;
  const double u = q.dot(p) / det;
  if (u < 0 || u > 1) return std::numeric_limits<double>::infinity();
  const Vec3 r = q.cross(e1);
  const double v = d.dot(r) / det;
  if (v < 0 || u + v > 1) return std::numeric_limits<double>::infinity();
  const double s = e2.dot(r) / det;
  return s > 0 ? s : std::numeric_limits<double>::infinity();
}

}  // namespace

SplitResult resolve_split(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                          const SplitOptions& options) {
  SplitResult r;
  const PriorityResult p = resolve_priority(tow_a, tow_b, c, 0);
  r.volume_a_before = tow_volume(tow_a);
  r.volume_b_before = p.volume_before;
  if (p.status != ResolveStatus::kResolved) {
    r.status = p.status;
    r.message = p.message;
    return r;
  }
  r.overlap_volume = p.overlap_volume;
  // P_a: a's triangles borrowed by b'; P_b: b's triangles b' dropped.
  std::vector<int32_t> pa;
  std::vector<uint8_t> kept_b(tow_b.triangles.size(), 0);
  for (const auto& s : p.source_triangle) {
    if (s[0] == c.tow_a) pa.push_back(s[1]);
    else kept_b[s[1]] = 1;
  }
  std::vector<int32_t> pb;
  for (int32_t f = 0; f < static_cast<int32_t>(tow_b.triangles.size()); ++f) {
    if (!kept_b[f]) pb.push_back(f);
  }
  // Free vertices of P_a and their places in b'.
  std::vector<uint8_t> on_chain(tow_a.vertices.size(), 0);
  for (int32_t v : c.chain_a) on_chain[v] = 1;
  std::vector<int32_t> in_b(tow_a.vertices.size(), -1);
  for (const auto& x : p.interface) in_b[x[1]] = x[2];
  std::vector<int32_t> free_v;
  std::vector<int32_t> slot(tow_a.vertices.size(), -1);
  for (int32_t f : pa) {
    for (int32_t v : tow_a.triangles[f]) {
      if (on_chain[v] || slot[v] >= 0) continue;
      slot[v] = static_cast<int32_t>(free_v.size());
      free_v.push_back(v);
    }
  }
  std::sort(free_v.begin(), free_v.end());  // deterministic order
  for (size_t i = 0; i < free_v.size(); ++i) slot[free_v[i]] = static_cast<int32_t>(i);
  // Inward unit normals of a at the free vertices (area-weighted).
  std::vector<Vec3> normal(free_v.size(), Vec3::Zero());
  for (const Tri& t : tow_a.triangles) {
    const Vec3 n = (tow_a.vertices[t[1]] - tow_a.vertices[t[0]]).cross(tow_a.vertices[t[2]] - tow_a.vertices[t[0]]);
    for (int32_t v : t) {
      if (slot[v] >= 0) normal[slot[v]] -= n;
    }
  }
  for (Vec3& n : normal) {
    const double l = n.norm();
    n = l > 0 ? Vec3(n / l) : Vec3::Zero();
  }
  // Full displacement: along the inward normal to P_b (the first hit of the
  // ray; the closest distance where the ray misses P_b) (brute force over P_b, box-pruned by the
  // best distance so far).
  std::vector<Vec3> full(free_v.size(), Vec3::Zero());
  for (size_t i = 0; i < free_v.size(); ++i) {
    const Vec3& x = tow_a.vertices[free_v[i]];
    double best = std::numeric_limits<double>::infinity();
    Vec3 q = x;
    for (int32_t f : pb) {
      const Tri& t = tow_b.triangles[f];
      const Vec3 y = closest_point_on_triangle(x, tow_b.vertices[t[0]], tow_b.vertices[t[1]], tow_b.vertices[t[2]]);
      const double d = (y - x).squaredNorm();
      if (d < best) best = d, q = y;
    }
    double hit = std::numeric_limits<double>::infinity();
    for (int32_t f : pb) {
      const Tri& t = tow_b.triangles[f];
      hit = std::min(hit, ray_triangle(x, normal[i], tow_b.vertices[t[0]], tow_b.vertices[t[1]], tow_b.vertices[t[2]]));
    }
    full[i] = (hit < std::numeric_limits<double>::infinity() ? hit : std::sqrt(best)) * normal[i];
  }
  // Neighbours over P_a (free vertices only carry displacements).
  std::vector<std::vector<int32_t>> nbr(free_v.size());
  for (int32_t f : pa) {
    const Tri& t = tow_a.triangles[f];
    for (int k = 0; k < 3; ++k) {
      if (slot[t[k]] >= 0) nbr[slot[t[k]]].push_back(t[(k + 1) % 3]), nbr[slot[t[k]]].push_back(t[(k + 2) % 3]);
    }
  }
  for (auto& n : nbr) std::sort(n.begin(), n.end()), n.erase(std::unique(n.begin(), n.end()), n.end());
  // Moved triangles: those with a free vertex, in a' and in b'.
  std::vector<uint8_t> moved_a(tow_a.triangles.size(), 0), moved_b(p.mesh.triangles.size(), 0);
  std::vector<int32_t> ma, mb;
  for (int32_t f = 0; f < static_cast<int32_t>(tow_a.triangles.size()); ++f) {
    for (int32_t v : tow_a.triangles[f]) moved_a[f] |= slot[v] >= 0;
    if (moved_a[f]) ma.push_back(f);
  }
  for (int32_t f = 0; f < static_cast<int32_t>(p.mesh.triangles.size()); ++f) {
    const auto& s = p.source_triangle[f];
    if (s[0] == c.tow_a && moved_a[s[1]]) moved_b[f] = 1, mb.push_back(f);
  }
  // Pairs that meet before any move (zero-area triangles of the input,
  // coplanar neighbours: meet_beyond_shared is conservative there) are not
  // counted against a move.
  const auto base_a = meetings(tow_a, ma, moved_a), base_b = meetings(p.mesh, mb, moved_b);
  double t = free_v.empty() ? 0.0 : options.fraction;
  for (int tries = 0;; ++tries) {
    std::vector<Vec3> d(free_v.size());
    for (size_t i = 0; i < free_v.size(); ++i) d[i] = t * full[i];
    for (int it = 0; it < options.smoothing && t > 0; ++it) {
      std::vector<Vec3> e(d.size());
      for (size_t i = 0; i < d.size(); ++i) {
        Vec3 sum = Vec3::Zero();
        for (int32_t u : nbr[i]) sum += slot[u] >= 0 ? d[slot[u]] : Vec3::Zero();
        e[i] = nbr[i].empty() ? d[i] : Vec3(0.5 * d[i] + 0.5 * sum / static_cast<double>(nbr[i].size()));
      }
      d.swap(e);
    }
    r.mesh_a = tow_a;
    r.mesh_b = p.mesh;
    r.max_displacement = 0;
    for (size_t i = 0; i < free_v.size(); ++i) {
      const Vec3 x = tow_a.vertices[free_v[i]] + d[i];
      r.mesh_a.vertices[free_v[i]] = x;
      r.mesh_b.vertices[in_b[free_v[i]]] = x;
      r.max_displacement = std::max(r.max_displacement, d[i].norm());
    }
    if (t == 0) break;
    const int64_t v = count_new(meetings(r.mesh_a, ma, moved_a), base_a) +
                      count_new(meetings(r.mesh_b, mb, moved_b), base_b);
    r.violations += v;
    if (v == 0) break;
    ++r.halvings;
    t = r.halvings > options.max_halvings ? 0.0 : 0.5 * t;
  }
  r.fraction = t;
  r.moved_vertices = t > 0 ? static_cast<int64_t>(free_v.size()) : 0;
  for (const auto& x : p.interface) r.interface.push_back({x[1], x[2]});
  r.source_vertex_b = p.source_vertex;
  const TowValidation va = validate_tow(r.mesh_a), vb = validate_tow(r.mesh_b);
  for (const auto* v : {&va, &vb}) {
    if (!v->usable || !v->closed || !v->manifold || !v->consistently_oriented || !v->outward) {
      r.status = ResolveStatus::kInvalidResult;
      r.message = "split: the new surface of tow " + std::to_string(v == &va ? c.tow_a : c.tow_b) +
                  " is not valid" + (v->reasons.empty() ? std::string() : ": " + v->reasons[0]);
      r.mesh_a = {};
      r.mesh_b = {};
      return r;
    }
  }
  r.volume_a_after = va.volume;
  r.volume_b_after = vb.volume;
  return r;
}

}  // namespace rve
