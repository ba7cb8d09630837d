#include "core/mesh_fix.h"

#include "core/edge_map.h"
#include "core/error.h"
#include "core/validate.h"

#include <cmath>
#include <string>
#include <utility>

namespace rve {
namespace {

void check_indices(const Tow& tow) {
  const auto nv = static_cast<uint64_t>(tow.vertices.size());
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    for (const int32_t v : tow.triangles[f]) {
      if (v >= 0 && static_cast<uint64_t>(v) < nv) continue;
      ErrorContext where;
      where.tow = tow.name;
      where.element = static_cast<int64_t>(f);
      where.element_kind = "triangle";
      throw Error("vertex index " + std::to_string(v) + " outside [0, " + std::to_string(nv) +
                      "); cannot fix the mesh",
                  where);
    }
  }
  if (tow.triangles.size() > static_cast<size_t>(INT32_MAX / 3)) {
    ErrorContext where;
    where.tow = tow.name;
    throw Error("too many triangles to fix (" + std::to_string(tow.triangles.size()) + ")", where);
  }
}

// map2 o map1, where either may be empty (identity).
std::vector<int32_t> compose(const std::vector<int32_t>& map1, const std::vector<int32_t>& map2) {
  if (map1.empty()) return map2;
  if (map2.empty()) return map1;
  std::vector<int32_t> out(map1.size());
  for (size_t i = 0; i < map1.size(); ++i) out[i] = map1[i] < 0 ? -1 : map2[map1[i]];
  return out;
}

// Start vertex of half-edge h when its triangle is flipped or not.
int32_t start_of(const std::vector<Tri>& tris, const std::vector<uint8_t>& flip, int32_t h) {
  const int32_t f = EdgeMap::face(h), k = EdgeMap::corner(h);
  return tris[f][flip[f] ? (k + 1) % 3 : k];
}

}  // namespace

void FixReport::merge(const FixReport& o) {
  patches += o.patches;
  triangles_flipped += o.triangles_flipped;
  consistency_flips += o.consistency_flips;
  patches_flipped_outward += o.patches_flipped_outward;
  cavities_kept += o.cavities_kept;
  conflicting_edges += o.conflicting_edges;
  duplicate_triangles_removed += o.duplicate_triangles_removed;
  unreferenced_vertices_removed += o.unreferenced_vertices_removed;
  triangle_map = compose(triangle_map, o.triangle_map);
  vertex_map = compose(vertex_map, o.vertex_map);
}

