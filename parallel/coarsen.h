// Curve coarsening for the quality stage (parallel/improve.h, issue 5, the
// method's first plan): a curve point closer than snap_tolerance * L to a
// neighbour along its curve (L: the mean length of the free edges at it, the
// smaller over the two tows) is merged into that neighbour on both tows of
// the pair, when the curve moves by at most coarsen_deviation * L, the angle
// deficit of the two stars drops and the two stars together take the change
// (worst_acceptable, core/improve.h). With a `between` step (the snap,
// MeshImprover::prepare) the passes run again after it, so that L is measured
// on the edges that remain; merges at rounding distance are the first
// round's only. A closed curve keeps at least 3 points but for merges at
// rounding distance; one of no length (its perimeter within
// kRoundingDistance of the tow's size) merges at rounding distance
// throughout, down to one point (a point contact).
//
// A pass lists the candidates of every pair (pairs ascending, curves in
// order, points along each curve), evaluates each on both tows
// (MeshImprover::evaluate_curve_collapse), accepts in that order those that
// pass and whose neighbourhoods are disjoint from the ones accepted before in
// the pass (so one pass's merges do not interact), and applies them on every
// tow in that order. The record of each tow's merges replays them exactly on
// a fresh MeshImprover.
//
// Internal to the parallel module.
#pragma once

#include "core/constraints.h"
#include "core/improve.h"

#include <array>
#include <compare>
#include <cstdint>
#include <functional>
#include <vector>

namespace rve::parallel {
class MpiContext;
}

namespace rve::parallel::detail {

// One merge on one tow: curve vertex v into chain neighbour c, for constraint
// pair `pair` (index into the constraints), moving the curve by `deviation`.
struct CurveDrop {
  int32_t v = -1, c = -1;
  int32_t pair = -1;
  double deviation = 0;
  // v was within kRoundingDistance (core/improve.h) of c: a geometric
  // no-op that removes a needle; kept when its pair's coarsening is banned
  // once, replayed past frozen vertices.
  bool rounding = false;
  // Planned after the tow's snap (MeshImprover::prepare): the second of the
  // coarsening's two rounds (parallel/improve.cpp).
  bool after_snap = false;
  // The merge's number in its coarsening run, the same on both tows of the
  // pair (and on every rank): the two sides of one merge.
  int64_t id = -1;
  // On both tows, tow a's vertices of the point merged, its target and its
  // neighbours along the curve when planned: which later merges of the pair
  // were judged on a curve without this one (parallel/improve.cpp).
  std::array<int32_t, 4> curve_a = {-1, -1, -1, -1};
};

// A merge that failed to replay: its pair and CurveDrop::id.
struct FailedDrop {
  int32_t pair = -1;
  int32_t pad = 0;
  int64_t id = -1;
  friend auto operator<=>(const FailedDrop&, const FailedDrop&) = default;
};

struct CoarsenOutcome {
  std::vector<std::vector<CurveDrop>> drops;  // #tows, each in the order applied
  std::vector<int32_t> mismatched;            // pairs whose merge failed on one side only (sorted)
};

// The coarsening split over the ranks of a distributed run: each rank holds
// the improvers of its own tows only (owner[t] == its rank, improved[t]);
// the owner of a pair's tow a lists the pair's candidates (the owner of b
// sends the edge lengths of its side), each side is evaluated, measured and
// applied by the owner of its tow, and every rank takes the same acceptance
// decisions from the shared records. Each rank's drops are those of its own
// tows; the result is otherwise the single-process one.
struct CoarsenSplit {
  const MpiContext* mpi = nullptr;
  std::vector<int32_t> owner;  // #tows
  std::vector<char> improved;  // #tows: 1 when the tow takes part (has an improver on its owner)
};

// Plans and applies the coarsening on `improvers` (#tows; null for tows not
// improved, whose pairs are left alone; with `split`, null also for other
// ranks' tows) for every pair of `constraints` not banned (#constraints
// levels: 0 coarsened, 1 only its merges at rounding distance, 2 left
// alone). On a mismatch the improvers are spent: the caller bans the pairs
// listed and starts again from fresh improvers. With `split`, every rank
// calls it at the same point (collective).
// With `between`: two rounds of passes, `between` run after the first (on
// every rank, at the same point: the snap of each process's tows), the
// curves as the first round left them (its merged points and the
// deviations they hid carry over); the second round's drops are after_snap.
// `pass_done` is called (on the calling thread) as each pass after a round's
// first begins: the stage's progress.
CoarsenOutcome coarsen_curves(const std::vector<PairConstraints>& constraints, const std::vector<char>& banned,
                              std::vector<MeshImprover*>& improvers, const ImproveOptions& opt,
                              const CoarsenSplit* split = nullptr, const std::function<void()>& between = {},
                              const std::function<void()>& pass_done = {});

// Replays those of `drops` planned before the snap (after_snap false) or
// after it (true) on an improver of the same tow in the state they were
// planned on; returns those that failed (in order; empty when all applied).
std::vector<FailedDrop> replay_drops(MeshImprover& m, const std::vector<CurveDrop>& drops, bool after_snap);

}  // namespace rve::parallel::detail
