// JSON and table forms of the repair result (`rverepair repair`).
#pragma once

#include "core/rve.h"
#include "parallel/detect.h"
#include "parallel/repair.h"
#include "parallel/resolve_stage.h"
#include "parallel/split_stage.h"

#include <nlohmann/json.hpp>

#include <string>

namespace rve::cli {

class InputQuality;  // drivers/quality_report.h

struct RepairStageSeconds {
  double read = 0;   // reading the inputs
  double validate = 0;  // validating them (drivers/input_check.h)
  double write = 0;  // HDF5 (and exports)
  double resolve = 0;  // the resolve stage (0 without --resolve)
  double verify = 0;   // its verification (the resolved meshes detected again), beside the write: not in the total
  double report = 0;   // the report (quality figures of the input and output, the table), where it did not
                       // overlap the write
};

// What the quality part of the report says beside the figures.
struct QualityReportOptions {
  std::string mode = "none";  // the --quality mode
  double max_aspect = 100;    // triangles_above_max_aspect counts those above it
  double volume_budget = 0;   // the bound on a tow's relative volume change (improvement.volume_budget)
};

// The report written by --json: the detection keys (drivers/detect_report.h
// detect_json) plus inserted_vertices, crossing_vertices,
// retriangulated_triangles, constraint_pairs, constraint_vertex_pairs,
// unshared_chain_vertices, failed_tows, quality_mode, improvement{...} (the
// quality stage's counts, unless the mode is none), tows_repair[...] (per
// tow: status, message, counts, quality of the repaired mesh) and
// skipped_repair_pairs[...]; add_quality_json adds the figures of the meshes
// written (computed while the output is written). Non-finite figures become null.
// It holds no timings, so it depends neither on run time nor on the thread
// count: the HDF5 file stores it as it is.
nlohmann::json repair_json_untimed(const Rve& input, const parallel::DetectResult& det,
                                   const parallel::RepairResult& rep, const QualityReportOptions& qopt = {});

// The output meshes a quality report reads, per tow: the mesh, its
// parent_triangle and source_vertex (TowRepair's fields; empty source_vertex:
// the input vertices first, then the new ones). Views: nothing is copied.
// source_tow: null (or empty) when every parent is the tow's own input
// triangle, else the input tow of each triangle's parent (--resolve).
struct OutputView {
  const Tow* mesh = nullptr;
  const std::vector<int32_t>* parent_triangle = nullptr;
  const std::vector<int32_t>* source_vertex = nullptr;
  const std::vector<int32_t>* source_tow = nullptr;
};

// The "quality" object of the report (input, output, the ring of output
// triangles at a new vertex, new_min_angle_below_5, ...); tows as parallel tasks.
// `input_figures`: the input's share done beforehand (InputQuality(input.tows)),
// or null to compute it here.
nlohmann::json repair_quality_json(const Rve& input, const std::vector<OutputView>& out, double max_aspect,
                                   InputQuality* input_figures = nullptr);
// Adds quality (from repair_quality_json) to the report, with the figures of
// the meshes written beside it: min_angle_deg, max_aspect_ratio,
// output_triangles, p99_aspect_ratio, new_min_angle_below_5.
void add_quality_json(nlohmann::json& untimed, nlohmann::json quality);

// `untimed` with timings_s added: read, the detection stages (bvh, broad,
// self, narrow, curves, depth, detect), repair_gather, repair_embed,
// repair_constraints, repair_improve, repair_quality, repair, resolve, write, total.
nlohmann::json with_timings(nlohmann::json untimed, const parallel::DetectResult& det,
                            const parallel::RepairResult& rep, const RepairStageSeconds& io_seconds);

// The "resolve" object of the report (`--resolve priority|split`): mode,
// priority_order, domain_volume, tow_volume_before / tow_volume_after (sums
// over the tows), volume_fraction_before / _after (those over the domain
// box's volume; null when the box is empty or flat), failed_tows,
// nested_pairs, max_vertex_displacement, tows[...] (per tow: tow, name, rank,
// status, message, winners, volume_before, volume_after, volume_given_up,
// borrowed_triangles, removed_triangles, max_displacement, resolved: 1 when
// its output is the resolved mesh) and pairs[...] (per constrained or nested
// pair, in pair order: a, b, nested, winner, loser, interface_vertex_pairs
// and unmapped_vertices of its tie interface (0 when the loser took none of
// the winner's surface, e.g. where the pair's overlap lies inside a third tow
// that outranks both), volume_given_up (ResolvedInterface::given_up: the
// pair's overlap volume where no third tow shares it), overlap_volume (of
// the pair alone: ResolveStageResult::pair_overlap, null where that failed)
// and overlap_status, both only with --pair-volumes; with split also an
// object split (status, fraction, halvings, halved_vertices, free_vertices, fixed_vertices,
// frozen_vertices, volume_returned, max_displacement, shares_vertices_with [[a, b], ...])).
// split: the split stage's result
// (its base moved into res), or null for priority; with it the object also
// holds split_rounds, split_violations, split_fallback_pairs,
// split_shared_pairs. constraints: the repair's (the nested pairs are res's).
nlohmann::json resolve_json(const Rve& input, const std::vector<PairConstraints>& constraints,
                            const parallel::ResolveStageResult& res, const std::string& mode,
                            const std::vector<std::string>& priority_order,
                            const parallel::SplitStageResult* split = nullptr);

// A short human summary.
std::string repair_table(const Rve& input, const parallel::DetectResult& det,
                         const parallel::RepairResult& rep);

}  // namespace rve::cli