FixReport fix_orientation(Tow& tow) {
  check_indices(tow);
  FixReport rep;
  auto& tris = tow.triangles;
  const int32_t nf = static_cast<int32_t>(tris.size());
  const EdgeMap em(tris, static_cast<int32_t>(tow.vertices.size()));

  // Breadth-first walk per patch; seeds in ascending order keep theirs.
  std::vector<uint8_t> flip(nf, 0);
  std::vector<int32_t> patch(nf, -1);
  std::vector<int32_t> order;  // triangles by patch, in visiting order
  order.reserve(nf);
  std::vector<int32_t> patch_begin;
  for (int32_t seed = 0; seed < nf; ++seed) {
    if (patch[seed] >= 0) continue;
    const int32_t id = static_cast<int32_t>(patch_begin.size());
    patch_begin.push_back(static_cast<int32_t>(order.size()));
    patch[seed] = id;
    order.push_back(seed);
    for (size_t head = patch_begin.back(); head < order.size(); ++head) {
      const int32_t f = order[head];
      for (int k = 0; k < 3; ++k) {
        const int32_t h = 3 * f + k;
        const int32_t g = em.mate(h);
        if (g < 0) continue;
        const int32_t f2 = EdgeMap::face(g);
        if (patch[f2] >= 0) continue;  // visited (or f itself); conflicts counted below
        patch[f2] = id;
        // f2 must run the edge the other way: flip it when it starts where h does.
        flip[f2] = tris[f2][EdgeMap::corner(g)] == start_of(tris, flip, h);
        order.push_back(f2);
      }
    }
  }
  patch_begin.push_back(nf);
  rep.patches = static_cast<int64_t>(patch_begin.size()) - 1;
  for (int32_t f = 0; f < nf; ++f) rep.consistency_flips += flip[f];

  // Outward: flip patches with negative signed volume.
  Box3 box;
  for (const Vec3& p : tow.vertices) {
    if (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z())) box.extend(p);
  }
  const Vec3 c = box.empty() ? Vec3::Zero() : Vec3(0.5 * (box.min + box.max));
  // (A patch of a closed tow lying inside its other patches is a cavity, kept
  // inward: validate_tow's cavity_shells.)
  bool closed = true;
  for (int32_t e = 0; e < em.num_edges() && closed; ++e) closed = em.valence(e) == 2;
  std::vector<char> negative(static_cast<size_t>(rep.patches), 0);
  for (int64_t p = 0; p < rep.patches; ++p) {
    double s = 0, comp = 0;  // Neumaier sum
    bool finite = true;
    for (int32_t i = patch_begin[p]; i < patch_begin[p + 1]; ++i) {
      const int32_t f = order[i];
      const Tri& t = tris[f];
      const Vec3 p0 = tow.vertices[t[0]] - c, p1 = tow.vertices[t[1]] - c,
                 p2 = tow.vertices[t[2]] - c;
      const double v = (flip[f] ? -1.0 : 1.0) * p0.dot(p1.cross(p2));
      finite = finite && std::isfinite(v);
      const double sum = s + v;
      comp += std::fabs(s) >= std::fabs(v) ? (s - sum) + v : (v - sum) + s;
      s = sum;
    }
    negative[p] = finite && s + comp < 0;
  }
  const std::vector<char> cavity = closed && rep.patches > 1
                                       ? inside_other_parts(tow, patch, static_cast<int32_t>(rep.patches), negative)
                                       : std::vector<char>(negative.size(), 0);
  for (int64_t p = 0; p < rep.patches; ++p) {
    if (!negative[p]) continue;
    if (cavity[p]) {
      ++rep.cavities_kept;
      continue;
    }
    ++rep.patches_flipped_outward;
    for (int32_t i = patch_begin[p]; i < patch_begin[p + 1]; ++i) flip[order[i]] ^= 1;
  }

  // What is still inconsistent lies inside non-orientable patches.
  for (int32_t e = 0; e < em.num_edges(); ++e) {
    if (em.valence(e) != 2) continue;
    const auto hs = em.half_edges(e);
    if (EdgeMap::face(hs[0]) == EdgeMap::face(hs[1])) continue;
    if (start_of(tris, flip, hs[0]) == start_of(tris, flip, hs[1])) ++rep.conflicting_edges;
  }
  for (int32_t f = 0; f < nf; ++f) {
    if (!flip[f]) continue;
    std::swap(tris[f][1], tris[f][2]);
    ++rep.triangles_flipped;
  }
  return rep;
}

FixReport remove_duplicate_triangles(Tow& tow) {
  check_indices(tow);
  FixReport rep;
  auto& tris = tow.triangles;
  const EdgeMap em(tris, static_cast<int32_t>(tow.vertices.size()));
  std::vector<std::array<int32_t, 2>> dups;
  find_duplicate_triangles(tris, em, dups);
  if (dups.empty()) return rep;
  rep.duplicate_triangles_removed = static_cast<int64_t>(dups.size());
  rep.triangle_map.assign(tris.size(), 0);
  for (const auto& d : dups) rep.triangle_map[d[0]] = -1;
  int32_t n = 0;
  for (size_t f = 0; f < tris.size(); ++f) {
    if (rep.triangle_map[f] < 0) continue;
    rep.triangle_map[f] = n;
    tris[n++] = tris[f];
  }
  tris.resize(n);
  return rep;
}

FixReport remove_unreferenced_vertices(Tow& tow) {
  check_indices(tow);
  FixReport rep;
  std::vector<int32_t> map(tow.vertices.size(), -1);
  for (const Tri& t : tow.triangles) map[t[0]] = map[t[1]] = map[t[2]] = 0;
  int32_t n = 0;
  for (size_t v = 0; v < map.size(); ++v) {
    if (map[v] < 0) continue;
    map[v] = n;
    tow.vertices[n++] = tow.vertices[v];
  }
  if (static_cast<size_t>(n) == map.size()) return rep;
  rep.unreferenced_vertices_removed = static_cast<int64_t>(map.size()) - n;
  tow.vertices.resize(n);
  for (Tri& t : tow.triangles) {
    for (int32_t& v : t) v = map[v];
  }
  rep.vertex_map = std::move(map);
  return rep;
}

FixReport fix_mesh(Tow& tow, const FixOptions& options) {
  FixReport rep;
  if (options.remove_duplicates) rep.merge(remove_duplicate_triangles(tow));
  if (options.orient) rep.merge(fix_orientation(tow));
  if (options.remove_unreferenced) rep.merge(remove_unreferenced_vertices(tow));
  return rep;
}

}  // namespace rve
