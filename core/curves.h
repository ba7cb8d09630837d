// Intersection curves of one tow pair: segments from the narrow phase chained
// by symbolic identity into unique curves (the consolidation step of the
// method), and junctions where curves of different pairs meet.
//
// Thread-safety: reentrant; pairs may be processed concurrently.
#pragma once

#include "core/rve.h"
#include "core/simplex.h"
#include "core/tri_tri.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve {

// A unique curve segment between two points of the pair.
struct CurveSegment {
  int32_t p, q;          // indices into PairCurves::points, ordered along nA x nB
  int32_t tri_a, tri_b;  // the triangles (of A and B) that contain it (smallest pair)
};

struct Curve {
  std::vector<int32_t> points;    // point indices in order; closed curves do not repeat the first
  std::vector<int32_t> segments;  // segment indices in order (#points for closed, #points-1 open)
  bool closed = false;
  std::string open_reason;        // why it does not close, with the place
  double length = 0;
  Box3 box;
  std::vector<int32_t> crossed_a;  // triangles of A the curve crosses, sorted, unique
  std::vector<int32_t> crossed_b;  // likewise for B
};

enum class PairStatus { kDisjoint, kIntersecting, kContact };

struct PairCurves {
  int32_t tow_a = -1, tow_b = -1;
  std::vector<SymPoint> points;  // sorted by key, unique
  std::vector<Vec3> positions;   // #points, canonical coordinates; points whose coordinates
                                 // round to the same bits and whose simplices on one tow share
                                 // only a vertex within 2^-40 (of their longest edge) of them
                                 // take that vertex's bits (so the embedding makes them it)
  std::vector<CurveSegment> segments;  // sorted by (p, q), unique
  std::vector<Curve> curves;     // closed curves first? no: in order of their smallest point
  int64_t contacts = 0;          // touching or coplanar triangle pairs
  int64_t point_contacts = 0;    // of which touch in one point only (no line, no area)
  int64_t degenerate = 0;        // zero-area triangle meetings without a usable segment
  int64_t touching_edge_segments = 0;  // segments along an edge where the surfaces only touch
  PairStatus status = PairStatus::kDisjoint;
  std::vector<int32_t> crossed_a, crossed_b;  // union over curves, sorted, unique
  double max_depth = 0;  // penetration depth (parallel/depth.h); 0 until computed
  double length() const;
  int64_t closed_curves() const;
};

struct CurveOptions {
  // Reason given for open curves when the tows themselves are closed and
  // manifold; set by the caller from validation.
  bool tow_a_closed = true;
  bool tow_b_closed = true;
};

// Builds the pair's curves from its narrow-phase hits (any order; the result
// does not depend on it).
PairCurves build_curves(int32_t tow_a, int32_t tow_b, const Tow& a, const Tow& b,
                        std::vector<PairHit> hits, const CurveOptions& opt = {});

// A place where curves of two different pairs that share a tow meet on that
// tow's surface (the tow is crossed by two others at one place).
struct Junction {
  int32_t tow;          // the shared tow
  int32_t triangle;     // its triangle where the curves meet
  int32_t pair_1, pair_2;  // indices into the pair list given to find_junctions, pair_1 < pair_2
  Vec3 position;        // approximate meeting point
};

// Junctions among all pairs (each PairCurves of the RVE). Sorted by
// (tow, triangle, pair_1, pair_2).
std::vector<Junction> find_junctions(const std::vector<PairCurves>& pairs);

}  // namespace rve
