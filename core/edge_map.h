// Flat edge -> triangles map of a triangle mesh.
//
// Notation: triangle f has corners k = 0, 1, 2 and half-edges h = 3 f + k;
// half-edge h runs from tri[f][k] to tri[f][(k + 1) % 3] (so it is the edge
// opposite corner (k + 2) % 3). An edge is an unordered vertex pair (a, b),
// a < b, used by at least one half-edge. Its valence is the number of
// half-edges on it: 1 on a boundary, 2 on a manifold interior edge, > 2 on a
// non-manifold edge. A half-edge whose two ends are the same vertex (from a
// triangle with a repeated index) is degenerate and lies on no edge.
//
// Layout (CSR, no per-edge heap objects):
//   edges        #E     (a, b) with a < b, in lexicographic order
//   offsets      #E + 1 half-edges of edge e: half_edges[offsets[e] .. offsets[e + 1])
//   half_edges   #H     grouped by edge, ascending within an edge
//   edge_of      3 #F   edge of each half-edge, -1 when degenerate
// The numbering depends only on the triangle list, never on timing, so it is
// deterministic. Building is linear: a counting sort of the half-edges by
// their smaller vertex, then a sort of each (small) bucket by the larger.
//
// Cost: about 4 (3 #F) + 12 #E bytes, i.e. ~90 bytes per triangle on a closed
// mesh. build() reuses the capacity of an EdgeMap that is built again, so a
// caller that keeps one EdgeMap per thread allocates once.
//
// Thread-safety: const members may be called from many threads at once;
// build() needs exclusive access. Reentrant: distinct maps are independent.
#pragma once

#include "core/types.h"

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace rve {

class EdgeMap {
 public:
  EdgeMap() = default;
  // Same as build(triangles, num_vertices).
  EdgeMap(std::span<const Tri> triangles, int32_t num_vertices) { build(triangles, num_vertices); }

  // Builds the map of `triangles` (#F by 3) over vertices [0, num_vertices).
  // Throws rve::Error (naming the triangle) when an index is outside
  // [0, num_vertices), and when 3 #F does not fit in int32_t.
  void build(std::span<const Tri> triangles, int32_t num_vertices);

  int32_t num_edges() const { return static_cast<int32_t>(edges_.size()); }
  int32_t num_half_edges() const { return static_cast<int32_t>(edge_of_.size()); }

  // Vertices (a, b), a < b, of edge e in [0, num_edges()).
  const std::array<int32_t, 2>& edge(int32_t e) const { return edges_[e]; }
  // Half-edges on edge e, ascending.
  std::span<const int32_t> half_edges(int32_t e) const {
    return {half_edges_.data() + offsets_[e], static_cast<size_t>(offsets_[e + 1] - offsets_[e])};
  }
  int32_t valence(int32_t e) const { return offsets_[e + 1] - offsets_[e]; }
  // Edge of half-edge h in [0, 3 #F), -1 when h is degenerate.
  int32_t edge_of(int32_t h) const { return edge_of_[h]; }
  // The other half-edge of h's edge when that edge has valence 2, else -1
  // (degenerate, boundary or non-manifold).
  int32_t mate(int32_t h) const {
    const int32_t e = edge_of_[h];
    if (e < 0 || valence(e) != 2) return -1;
    const int32_t* p = half_edges_.data() + offsets_[e];
    return p[0] == h ? p[1] : p[0];
  }

  // Triangle and corner of half-edge h; the half-edge's start vertex is
  // tri[face(h)][corner(h)].
  static int32_t face(int32_t h) { return h / 3; }
  static int32_t corner(int32_t h) { return h % 3; }
  static int32_t next(int32_t h) { return h - corner(h) + (corner(h) + 1) % 3; }

  // Whole arrays, for callers that stream over them.
  std::span<const std::array<int32_t, 2>> edges() const { return edges_; }
  std::span<const int32_t> offsets() const { return offsets_; }
  std::span<const int32_t> all_half_edges() const { return half_edges_; }

 private:
  std::vector<std::array<int32_t, 2>> edges_;
  std::vector<int32_t> offsets_;
  std::vector<int32_t> half_edges_;
  std::vector<int32_t> edge_of_;
  std::vector<int32_t> bucket_;  // scratch: per-vertex bucket starts
};

}  // namespace rve
