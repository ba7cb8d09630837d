// Exact triangle-triangle intersection with symbolic endpoints (the narrow
// phase of detection).
//
// Notation: triangles A = (a0, a1, a2) of the pair's first tow and B = (b0, b1,
// b2) of its second; nA, nB their normals ((a1 - a0) x (a2 - a0)); L the line
// plane(A) ^ plane(B), directed by d = nA x nB.
//
// The test is the Separating Axis Theorem specialised to triangles: the two
// face-normal axes are the plane-side signs orient3d(B, a_i) and orient3d(A,
// b_j); for non-coplanar triangles the nine edge-cross-product axes reduce to
// the overlap of the intervals A ^ L and B ^ L, whose endpoints are ordered by
// the signs orient3d(a_x, a_y, b_u, b_v) of edge pairs (Guigue-Devillers). Every
// decision is an exact sign, so the topology of the answer is exact.
//
// Each endpoint of an intersection segment is named by the smallest simplex of
// A and of B containing it (core/simplex.h), so the same point found from any
// triangle pair gets the same name.
//
// Thread-safety: pure functions.
#pragma once

#include "core/rve.h"
#include "core/simplex.h"
#include "core/types.h"

#include <cstdint>
#include <vector>

namespace rve {

enum class TriTriKind : uint8_t {
  kDisjoint,    // no common point
  kCrossing,    // a segment of positive length along which the triangles cross transversally
  kOnEdgeA,     // a segment along an edge of A lying in plane(B): whether the surfaces cross
                // there depends on A's other triangle at that edge (see side_a)
  kOnEdgeB,     // the same with the roles swapped (see side_b)
  kTouching,    // a single common point, or edges of both lying on one line: contact
  kCoplanar,    // coplanar triangles with a common point: contact
  kDegenerate,  // a zero-area triangle that meets the other without a usable segment
};

// One triangle of a tow: its corner positions, their vertex ids and its index.
struct TriRef {
  const Vec3* p[3];
  int32_t v[3];
  int32_t f;
};

struct TriTriResult {
  TriTriKind kind = TriTriKind::kDisjoint;
  // For segment kinds: the endpoints, ordered along d (so curves chained from
  // them are consistently oriented).
  SymPoint p, q;
  // kOnEdgeA: the side (+1 / -1) of plane(B) on which A's third vertex lies;
  // kOnEdgeB likewise for B w.r.t. plane(A). 0 otherwise.
  int8_t side = 0;
};

// One triangle pair's answer, as collected for a tow pair.
struct PairHit {
  int32_t tri_a, tri_b;
  TriTriResult result;
};

// Intersects two triangles of different tows (or non-adjacent triangles of
// one tow). Either may have zero area.
TriTriResult intersect_triangles(const TriRef& a, const TriRef& b);

// A cheap, conservative disjointness test: true only when a and b certainly
// have no common point, proven by floating-point filters with certified error
// bounds (no exact fallback): every corner of b strictly on one side of
// plane(a), or, in the projection dropping the dominant axis of a's normal,
// an edge line of one triangle with that triangle's third corner strictly on
// one side and the other triangle's three corners strictly on the other.
// False means "undecided", not "meeting". Never true for two zero-area
// triangles (their projections have no strict side), so it may run before
// intersect_triangles on any pair: where it is true, intersect_triangles
// returns kDisjoint. About 10-20 ns; meant for the self-check's many pairs of
// nearby, nearly coplanar triangles, where the exact test's zero signs are
// its slow path.
bool certainly_disjoint(const TriRef& a, const TriRef& b);

// Runs intersect_triangles on `n` candidate triangle pairs (tri_a[i] of tow a,
// tri_b[i] of tow b) and appends every non-disjoint answer to `out`. For a
// self-check (&a == &b) pairs sharing a vertex must not be passed.
void intersect_candidates(const Tow& a, const Tow& b, const int32_t* tri_a, const int32_t* tri_b,
                          size_t n, std::vector<PairHit>& out);

// The coordinates of a symbolic point, computed from the named simplices in a
// canonical order, so the same point gets bitwise the same coordinates
// whichever triangle pair produced it. `va`/`vb` are the two tows' vertices,
// `fa`/`fb` their triangles.
Vec3 construct_point(const SymPoint& p, const Vec3* va, const Tri* fa, const Vec3* vb,
                     const Tri* fb);

}  // namespace rve
