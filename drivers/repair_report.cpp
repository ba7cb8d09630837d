#include "drivers/repair_report.h"

#include "drivers/cli_common.h"
#include "drivers/detect_report.h"
#include "drivers/quality_report.h"

#include <tbb/parallel_for.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace rve::cli {

namespace {

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json improvement_json(const parallel::ImproveStageReport& r) {
  return {{"curve_points_merged", r.curve_points_merged},
          {"collapses", r.collapses},
          {"flips", r.flips},
          {"smoothed_vertices", r.smoothed_vertices},
          {"steiner_vertices", r.steiner_vertices},
          {"rounds", r.rounds},
          {"violations_found", r.violations},
          {"pre_existing_contacts", r.pre_existing_contacts},
          {"frozen_vertices", r.frozen_vertices},
          {"reverted_tows", r.reverted_tows},
          {"outward_barred_tows", r.outward_barred_tows},
          {"improved_tows", r.improved_tows},
          {"max_vertex_displacement", r.max_displacement},
          {"max_relative_volume_change", r.max_relative_volume_change},
          {"curve_deviation", r.curve_deviation}};
}

nlohmann::json repair_quality_json(const Rve& input, const std::vector<OutputView>& views, double max_aspect,
                                   InputQuality* input_figures) {
  using nlohmann::json;
  const size_t nt = views.size();
  std::vector<const Tow*> out(nt);
  std::vector<const std::vector<int32_t>*> parent(nt), source(nt);
  std::vector<std::vector<char>> ring(nt);
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    const OutputView& r = views[t];
    out[t] = r.mesh;
    parent[t] = r.parent_triangle;
    source[t] = r.source_tow;
    // The ring: output triangles at a new (curve) vertex.
    const std::vector<int32_t>& sv = *r.source_vertex;
    const size_t input_nv = input.tows[t].vertices.size();
    std::vector<char> is_new(r.mesh->vertices.size(), 0);
    for (size_t v = 0; v < is_new.size(); ++v) is_new[v] = sv.empty() ? v >= input_nv : sv[v] < 0;
    ring[t].resize(r.mesh->triangles.size());
    for (size_t f = 0; f < ring[t].size(); ++f) {
      const Tri& tri = r.mesh->triangles[f];
      ring[t][f] = is_new[tri[0]] || is_new[tri[1]] || is_new[tri[2]];
    }
  });
  const RepairQuality q = input_figures
                              ? repair_quality(input.tows, std::move(*input_figures), out, parent, ring, max_aspect, source)
                              : repair_quality(input.tows, out, parent, ring, max_aspect, source);
  json j = {{"input", quality_json(q.input)},
            {"output", quality_json(q.output)},
            {"output_ring", quality_json(q.output_ring)},
            {"new_min_angle_below_5", q.new_min_angle_below_5},
            {"max_aspect", max_aspect},
            {"triangles_above_max_aspect", q.triangles_above_max_aspect}};
  return j;
}

void add_quality_json(nlohmann::json& j, nlohmann::json quality) {
  const nlohmann::json& o = quality["output"];
  j["min_angle_deg"] = o["min_angle_deg"];
  j["max_aspect_ratio"] = o["max_aspect_ratio"];
  j["output_triangles"] = o["triangles"];
  j["p99_aspect_ratio"] = o["p99_aspect_ratio"];
  j["new_min_angle_below_5"] = quality["new_min_angle_below_5"];
  j["quality"] = std::move(quality);
}

nlohmann::json repair_json_untimed(const Rve& input, const parallel::DetectResult& det,
                                   const parallel::RepairResult& rep, const QualityReportOptions& qopt) {
  using nlohmann::json;
  json j = detect_json(input, det, 0.0);
  j.erase("timings_s");
  json tows = json::array();
  int64_t crossing = 0;
  for (size_t t = 0; t < rep.tows.size(); ++t) {
    const parallel::TowRepair& r = rep.tows[t];
    crossing += r.crossing_vertices;
    tows.push_back({{"tow", t},
                    {"name", input.tows[t].name},
                    {"status", parallel::tow_repair_status_name(r.status)},
                    {"message", r.message},
                    {"points", r.points},
                    {"segments", r.segments},
                    {"vertices", r.mesh.vertices.size()},
                    {"triangles", r.mesh.triangles.size()},
                    {"inserted_vertices", r.inserted_vertices},
                    {"crossing_vertices", r.crossing_vertices},
                    {"retriangulated_triangles", r.retriangulated_triangles},
                    {"min_angle_deg", finite_or_null(r.min_angle_deg)},
                    {"max_aspect_ratio", finite_or_null(r.max_aspect_ratio)}});
  }
  json skipped = json::array();
  for (const parallel::SkippedRepairPair& s : rep.skipped_pairs) {
    const PairCurves& p = det.pairs[s.pair];
    skipped.push_back({{"a", p.tow_a}, {"b", p.tow_b}, {"reason", s.reason}});
  }
  int64_t vertex_pairs = 0, unshared = 0;
  for (const PairConstraints& c : rep.constraints) {
    vertex_pairs += static_cast<int64_t>(c.vertex_pairs.size());
    unshared += c.unshared_a + c.unshared_b;
  }
  j["inserted_vertices"] = rep.inserted_vertices();
  j["crossing_vertices"] = crossing;
  j["retriangulated_triangles"] = rep.retriangulated_triangles();
  j["constraint_pairs"] = rep.constraints.size();
  j["constraint_vertex_pairs"] = vertex_pairs;
  j["unshared_chain_vertices"] = unshared;
  j["failed_tows"] = rep.failed_tows();
  j["quality_mode"] = qopt.mode;
  if (qopt.mode != "none") {
    j["improvement"] = improvement_json(rep.improvement);
    j["improvement"]["volume_budget"] = qopt.volume_budget;
  }
  j["tows_repair"] = tows;
  j["skipped_repair_pairs"] = skipped;
  return j;
}

