// Broad phase: which triangles of which tow pairs may intersect.
//
// One Embree BVH per tow (user geometry: rtcCollide works only on
// RTC_GEOMETRY_TYPE_USER), built in parallel. Tow pairs come from the tows'
// boxes; rtcCollide per candidate tow pair lists the triangle pairs whose
// boxes overlap. Boxes are float, rounded outward from the doubles, so no real
// pair is missed. The collide callback runs on several threads at once: hits
// go to thread-local buffers and are sorted afterwards, so the result does not
// depend on callback order or thread count.
#pragma once

#include "core/rve.h"

#include <cstdint>
#include <vector>

namespace rve::parallel {

struct CandidatePair {
  int32_t tri_a;  // triangle of the pair's first tow
  int32_t tri_b;  // triangle of the pair's second tow
  friend bool operator==(const CandidatePair&, const CandidatePair&) = default;
};

struct TowPairCandidates {
  int32_t tow_a = -1;  // tow_a < tow_b; tow_a == tow_b for self-intersection checks
  int32_t tow_b = -1;
  std::vector<CandidatePair> pairs;  // sorted by (tri_a, tri_b), unique
};

enum class BvhQuality { kLow, kMedium, kHigh };

struct BroadPhaseOptions {
  BvhQuality quality = BvhQuality::kLow;  // LOW measured fastest for build + collide here
  bool self_pairs = false;  // also collide each tow with itself (pairs of triangles
                            // sharing a vertex are left out), for self-intersection checks
};

struct BroadPhaseResult {
  int64_t candidate_tow_pairs = 0;        // tow pairs whose boxes overlap
  std::vector<TowPairCandidates> pairs;   // tow pairs with >= 1 candidate, sorted by (tow_a, tow_b)
  double bvh_seconds = 0;                 // BVH build time
  double collide_seconds = 0;             // tow boxes + rtcCollide + sort
};

// Runs on the current TBB arena (its thread count). Throws rve::Error when
// Embree fails (the message names the tow).
BroadPhaseResult broad_phase(const std::vector<Tow>& tows, const BroadPhaseOptions& opt = {});

}  // namespace rve::parallel
