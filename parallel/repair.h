// Conforming repair (`rverepair repair`, issue 4): after detection, insert
// every curve point into the tows it lies on, sub-mesh the crossed triangles
// (core/embed.h) and derive the compatibility constraints of every
// intersecting tow pair (core/constraints.h).
//
// Stages (RepairTimings):
//   gather       per tow (TBB tasks): the curve points of every usable pair
//                the tow belongs to, keyed by the tow's own Simplex. A point
//                that two pairs put on the same simplex with the same
//                coordinate bits is one point; different bits give distinct
//                points. Points are sorted by (simplex, bits), segments
//                follow pair order then segment order, so the input of
//                embed_curves does not depend on scheduling.
//   embed        per touched tow (TBB tasks, largest first, one EmbedWorkspace
//                per thread): embed_curves. Untouched tows are copied.
//   constraints  per usable pair (TBB tasks): vertex pairs and chains; every
//                vertex pair's coordinates are compared bit for bit (a
//                mismatch is a bug and throws rve::Error).
//   quality      per output tow (TBB tasks): min angle, max aspect ratio.
//
// A pair is usable when its status is kIntersecting and neither tow is
// refused by detection (self-intersecting). Disjoint pairs are left out
// silently; contact pairs (touching only, no crossing curve), pairs of refused
// tows and pairs of a tow whose embedding failed are listed in
// `skipped_pairs` with the reason. A tow whose
// embedding failed is output unchanged (status kFailed, with embed_curves'
// message); the run goes on.
//
// Determinism: every task writes its own slot; the output is identical at any
// thread count.
#pragma once