nlohmann::json with_timings(nlohmann::json j, const parallel::DetectResult& det,
                            const parallel::RepairResult& rep, const RepairStageSeconds& io) {
  const auto& d = det.timings;
  const auto& r = rep.timings;
  j["timings_s"] = {{"read", io.read},
                    {"validate", io.validate},
                    {"bvh", d.bvh},
                    {"broad", d.broad},
                    {"self", d.self},
                    {"narrow", d.narrow},
                    {"curves", d.curves},
                    {"depth", d.depth},
                    {"detect", d.total},
                    {"repair_gather", r.gather},
                    {"repair_embed", r.embed},
                    {"repair_constraints", r.constraints},
                    {"repair_improve", r.improve},
                    {"repair_improve_mesh", rep.improvement.improve_seconds},
                    {"repair_improve_check", rep.improvement.check_seconds},
                    {"repair_quality", r.quality},
                    {"repair", r.total},
                    {"resolve", io.resolve},
                    {"resolve_verify", io.verify},
                    {"report", io.report},
                    {"write", io.write},
                    {"total", io.read + io.validate + d.total + r.total + io.resolve + io.report + io.write}};
  return j;
}

nlohmann::json resolve_json(const Rve& input, const std::vector<PairConstraints>& constraints,
                            const parallel::ResolveStageResult& res, const std::string& mode,
                            const std::vector<std::string>& priority_order,
                            const parallel::SplitStageResult* split) {
  using nlohmann::json;
  json tows = json::array();
  double before = 0, after = 0, max_move = 0;
  for (size_t t = 0; t < res.tows.size(); ++t) {
    const PriorityResult& p = res.tows[t];
    before += res.volume_before[t];
    after += res.volume_after[t];
    const double move = split ? split->max_displacement[t] : 0.0;
    max_move = std::max(max_move, move);
    tows.push_back({{"tow", t},
                    {"name", t < input.tows.size() ? input.tows[t].name : std::string()},
                    {"rank", res.rank[t]},
                    {"status", resolve_status_name(p.status)},
                    {"message", p.message},
                    {"winners", p.winners},
                    {"resolved", res.changed[t] != 0},  // (the mesh changed: kept for scripts; see "changed")
                    {"changed", res.changed[t] != 0},
                    {"volume_before", finite_or_null(res.volume_before[t])},
                    {"volume_after", finite_or_null(res.volume_after[t])},
                    {"volume_given_up", finite_or_null(res.volume_before[t] - res.volume_after[t])},
                    {"borrowed_triangles", p.borrowed_triangles},
                    {"removed_triangles", p.removed_triangles},
                    {"max_displacement", finite_or_null(move)}});
  }
  // One entry per constrained or nested pair; the tie interface where the
  // loser took the winner's surface.
  const std::vector<const PairConstraints*> list = parallel::pair_list(constraints, res);
  auto key_of = [](int32_t x, int32_t y) { return std::pair(std::min(x, y), std::max(x, y)); };
  json pairs = json::array();
  size_t next_interface = 0;  // both lists are sorted by (a, b)
  int64_t fallback = 0, shared = 0;
  for (size_t k = 0; k < list.size(); ++k) {
    const int32_t a = list[k]->tow_a, b = list[k]->tow_b;
    const bool b_wins = std::pair(res.rank[b], b) < std::pair(res.rank[a], a);
    const parallel::ResolvedInterface* ri = nullptr;
    size_t at = 0;
    while (next_interface < res.interfaces.size()) {
      const parallel::ResolvedInterface& x = res.interfaces[next_interface];
      const auto key = key_of(x.winner, x.loser);
      if (key > std::pair(a, b)) break;
      if (key == std::pair(a, b)) ri = &x, at = next_interface;
      ++next_interface;
    }
    json jp = {{"a", a},
               {"b", b},
               {"nested", list[k]->num_curves() == 0},
               {"winner", b_wins ? b : a},
               {"loser", b_wins ? a : b},
               {"interface_vertex_pairs", ri ? ri->vertex_pairs.size() : 0},
               {"unmapped_vertices", ri ? ri->unmapped : 0},
               {"interface_triangle_pairs", ri ? ri->triangle_pairs.size() : 0},
               {"unmapped_triangles", ri ? ri->unmapped_triangles : 0},
               {"volume_given_up", ri ? finite_or_null(ri->given_up) : json(0.0)}};
    if (k < res.pair_overlap.size()) {
      jp["overlap_volume"] = finite_or_null(res.pair_overlap[k]);
      jp["overlap_status"] = resolve_status_name(res.pair_status[k]);
    }
    if (split && ri) {
      const parallel::SplitPair& sp = split->pairs[at];
      json with = json::array();
      for (int32_t j : sp.shares_vertices_with) {
        const parallel::ResolvedInterface& o = res.interfaces[j];
        with.push_back({std::min(o.winner, o.loser), std::max(o.winner, o.loser)});
      }
      fallback += sp.status == parallel::SplitPairStatus::kPriorityFallback;
      shared += !sp.shares_vertices_with.empty();
      jp["split"] = {{"status", parallel::split_pair_status_name(sp.status)},
                     {"fraction", sp.fraction},
                     {"halvings", sp.halvings},
                     {"halved_vertices", sp.halved_vertices},
                     {"free_vertices", sp.free_vertices},
                     {"fixed_vertices", sp.fixed_vertices},
                     {"frozen_vertices", sp.frozen_vertices},
                     {"volume_returned", finite_or_null(sp.volume_returned)},
                     {"max_displacement", finite_or_null(sp.max_displacement)},
                     {"shares_vertices_with", with}};
    }
    pairs.push_back(std::move(jp));
  }
  const Box3& d = input.domain;
  const double dv = d.empty() ? 0.0 : (d.max - d.min).prod();
  auto fraction = [&](double v) { return dv > 0 ? finite_or_null(v / dv) : json(nullptr); };
  json j = {{"mode", mode},
            {"priority_order", priority_order},
            {"domain_volume", finite_or_null(dv)},
            {"tow_volume_before", finite_or_null(before)},
            {"tow_volume_after", finite_or_null(after)},
            {"volume_fraction_before", fraction(before)},
            {"volume_fraction_after", fraction(after)},
            {"failed_tows", res.failed},
            {"nested_pairs", res.nested.size()},
            {"max_vertex_displacement", finite_or_null(max_move)},
            {"tows", tows},
            {"pairs", pairs}};
  if (split) {
    j["split_rounds"] = split->rounds;
    j["split_violations"] = split->violations;
    j["split_fallback_pairs"] = fallback;
    j["split_shared_pairs"] = shared;
  }
  return j;
}

