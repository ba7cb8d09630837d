// The quality stage of repair (issue 5): curve coarsening on both tows of
// every pair (parallel/coarsen.h), then core/improve.h on every repaired tow,
// then an exact check that no changed triangle meets another tow beyond
// their shared curve vertices, freezing around every violation and redoing
// the tows concerned, so "interpenetration must not grow" holds on every
// output.
//
// Rounds: 1. improve every dirty tow (TBB tasks, one per tow, each with its
// frozen set; round 0 plans the coarsening, later rounds replay each tow's
// merges, and a pair whose merges no longer apply on both sides loses its
// coarsening on both); 2. test the changed triangles of every tow against
// every triangle of every other tow near them (a hashed grid, only pairs
// with a tow redone in this round) with meet_beyond_shared
// (core/shared_contact.h); 3. keep the corners of the violating triangles
// from snapping (after the first round: kNoSnap, core/improve.h), freeze
// them and the tow's kNoSnap vertices (after the second), or freeze every
// vertex within one edge of them (after later ones), on both sides when both
// changed, and mark their tows dirty (without snaps, ImproveOptions::snap
// off, the first round goes straight to the second's freezing: its marks
// would stop nothing, and the rounds below count as if it had run); a tow
// blamed for a triangle with a corner that a smoothing move shifted outward
// (ImproveOptions::keep_star_volume_outward) and none that a snap merged
// into is barred from such shifts from then on (ImproveInput::no_outward;
// counted in outward_barred_tows). A tow
// is not checked against itself
// (see check() in the .cpp for why). After max_rounds rounds with violations left, the tows still
// violating are reverted to their embedded meshes and the check repeats
// until it finds nothing (reverting only ever removes changes, so it ends).
//
// Curve vertices never move; coarsening removes some on both tows of a pair
// alike, so the constraints are renumbered (vertex_map) and their repeated
// rows and chain entries dropped. Outputs of improved tows get source_vertex.
//
// Determinism: every decision depends on sorted candidate lists and per-tow
// results; the output is identical at any thread count.
#pragma once

#include "core/improve.h"
#include "parallel/repair.h"

#include <cstdint>
#include <vector>

namespace rve::parallel {

class MpiContext;

// The stage split over the ranks of a distributed run (parallel/mpi_context.h):
// every rank calls improve_repaired with the same `out` (repair_from_embeddings
// on every rank) and the same owners. Each rank builds, coarsens, improves
// and checks its own tows: the coarsening exchanges what the pairs across
// ranks need (parallel/coarsen.h CoarsenSplit) and takes the same decisions
// everywhere; after each round a rank sends only what the others' checks
// need (its tows' changed triangles and bounds) and the violations it found;
// the improved meshes go to the root once, at the end. Only the root's `out`
// is complete afterwards; the other ranks' `out` is left unspecified. Same
// bytes on the root as one process (ctest: 1, 2 and 3 ranks).
struct ImproveDistribution {
  const MpiContext* mpi = nullptr;
  std::vector<int32_t> owner;  // #tows: the rank that improves tow t
};

// Improves the repaired tows of `out` in place (meshes, parent_triangle,
// source_vertex, constraint vertex indices). `tows` are the input tows.
// Runs on the current TBB arena. Throws rve::Error when the result does not
// match `tows`. `progress` (from the calling thread) follows its steps:
// "repair: coarsening" (passes), "repair: improve" and "repair: check" (tows),
// in each round.
ImproveStageReport improve_repaired(const std::vector<Tow>& tows, RepairResult& out,
                                    const ImproveStageOptions& opt = {},
                                    const ImproveDistribution* dist = nullptr, const ProgressFn& progress = {});

}  // namespace rve::parallel
