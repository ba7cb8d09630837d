// `split` overlap resolution of a whole RVE (`rverepair repair --resolve
// split`, issue 7): every overlap is divided by an interface between the two
// tows, so each gives up about half of it.
//
// Method (notation: w outranks l; P_w the triangles of w that l borrowed in
// the priority result, P_l the triangles l dropped inside w):
//   1. priority (parallel/resolve_stage.h resolve_priority_stage): every tow
//      minus the tows that outrank it; the interface (w, l) is P_w, a set of
//      vertices of both outputs with the same bits;
//   2. the free vertices of each interface are its vertices that lie on no
//      chain of any pair and in no other interface (so triple points, curve
//      vertices and the junctions of two interfaces on one tow stay where
//      they are: interfaces meeting at one place are resolved together and
//      consistently, each moving only its own inner vertices). Each free
//      vertex v gets the full move h(v) (-n(v)), n(v) w's outward unit vertex
//      normal, h(v) the distance along -n(v) to the first triangle of P_l,
//      at most 4 times the distance from v to P_l (and that bound where the
//      ray misses), then `smoothing` rounds of d <- (d + mean of the
//      neighbours' d) / 2 with the fixed vertices at 0 (core/resolve.h
//      SplitOptions); the interface moves by fraction t of that, in w's and
//      l's output at once. Free vertices in a component of the interface
//      with no fixed vertex (a whole shell: a cavity) do not move;
//   3. exact check: every moved triangle of w (l holds the same triangles)
//      against every triangle of every output tow near it (its own tow
//      included, except its edge neighbours, which the fold test below
//      covers; a hashed uniform grid over the moved triangles, every tow's
//      triangles scanned against it: split_violations), core/shared_contact.h
//      meet_beyond_shared. A pair that already meets in the priority output
//      (coplanar contact, zero-area triangles of the input) is not counted.
//      Every free vertex of a triangle in such a violation, and its
//      neighbours on the interface, halve their own fraction (so the move
//      tapers off around the meeting and the rest of the interface keeps its
//      fraction; halving whole interfaces gave back a quarter where half was
//      due); after max_halvings a vertex's fraction is 0 (its priority
//      place). An interface whose free vertices are all at 0 is the priority
//      interface for that pair, reported as "priority_fallback". Before
//      each exact check, a moved triangle whose normal turns by more than
//      max_normal_turn_deg (turned over: a fold, which the pair test cannot
//      see next to its edge neighbours; slivers along the curves do it at
//      any fraction) freezes its free vertices (they stay, like fixed ones)
//      and the interface is smoothed again, until no triangle is folded (a
//      local test; each pass freezes a vertex, so it ends). The check runs
//      again on the triangles changed since and on those of the last
//      meetings (a halving may change no bit), until nothing is found (a
//      meeting where no blamed vertex has a fraction left sends its
//      interfaces back to priority; each halving counts towards
//      max_halvings, so it ends), so the
//      final state has no fold and no new meeting anywhere: no two tows
//      overlap (the priority output's guarantee) and no moved interface
//      meets a third tow.
//   Nested tows (one, or a shell of one, wholly inside another: no curve, so
//   no constraints) are found as detect() finds them (resolve_stage.h
//   nested_pairs) and resolved with constraints without curves: a winner
//   inside the loser becomes a cavity of it, a loser's shell inside its
//   winner is given up (a loser with nothing left is a failure, reported).
//   Such pairs have no P_l to move towards and stay priority.
//
// Output: the priority output's meshes and numbering (moving vertices changes
// no topology, so it stays closed, manifold and consistently oriented; every
// tow's volume is recomputed and must stay positive), vertex_map, interfaces
// (winner = the tow whose inside patch was moved) as in ResolveStageResult.
//
// Determinism: tasks write their own slots, violations are sorted, the
// halving decisions depend only on the set found, and the closest-point and
// ray searches run over fixed blocks of vertices (their hints follow the
// same sequence): identical at any thread count.
#pragma once

#include "core/constraints.h"
#include "core/resolve.h"
#include "core/rve.h"
#include "parallel/resolve_stage.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rve::parallel {

enum class SplitPairStatus : uint8_t {
  kSplit,             // the interface moved (some free vertex at fraction > 0)
  kPriorityFallback,  // no free vertex moved (every try met something, or all frozen): the priority interface
  kNoFreeVertex,      // nothing to move (a coarse flat patch, a cavity): priority
};

// "split", "priority_fallback", "no_free_vertex".
const char* split_pair_status_name(SplitPairStatus s);

