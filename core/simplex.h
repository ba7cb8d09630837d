// Symbolic identity of points on tow surfaces.
//
// An intersection point between the surfaces of two tows is named by the
// smallest simplex of each tow that contains it (a vertex, an edge or a
// triangle). The name does not depend on which triangle pair found the point,
// so segments chain by identity with no distance tolerance, duplicates merge
// by equal keys, and the key tells the sub-mesher where to put the node.
#pragma once

#include <compare>
#include <cstdint>

namespace rve {

struct Simplex {
  int8_t dim = -1;  // 0: vertex a; 1: edge (a, b) with a < b (vertex ids); 2: triangle a
  int32_t a = -1;
  int32_t b = -1;   // only for edges

  static Simplex vertex(int32_t v) { return {0, v, -1}; }
  static Simplex edge(int32_t u, int32_t v) { return u < v ? Simplex{1, u, v} : Simplex{1, v, u}; }
  static Simplex face(int32_t f) { return {2, f, -1}; }

  // (dim, a, b) packed into one integer whose order is theirs, in that
  // order (dim >= -1, a, b >= -1 and below 2^31 - 1): comparisons are one
  // integer compare, and sorting by symbolic keys is most of the curve
  // stage's work.
  constexpr uint64_t key() const {
    return (static_cast<uint64_t>(dim + 1) << 62) | (static_cast<uint64_t>(static_cast<uint32_t>(a + 1)) << 31) |
           static_cast<uint64_t>(static_cast<uint32_t>(b + 1));
  }

  friend bool operator==(const Simplex&, const Simplex&) = default;
  friend std::strong_ordering operator<=>(const Simplex& x, const Simplex& y) { return x.key() <=> y.key(); }
};

// A point where the surface of tow A meets the surface of tow B (A < B in tow
// order): its simplex on A and its simplex on B.
struct SymPoint {
  Simplex on_a;
  Simplex on_b;
  friend bool operator==(const SymPoint&, const SymPoint&) = default;
  friend std::strong_ordering operator<=>(const SymPoint& x, const SymPoint& y) {
    const uint64_t xa = x.on_a.key(), ya = y.on_a.key();
    if (xa != ya) return xa <=> ya;
    return x.on_b.key() <=> y.on_b.key();
  }
};

}  // namespace rve
