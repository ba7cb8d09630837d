// rverepair generate [--preset default | --weave KIND] [--triangles N] [geometry options]
//                    -o OUT.h5 [--export-dir DIR --export-format obj|ply|stl|off] [--json FILE]
#include "drivers/commands.h"

#include "core/error.h"
#include "core/generator.h"
#include "io/h5_store.h"
#include "io/mesh_formats.h"
#include "parallel/generate.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

namespace rve::cli {

namespace {

struct GenerateArgs {
  std::string preset, weave, output, export_dir, export_format = "ply", json, section;
  double triangles = 0;  // (a double: "5e6" and "1e12" are read as numbers)
  WeaveParams p;  // holds the values of the geometry options; only those given are applied
  std::vector<std::pair<CLI::Option*, std::function<void(WeaveParams&)>>> overrides;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int run_generate(GenerateArgs& a, const GlobalOptions& g) {
  // (-o and its .xmf are written before the export folder is made, the report after.)
  const std::vector<std::pair<std::string, std::string>> outputs = {
      {"-o", a.output}, {"the .xmf beside -o", io::xdmf_path_for(a.output)}, {"--json", a.json}};
  refuse_clashing_outputs(outputs);
  refuse_unwritable_outputs(outputs, {}, a.export_dir, {a.export_dir}, 2);
  ThreadLimit threads(g.threads);
  if (!a.preset.empty() && a.preset != "default") {
    throw CLI::ValidationError("--preset", "unknown preset '" + a.preset + "' (default)");
  }
  if (!a.preset.empty() && !a.weave.empty()) {
    throw CLI::ValidationError("--preset", "give --preset or --weave, not both");
  }
  std::optional<io::MeshFormat> format;
  if (!a.export_dir.empty()) {
    format = io::format_from_extension("x." + a.export_format);
    if (!format) throw CLI::ValidationError("--export-format", "must be obj, ply, stl or off");
  }
  WeaveParams p;
  try {
    p = a.weave.empty() ? default_rve_params() : preset_params(parse_weave(a.weave));
  } catch (const Error& e) {
    throw CLI::ValidationError("--weave", e.message());
  }
  for (auto& [opt, apply] : a.overrides) {
    if (opt->count() > 0) apply(p);
  }
  // (Rounded; beyond 4e18 it is beyond reach anyway, and stays in range.)
  const int64_t target = a.triangles > 0 ? std::llround(std::min(a.triangles, 4e18)) : 0;
  int64_t expected = 0, tows = 0;
  try {
    check_params(p);
    if (target > 0) p = scale_to_triangles(p, target);
    expected = triangle_count(p);
    tows = tow_count(p);
  } catch (const Error& e) {
    throw CLI::ValidationError("generate", e.message());
  }
  // The scaling stops at 1000 tows and 64 points per section: a target far
  // beyond that used to run for minutes and write a smaller RVE than asked.
  if (target > 0 && expected < target / 2) {
    throw CLI::ValidationError(
        "--triangles", fmt::format("{} is beyond what the generator makes of this weave: at most about {} triangles "
                                   "({} tows, {} points per section)",
                                   a.triangles < 1e15 ? std::to_string(target) : fmt::format("{:g}", a.triangles),
                                   expected, tow_count(p), p.points_per_section));
  }
  // With the 8 neighbouring cells' copies, 9 times the tows and triangles
  // (the counts above are the cell's).
  const int64_t copies = p.periodic_copies == 1 ? 9 : 1;
  warn_if_short_of_memory(kGenerateBytesPerTriangle * static_cast<uint64_t>(expected * copies),
                          fmt::format("generating {} triangles", expected * copies));
  {
    // (The estimates are within 7 %: 0.9 of them are lower bounds. A rerun
    // into the export folder replaces its files one by one.)
    std::vector<RoomNeed> needs = {{"-o", a.output, estimated_rve_bytes(expected * copies, tows * copies) * 9 / 10}};
    if (!a.export_dir.empty()) {
      RoomNeed e{"--export-dir", a.export_dir,
                 estimated_export_bytes(expected * copies, tows * copies, a.export_format) * 9 / 10, true};
      std::error_code ec;
      for (const auto& f : std::filesystem::directory_iterator(a.export_dir, ec)) {
        // (the files named as the generator names its tows: warp_<i>,
        // weft_<i>, binder_<i>, with @<i>,<j> for the copies)
        const std::string stem = f.path().stem().string();
        const bool ours = stem.rfind("warp_", 0) == 0 || stem.rfind("weft_", 0) == 0 || stem.rfind("binder_", 0) == 0;
        if (ours && f.path().extension() == "." + a.export_format) e.replaced.push_back(f.path().string());
      }
      e.largest = e.bytes / static_cast<uint64_t>(std::max<int64_t>(tows * copies, 1));
      needs.push_back(std::move(e));
    }
    refuse_if_no_room(needs);
  }

  const auto t0 = std::chrono::steady_clock::now();
  Rve rve = parallel::generate_rve(p);
  const double gen_s = seconds_since(t0);
  spdlog::info("generated {} tows, {} triangles in {:.3f} s ({} threads)", rve.tows.size(), rve.num_triangles(), gen_s,
               threads.threads());

  const auto t1 = std::chrono::steady_clock::now();
  as_output([&] { io::write_rve_hdf5(a.output, rve); });
  const double h5_s = seconds_since(t1);

  double export_s = 0;
  if (format) {
    const auto t2 = std::chrono::steady_clock::now();
    as_output([&] {
      namespace fs = std::filesystem;
      std::error_code ec;
      fs::create_directories(a.export_dir, ec);
      if (ec) throw Error("cannot create the export folder: " + ec.message(), {.file = a.export_dir});
      const std::string ext = a.export_format;
      const std::vector<std::string> protect = {a.output};
      // Files are independent: write them in parallel, report the first failure by tow.
      std::vector<std::optional<Error>> errors(rve.tows.size());
      tbb::parallel_for(size_t(0), rve.tows.size(), [&](size_t i) {
        try {
          const Tow& t = rve.tows[i];
          io::write_mesh_file((fs::path(a.export_dir) / (t.name + "." + ext)).string(), t, *format, protect);
        } catch (const Error& e) {
          errors[i] = e;
        }
      });
      for (const auto& e : errors) {
        if (e) throw *e;
      }
    });
    export_s = seconds_since(t2);
  }

  if (!a.json.empty()) {
    nlohmann::json ordered = nlohmann::json::array();
    for (const auto& [k, v] : rve.provenance.parameters) ordered.push_back({k, v});
    nlohmann::json tows = nlohmann::json::array();
    for (const Tow& t : rve.tows) {
      tows.push_back({{"name", t.name}, {"vertices", t.num_vertices()}, {"triangles", t.num_triangles()}});
    }
    const Box3& d = rve.domain;
    write_json(a.json,
               {{"output", a.output},
                {"tows", rve.tows.size()},
                {"triangles", rve.num_triangles()},
                {"vertices", rve.num_vertices()},
                {"domain_min", {d.min.x(), d.min.y(), d.min.z()}},
                {"domain_max", {d.max.x(), d.max.y(), d.max.z()}},
                {"parameters", ordered},
                {"threads", threads.threads()},
                {"seconds", {{"generate", gen_s}, {"write_hdf5", h5_s}, {"export", export_s}}},
                {"resources", resources_json(threads.threads())},
                {"tow_list", tows}},
               {a.output});
  }
  if (g.verbosity != Verbosity::kQuiet) {
    std::string s = fmt::format("{} weave: {} tows, {} triangles, {} vertices\n", weave_name(p.weave), rve.tows.size(),
                                rve.num_triangles(), rve.num_vertices());
    s +=
        fmt::format("domain [{:g}, {:g}] x [{:g}, {:g}] x [{:g}, {:g}] mm, periodic in x and y\n", rve.domain.min.x(),
                    rve.domain.max.x(), rve.domain.min.y(), rve.domain.max.y(), rve.domain.min.z(), rve.domain.max.z());
    s += fmt::format("generated in {:.3f} s ({:.3g} M triangles/s, {} threads); HDF5 written in {:.3f} s: {}\n", gen_s,
                     gen_s > 0 ? double(rve.num_triangles()) / gen_s / 1e6 : 0.0, threads.threads(), h5_s, a.output);
    if (format) {
      s += fmt::format("{} {} files written in {:.3f} s to {}\n", rve.tows.size(), a.export_format, export_s,
                       a.export_dir);
    }
    std::fputs(s.c_str(), stdout);
  }
  return kExitOk;
}

// Registers a geometry option whose value, when given, overrides the preset.
template <class T>
void add_override(CLI::App* sub, GenerateArgs& a, const std::string& flag, T WeaveParams::*field,
                  const std::string& help) {
  CLI::Option* opt = sub->add_option(flag, a.p.*field, help);
  a.overrides.emplace_back(opt, [&a, field](WeaveParams& p) { p.*field = a.p.*field; });
}

}  // namespace

Command register_generate(CLI::App& app, const GlobalOptions& g) {
  auto args = std::make_shared<GenerateArgs>();
  GenerateArgs& a = *args;
  CLI::App* sub = app.add_subcommand(
      "generate",
      "Generate a textile RVE (plain, twill, satin, 3D orthogonal, angle interlock) whose tows interpenetrate");
  sub->add_option("--preset", a.preset, "Built-in RVE: 'default' (3D orthogonal, ~1.1 M triangles; the default)");
  sub->add_option("--weave", a.weave, "Weave kind: plain, twill, satin, orthogonal, interlock (its preset)");
  sub->add_option("--triangles", a.triangles, "Scale resolution and yarn counts to about N triangles")
      ->check(positive_number());
  add_override(sub, a, "--warp", &WeaveParams::warp_count, "Warp yarns per layer (multiple of the repeat)");
  add_override(sub, a, "--weft", &WeaveParams::weft_count, "Weft yarns per layer (multiple of the repeat)");
  add_override(sub, a, "--layers", &WeaveParams::layers, "Warp layers of 3D weaves");
  add_override(sub, a, "--twill-over", &WeaveParams::twill_over, "Twill n/m: wefts the warp floats over");
  add_override(sub, a, "--twill-under", &WeaveParams::twill_under, "Twill n/m: wefts the warp passes under");
  add_override(sub, a, "--harness", &WeaveParams::satin_harness, "Satin: harness count n");
  add_override(sub, a, "--satin-step", &WeaveParams::satin_step, "Satin: step (0: automatic)");
  add_override(sub, a, "--spacing", &WeaveParams::spacing, "Yarn centre distance (mm)");
  add_override(sub, a, "--width", &WeaveParams::width, "Warp and weft width (mm)");
  add_override(sub, a, "--thickness", &WeaveParams::thickness, "Warp and weft thickness (mm)");
  add_override(sub, a, "--binder-width", &WeaveParams::binder_width, "Orthogonal binder width (mm)");
  add_override(sub, a, "--binder-thickness", &WeaveParams::binder_thickness, "Orthogonal binder thickness (mm)");
  add_override(sub, a, "--binder-radius", &WeaveParams::binder_radius, "Binder bend radius (mm; 0: its thickness)");
  add_override(sub, a, "--power", &WeaveParams::power, "Power-ellipse exponent in (0, 2]");
  add_override(sub, a, "--transition", &WeaveParams::transition, "Fraction of the spacing a crimp step takes");
  add_override(sub, a, "--overlap", &WeaveParams::overlap,
               "Interpenetration at crossovers, fraction of the thickness (0: touching, < 0: gap)");
  add_override(sub, a, "--jitter", &WeaveParams::jitter, "Random vertical shift of each crossover (mm)");
  add_override(sub, a, "--seed", &WeaveParams::seed, "Seed of the jitter");
  add_override(sub, a, "--points-per-section", &WeaveParams::points_per_section, "Points per cross-section");
  add_override(sub, a, "--sections-per-spacing", &WeaveParams::sections_per_spacing, "Sections per spacing");
  add_override(sub, a, "--end-extension", &WeaveParams::end_extension, "Warps and wefts run this far past the domain");
  add_override(sub, a, "--periodic-copies", &WeaveParams::periodic_copies,
               "1: add the 8 neighbouring cells' copies of every tow (3 x 3 block; names <tow>@i,j)");
  CLI::Option* section = sub->add_option("--section", a.section, "Cross-section: ellipse, lenticular, power")
                             ->check(CLI::IsMember({"ellipse", "lenticular", "power"}));
  a.overrides.emplace_back(section, [&a](WeaveParams& p) { p.section = parse_section(a.section); });
  sub->add_option("-o,--output", a.output, "Output RVE (.h5, with a ParaView .xmf beside it)")
      ->required()
      ->check(xdmf_named_file());
  sub->add_option("--export-dir", a.export_dir, "Also write one mesh file per tow into DIR");
  sub->add_option("--export-format", a.export_format, "Format of the per-tow files: obj, ply, stl, off, vtk, vtp, vtu (default ply)")
      ->check(CLI::IsMember({"obj", "ply", "stl", "off", "vtk", "vtp", "vtu"}));
  sub->add_option("--json", a.json, "Write a summary as JSON to FILE");
  return [args, &g] { return run_generate(*args, g); };
}

}  // namespace rve::cli
