// Broad phase: which triangles of which tow pairs may intersect.
//
// One Embree BVH per tow (user geometry: rtcCollide works only on
// RTC_GEOMETRY_TYPE_USER), built in parallel. Tow pairs come from the tows'
// boxes; rtcCollide per candidate tow pair lists the triangle pairs whose
// boxes overlap. Embree boxes are float, rounded outward from the doubles, so
// no real pair is missed; every pair Embree reports is then checked against
// the triangles' double boxes, so the result is exactly the set of triangle
// pairs whose double boxes overlap (inclusive: touching counts), no more. The
// collide callback runs on several threads at once: hits go to thread-local
// buffers and are sorted afterwards, so the result does not depend on
// callback order or thread count.
//
// Box of a triangle: the componentwise min and max of its three vertices.
// Box of a tow: the box of its triangles (vertices no triangle uses do not
// count), so a tow without triangles has an empty box and no pairs.
//
// detect() and the distributed detect check the self pairs on the
// self-check's own per-tow trees instead (parallel/self_check.h,
// detail::broad_phase_self_narrow): rtcCollide of a tow with itself spends
// most of its time on neighbours that share a vertex. The pairs of distinct
// tows go through the self-check's trees too (no Embree scene), or, with
// PairEngine::kEmbree, through Embree as above (the same candidates).
//
// Thread-safety: broad_phase may be called from several threads at once; it
// runs on the calling thread's TBB arena and obeys tbb::global_control.
#pragma once

#include "core/inside.h"
#include "core/rve.h"

#include <compare>
#include <cstdint>
#include <vector>

namespace rve::parallel {

struct TowPair {
  int32_t tow_a = -1;  // tow_a < tow_b; tow_a == tow_b for a self pair
  int32_t tow_b = -1;
  friend bool operator==(const TowPair&, const TowPair&) = default;
  friend auto operator<=>(const TowPair&, const TowPair&) = default;
};

struct CandidatePair {
  int32_t tri_a;  // triangle of the pair's first tow
  int32_t tri_b;  // triangle of the pair's second tow
  friend bool operator==(const CandidatePair&, const CandidatePair&) = default;
  friend auto operator<=>(const CandidatePair&, const CandidatePair&) = default;
};

struct TowPairCandidates {
  int32_t tow_a = -1;  // tow_a < tow_b; tow_a == tow_b for self-intersection checks
  int32_t tow_b = -1;
  std::vector<CandidatePair> pairs;  // sorted by (tri_a, tri_b), unique; self pairs:
                                     // tri_a < tri_b, no shared vertex index
};

enum class BvhQuality { kLow, kMedium, kHigh };

// What collides the pairs of distinct tows on detect()'s route (the self
// pairs always go through parallel/self_check.h): the self-check's own
// per-tow trees (collide_tow_trees, the default), or one Embree BVH per tow
// and rtcCollide per pair. The same candidates; chosen by measurement
// (`rverepair -t 2 detect`, 2-core VM): the Embree scenes took 0.31 s and
// 86 MB more on the default RVE (0.95 vs 0.70 s in all), 1.5 s and 460 MB
// more on 5 M triangles (3.9 vs 2.6 s), where the trees cost 0.01-0.03 s.
enum class PairEngine { kTrees, kEmbree };

struct BroadPhaseOptions {
  BvhQuality quality = BvhQuality::kLow;  // LOW measured fastest for build + collide here
  PairEngine pair_engine = PairEngine::kTrees;
  bool self_pairs = false;                // also collide each tow with itself (pairs of triangles
                            // sharing a vertex index are left out), for self-intersection checks
  // #tows or empty: tows left out (set: the caller refused them, e.g. a
  // validation found them unusable). Their box is still taken, so the pairs
  // whose boxes overlap are listed in excluded_pairs, but nothing of theirs
  // is collided: a degenerate tow (every triangle on one point) would give
  // a quadratic number of candidates.
  std::vector<char> exclude;
};

struct BroadPhaseResult {
  int64_t candidate_tow_pairs = 0;       // pairs of distinct tows whose boxes overlap (collided, or excluded)
  int64_t self_tows = 0;                 // tows collided with themselves (>= 2 triangles)
  int64_t triangle_pairs = 0;            // total of pairs[k].pairs.size()
  int64_t embree_pairs = 0;              // pairs Embree reported before the double-box check
                                         // (self pairs count in both orders)
  std::vector<TowPairCandidates> pairs;  // tow pairs with >= 1 candidate, sorted by (tow_a, tow_b)
  std::vector<TowPair> excluded_pairs;   // pairs of distinct tows (boxes overlap) with an excluded tow, sorted
  double bvh_seconds = 0;                // input checks, tow boxes, BVH builds
  double collide_seconds = 0;            // tow pairs from boxes + rtcCollide + sort
  double self_seconds = 0;               // of collide_seconds: the self-check (with self hits;
                                         // with the trees engine also the per-tow trees it
                                         // builds, which the pairs then use)
  // Per tow, the self-check's tree (core/inside.h; PairEngine::kTrees with
  // the self-check, detail::broad_phase_self_narrow; empty otherwise), which
  // served the pairs' collisions and serves the depth stage, so that stage
  // builds none of its own.
  std::vector<TriangleTree> depth_trees;
};

// All tow pairs and, with opt.self_pairs, every tow with itself.
// Preconditions, checked (rve::Error naming the tow and the triangle or
// vertex): triangle indices in [0, #V); used coordinates finite and within
// float range; fewer than 2^31 tows.
// Throws rve::Error when Embree fails (the message names the tow).
BroadPhaseResult broad_phase(const std::vector<Tow>& tows, const BroadPhaseOptions& opt = {});

// Only the listed tow pairs (e.g. one MPI rank's share): each with
// 0 <= tow_a <= tow_b < #tows, listed once, in any order; (i, i) asks for the
// self pairs of tow i. BVHs are built only for the tows named. opt.self_pairs
// is ignored. A listed pair whose boxes do not overlap is collided anyway
// (it then yields no candidates); candidate_tow_pairs counts the listed pairs
// of distinct tows that have triangles on both sides.
// Throws rve::Error on a malformed list, and as above.
BroadPhaseResult broad_phase_for_pairs(const std::vector<Tow>& tows,
                                       const std::vector<TowPair>& tow_pairs,
                                       const BroadPhaseOptions& opt = {});

// Pairs (a, b), a < b, of non-empty boxes that overlap (inclusive), sorted by
// (a, b). Sweep and prune on x: O(n log n + pairs scanned). Throws rve::Error
// on a NaN coordinate.
std::vector<TowPair> overlapping_box_pairs(const std::vector<Box3>& boxes);

// The outward float rounding used for Embree's boxes: the largest float <= x
// and the smallest float >= x (x itself when x is a float). Finite x beyond
// the float range rounds to +-FLT_MAX on the inner side and +-inf outside.
float float_down(double x) noexcept;
float float_up(double x) noexcept;

}  // namespace rve::parallel
