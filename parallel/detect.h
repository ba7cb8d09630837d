// Detection (`rverepair detect`): every tow pair whose surfaces cross, as
// unique closed curves. Broad phase (per-tow trees shared with the
// self-intersection check, parallel/self_check.h; the candidates of
// broad_phase.h), then per tow pair the exact narrow phase and curve building
// as TBB tasks, then junctions.
//
// Output is identical at any thread count: tasks write to their pair's slot,
// and every collection is sorted by a stable key before numbering.
#pragma once

#include "core/curves.h"
#include "core/rve.h"
#include "parallel/broad_phase.h"
#include "parallel/depth.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rve::parallel {

struct DetectOptions {
  BroadPhaseOptions broad;       // BVH settings (self_pairs is set by check_self)
  bool check_self = true;        // find self-intersections first; such tows are isolated
  std::vector<bool> tow_closed;  // per tow (from validation), for open-curve reasons; empty: all
  // Per tow or empty: NestedOptions::shells (from validation: the shell
  // count of a tow whose every vertex is used, else 0), so that the
  // nested-pair test (find_nested) skips the shell search of one-shell tows.
  std::vector<int32_t> tow_shells;
  // #tows or empty: a non-empty entry refuses tow t with that reason (the
  // caller's, e.g. its validation found the tow unusable). A refused tow is
  // left out of everything (no self-check, nothing collided: BroadPhaseOptions::
  // exclude); its pairs whose boxes overlap are listed and skipped, as those
  // of a self-intersecting tow, and repair() copies it unchanged.
  std::vector<std::string> refuse;
  // Leave out candidate pairs of different tows whose triangles can only
  // touch by their corners at the same coordinates (bitwise): all three (the
  // same triangle twice), or one with the rest of either triangle strictly on
  // one side of the other's plane (exact signs). For checking resolved
  // meshes (drivers/cmd_repair.cpp), whose interfaces are shared surfaces:
  // the exact tests of those pairs were 40 % of the time there. (Pairs
  // sharing an edge are tested: the surfaces may cross along it.) The curves
  // are the same; a pair whose only meetings are such corners comes out
  // kDisjoint instead of kContact.
  bool skip_touching_corners = false;
};

struct RefusedTow {
  int32_t tow = -1;
  std::string reason;  // DetectOptions::refuse's
};

// A tow that intersects itself: the first few crossing triangle pairs.
// Only crossings count (a kCrossing pair, or an edge lying in another
// triangle's plane with the tow's two triangles at that edge on opposite
// sides of it): a tow that merely touches itself (T-junctions in cut-face
// fills, coplanar pieces, zero-area slivers) is not refused; those
// non-adjacent triangle pairs that meet without crossing are counted in
// `contact_pairs`.
struct SelfIntersection {
  int32_t tow = -1;
  int64_t triangle_pairs = 0;                         // crossing non-adjacent pairs
  std::vector<std::pair<int32_t, int32_t>> examples;  // up to 10 crossing pairs, sorted
  int64_t contact_pairs = 0;                          // meeting without crossing
};

// Seconds per stage. bvh: input checks and tow boxes (and Embree's scenes);
// broad: the tow pairs' candidate triangle pairs; self: the self-check (with
// the default trees engine also each tow's tree, built there and then used by
// the pairs and the depth stage), with its hits turned into the report;
// narrow, curves, depth; total: the whole of detect().
struct DetectTimings {
  double bvh = 0, broad = 0, self = 0, narrow = 0, curves = 0, depth = 0, total = 0;
};

struct DetectResult {
  int64_t candidate_tow_pairs = 0;  // tow pairs whose boxes overlap
  int64_t candidate_triangle_pairs = 0;
  std::vector<PairCurves> pairs;    // every tow pair with candidates (or a refused tow and
                                    // overlapping boxes), sorted by (tow_a, tow_b)
  std::vector<Junction> junctions;  // pair indices refer to `pairs`
  std::vector<SelfIntersection> self_intersections;  // tows that cross themselves, sorted by tow
  std::vector<SelfIntersection> self_contacts;  // tows that only touch themselves (not refused)
  std::vector<RefusedTow> refused_tows;  // DetectOptions::refuse's, sorted by tow
  std::vector<int32_t> skipped_pairs;  // indices into `pairs` left out (a tow self-intersects or is refused)
  // Pairs of closed, usable tows whose surfaces do not cross while vertices
  // of one lie inside the other (a tow or shell nested in another; depth.h
  // find_nested), sorted by (tow_a, tow_b). Their depth counts in no pair of
  // `pairs` (max_depth()).
  std::vector<NestedPair> nested;
  DetectTimings timings;

  int64_t intersecting_pairs() const;
  int64_t contact_pairs() const;
  int64_t curves() const;
  int64_t closed_curves() const;
  double curve_length() const;
  // The largest depth of the crossing pairs and the nested ones.
  double max_depth() const;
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

// --- The stages of detect() one tow pair at a time (for parallel/distributed.h) ---
// Each pair's result depends only on the tows, its candidates and `opt`, so
// pairs may be split over processes; detect() is the reference these match.

// The narrow phase of one tow pair's candidates (tow_a == tow_b: a self
// pair): the triangle pairs that meet. Reentrant.
std::vector<PairHit> narrow_phase(const std::vector<Tow>& tows, const TowPairCandidates& c);

// Self-intersections from the candidates of self pairs (tow_a == tow_b, from
// broad_phase or broad_phase_for_pairs), sorted by tow, as detect() reports
// them, and in `contacts` (when given) the tows that only touch themselves.
// Runs on the current TBB arena.
std::vector<SelfIntersection> self_intersections_of(const std::vector<Tow>& tows,
                                                    const std::vector<const TowPairCandidates*>& self,
                                                    std::vector<SelfIntersection>* contacts = nullptr);

// The curves detect() builds for tow pair (a, b) from its hits (no hits for a
// pair with a self-intersecting tow); max_depth is left 0. Reentrant.
PairCurves pair_curves(const std::vector<Tow>& tows, int32_t a, int32_t b, std::vector<PairHit> hits,
                       const DetectOptions& opt);

// Whether detect() computes the penetration depth of `p` (a crossing pair of
// closed tows).
bool wants_depth(const PairCurves& p, const DetectOptions& opt);

}  // namespace rve::parallel
