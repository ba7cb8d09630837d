// Per-tow Embree scenes and rtcCollide over tow pairs: the Embree half of the
// broad phase (parallel/broad_phase.h is the public interface).
//
// Internal to the parallel module (includes Embree through embree_device.h).
#pragma once

#include "core/tri_tri.h"
#include "parallel/broad_phase.h"
#include "parallel/detect.h"
#include "parallel/embree_device.h"
#include "parallel/self_check.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace rve::parallel::detail {

// "name", or "#index" for an unnamed tow: the tow field of ErrorContext.
std::string tow_label(const std::vector<Tow>& tows, size_t i);

// An ErrorContext naming a tow and optionally one of its elements.
ErrorContext tow_context(std::string tow, std::optional<int64_t> element = {},
                         std::string element_kind = {});

// The box of a tow's triangles after the broad phase's input checks (throws
// rve::Error naming the tow and the triangle or vertex: the first bad index
// in triangle order, else the first bad used vertex in vertex order; unused
// vertices are not looked at). The MPI plan uses it too, so the same input
// fails the same way with and without MPI.
Box3 checked_tow_box(const Tow& tow, const std::string& label);

// --- Outward float rounding (inline: the bounds callback runs per triangle) --

inline constexpr float kFloatMax = std::numeric_limits<float>::max();

// The largest float <= x and the smallest float >= x (core/types.h).
inline float round_down(double x) noexcept { return round_down_to_float(x); }
inline float round_up(double x) noexcept { return round_up_to_float(x); }

// --- Triangle boxes in double -------------------------------------------------

struct TriBox {
  double lo[3];
  double hi[3];
};

// v: the tow's vertices; t: a triangle with indices into v.
inline TriBox tri_box(const Vec3* v, const Tri& t) {
  const Vec3& p = v[t[0]];
  const Vec3& q = v[t[1]];
  const Vec3& r = v[t[2]];
  TriBox b;
  for (int k = 0; k < 3; ++k) {
    b.lo[k] = std::min(std::min(p[k], q[k]), r[k]);
    b.hi[k] = std::max(std::max(p[k], q[k]), r[k]);
  }
  return b;
}

// Inclusive: boxes that touch overlap.
inline bool overlap(const TriBox& a, const TriBox& b) {
  for (int k = 0; k < 3; ++k) {
    if (a.lo[k] > b.hi[k] || b.lo[k] > a.hi[k]) return false;
  }
  return true;
}

inline bool share_vertex(const Tri& s, const Tri& t) {
  for (int i = 0; i < 3; ++i) {
    if (s[i] == t[0] || s[i] == t[1] || s[i] == t[2]) return true;
  }
  return false;
}

// --- Deterministic error reporting from parallel loops -----------------------

// Keeps the error of the smallest index (tow or tow pair) among those raised
// in parallel, so the error reported does not depend on the schedule.
// Thread-safe.
class FirstError {
 public:
  void record(int64_t index, std::exception_ptr e) {
    std::lock_guard lock(mutex_);
    if (index < index_) {
      index_ = index;
      error_ = std::move(e);
    }
    failed_.store(true, std::memory_order_relaxed);
  }
  bool failed() const { return failed_.load(std::memory_order_relaxed); }
  // Call after the parallel loop has finished.
  void rethrow_if_any() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mutex_;
  int64_t index_ = std::numeric_limits<int64_t>::max();
  std::exception_ptr error_;
  std::atomic<bool> failed_{false};
};

// --- Scenes and collide --------------------------------------------------------

// What the bounds callback of one tow's geometry reads.
struct TowGeometry {
  const Vec3* vertices = nullptr;
  const Tri* triangles = nullptr;
  // The triangles' float boxes (lower xyz, upper xyz per triangle), computed
  // once before the build: Embree's LOW builder asks for each box ~4.5 times.
  // Valid only while the tow's scene is being built (a per-thread buffer,
  // reused for the next tow); rtcCollide on user geometry never asks for
  // bounds, it reports every primitive pair of overlapping leaves.
  const float* boxes = nullptr;
};

