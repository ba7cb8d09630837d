#include "core/edge_map.h"

#include "core/error.h"

#include <algorithm>
#include <limits>
#include <string>

namespace rve {

void EdgeMap::build(std::span<const Tri> triangles, int32_t num_vertices) {
  if (num_vertices < 0) throw Error("negative vertex count " + std::to_string(num_vertices));
  if (triangles.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max() / 3)) {
    throw Error("too many triangles for an edge map (" + std::to_string(triangles.size()) +
                "; at most " + std::to_string(std::numeric_limits<int32_t>::max() / 3) + ")");
  }
  const int32_t nf = static_cast<int32_t>(triangles.size());
  const int32_t nh = 3 * nf;
  const uint32_t nv = static_cast<uint32_t>(num_vertices);

  // Pass 1: check indices, count half-edges per smaller vertex, and park each
  // half-edge's larger vertex in edge_of_ (overwritten by the edge id below).
  edge_of_.resize(nh);
  bucket_.assign(static_cast<size_t>(num_vertices) + 1, 0);
  for (int32_t f = 0; f < nf; ++f) {
    const Tri& t = triangles[f];
    for (int k = 0; k < 3; ++k) {
      if (static_cast<uint32_t>(t[k]) >= nv) {
        ErrorContext where;
        where.element = f;
        where.element_kind = "triangle";
        throw Error("vertex index " + std::to_string(t[k]) + " outside [0, " +
                        std::to_string(num_vertices) + ")",
                    where);
      }
    }
    for (int k = 0; k < 3; ++k) {
      const int32_t u = t[k], v = t[(k + 1) % 3];
      if (u == v) {
        edge_of_[3 * f + k] = -1;
        continue;
      }
      ++bucket_[std::min(u, v) + 1];
      edge_of_[3 * f + k] = std::max(u, v);
    }
  }
  for (uint32_t v = 0; v < nv; ++v) bucket_[v + 1] += bucket_[v];
  const int32_t nonzero = bucket_[nv];

  // Pass 2: counting sort by the smaller vertex; stable, so each bucket holds
  // its half-edges in ascending order. Afterwards bucket_[v] is the end of
  // vertex v's bucket.
  half_edges_.resize(nonzero);
  for (int32_t f = 0; f < nf; ++f) {
    const Tri& t = triangles[f];
    for (int k = 0; k < 3; ++k) {
      const int32_t u = t[k], v = t[(k + 1) % 3];
      if (u != v) half_edges_[bucket_[std::min(u, v)]++] = 3 * f + k;
    }
  }

  // Pass 3: sort each bucket by (larger vertex, half-edge) and emit edges.
  // The key is a total order, so the result does not depend on the sort.
  edges_.clear();
  offsets_.clear();
  edges_.reserve(nonzero / 2 + 1);
  offsets_.reserve(nonzero / 2 + 2);
  auto less = [this](int32_t x, int32_t y) {
    return edge_of_[x] != edge_of_[y] ? edge_of_[x] < edge_of_[y] : x < y;
  };
  int32_t begin = 0;
  for (uint32_t lo = 0; lo < nv; ++lo) {
    const int32_t end = bucket_[lo];
    int32_t* b = half_edges_.data() + begin;
    const int32_t n = end - begin;
    if (n <= 16) {
      // Insertion sort: buckets are ~3 half-edges on a typical closed mesh.
      for (int32_t i = 1; i < n; ++i) {
        const int32_t x = b[i];
        int32_t j = i;
        for (; j > 0 && less(x, b[j - 1]); --j) b[j] = b[j - 1];
        b[j] = x;
      }
    } else {
      std::sort(b, b + n, less);
    }
    int32_t prev_hi = -1;
    for (int32_t i = begin; i < end; ++i) {
      const int32_t h = half_edges_[i];
      const int32_t hi = edge_of_[h];
      if (hi != prev_hi) {
        edges_.push_back({static_cast<int32_t>(lo), hi});
        offsets_.push_back(i);
        prev_hi = hi;
      }
      edge_of_[h] = static_cast<int32_t>(edges_.size()) - 1;
    }
    begin = end;
  }
  offsets_.push_back(nonzero);
}

}  // namespace rve
