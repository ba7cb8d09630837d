// Detection (`rverepair detect`): every tow pair whose surfaces cross, as
// unique closed curves. Broad phase (Embree), then per tow pair the exact
// narrow phase and curve building as TBB tasks, then junctions.
//
// Output is identical at any thread count: tasks write to their pair's slot,
// and every collection is sorted by a stable key before numbering.
#pragma once

#include "core/curves.h"
#include "core/rve.h"
#include "parallel/broad_phase.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rve::parallel {

struct DetectOptions {
  BroadPhaseOptions broad;       // BVH settings (self_pairs is set by check_self)
  bool check_self = true;        // find self-intersections first; such tows are isolated
  std::vector<bool> tow_closed;  // per tow (from validation), for open-curve reasons; empty: all
};

// A tow that intersects itself: the first few crossing triangle pairs.
struct SelfIntersection {
  int32_t tow = -1;
  int64_t triangle_pairs = 0;                         // intersecting non-adjacent pairs
  std::vector<std::pair<int32_t, int32_t>> examples;  // up to 10, sorted
};

struct DetectTimings {
  double bvh = 0, broad = 0, self = 0, narrow = 0, curves = 0, depth = 0, total = 0;
};

struct DetectResult {
  int64_t candidate_tow_pairs = 0;  // tow pairs whose boxes overlap
  int64_t candidate_triangle_pairs = 0;
  std::vector<PairCurves> pairs;    // every tow pair with candidates, sorted by (tow_a, tow_b)
  std::vector<Junction> junctions;  // pair indices refer to `pairs`
  std::vector<SelfIntersection> self_intersections;  // sorted by tow
  std::vector<int32_t> skipped_pairs;  // indices into `pairs` left out (a tow self-intersects)
  DetectTimings timings;

  int64_t intersecting_pairs() const;
  int64_t contact_pairs() const;
  int64_t curves() const;
  int64_t closed_curves() const;
  double curve_length() const;
};

// Self-intersections of every tow (non-adjacent triangle pairs of one tow
// that meet), sorted by tow; tows without any are left out.
std::vector<SelfIntersection> find_self_intersections(const std::vector<Tow>& tows,
                                                      const BroadPhaseOptions& opt = {});

// Progress: called from the calling thread with (stage, done, total).
using ProgressFn = std::function<void(const std::string& stage, int64_t done, int64_t total)>;

// Runs on the current TBB arena. Throws rve::Error on invalid tows (indices
// out of range, non-finite coordinates) naming the tow and element.
DetectResult detect(const std::vector<Tow>& tows, const DetectOptions& opt = {},
                    const ProgressFn& progress = {});

}  // namespace rve::parallel
