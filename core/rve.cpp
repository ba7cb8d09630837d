#include "core/rve.h"

#include <numeric>

namespace rve {

Box3 Tow::bounds() const {
  Box3 b;
  for (const Vec3& p : vertices) b.extend(p);
  return b;
}

Shells compute_shells(const Tow& tow) {
  // Union-find over vertices; a triangle joins its three vertices.
  std::vector<int32_t> parent(tow.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int32_t v) {
    while (parent[v] != v) {
      parent[v] = parent[parent[v]];
      v = parent[v];
    }
    return v;
  };
  for (const Tri& t : tow.triangles) {
    int32_t r0 = find(t[0]);
    for (int k = 1; k < 3; ++k) {
      int32_t rk = find(t[k]);
      if (rk != r0) parent[std::max(rk, r0)] = std::min(rk, r0);
      r0 = std::min(rk, r0);
    }
  }
  Shells s;
  s.shell.resize(tow.triangles.size());
  std::vector<int32_t> id(tow.vertices.size(), -1);
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    int32_t r = find(tow.triangles[f][0]);
    if (id[r] < 0) id[r] = s.count++;
    s.shell[f] = id[r];
  }
  return s;
}

size_t Rve::num_triangles() const {
  size_t n = 0;
  for (const Tow& t : tows) n += t.triangles.size();
  return n;
}

size_t Rve::num_vertices() const {
  size_t n = 0;
  for (const Tow& t : tows) n += t.vertices.size();
  return n;
}

Box3 Rve::bounds() const {
  Box3 b;
  for (const Tow& t : tows) b.extend(t.bounds());
  return b;
}

}  // namespace rve
