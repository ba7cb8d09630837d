// Compatibility constraints between two repaired tow meshes: what an FE
// analysis needs to tie them along their intersection curves (issue 4).
// A plain data type shared by parallel/repair.h (which builds it) and
// io/repair_store.h (which stores it); no code.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rve {

// Constraints of one intersecting tow pair (a < b) after repair.
//
// vertex_pairs: one row per curve point of the pair: (vertex of repaired a,
// vertex of repaired b) whose coordinates are bitwise equal; then one row per
// junction point on the pair's curves (core/triple_points.h: where a curve of
// another pair sharing a tow crosses this one, a point on three or more tows,
// computed once and inserted into all of them). Sorted, unique.
//
// Chains (CSR, one entry per curve of the pair, in the pair's curve order):
// curve c runs through chain_a[chain_offsets_a[c] .. chain_offsets_a[c + 1])
// on tow a and likewise on tow b; consecutive vertices share an edge of the
// repaired mesh. A closed curve does not repeat its first vertex (its last
// vertex shares an edge with the first when it has 3 or more; the quality
// stage's coarsening takes a closed curve of no length down to one vertex, a
// point contact, parallel/coarsen.h). Every curve point and junction point
// is on both chains (and in vertex_pairs), in the same order. Where a crossing
// with another pair's curve could not be made a junction point (an
// ill-conditioned or degenerate place, see core/triple_points.h), each tow
// computes its own crossing vertex in its own plane, so the chains of a and b
// differ there: such inner vertices are not in vertex_pairs; unshared_a /
// unshared_b count them.
struct PairConstraints {
  int32_t tow_a = -1, tow_b = -1;
  std::vector<std::array<int32_t, 2>> vertex_pairs;  // K by 2
  std::vector<int64_t> chain_offsets_a = {0}, chain_offsets_b = {0};  // C + 1 each
  std::vector<int32_t> chain_a, chain_b;
  std::vector<int8_t> chain_closed;  // C: 1 when the curve is closed
  int64_t unshared_a = 0, unshared_b = 0;  // chain vertices not in vertex_pairs

  size_t num_curves() const { return chain_closed.size(); }
};

}  // namespace rve