#include "core/constraints.h"
#include "core/embed.h"
#include "core/improve.h"
#include "core/rve.h"
#include "parallel/detect.h"

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rve::parallel {

// The quality stage (parallel/improve.h): local improvement around the
// curves with an exact no-new-crossing check.
struct ImproveStageOptions {
  ImproveOptions improve;  // passed to every tow's MeshImprover and to the coarsening
  int max_rounds = 4;      // freeze-and-redo rounds before reverting a tow
  // Fill TowRepair::min_angle_deg / max_aspect_ratio of the tows it takes
  // (repair() turns it off: it measures every tow afterwards). A split run
  // (ImproveDistribution) always measures, on each tow's owner.
  bool measure = true;
  // #tows or empty: 1 for the tows of a pair whose surfaces touch, 2 where
  // they touch along a line or an area (tows_in_contact). When the first
  // round finds violations, their meetings with other tows that the embedded
  // meshes already have (coplanar cut faces of clipped RVEs, cut-face rims
  // lying on a neighbour's cut face) are found by the same check and frozen,
  // so that the check's later rounds see only new ones: with flips or
  // smoothing, the corners of every meeting near a violation, on every tow
  // (the levels do not matter then: an embedding can leave such meetings
  // without any contact); else, as until 0.4.4, the ring around every
  // meeting in one plane, on tows of level 2 (parallel/improve.cpp).
  std::vector<char> contact_tows;
  // #tows or empty: 1 for tows the crossing check never scans, so nothing
  // is frozen or redone for meeting them: copies of another tow (the
  // caller's refusals, drivers/input_check.h), which lie on their original
  // everywhere and are written unchanged.
  std::vector<char> unchecked;
};

// Per tow of the detected pairs: 2 where a pair touches along a line or an
// area (PairCurves::contacts > point_contacts), 1 where it touches only in
// points, else 0 (#num_tows).
std::vector<char> tows_in_contact(const DetectResult& det, size_t num_tows);

struct ImproveStageReport {
  int64_t curve_points_merged = 0;  // curve coarsening: points merged into a neighbour (both tows)
  double curve_deviation = 0;       // the largest distance a merged point lies from the new curve
  int64_t collapses = 0, flips = 0, smoothed_vertices = 0;
  int64_t steiner_vertices = 0;    // added by the refinement (on the current surface, core/refine.cpp)
  int32_t rounds = 0;              // improve + check rounds run
  int64_t violations = 0;          // triangle pairs found meeting beyond their shared corners
  int64_t pre_existing_contacts = 0;  // such pairs the embedded meshes already had (contact_tows; searched for when the first round finds violations)
  int64_t frozen_vertices = 0;     // frozen or kept from snapping (core/improve.h) at the end, over all tows
  int32_t reverted_tows = 0;       // improvements dropped after max_rounds
  int32_t outward_barred_tows = 0;  // tows barred from outward volume-keeping shifts (ImproveInput::no_outward)
  int32_t improved_tows = 0;       // tows whose output changed
  double max_displacement = 0;     // largest vertex move, over all tows
  double max_relative_volume_change = 0;  // |V' - V| / |V| over improved tows (V: embedded mesh)
  double improve_seconds = 0, check_seconds = 0;
};

struct RepairOptions {
  EmbedOptions embed;           // passed to embed_curves
  bool improve = false;         // run the quality stage (improve_repaired) after the constraints
  ImproveStageOptions quality;  // its options
  bool compute_quality = true;  // fill TowRepair::min_angle_deg / max_aspect_ratio
};

// The quality modes of `repair --quality`, in the order the CLI lists them:
// none (conforming only), coarsen (curve coarsening only), snap (coarsening,
// then snaps), improve (coarsening, then Steiner refinement, flips and
// smoothing), all (every remedy).
inline constexpr std::array<const char*, 5> kQualityModes = {"none", "coarsen", "snap", "improve", "all"};

// Sets o.improve and the remedies of o.quality.improve for `mode` (one of
// kQualityModes; the other options are left as they are). Throws rve::Error
// for any other name.
void set_quality_mode(std::string_view mode, RepairOptions& o);

enum class TowRepairStatus {
  kUntouched,  // no usable pair touches it: copied unchanged
  kRepaired,   // embed_curves succeeded
  kRefused,    // self-intersecting or refused by the caller (DetectResult::refused_tows): copied unchanged
  kFailed,     // embed_curves failed: copied unchanged, `message` says why
};

// "untouched", "repaired", "refused", "failed".
const char* tow_repair_status_name(TowRepairStatus s);

struct TowRepair {
  TowRepairStatus status = TowRepairStatus::kUntouched;
  std::string message;                   // kFailed: embed_curves' message; kRefused: why
  Tow mesh;                              // the output tow (name kept)
  std::vector<int32_t> parent_triangle;  // #mesh.triangles: input triangle of each
  std::vector<int32_t> source_vertex;    // empty: vertex i < #input vertices is input vertex i,
                                         // the rest are new; else #mesh.vertices: the input
                                         // vertex each is, or -1 for a new (curve) vertex
  int64_t points = 0;                    // curve points given to embed_curves
  int64_t segments = 0;                  // curve segments given to embed_curves
  int64_t inserted_vertices = 0;         // from EmbedResult (0 unless kRepaired)
  int64_t crossing_vertices = 0;
  int64_t retriangulated_triangles = 0;
  double min_angle_deg = 0;              // of the output mesh (RepairOptions::compute_quality)
  double max_aspect_ratio = 0;
};

struct SkippedRepairPair {
  int32_t pair = -1;  // index into DetectResult::pairs
  std::string reason;
};

struct RepairTimings {
  double gather = 0, embed = 0, constraints = 0, improve = 0, quality = 0, total = 0;
};

struct RepairResult {
  std::vector<TowRepair> tows;                // one per input tow, in input order
  std::vector<PairConstraints> constraints;   // one per repaired pair, sorted by (tow_a, tow_b)
  std::vector<int32_t> constraint_pair;       // #constraints: its index into DetectResult::pairs
  std::vector<SkippedRepairPair> skipped_pairs;  // sorted by pair
  int64_t contact_pairs = 0;                  // of skipped_pairs: contact only
  ImproveStageReport improvement;             // when RepairOptions::improve
  RepairTimings timings;

  int64_t inserted_vertices() const;
  int64_t retriangulated_triangles() const;
  int64_t failed_tows() const;
  double min_angle_deg() const;     // over all output tows (0 when there are none)
  double max_aspect_ratio() const;  // over all output tows
};

// --- The stages of repair() one tow at a time (for parallel/distributed.h) ---
//
// Each tow's embedding depends only on `tows` and `det`, so the tows may be
// split over processes: repair_from_embeddings(tows, det, E) with E the
// embeddings of every tow from any split of repair_tows calls gives exactly
// what repair(tows, det, opt) gives (timings aside).

// One tow's embedding and what the constraints of its pairs need from it.
struct TowEmbedding {
  int32_t tow = -1;
  TowRepair repair;                            // as RepairResult::tows[tow] (quality included, see repair_tows)
  std::vector<int32_t> point_vertex;           // EmbedResult's (kRepaired only; else empty)
  std::vector<int64_t> segment_chain_offsets;  // EmbedResult's
  std::vector<int32_t> segment_chain_vertices; // EmbedResult's
};

// Embeds (and, with opt.compute_quality, measures) the tows `which`
// (distinct indices, any order) as repair() does: one entry per listed tow,
// in the order of `which`. With opt.improve the repaired tows are not
// measured here: the quality stage measures them after it changed them.
// Runs on the current TBB arena. Throws like repair() when `det` does not
// match `tows`, or on an index out of range.
std::vector<TowEmbedding> repair_tows(const std::vector<Tow>& tows, const DetectResult& det,
                                      const std::vector<int32_t>& which,
                                      const RepairOptions& opt = {});

// The rest of repair() from the embeddings of every tow (#tows entries, each
// tow once, any order; moved from): constraints and skipped pairs.
// timings.embed and timings.quality are left 0 (the caller measured them).
// Throws rve::Error when a tow is missing or listed twice, and like repair().
RepairResult repair_from_embeddings(const std::vector<Tow>& tows, const DetectResult& det,
                                    std::vector<TowEmbedding> embeddings,
                                    const ProgressFn& progress = {});

// Repairs `tows` along the curves of `det` (detect() on the same tows).
// Runs on the current TBB arena; `progress` is called from the calling thread
// between stages. Throws rve::Error when `det` does not match `tows` (a pair
// or simplex out of range) or a constraint's coordinates differ (a bug).
RepairResult repair(const std::vector<Tow>& tows, const DetectResult& det,
                    const RepairOptions& opt = {}, const ProgressFn& progress = {});

}  // namespace rve::parallel