// One committed scene (a single user geometry, one primitive per triangle) for
// every tow with build[i] set and >= 1 triangle; a null handle elsewhere.
// Built in parallel over tows, each build itself parallel inside Embree.
// Preconditions: the tows passed the broad phase's input checks. `geometry`
// is resized to #tows and must outlive the returned scenes' use.
// Throws rve::Error naming the first tow (by index) whose build failed.
std::vector<embree::SceneHandle> build_tow_scenes(const std::vector<Tow>& tows,
                                                  const std::vector<char>& build,
                                                  std::vector<TowGeometry>& geometry,
                                                  BvhQuality quality);

// rtcCollide for every pair (sorted, unique; both tows with a scene; a self
// pair's tow with >= 2 triangles), in parallel over pairs. Fills out.pairs,
// out.triangle_pairs and out.embree_pairs.
// Throws rve::Error naming the first tow pair (by index) that failed.
// `tick`, when given, is called (on any thread) as each pair is done.
void collide_tow_pairs(const std::vector<Tow>& tows, const std::vector<embree::SceneHandle>& scenes,
                       const std::vector<TowPair>& pairs, BroadPhaseResult& out,
                       const std::function<void()>& tick = {});

// The same as collide_tow_pairs for pairs of distinct tows, on the trees of
// self_check (parallel/self_check.h) instead of Embree scenes: every pair's
// tows have non-empty trees[i]. embree_pairs counts the triangle pairs of
// overlapping leaves (before the double-box check), as Embree's leaves would.
void collide_tow_trees(const std::vector<Tow>& tows, const std::vector<TowTree>& trees,
                       const std::vector<TowPair>& pairs, BroadPhaseResult& out,
                       const std::function<void()>& tick = {});

// broad_phase() (listed null: all pairs, self pairs when opt.self_pairs) or
// broad_phase_for_pairs() (listed: those pairs), without Embree: the self
// pairs go through self_check (parallel/self_check.h), their hits to
// self_hits (one entry per self pair, in pair order), and the same per-tow
// trees serve the pairs of distinct tows (collide_tow_trees), whose
// candidates are those of broad_phase. The result holds the pairs of distinct
// tows only; embree_pairs counts no self pairs; opt.quality is not used; the
// tree builds and the self-check count in collide_seconds (bvh_seconds: the
// input checks).
// Thread-safety and errors: as broad_phase.
// `progress`, when given, gets the stages "broad phase" (the trees and the
// self-check, per tow) and "broad phase: tow pairs" (per pair), from the
// calling thread (parallel/progress.h).
BroadPhaseResult broad_phase_self_narrow(const std::vector<Tow>& tows, const std::vector<TowPair>* listed,
                                         const BroadPhaseOptions& opt, std::vector<SelfHits>& self_hits,
                                         const ProgressFn& progress = {});

// Self-intersections (tows that cross themselves) from the self pairs' hits,
// sorted by tow, as detect() reports them; in `contacts` (when given) the
// tows that only touch themselves. Runs on the current TBB arena.
std::vector<SelfIntersection> self_intersections_from_hits(const std::vector<SelfHits>& self,
                                                           std::vector<SelfIntersection>* contacts);

// DetectOptions::refuse as #tows flags (empty when no tow is refused), and
// as detect() reports it. Throws when refuse is neither empty nor #tows.
std::vector<char> refused_flags(const std::vector<Tow>& tows, const DetectOptions& opt);
std::vector<RefusedTow> refused_tows(const DetectOptions& opt);

// The tows whose nested pairs detect() looks for (find_nested's `usable`):
// not refused (refused[t]: a self-intersecting tow or DetectOptions::refuse's)
// and closed (DetectOptions::tow_closed).
std::vector<char> nested_candidates(size_t num_tows, const DetectOptions& opt, const std::vector<bool>& refused);

}  // namespace rve::parallel::detail
