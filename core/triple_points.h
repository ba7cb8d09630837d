// Triple points of the repair: places where the curves of three tow pairs
// (A,B), (A,C), (B,C) meet, a point on the surfaces of three tows. There the
// segment of (A,B) and the segment of (A,C) cross on a triangle of A, and
// likewise on B and on C. Each tow's embedding would compute its own crossing
// vertex in its own plane (three different points); instead the repair
// inserts the one point found here into all three tows, splitting the six
// segment sides at it, so the crossing is a shared vertex of all three pairs.
//
// Notation: tA, tB, tC the three triangles (one per tow) whose planes meet in
// the point; s_AB, s_AC, s_BC the segments of the three pairs through it
// (s_AB lies on tA and tB, and so on).
//
// Method: every pair of segments of (A,B) and (A,C) on one triangle tA of A
// (A the smallest of the three tows, so each triple is looked at once) whose
// partner triangles tB, tC carry a segment of (B,C) is a candidate. Its point
// is the intersection of the three planes, solved once in long double
// relative to tA's first corner (so it has one set of bits whatever tow asks).
// It is accepted when it is well conditioned and, in each tow's triangle (2D,
// dropping the dominant axis of its normal), lies inside the triangle with a
// margin, splits both segments there into four pieces that turn around it in
// alternation (a proper crossing, with margins), and keeps a margin from every
// other segment on that triangle. Triples that share a segment are one
// junction (where four tows meet at one place, each three of them give a
// triple; the junction is one point on all four, on the intersection of the
// first triple's planes, splitting the segments of all six pairs). A cluster
// that is not such a complete junction (a segment split at two places, a tow
// with two triangles), or whose point does not fit every tow, is left to the
// embedding, as is every rejected candidate: there the embedding computes its
// per-tow crossings as before (PairConstraints::unshared_a / unshared_b
// count them).
//
// Thread-safety: reentrant.
#pragma once

#include "core/curves.h"
#include "core/rve.h"

#include <array>
#include <cstdint>
#include <vector>

namespace rve {

// A junction point of n >= 3 tows (n > 3 where more tows meet at one place:
// the triples of every three of them are one point).
struct TriplePoint {
  std::vector<int32_t> tow;                 // #n, ascending
  std::vector<int32_t> tri;                 // #n: the triangle of each tow whose plane holds it
  std::vector<std::array<int32_t, 2>> seg;  // n (n - 1) / 2 (pair, segment): for every two of the
                                            // tows, the segment of their pair through it; sorted
  Vec3 position;
};

struct TriplePointSet {
  std::vector<TriplePoint> points;  // accepted, in the order they were found
  int64_t candidates = 0;           // triples: segments of (A,B) and (A,C) crossing on a triangle of A
  int64_t rejected = 0;             // of which left to the embedding
};

// The triple points among `pairs` (each PairCurves of the RVE, over `tows`),
// using only the pairs listed in `usable` (indices into `pairs`, ascending).
// Deterministic: the result depends on the inputs only.
TriplePointSet find_triple_points(const std::vector<Tow>& tows, const std::vector<PairCurves>& pairs,
                                  const std::vector<int32_t>& usable);

}  // namespace rve
