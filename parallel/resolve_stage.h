// The overlap-resolution stage of `rverepair repair --resolve priority` (and
// the first step of `split`, parallel/split_stage.h) (issue 7): after
// repair() (and its quality stage), every tow becomes itself
// minus the union of the tows that outrank it (core/resolve.h
// resolve_priority_tow), one TBB task per tow, with the triangle trees of the
// tows in a pair built once and shared.
//
// Ranks: lower rank wins; equal ranks: lower index wins (core/resolve.h).
// priority_ranks turns a list of name substrings into ranks.
//
// Output numbering: a resolved tow's vertices are numbered as its
// PriorityResult (its own kept vertices first, ascending, then the borrowed
// winner vertices); vertex_map maps the repaired numbering to that one, so
// the conforming constraints and the winners' side of the tie interfaces can
// be renumbered. A tow whose resolution failed keeps its repaired mesh (and
// its numbering); it then still overlaps its winners, and its status says so.
//
// Determinism: every task writes its own slot, the interfaces are sorted; the
// result is identical at any thread count.
#pragma once

#include "core/constraints.h"
#include "core/resolve.h"
#include "core/rve.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rve::parallel {

// #names ranks: the index of the first substring of `order` that the name
// contains, order.size() for a name that contains none. Empty `order`: all 0
// (input order decides). Empty substrings are not allowed (rve::Error).
std::vector<int32_t> priority_ranks(const std::vector<std::string>& names,
                                    const std::vector<std::string>& order);

// The tie interface of one resolved pair: the loser borrowed the winner's
// surface there; the same coordinates bit for bit on both sides.
struct ResolvedInterface {
  int32_t winner = -1, loser = -1;
  // (winner vertex, loser vertex), both in the output numbering; sorted.
  std::vector<std::array<int32_t, 2>> vertex_pairs;
  // (winner triangle, loser triangle), both in the output numbering: the
  // loser's triangle is the winner's, borrowed reversed (the same corners in
  // the other order, so the same bits); sorted. The facets of the tie, one
  // pair per facet. Priority and split alike (split moves vertices, not
  // triangles).
  std::vector<std::array<int32_t, 2>> triangle_pairs;
  // Interface vertices of the winner that its own output no longer has
  // (expected 0, see core/resolve.h "Why this is consistent"); left out.
  int64_t unmapped = 0;
  // Borrowed triangles whose winner triangle its own output no longer has
  // (expected 0, likewise); left out of triangle_pairs.
  int64_t unmapped_triangles = 0;
  // The volume the loser gave up to this winner: the signed volumes of its
  // triangles dropped inside the winner (PriorityResult::removed_inside; a
  // region inside several winners counts for the first) less those of the
  // winner's triangles it borrowed. Over a loser's winners these sum to its
  // volume given up; where no third tow shares the region it is the pair's
  // overlap volume.
  double given_up = 0;
};

struct ResolveStageResult {
  std::vector<PriorityResult> tows;  // #tows, by loser index (mesh moved out into `meshes`)
  std::vector<int32_t> rank;         // #tows, as used
  std::vector<uint8_t> changed;      // #tows: 1 when the output is the resolved mesh (it lost volume)
  std::vector<Tow> meshes;           // #tows: the output meshes (resolved, or the repaired one)
  // #tows: repaired vertex -> output vertex, -1 where it is gone; empty for an
  // unchanged tow (identity).
  std::vector<std::vector<int32_t>> vertex_map;
  std::vector<double> volume_before;          // #tows: of the repaired mesh
  std::vector<double> volume_after;           // #tows: of the output mesh (the repaired one unless changed)
  std::vector<ResolvedInterface> interfaces;  // sorted by (min(winner, loser), max(...))
  // #constraints + #nested, in pair order (the repair's constraints and the
  // nested pairs merged, as pair_list gives): the overlap volume of each pair alone (core/resolve.h
  // resolve_priority of the pair, the higher-ranked tow winning), NaN where
  // that failed; with its status. Empty unless ResolveStageOptions::pair_volumes.
  std::vector<double> pair_overlap;
  std::vector<ResolveStatus> pair_status;
  // The nested pairs found (constraints without curves, sorted), resolved
  // like the others; not part of the repair's constraints.
  std::vector<PairConstraints> nested;
  int64_t failed = 0;                         // tows whose resolution failed
  double seconds = 0;
};

struct ResolveStageOptions {
  // Also resolve nested tows (one wholly inside the other, so no curves and no
  // constraints): nested_pairs below. Pairs listed in
  // `not_nested` ((a, b), a < b: those whose surfaces cross or touch, from
  // detection) are never taken as nested.
  bool nested = true;
  std::vector<std::array<int32_t, 2>> not_nested;
  // Also resolve each pair alone for its overlap volume (one more task per
  // pair; resolve_priority builds its own trees: about 4 s on 2 threads for
  // the 448 pairs of the default RVE, against 0.9 s for the tows).
  bool pair_volumes = false;
};

// Resolves every tow of `repaired` (the repaired meshes, #T, moved from)
// against the tows that outrank it along `constraints` (RepairResult's).
// rank: #T. Runs on the current TBB arena. Throws rve::Error like
// resolve_priority_tow (rank or constraint indices out of range).
ResolveStageResult resolve_priority_stage(std::vector<Tow> repaired,
                                          const std::vector<PairConstraints>& constraints,
                                          const std::vector<int32_t>& rank,
                                          const ResolveStageOptions& options = {});

// The pairs (a, b), a < b, of `tows` in no entry of `constraints` or
// `not_nested` where one tow, or a shell of it, lies inside the other, as
// detect() finds them (parallel/depth.h find_nested: the box of a shell
// within the other tow's box, then exact inside tests, here of every vertex
// on its own). As constraints without curves, sorted. trees: empty or #tows
// (entries may be empty: built here).
std::vector<PairConstraints> nested_pairs(const std::vector<Tow>& tows,
                                          const std::vector<PairConstraints>& constraints,
                                          const std::vector<std::array<int32_t, 2>>& not_nested,
                                          const std::vector<TriangleTree>& trees = {});

// The repair's constraints and the stage's nested pairs, merged in pair
// order: the pairs that the report lists (pointers into both).
std::vector<const PairConstraints*> pair_list(const std::vector<PairConstraints>& constraints,
                                              const ResolveStageResult& res);

// The constraints renumbered through `vertex_map` (ResolveStageResult's):
// vertex pairs with a vertex gone are dropped, chain vertices gone are
// dropped from their chains (the offsets follow). unshared_a / unshared_b are
// copied (they count the repair's chains, before resolution).
std::vector<PairConstraints> map_constraints(const std::vector<PairConstraints>& constraints,
                                             const std::vector<std::vector<int32_t>>& vertex_map);

}  // namespace rve::parallel