// One interface (w, l) of the split.
struct SplitPair {
  int32_t winner = -1, loser = -1;  // as in ResolvedInterface: the winner's patch moved
  SplitPairStatus status = SplitPairStatus::kSplit;
  double fraction = 0;          // of the full move, in the end: the mean over the free vertices
  int32_t halvings = 0;         // check rounds that halved some of its free vertices
  int64_t halved_vertices = 0;  // free vertices whose fraction was halved (near a meeting)
  int64_t free_vertices = 0;    // of the interface (moved when fraction > 0)
  int64_t fixed_vertices = 0;   // interface vertices on chains or shared with other interfaces
  int64_t frozen_vertices = 0;  // free vertices kept in place because a triangle at them turned over
  // Other interfaces that share a vertex with this one (on either tow):
  // where three tows meet; sorted indices into SplitStageResult::pairs.
  std::vector<int32_t> shares_vertices_with;
  double overlap_volume = 0;    // the volume of l given up to w in the priority step
                                // (core/resolve.h removed_inside: a region inside several
                                // winners counts for the first)
  double volume_returned = 0;   // what the moves gave back to l (w's loss here)
  double max_displacement = 0;
};

struct SplitStageOptions {
  SplitOptions split;          // fraction, smoothing, max_halvings (core/resolve.h)
  double max_normal_turn_deg = 90;  // in (0, 180): a moved triangle turning more is a fold (its vertices freeze)
  ResolveStageOptions priority;  // of the priority step (pair_volumes, nested pairs)
  // #tows or empty: 1 for tows the exact check never scans (copies of another
  // tow, drivers/input_check.h: they lie on their original everywhere).
  std::vector<char> unchecked;
};

struct SplitStageResult {
  ResolveStageResult base;        // the priority stage's result, meshes moved (final positions)
  std::vector<SplitPair> pairs;   // #base.interfaces, same order
  std::vector<double> max_displacement;  // #tows: the largest move of a vertex of the tow
  // #tows: the output vertices that moved (a free vertex with a fraction > 0 and a move), ascending.
  std::vector<std::vector<int32_t>> moved_vertices;
  int32_t rounds = 0;             // check rounds
  int64_t violations = 0;         // triangle pairs found meeting, all rounds
  int64_t folds = 0;              // moved triangles found turned over, all rounds
  int64_t slivers = 0;            // moved triangles found made slivers (under 5 degrees), all rounds
  int64_t checked_triangles = 0;  // moved triangles checked, all rounds
  double priority_seconds = 0, move_seconds = 0, check_seconds = 0, seconds = 0;
};

// Resolves `repaired` (#T, moved from) along `constraints` (RepairResult's)
// with ranks `rank` (#T, parallel/resolve_stage.h) as described at the top.
// Runs on the current TBB arena. Throws rve::Error like resolve_priority_stage.
SplitStageResult resolve_split_stage(std::vector<Tow> repaired, const std::vector<PairConstraints>& constraints,
                                     const std::vector<int32_t>& rank, const SplitStageOptions& options = {});

// --- The exact check (split_check.cpp) ---

// A triangle pair found meeting: triangle fa of tow ta (moved) and fb of tb.
struct SplitViolation {
  int32_t ta, fa, tb, fb;
  friend auto operator<=>(const SplitViolation&, const SplitViolation&) = default;
};

// The moved vertices of one tow: slot[v] indexes base (the position before
// the moves) or is -1; slot empty: none moved.
struct MovedVertices {
  std::vector<int32_t> slot;
  std::vector<Vec3> base;
};

// Every triangle listed in `query` ((tow, triangle), sorted, unique) against
// every triangle of every tow of `meshes` whose box overlaps it (its own tow
// included) that meets it beyond their shared corners
// (core/shared_contact.h) and did not meet at the positions before the moves
// (moved: #meshes). Not tested: a triangle against itself or against a
// triangle of its own tow that shares an edge with it (two such triangles
// meet beyond the edge only when one has turned over onto the other: the
// caller's fold test), and, where `group` is given (#meshes, each empty or
// one id per triangle, -1 for none), a pair of different tows with the same
// id >= 0 (the split's copies of one interface: the same triangles). Where
// `twin` is given (#meshes, each empty or one flag per triangle), a flagged
// triangle is not scanned: the caller vouches that another triangle, of
// another tow and not flagged, has the same corner coordinates before and
// after the moves (the loser's copy of an interface triangle; the winner's
// is scanned). Its pairs with the queries are then tested on the twin, and
// the test of a pair reads only coordinates, except that edge neighbours in
// one tow are skipped: so every meeting on a flagged triangle is found on
// its twin (named in its place); the only pairs tested differently are edge
// neighbours of the twins across the two tows, which meet beyond their edge
// only when coplanar. Sorted, unique; a pair
// of two query triangles is tested and listed once. Runs on the current
// TBB arena. Tows with skip[t] != 0 (skip: empty or #meshes) are not scanned.
std::vector<SplitViolation> split_violations(const std::vector<Tow>& meshes, const std::vector<MovedVertices>& moved,
                                             const std::vector<std::array<int32_t, 2>>& query,
                                             const std::vector<std::vector<int32_t>>& group = {},
                                             const std::vector<std::vector<uint8_t>>& twin = {},
                                             const std::vector<char>& skip = {});

}  // namespace rve::parallel
