// rverepair check INPUT... [--json FILE] [--self-intersections] [--fix -o OUT.h5]
#include "drivers/commands.h"
#include "drivers/input_check.h"

#include "core/error.h"
#include "core/mesh_fix.h"
#include "core/quality.h"
#include "core/validate.h"
#include "io/h5_store.h"
#include "io/read_inputs.h"
#include "parallel/detect.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <cstdio>

namespace rve::cli {

namespace {

struct CheckArgs {
  std::vector<std::string> inputs;
  std::string json;
  std::string output;
  bool split_shells = false, split_groups = false;
  bool self = false;
  bool fix = false;
};

nlohmann::json quality_json(const QualitySummary& q) {
  return {{"min_angle_deg", q.min_angle.min},
          {"max_angle_deg", q.max_angle.max},
          {"max_aspect_ratio", q.aspect.max},
          {"p99_aspect_ratio", q.aspect.p99},
          {"p50_aspect_ratio", q.aspect.p50},
          {"aspect_above_5_10_100", q.aspect_above},
          {"min_angle_below_5_10", q.min_angle_below},
          {"aspect_histogram", q.aspect.histogram},
          {"aspect_bin_edges", std::vector<double>(kAspectBinEdges.begin(), kAspectBinEdges.end() - 1)}};
}

nlohmann::json tow_json(const TowValidation& v, const QualitySummary& q) {
  return {{"name", v.name},
          {"vertices", v.vertices},
          {"triangles", v.triangles},
          {"usable", v.usable},
          {"reasons", v.reasons},
          {"closed", v.closed},
          {"manifold", v.manifold},
          {"consistently_oriented", v.consistently_oriented},
          {"outward", v.outward},
          {"shells", v.shells},
          {"boundary_edges", v.boundary_edges},
          {"nonmanifold_edges", v.nonmanifold_edges},
          {"nonmanifold_vertices", v.nonmanifold_vertices},
          {"inconsistent_edges", v.inconsistent_edges},
          {"inward_shells", v.inward_shells},
          {"cavity_shells", v.cavity_shells},
          {"nested_shells", v.nested_shells},
          {"flat_shells", v.flat_shells},
          {"zero_area_triangles", v.zero_area_triangles},
          {"duplicate_triangles", v.duplicate_triangles},
          {"unreferenced_vertices", v.unreferenced_vertices},
          {"invalid_index_triangles", v.invalid_index_triangles},
          {"nonfinite_vertices", v.nonfinite_vertices},
          {"beyond_float_vertices", v.beyond_float_vertices},
          {"bbox_min", {v.bounds.min.x(), v.bounds.min.y(), v.bounds.min.z()}},
          {"bbox_max", {v.bounds.max.x(), v.bounds.max.y(), v.bounds.max.z()}},
          {"area", v.area},
          {"volume", v.volume},
          {"quality", quality_json(q)}};
}

nlohmann::json fix_json(const FixReport& f) {
  return {{"triangles_flipped", f.triangles_flipped},
          {"patches_flipped_outward", f.patches_flipped_outward},
          {"cavities_kept", f.cavities_kept},
          {"conflicting_edges", f.conflicting_edges},
          {"duplicate_triangles_removed", f.duplicate_triangles_removed},
          {"unreferenced_vertices_removed", f.unreferenced_vertices_removed}};
}

int run_check(const CheckArgs& a, const GlobalOptions& g) {
  if (a.fix && a.output.empty()) {
    throw CLI::ValidationError("--fix", "needs -o OUT.h5: inputs are never modified");
  }
  if (!a.fix && !a.output.empty()) {  // (until 0.4.14 it ran, wrote nothing and exited 0)
    throw CLI::ValidationError("-o", "is where --fix writes the fixed RVE: give --fix too");
  }
  refuse_clashing_outputs({{"--json", a.json},
                           {"-o", a.fix ? a.output : ""},
                           {"the .xmf beside -o", a.fix ? io::xdmf_path_for(a.output) : ""}});
  refuse_unwritable_outputs({{"--json", a.json}, {"-o", a.fix ? a.output : ""}}, a.inputs);
  ThreadLimit threads(g.threads);
  io::InputOptions in;
  in.mesh.split_shells = a.split_shells;
  in.mesh.split_groups = a.split_groups;
  Rve rve = io::read_inputs(a.inputs, in);
  const size_t n = rve.tows.size();

  std::vector<FixReport> fixes(n);
  if (a.fix) {
    tbb::parallel_for(size_t(0), n, [&](size_t i) { fixes[i] = fix_mesh(rve.tows[i]); });
  }
  std::vector<TowValidation> val(n);
  std::vector<QualitySummary> qual(n);
  tbb::parallel_for(size_t(0), n, [&](size_t i) {
    val[i] = validate_tow(rve.tows[i]);
    if (!broken_data(val[i])) qual[i] = tow_quality(rve.tows[i]);
  });
  std::vector<parallel::SelfIntersection> self;
  if (a.self) self = parallel::find_self_intersections(rve.tows);

  int64_t unusable = 0;
  nlohmann::json tows = nlohmann::json::array();
  for (size_t i = 0; i < n; ++i) {
    unusable += !val[i].usable;
    nlohmann::json t = tow_json(val[i], qual[i]);
    t["index"] = i;
    if (a.fix) t["fixed"] = fix_json(fixes[i]);
    tows.push_back(std::move(t));
  }
  nlohmann::json selfj = nlohmann::json::array();
  for (const auto& s : self) {
    nlohmann::json ex = nlohmann::json::array();
    for (auto [x, y] : s.examples) ex.push_back({x, y});
    selfj.push_back({{"tow", s.tow}, {"name", rve.tows[s.tow].name}, {"triangle_pairs", s.triangle_pairs}, {"examples", ex}});
  }
  // Copies (drivers/input_check.h): usable tows with an earlier one's triangles.
  std::vector<char> usable(n);
  for (size_t i = 0; i < n; ++i) usable[i] = val[i].usable;
  const std::vector<std::array<size_t, 2>> copies = find_copies(rve.tows, usable);
  nlohmann::json copyj = nlohmann::json::array();
  for (const auto& [i, j] : copies) copyj.push_back(report_copy(rve.tows, i, j, "", true));
  const bool ok = unusable == 0 && self.empty() && copies.empty();
  std::vector<std::string> protect = io::expand_inputs(a.inputs);
  if (!a.json.empty()) {
    write_json(a.json, {{"tows", tows}, {"usable", ok}, {"unusable_tows", unusable},
                        {"self_intersections_checked", a.self}, {"self_intersections", selfj},
                        {"copied_tows", copies.size()}, {"copies", copyj}}, protect);
  }
  if (a.fix) as_output([&] { io::write_rve_hdf5(a.output, rve, {}, protect); });

  if (g.verbosity != Verbosity::kQuiet) {
    std::string s = fmt::format("{:>4} {:<20} {:>9} {:>6} {:>6} {:>6} {:>7} {:>6} {:>5} {:>11} {:>11} {:>8} {:>8}\n",
                                "tow", "name", "triangles", "closed", "manif", "orient", "outward", "shells",
                                "zero", "area", "volume", "min_ang", "max_asp");
    for (size_t i = 0; i < n; ++i) {
      const TowValidation& v = val[i];
      s += fmt::format("{:>4} {:<20} {:>9} {:>6} {:>6} {:>6} {:>7} {:>6} {:>5} {:>11.5g} {:>11.5g} {:>8.3g} {:>8.3g}\n", i,
                       v.name.substr(0, 20), v.triangles, v.closed ? "yes" : "NO", v.manifold ? "yes" : "NO",
                       v.consistently_oriented ? "yes" : "NO", v.outward ? "yes" : "NO", v.shells,
                       v.zero_area_triangles, v.area, v.volume, qual[i].min_angle.min, qual[i].aspect.max);
      for (const std::string& r : v.reasons) s += fmt::format("       {}\n", r);
      if (a.fix && fixes[i].changed()) {
        s += fmt::format("       fixed: {} triangles flipped, {} duplicates removed, {} unreferenced vertices removed\n",
                         fixes[i].triangles_flipped, fixes[i].duplicate_triangles_removed,
                         fixes[i].unreferenced_vertices_removed);
      }
    }
    for (const auto& si : self) {
      s += fmt::format("tow {} '{}' intersects itself: {} triangle pairs, e.g. triangles {} and {}\n", si.tow,
                       rve.tows[si.tow].name, si.triangle_pairs, si.examples[0].first, si.examples[0].second);
    }
    s += fmt::format("{} tows, {} usable{}{}\n", n, n - unusable,
                     a.self ? fmt::format(", {} self-intersecting", self.size()) : std::string(),
                     copies.empty() ? std::string() : fmt::format(", {} copying another", copies.size()));
    std::fputs(s.c_str(), stdout);
  }
  return ok ? kExitOk : kExitFindings;
}

}  // namespace

Command register_check(CLI::App& app, const GlobalOptions& g) {
  auto args = std::make_shared<CheckArgs>();
  CLI::App* sub = app.add_subcommand("check", "Validate tow meshes (closed, manifold, oriented, ...) and report quality");
  sub->add_option("inputs", args->inputs, "Mesh files (.stl .obj .ply .off .vtk .vtp .vtu), folders of them, VTK multiblock (.vtm) and parallel (.pvtp .pvtu) files, or RVEs (.h5)")->required();
  sub->add_option("--json", args->json, "Write the report as JSON to FILE");
  sub->add_flag("--self-intersections", args->self, "Also look for self-intersecting tows");
  sub->add_flag("--fix", args->fix, "Fix orientation, duplicate triangles and unreferenced vertices (needs -o)");
  sub->add_option("-o,--output", args->output, "Where --fix writes the fixed RVE (.h5)")->check(xdmf_named_file());
  sub->add_flag("--split-shells", args->split_shells, "Each shell of a mesh file is a tow");
  sub->add_flag("--split-groups", args->split_groups, "Each OBJ group / STL solid is a tow");
  return [args, &g] { return run_check(*args, g); };
}

}  // namespace rve::cli