std::string repair_table(const Rve& input, const parallel::DetectResult& det,
                         const parallel::RepairResult& rep) {
  std::string s;
  int64_t repaired = 0;
  for (size_t t = 0; t < rep.tows.size(); ++t) {
    const parallel::TowRepair& r = rep.tows[t];
    if (r.status == parallel::TowRepairStatus::kRepaired) ++repaired;
    if (r.status == parallel::TowRepairStatus::kFailed || r.status == parallel::TowRepairStatus::kRefused) {
      s += fmt::format("tow {} '{}': {}: {}\n", t, input.tows[t].name,
                       parallel::tow_repair_status_name(r.status), r.message);
    }
  }
  for (const parallel::SkippedRepairPair& p : rep.skipped_pairs) {
    s += fmt::format("pair {} {}: skipped: {}\n", det.pairs[p.pair].tow_a, det.pairs[p.pair].tow_b, p.reason);
  }
  s += fmt::format(
      "{} tows ({} repaired, {} failed), {} intersecting pairs, {} constrained; {} vertices inserted, "
      "{} triangles re-triangulated; repaired meshes: min angle {} deg, max aspect ratio {}\n",
      input.tows.size(), repaired, rep.failed_tows(), det.intersecting_pairs(), rep.constraints.size(),
      rep.inserted_vertices(), rep.retriangulated_triangles(), fmt_num(rep.min_angle_deg()),
      fmt_num(rep.max_aspect_ratio()));
  const parallel::ImproveStageReport& im = rep.improvement;
  if (im.rounds > 0) {
    s += fmt::format(
        "quality: {} curve points merged (curve moved <= {}), {} snaps, {} Steiner points, {} flips, {} vertices smoothed in {} tows; largest vertex "
        "move {}, volume change {} (relative); {} reverted tows\n",
        im.curve_points_merged, fmt_num(im.curve_deviation), im.collapses, im.steiner_vertices, im.flips,
        im.smoothed_vertices, im.improved_tows, fmt_num(im.max_displacement),
        fmt_num(im.max_relative_volume_change), im.reverted_tows);
  }
  return s;
}

}  // namespace rve::cli
