// Repair on the raw TexGen sets (every invariant of tests/common/repair_checks.h
// on every output), the HDF5 format 2 round trip, and the `rverepair repair`
// command: JSON identical at -t 1 and -t 2 (timings aside), HDF5 and XDMF
// byte-identical, --export-dir files bit-exact, and the repaired file
// readable by `detect`.
//
// Here because it needs repair (rve_parallel) and the readers and writers
// (rve_io), which only tests/drivers links together.
#include "parallel/repair.h"

#include "core/error.h"
#include "core/quality.h"
#include "core/validate.h"

#include "io/h5_store.h"
#include "io/mesh_codecs.h"
#include "io_test_util.h"
#include "io/mesh_formats.h"
#include "io/read_inputs.h"
#include "io/repair_store.h"
#include "repair_checks.h"
#include "cli_run.h"
#include "test_common.h"
#include "texgen_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <vector>

namespace rve::parallel {
namespace {

namespace fs = std::filesystem;

std::vector<Tow> load_texgen(const std::string& folder) { return test::read_texgen(folder); }

// The constructed case of tests/parallel/repair_test.cpp: a cube crossed by
// three boxes, two of which cross each other on its top face.
std::vector<Tow> three_crossing() {
  return {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
          test::make_box(Vec3(0.21, 0.17, 0.8), Vec3(0.63, 0.58, 1.3), "b"),
          test::make_box(Vec3(0.41, 0.29, 0.85), Vec3(0.83, 0.71, 1.25), "c"),
          test::make_box(Vec3(-0.3, 0.4, 0.27), Vec3(0.35, 0.6, 0.52), "d"),
          test::make_cube(Vec3(5, 5, 5), 1.0, "far")};
}

// --- TexGen --------------------------------------------------------------------

class RepairTexGen : public ::testing::TestWithParam<std::string> {};

TEST_P(RepairTexGen, EveryOutputValid) {
  const std::vector<Tow> tows = load_texgen(GetParam());
  ASSERT_FALSE(tows.empty());
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
  const DetectResult det = detect(tows);
  const RepairResult rep = repair(tows, det);
  // The refined weave is TexGen's interference-corrected reference: no tow
  // crosses another, so every tow is untouched. The others cross.
  const bool reference = GetParam() == "plain_weave_2x2_texgen_refined";
  if (reference) {
    EXPECT_EQ(det.intersecting_pairs(), 0);
  } else {
    EXPECT_GT(det.intersecting_pairs(), 0);
  }
  for (size_t t = 0; t < tows.size(); ++t) {
    const TowRepair& tr = rep.tows[t];
    EXPECT_EQ(tr.status, reference ? TowRepairStatus::kUntouched : TowRepairStatus::kRepaired)
        << "tow " << t << ": " << tr.message;
    EXPECT_TRUE(test::repaired_tow_valid(tows[t], tr.mesh, tr.parent_triangle)) << "tow " << t;
  }
  EXPECT_EQ(static_cast<int64_t>(rep.constraints.size()), det.intersecting_pairs());
  for (size_t k = 0; k < rep.constraints.size(); ++k) {
    const PairCurves& pc = det.pairs[rep.constraint_pair[k]];
    EXPECT_TRUE(test::constraints_valid(pc, rep.tows[pc.tow_a].mesh, rep.tows[pc.tow_b].mesh,
                                        rep.constraints[k]))
        << "pair " << pc.tow_a << ", " << pc.tow_b;
  }
}

INSTANTIATE_TEST_SUITE_P(RawSets, RepairTexGen,
                         ::testing::Values("plain_weave_2x2", "plain_weave_2x2_texgen_refined",
                                           "twill_2_2_4x4"));

// --- HDF5 format 2 -------------------------------------------------------------

io::RepairedRve repaired_of(const std::vector<Tow>& tows, const RepairResult& rep) {
  io::RepairedRve r;
  r.rve.units = "mm";
  r.rve.provenance.inputs.push_back({"made/up.stl", std::string(64, 'a'), 12});
  for (size_t t = 0; t < tows.size(); ++t) {
    r.rve.tows.push_back(rep.tows[t].mesh);
    r.rve.domain.extend(tows[t].bounds());
    r.parent_triangle.push_back(rep.tows[t].parent_triangle);
    r.input_triangles.push_back(static_cast<int64_t>(tows[t].triangles.size()));
    r.repair_status.emplace_back(tow_repair_status_name(rep.tows[t].status));
  }
  r.constraints = rep.constraints;
  r.report_json = R"({"note": "a report \"quoted\" with\nnewlines"})";
  return r;
}

TEST(RepairStore, RoundTripFormat2) {
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  const RepairResult rep = repair(tows, det);
  ASSERT_EQ(rep.constraints.size(), 4u);
  const io::RepairedRve w = repaired_of(tows, rep);
  test::TempDir dir("repair_store");
  const std::string path = dir.file("out.h5");
  io::write_repaired_hdf5(path, w, det.pairs);
  ASSERT_TRUE(fs::exists(dir.file("out.xmf")));

  const io::RepairedRve r = io::read_repaired_hdf5(path);
  ASSERT_EQ(r.rve.tows.size(), w.rve.tows.size());
  for (size_t t = 0; t < w.rve.tows.size(); ++t) {
    EXPECT_TRUE(test::same_bits(w.rve.tows[t], r.rve.tows[t])) << "tow " << t;
    EXPECT_EQ(r.rve.tows[t].name, w.rve.tows[t].name);
  }
  EXPECT_EQ(r.parent_triangle, w.parent_triangle);
  EXPECT_EQ(r.input_triangles, w.input_triangles);
  EXPECT_EQ(r.repair_status, w.repair_status);
  EXPECT_EQ(r.report_json, w.report_json);
  ASSERT_EQ(r.constraints.size(), w.constraints.size());
  for (size_t k = 0; k < w.constraints.size(); ++k) {
    const PairConstraints &a = w.constraints[k], &b = r.constraints[k];
    EXPECT_EQ(a.tow_a, b.tow_a);
    EXPECT_EQ(a.tow_b, b.tow_b);
    EXPECT_EQ(a.vertex_pairs, b.vertex_pairs);
    EXPECT_EQ(a.chain_offsets_a, b.chain_offsets_a);
    EXPECT_EQ(a.chain_offsets_b, b.chain_offsets_b);
    EXPECT_EQ(a.chain_a, b.chain_a);
    EXPECT_EQ(a.chain_b, b.chain_b);
    EXPECT_EQ(a.chain_closed, b.chain_closed);
    EXPECT_EQ(a.unshared_a, b.unshared_a);
    EXPECT_EQ(a.unshared_b, b.unshared_b);
  }
  // /curves holds every curve point of every pair, curve after curve.
  const io::H5File f = io::H5File::open(path);
  const io::StoredCurves sc = io::read_curves_group(f);
  size_t points = 0, curves = 0;
  for (const PairCurves& pc : det.pairs) {
    curves += pc.curves.size();
    for (const Curve& c : pc.curves) points += c.points.size();
  }
  EXPECT_EQ(sc.curve_closed.size(), curves);
  EXPECT_EQ(sc.points.size(), points);

  // Format 2 files are RVE inputs too; the format 1 reader refuses them.
  const Rve any = io::read_rve_any_hdf5(path);
  ASSERT_EQ(any.tows.size(), w.rve.tows.size());
  EXPECT_TRUE(test::same_bits(w.rve.tows[0], any.tows[0]));
  const Rve in = io::read_inputs({path});
  EXPECT_EQ(in.tows.size(), w.rve.tows.size());
  EXPECT_THROW(io::read_rve_hdf5(path), Error);
}

TEST(RepairStore, RefusesInconsistentInput) {
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  const RepairResult rep = repair(tows, det);
  test::TempDir dir("repair_store_bad");
  io::RepairedRve w = repaired_of(tows, rep);
  w.parent_triangle[0][0] = static_cast<int32_t>(tows[0].triangles.size());  // out of range
  EXPECT_THROW(io::write_repaired_hdf5(dir.file("bad.h5"), w, det.pairs), Error);
  EXPECT_FALSE(fs::exists(dir.file("bad.h5")));
  w = repaired_of(tows, rep);
  w.constraints[0].chain_a.push_back(1 << 30);
  EXPECT_THROW(io::write_repaired_hdf5(dir.file("bad.h5"), w, det.pairs), Error);
  EXPECT_FALSE(fs::exists(dir.file("bad.h5")));
}

// --- CLI -------------------------------------------------------------------------

int run_cli(const std::string& args) {
  const std::string cmd = std::string(RVE_CLI) + " -q " + args + " > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

nlohmann::json read_json(const std::string& path) { return test::read_json_file(path); }

// Writes the constructed case as OBJ files tow_<i>.obj into `dir`.
void write_case(const test::TempDir& dir, const std::vector<Tow>& tows) {
  fs::create_directories(dir.file("in"));
  for (size_t t = 0; t < tows.size(); ++t) {
    io::write_mesh_file(dir.file("in/" + std::to_string(t) + "_" + tows[t].name + ".obj"), tows[t],
                        io::MeshFormat::kObj);
  }
}

void expect_same_at_1_and_2_threads(const std::string& input, int expected_rc) {
  test::TempDir dir("repair_cli_threads");
  for (int t : {1, 2}) {
    const std::string s = std::to_string(t);
    EXPECT_EQ(run_cli("repair " + input + " -o " + dir.file("o" + s + ".h5") + " --json " +
                      dir.file("r" + s + ".json") + " -t " + s),
              expected_rc);
  }
  nlohmann::json j1 = read_json(dir.file("r1.json")), j2 = read_json(dir.file("r2.json"));
  ASSERT_TRUE(j1.contains("timings_s"));
  for (const char* key : {"inserted_vertices", "retriangulated_triangles", "constraint_pairs",
                          "min_angle_deg", "max_aspect_ratio", "intersecting_pairs", "curves"}) {
    EXPECT_TRUE(j1.contains(key)) << key;
  }
  EXPECT_EQ(j1["resources"]["threads"], 1);
  EXPECT_EQ(j2["resources"]["threads"], 2);
  for (auto* j : {&j1, &j2}) j->erase("timings_s"), j->erase("resources");
  EXPECT_EQ(j1.dump(), j2.dump());
  const std::string h1 = test::read_bytes(dir.file("o1.h5")), h2 = test::read_bytes(dir.file("o2.h5"));
  EXPECT_FALSE(h1.empty());
  EXPECT_TRUE(h1 == h2) << "HDF5 files differ (" << h1.size() << " and " << h2.size() << " bytes)";
  // The .xmf files name their own .h5, so they differ only in that name.
  std::string x1 = test::read_bytes(dir.file("o1.xmf")), x2 = test::read_bytes(dir.file("o2.xmf"));
  for (size_t p; (p = x2.find("o2.h5")) != std::string::npos;) x2.replace(p, 5, "o1.h5");
  EXPECT_EQ(x1, x2);
}

TEST(RepairCli, ConstructedCaseSameAtOneAndTwoThreads) {
  test::TempDir dir("repair_cli_case");
  write_case(dir, three_crossing());
  expect_same_at_1_and_2_threads(dir.file("in"), 0);
}

TEST(RepairCli, TexGenSameAtOneAndTwoThreads) {
  // Exit code 0 once every tow repairs (3 while some embedding fails).
  expect_same_at_1_and_2_threads(test::data_path("texgen/plain_weave_2x2"), 0);
}

// --export-format vtk (legacy VTK, binary, double points), vtp and vtu (VTK
// XML, raw appended doubles) read back bit for bit, and an export folder of
// such files is an input like any other: the same detection as the HDF5 it
// came from.
class VtkExports : public ::testing::TestWithParam<const char*> {};

TEST_P(VtkExports, ReadBackAndAreInputs) {
  const std::string ext = GetParam();
  test::TempDir dir("repair_cli_" + ext);
  write_case(dir, three_crossing());
  const std::string out = dir.file("out.h5");
  ASSERT_EQ(run_cli("repair " + dir.file("in") + " -o " + out + " --export-dir " + dir.file("exp") +
                    " --export-format " + ext + " --resolve none"),
            0);
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  for (size_t t = 0; t < r.rve.tows.size(); ++t) {
    const std::vector<Tow> back = io::read_mesh_file(dir.file("exp/tow_" + std::to_string(t) + "." + ext));
    ASSERT_EQ(back.size(), 1u);
    EXPECT_TRUE(test::same_bits(r.rve.tows[t], back[0])) << "tow " << t;
  }
  ASSERT_EQ(run_cli("detect " + out + " --json " + dir.file("h.json")) % 3, 0);
  ASSERT_EQ(run_cli("detect " + dir.file("exp") + " --json " + dir.file("v.json")) % 3, 0);
  const nlohmann::json h = read_json(dir.file("h.json")), v = read_json(dir.file("v.json"));
  for (const char* k : {"tows", "triangles", "intersecting_pairs", "curves", "closed_curves"}) EXPECT_EQ(h[k], v[k]) << k;
  EXPECT_EQ(h["pairs"].size(), v["pairs"].size());
}

INSTANTIATE_TEST_SUITE_P(Formats, VtkExports, ::testing::Values("vtk", "vtp", "vtu"));

TEST(RepairCli, ReportExportsAndReadsBack) {
  test::TempDir dir("repair_cli_export");
  const std::vector<Tow> tows = three_crossing();
  write_case(dir, tows);
  const std::string out = dir.file("out.h5");
  ASSERT_EQ(run_cli("repair " + dir.file("in") + " -o " + out + " --json " + dir.file("r.json") +
                    " --export-dir " + dir.file("exp") + " --export-format ply --resolve none"),
            0);
  const nlohmann::json j = read_json(dir.file("r.json"));
  EXPECT_EQ(j["tows"], tows.size());
  EXPECT_EQ(j["intersecting_pairs"], 4);
  EXPECT_EQ(j["constraint_pairs"], 4);
  EXPECT_EQ(j["failed_tows"], 0);
  EXPECT_GT(j["inserted_vertices"].get<int64_t>(), 0);
  EXPECT_GT(j["retriangulated_triangles"].get<int64_t>(), 0);
  for (const char* stage : {"read", "detect", "repair_gather", "repair_embed", "repair_constraints", "write", "total"}) {
    EXPECT_TRUE(j["timings_s"].contains(stage)) << stage;
  }
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  ASSERT_EQ(r.rve.tows.size(), tows.size());
  // The stored report is the JSON report without timings.
  nlohmann::json stored = nlohmann::json::parse(r.report_json), full = j;
  EXPECT_GT(full["resources"]["peak_memory_bytes"].get<int64_t>(), 0);
  full.erase("timings_s");
  full.erase("resources");
  EXPECT_EQ(stored, full);
  for (size_t t = 0; t < tows.size(); ++t) {
    const std::vector<Tow> back = io::read_mesh_file(dir.file("exp/tow_" + std::to_string(t) + ".ply"));
    ASSERT_EQ(back.size(), 1u);
    EXPECT_TRUE(test::same_bits(r.rve.tows[t], back[0])) << "tow " << t;
  }
  // The repaired file is an input of detect. A pair's curves are now chains
  // of shared vertices and edges on both tows, along which the surfaces still
  // cross (conforming is not resolving the overlap): detection finds the same
  // closed curves along those edges, nothing else, with the length of the
  // repaired chains (the curves as coarsened by the quality stage, within its
  // reported deviation per point). (Pair (1,2) keeps short crossing pieces at
  // the two triple points, whose crossing vertices are computed separately on
  // each tow, see core/constraints.h: not asserted.)
  const int rc = run_cli("detect " + out + " --json " + dir.file("d.json"));
  EXPECT_TRUE(rc == 0 || rc == 3) << rc;
  const nlohmann::json d = read_json(dir.file("d.json"));
  EXPECT_EQ(d["tows"], tows.size());
  int with_cube = 0;
  for (const nlohmann::json& p : d["pairs"]) {
    if (p["a"] != 0) continue;
    ++with_cube;
    const nlohmann::json* before = nullptr;
    for (const nlohmann::json& q : j["pairs"]) {
      if (q["a"] == p["a"] && q["b"] == p["b"]) before = &q;
    }
    ASSERT_NE(before, nullptr) << p.dump();
    EXPECT_EQ(p["status"], "intersecting") << p.dump();
    EXPECT_EQ(p["curves"], (*before)["curves"]) << p.dump();
    EXPECT_EQ(p["closed_curves"], (*before)["closed_curves"]) << p.dump();
    EXPECT_NEAR(p["curve_length"].get<double>(), (*before)["curve_length"].get<double>(),
                1e-2 * (*before)["curve_length"].get<double>())
        << p.dump();
  }
  EXPECT_EQ(with_cube, 3);
  // A missing input is an input error; an output in a missing folder an output error.
  EXPECT_EQ(run_cli("repair " + dir.file("nothing.stl") + " -o " + dir.file("x.h5")), 2);
  EXPECT_EQ(run_cli("repair " + dir.file("in") + " -o " + dir.file("no/such/x.h5")), 4);
}

}  // namespace
}  // namespace rve::parallel

namespace rve::parallel {
namespace {

// The report's quality figures against core/quality.h on the meshes
// themselves: the input's and the output's counts, extremes, histograms
// (summed per-tow summaries), percentiles (ranks of the sorted union), the
// ring (output triangles at a new vertex), and the new slivers counted
// triangle by triangle through parent_triangle.
// With the default --resolve split the figures describe the resolved meshes
// written, whose triangles may come from another tow (source_tow): a new
// sliver is judged against the parent in that tow.
class QualityFigures : public ::testing::TestWithParam<const char*> {};

TEST_P(QualityFigures, MatchThePerTowMetrics) {
  const std::string resolve = GetParam();
  test::TempDir dir("repair_cli_quality_oracle_" + resolve);
  const std::string in = test::data_path("texgen/twill_2_2_4x4");
  const std::string out = dir.file("o.h5"), json = dir.file("o.json");
  const std::string flag = resolve == "default" ? "" : " --resolve " + resolve;
  ASSERT_EQ(run_cli("repair " + in + " -o " + out + " --json " + json + flag + " -q"), 0);
  const nlohmann::json report = read_json(json);
  const nlohmann::json q = report["quality"];
  const Rve input = io::read_inputs({in});
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  ASSERT_EQ(r.rve.tows.size(), input.tows.size());
  EXPECT_EQ(r.resolve_mode, resolve == "none" ? "" : "split");
  std::vector<QualityMetrics> inputs(input.tows.size());
  for (size_t t = 0; t < input.tows.size(); ++t) inputs[t].compute(input.tows[t]);
  int64_t borrowed = 0;
  struct Expect {
    int64_t triangles = 0;
    double min_angle = 180, max_aspect = 0;
    std::vector<int64_t> aspect_hist = std::vector<int64_t>(kNumBins, 0), angle_hist = std::vector<int64_t>(kNumBins, 0);
    std::vector<double> aspects;
    void add(QualityMetrics& m, const std::vector<int32_t>* subset) {
      std::vector<int32_t> all;
      if (!subset) {
        for (int32_t f = 0; f < m.size(); ++f) all.push_back(f);
        subset = &all;
      }
      if (subset->empty()) return;
      const QualitySummary s = m.summarize(*subset);
      triangles += s.triangles;
      min_angle = std::min(min_angle, s.min_angle.min);
      max_aspect = std::max(max_aspect, s.aspect.max);
      for (int b = 0; b < kNumBins; ++b) aspect_hist[b] += s.aspect.histogram[b], angle_hist[b] += s.min_angle.histogram[b];
      for (int32_t f : *subset) aspects.push_back(m.aspect(f));
    }
    void check(const nlohmann::json& j, const char* what) {
      SCOPED_TRACE(what);
      EXPECT_EQ(j["triangles"].get<int64_t>(), triangles);
      EXPECT_EQ(j["min_angle_deg"].get<double>(), min_angle);
      EXPECT_EQ(j["max_aspect_ratio"].get<double>(), max_aspect);
      EXPECT_EQ(j["aspect_histogram"].get<std::vector<int64_t>>(), aspect_hist);
      EXPECT_EQ(j["min_angle_histogram"].get<std::vector<int64_t>>(), angle_hist);
      std::sort(aspects.begin(), aspects.end());
      const auto n = static_cast<int64_t>(aspects.size());
      EXPECT_EQ(j["p50_aspect_ratio"].get<double>(), aspects[nearest_rank(n, 1, 2) - 1]);
      EXPECT_EQ(j["p99_aspect_ratio"].get<double>(), aspects[nearest_rank(n, 99, 100) - 1]);
      EXPECT_EQ(j["p999_aspect_ratio"].get<double>(), aspects[nearest_rank(n, 999, 1000) - 1]);
    }
  } e_in, e_out, e_ring;
  int64_t fresh = 0;
  for (size_t t = 0; t < input.tows.size(); ++t) {
    QualityMetrics mo;
    mo.compute(r.rve.tows[t]);
    e_in.add(inputs[t], nullptr);
    e_out.add(mo, nullptr);
    const std::vector<int32_t>& sv = r.source_vertex.empty() ? std::vector<int32_t>() : r.source_vertex[t];
    const size_t nin = input.tows[t].vertices.size();
    std::vector<int32_t> ring;
    for (int32_t f = 0; f < mo.size(); ++f) {
      bool at_new = false;
      for (int32_t v : r.rve.tows[t].triangles[f]) at_new = at_new || (sv.empty() ? static_cast<size_t>(v) >= nin : sv[v] < 0);
      if (at_new) ring.push_back(f);
      const bool other = !r.source_tow.empty() && !r.source_tow[t].empty() && r.source_tow[t][f] != static_cast<int32_t>(t);
      const int32_t from = other ? r.source_tow[t][f] : static_cast<int32_t>(t);
      borrowed += other;
      fresh += mo.min_angle(f) < 5 && inputs[from].min_angle(r.parent_triangle[t][f]) >= 5;
    }
    e_ring.add(mo, &ring);
  }
  e_in.check(q["input"], "input");
  e_out.check(q["output"], "output");
  e_ring.check(q["output_ring"], "output_ring");
  EXPECT_EQ(q["new_min_angle_below_5"].get<int64_t>(), fresh);
  EXPECT_EQ(report["new_min_angle_below_5"].get<int64_t>(), fresh);
  // The top-level figures describe the written meshes too.
  EXPECT_EQ(report["output_triangles"].get<int64_t>(), e_out.triangles);
  EXPECT_EQ(report["min_angle_deg"].get<double>(), e_out.min_angle);
  EXPECT_EQ(report["max_aspect_ratio"].get<double>(), e_out.max_aspect);
  // Resolving borrows triangles of the winners (the case this test is for).
  if (resolve == "none") {
    EXPECT_EQ(borrowed, 0);
  } else {
    EXPECT_GT(borrowed, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Resolve, QualityFigures, ::testing::Values("default", "none"));

// The quality report of `repair`: keys, the remedies' effect per --quality
// mode on the TexGen twill, the source_vertex numbering in the HDF5 file.
TEST(RepairCli, QualityModesReportAndImprove) {
  test::TempDir dir("repair_cli_quality");
  const std::string in = test::data_path("texgen/twill_2_2_4x4");
  std::map<std::string, nlohmann::json> rep;
  for (const std::string mode : {"none", "coarsen", "snap", "all"}) {
    const std::string out = dir.file(mode + ".h5"), json = dir.file(mode + ".json");
    ASSERT_EQ(run_cli("repair " + in + " -o " + out + " --json " + json + " --quality " + mode + " --resolve none -q"), 0)
        << mode;
    rep[mode] = read_json(json);
    const nlohmann::json& j = rep[mode];
    EXPECT_EQ(j["quality_mode"], mode);
    for (const char* k : {"input", "output", "output_ring"}) {
      ASSERT_TRUE(j["quality"].contains(k)) << k;
      EXPECT_EQ(j["quality"][k]["aspect_histogram"].size(), 9u);
      EXPECT_EQ(j["quality"][k]["min_angle_histogram"].size(), 9u);
    }
    EXPECT_EQ(j["p99_aspect_ratio"], j["quality"]["output"]["p99_aspect_ratio"]);
    EXPECT_EQ(j["quality"]["input"]["triangles"], 27808);
    EXPECT_EQ(j.contains("improvement"), mode != "none");
    // The file's vertices: source_vertex where the stage renumbered them, in range.
    const io::RepairedRve r = io::read_repaired_hdf5(out);
    for (size_t t = 0; t < r.rve.tows.size(); ++t) {
      if (mode == "none") {
        EXPECT_TRUE(r.source_vertex.empty() || r.source_vertex[t].empty()) << t;
        continue;
      }
      ASSERT_EQ(r.source_vertex[t].size(), r.rve.tows[t].vertices.size()) << t;
      for (int32_t s : r.source_vertex[t]) EXPECT_GE(s, -1);
    }
  }
  auto below5 = [&](const std::string& m) { return rep[m]["quality"]["output"]["min_angle_below_5_10"][0].get<int64_t>(); };
  auto p99 = [&](const std::string& m) { return rep[m]["quality"]["output"]["p99_aspect_ratio"].get<double>(); };
  EXPECT_LT(below5("snap"), below5("none"));
  EXPECT_LT(below5("all"), below5("none"));
  EXPECT_LT(p99("all"), p99("none"));
  EXPECT_GE(rep["all"]["min_angle_deg"].get<double>(), rep["none"]["min_angle_deg"].get<double>());
  {  // the three budgets of the stage together (core/improve.h)
    const ImproveOptions io;
    EXPECT_LE(rep["all"]["improvement"]["max_relative_volume_change"].get<double>(),
              io.total_volume_change() * (1 + 1e-9));
  }
  EXPECT_LE(rep["all"]["new_min_angle_below_5"].get<int64_t>(), rep["none"]["new_min_angle_below_5"].get<int64_t>());
  // Measured 18 (31 before the flips' own volume budget, 393 before the
  // coarsening's second round after the snap and its acceptance by
  // poor-triangle count, 90 before the smoothing's search and budget, README
  // "Element quality"); the bound is the measurement plus 4 %, rounded up.
  EXPECT_LE(rep["all"]["new_min_angle_below_5"].get<int64_t>(), 19);
  // No needle: the largest aspect stays far below CGAL corefine's 2.3e6 on
  // this set (issue 5: at least 10x better; measured 2.0e2, 1.8e3 before
  // the flips' own volume budget).
  EXPECT_LT(rep["all"]["max_aspect_ratio"].get<double>(), 2.3e5);
  // The refinement belongs to improve and all; snap only snaps (after the
  // coarsening), coarsen only merges curve points along their curves.
  EXPECT_EQ(rep["snap"]["improvement"]["steiner_vertices"], 0);
  EXPECT_EQ(rep["snap"]["improvement"]["flips"], 0);
  EXPECT_GT(rep["snap"]["improvement"]["collapses"].get<int64_t>(), 0);
  const nlohmann::json& coarsen = rep["coarsen"]["improvement"];
  EXPECT_GT(coarsen["curve_points_merged"].get<int64_t>(), 0);
  for (const char* k : {"collapses", "flips", "smoothed_vertices", "steiner_vertices"}) EXPECT_EQ(coarsen[k], 0) << k;
  EXPECT_GT(coarsen["curve_deviation"].get<double>(), 0);
  // Measured 439 of the 2,525 without it (the snaps then take 439 -> 177).
  EXPECT_LT(below5("coarsen"), below5("none"));
  EXPECT_LT(rep["coarsen"]["new_min_angle_below_5"].get<int64_t>(), rep["none"]["new_min_angle_below_5"].get<int64_t>() / 4);
  EXPECT_LT(below5("snap"), below5("coarsen"));
  EXPECT_GT(rep["all"]["improvement"]["steiner_vertices"].get<int64_t>(), 0);
  // A bad mode is a usage error.
  EXPECT_EQ(run_cli("repair " + in + " -o " + dir.file("x.h5") + " --quality best"), 1);
}

// The clipped TexGen plain weave: its tows' cut faces lie in the domain's
// planes and overlap their neighbours' there already in the embedded
// meshes. The stage's check used to count those meetings as new each round
// and reverted 2 of the 4 tows (1,553 new triangles under 5 degrees with
// --resolve none). Now the first round's violations make it find the
// meetings the embedded meshes already have near them, freeze their corners
// and start again: no tow reverted, every tow improved; measured 874 new
// slivers (886 before 0.4.10's smoothing changes, 894 before its final
// refinement pass, 918 before 0.4.8's apex points; 992 when the ring around
// every coplanar meeting was frozen; the bound is the measurement plus 4 %,
// rounded up). The raw twill has no
// violation, so no such search: its report says 0.
TEST(RepairCli, ClippedCutFaceContactsAreNotTakenForNewCrossings) {
  test::TempDir dir("repair_cli_clipped_contacts");
  const std::string out = dir.file("o.h5"), json = dir.file("o.json");
  // (Exit code 3: the clipped set's curves run into the cut faces, so some
  // are open; the report says so.)
  ASSERT_EQ(run_cli("repair " + test::data_path("texgen/plain_weave_2x2/clipped") + " -o " + out + " --json " + json +
                    " --resolve none -q"),
            3);
  const nlohmann::json j = read_json(json);
  EXPECT_GT(j["open_curves"].get<int64_t>(), 0);
  const nlohmann::json& im = j["improvement"];
  EXPECT_GT(im["pre_existing_contacts"].get<int64_t>(), 1000);
  EXPECT_GT(im["violations_found"].get<int64_t>(), 0);  // the first round's, which set it off
  EXPECT_EQ(im["reverted_tows"], 0);
  EXPECT_EQ(im["improved_tows"], 4);
  EXPECT_LE(j["new_min_angle_below_5"].get<int64_t>(), 909);
  // The output: closed, manifold, oriented, every constraint pair bitwise equal.
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  for (size_t t = 0; t < r.rve.tows.size(); ++t) {
    const TowValidation v = validate_tow(r.rve.tows[t]);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented) << t;
  }
  for (const PairConstraints& c : r.constraints) {
    for (const auto& [a, b] : c.vertex_pairs) {
      EXPECT_TRUE(r.rve.tows[c.tow_a].vertices[a] == r.rve.tows[c.tow_b].vertices[b]) << c.tow_a << " " << c.tow_b;
    }
  }
  const std::string raw = dir.file("raw.json");
  ASSERT_EQ(run_cli("repair " + test::data_path("texgen/twill_2_2_4x4") + " -o " + dir.file("raw.h5") + " --json " +
                    raw + " --resolve none -q"),
            0);
  EXPECT_EQ(read_json(raw)["improvement"]["pre_existing_contacts"], 0);
}

// Inputs `check` calls unusable (2026-12-24, found by a geometry fuzz: an
// open tow, a fully inverted one, duplicate triangles and a tow collapsed
// onto one point were repaired with exit code 0, the last one in 14 s and
// 5 GB). Now `detect` and `repair` validate every tow first: an unusable one
// is named with its first offending element, left out (its pairs skipped)
// and written unchanged, and the exit code is 3; --keep-unusable processes
// it as before.
TEST(RepairCli, UnusableTowsAreNamedLeftOutAndWrittenUnchanged) {
  test::TempDir dir("repair_cli_unusable");
  std::vector<std::string> files = test::texgen_files("plain_weave_2x2", 4);
  // Tow 0 with one triangle fewer (3 boundary edges), tow 3 inside out.
  std::vector<Tow> in;
  for (const std::string& f : files) in.push_back(io::read_mesh_file(f).at(0));
  in[0].triangles.erase(in[0].triangles.begin() + 14);
  for (Tri& t : in[3].triangles) std::swap(t[1], t[2]);
  std::string inputs;
  for (size_t t = 0; t < in.size(); ++t) {
    const std::string path = dir.file(in[t].name + ".stl");
    io::write_mesh_file(path, in[t], io::MeshFormat::kStl);
    inputs += " " + path;
  }
  const std::string json = dir.file("o.json"), out = dir.file("o.h5");
  ASSERT_EQ(run_cli("repair" + inputs + " -o " + out + " --json " + json + " --resolve none -q"), 3);
  const nlohmann::json j = read_json(json);
  EXPECT_EQ(j["unusable_tows"], 2);
  const nlohmann::json& v = j["input_validation"]["tows"];
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0]["index"], 0);
  EXPECT_EQ(v[0]["name"], in[0].name);
  EXPECT_TRUE(v[0]["refused"].get<bool>());
  EXPECT_NE(v[0]["reasons"][0].get<std::string>().find("3 boundary edges; first: edge"), std::string::npos)
      << v[0]["reasons"][0];
  EXPECT_EQ(v[1]["index"], 3);
  EXPECT_NE(v[1]["reasons"].dump().find("signed volume <= 0"), std::string::npos) << v[1]["reasons"];
  ASSERT_EQ(j["refused_tows"].size(), 2u);
  EXPECT_EQ(j["refused_tows"][0]["tow"], 0);
  EXPECT_EQ(j["refused_tows"][1]["tow"], 3);
  // Their pairs are skipped; the pair of the two usable tows is repaired.
  int64_t repaired = 0;
  for (const nlohmann::json& p : j["pairs"]) {
    const bool refused = p["a"] == 0 || p["a"] == 3 || p["b"] == 0 || p["b"] == 3;
    EXPECT_EQ(p["status"] == "skipped", refused) << p["a"] << " " << p["b"];
    repaired += !refused && p["status"] == "intersecting";
  }
  EXPECT_EQ(repaired, 1);
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  ASSERT_EQ(r.rve.tows.size(), 4u);
  for (int t : {0, 3}) {
    EXPECT_EQ(r.repair_status[t], "refused");
    const Tow written = io::read_mesh_file(dir.file(in[t].name + ".stl")).at(0);  // (as the run read it)
    EXPECT_TRUE(r.rve.tows[t].vertices == written.vertices) << t;
    EXPECT_TRUE(r.rve.tows[t].triangles == written.triangles) << t;
  }
  ASSERT_EQ(r.constraints.size(), 1u);
  EXPECT_EQ(r.constraints[0].tow_a, 1);
  EXPECT_EQ(r.constraints[0].tow_b, 2);
  // With the resolution (the default, split): the refused tows take no part
  // in it (no inside test against them: an open or inverted surface), and
  // are written unchanged; the usable pair is resolved.
  ASSERT_EQ(run_cli("repair" + inputs + " -o " + dir.file("s.h5") + " --json " + dir.file("s.json") + " -q"), 3);
  const nlohmann::json sj = read_json(dir.file("s.json"));
  EXPECT_EQ(sj["resolve"]["nested_pairs"], 0);
  EXPECT_EQ(sj["resolve"]["failed_tows"], 0);
  const io::RepairedRve sr = io::read_repaired_hdf5(dir.file("s.h5"));
  for (int t : {0, 3}) {
    const Tow written = io::read_mesh_file(dir.file(in[t].name + ".stl")).at(0);
    EXPECT_TRUE(sr.rve.tows[t].vertices == written.vertices && sr.rve.tows[t].triangles == written.triangles) << t;
    EXPECT_FALSE(sj["resolve"]["tows"][t]["changed"].get<bool>()) << t;
  }
  EXPECT_TRUE(sj["resolve"]["tows"][1]["changed"].get<bool>() || sj["resolve"]["tows"][2]["changed"].get<bool>());
  // A file given twice to repair: a finding.
  ASSERT_EQ(run_cli("repair " + files[1] + " " + files[1] + " -o " + dir.file("t.h5") + " --json " + dir.file("t.json") +
                    " --resolve none -q"),
            3);
  EXPECT_EQ(read_json(dir.file("t.json"))["repeated_inputs"], 1);
  // detect says the same; --keep-unusable detects on them (findings still reported).
  ASSERT_EQ(run_cli("detect" + inputs + " --json " + dir.file("d.json") + " -q"), 3);
  const nlohmann::json d = read_json(dir.file("d.json"));
  EXPECT_EQ(d["unusable_tows"], 2);
  EXPECT_EQ(d["refused_tows"].size(), 2u);
  EXPECT_EQ(d["intersecting_pairs"], 1);
  ASSERT_EQ(run_cli("detect" + inputs + " --keep-unusable --json " + dir.file("k.json") + " -q"), 3);
  const nlohmann::json k = read_json(dir.file("k.json"));
  EXPECT_EQ(k["unusable_tows"], 2);
  EXPECT_FALSE(k["input_validation"]["tows"][0]["refused"].get<bool>());
  EXPECT_EQ(k["refused_tows"].size(), 0u);
  EXPECT_EQ(k["intersecting_pairs"], 6);
  // A file given twice is a finding too (its tows would lie on each other).
  ASSERT_EQ(run_cli("detect " + files[1] + " " + files[2] + " " + files[1] + " --json " + dir.file("r.json") + " -q"), 3);
  EXPECT_EQ(read_json(dir.file("r.json"))["repeated_inputs"], 1);
  // The usable input: exit code 0 and nothing refused.
  ASSERT_EQ(run_cli("detect " + test::data_path("texgen/plain_weave_2x2") + " --json " + dir.file("u.json") + " -q"),
            0);
  EXPECT_EQ(read_json(dir.file("u.json"))["unusable_tows"], 0);
  EXPECT_EQ(read_json(dir.file("u.json"))["repeated_inputs"], 0);
}

// A tow given twice under two names (the same triangles, renumbered and
// reordered, in another format): the two lay on each other, every triangle
// pair a coplanar contact, and the run failed to resolve every tow with
// "unshared_chain" without saying why (2026-12-24). The copy is found by
// the input validation now, named with its original, left out and written
// unchanged (exit code 3); the other tows come out as without it.
TEST(RepairCli, CopiedTowIsLeftOutAndTheOthersRepairAsWithoutIt) {
  test::TempDir dir("repair_cli_copied_tow");
  const std::vector<std::string> files = test::texgen_files("plain_weave_2x2", 4);
  std::string inputs;
  for (const std::string& f : files) inputs += " " + f;
  // yarn_1 again: triangles in reverse order, each starting at its second corner.
  Tow copy = io::read_mesh_file(files[1]).at(0);
  std::reverse(copy.triangles.begin(), copy.triangles.end());
  for (Tri& t : copy.triangles) t = {t[1], t[2], t[0]};
  const std::string again = dir.file("yarn_1_again.obj");
  io::write_mesh_file(again, copy, io::MeshFormat::kObj);
  // One vertex of it moved by an ulp: not a copy.
  Tow near = copy;
  near.vertices[5][2] = std::nextafter(near.vertices[5][2], 1e300);
  const std::string almost = dir.file("yarn_1_almost.obj");
  io::write_mesh_file(almost, near, io::MeshFormat::kObj);

  ASSERT_EQ(run_cli("repair" + inputs + " -o " + dir.file("four.h5") + " --json " + dir.file("four.json") + " -q"), 0);
  ASSERT_EQ(run_cli("repair" + inputs + " " + again + " -o " + dir.file("five.h5") + " --json " + dir.file("five.json") +
                    " -q"),
            3);
  const nlohmann::json j = read_json(dir.file("five.json"));
  EXPECT_EQ(j["copied_tows"], 1);
  ASSERT_EQ(j["input_validation"]["copies"].size(), 1u);
  EXPECT_EQ(j["input_validation"]["copies"][0]["index"], 4);
  EXPECT_EQ(j["input_validation"]["copies"][0]["copy_of"], 1);
  ASSERT_EQ(j["refused_tows"].size(), 1u);
  EXPECT_EQ(j["refused_tows"][0]["tow"], 4);
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_TRUE(j["resolve"]["verify"]["pairs"].empty());
  const io::RepairedRve four = io::read_repaired_hdf5(dir.file("four.h5"));
  const io::RepairedRve five = io::read_repaired_hdf5(dir.file("five.h5"));
  ASSERT_EQ(five.rve.tows.size(), 5u);
  for (size_t t = 0; t < 4; ++t) {
    EXPECT_TRUE(five.rve.tows[t].vertices == four.rve.tows[t].vertices) << t;
    EXPECT_TRUE(five.rve.tows[t].triangles == four.rve.tows[t].triangles) << t;
  }
  EXPECT_EQ(five.repair_status[4], "refused");
  const Tow written = io::read_mesh_file(again).at(0);
  EXPECT_TRUE(five.rve.tows[4].vertices == written.vertices && five.rve.tows[4].triangles == written.triangles);
  // detect: the same finding, the same pairs as the four tows alone.
  ASSERT_EQ(run_cli("detect" + inputs + " " + again + " --json " + dir.file("d5.json") + " -q"), 3);
  ASSERT_EQ(run_cli("detect" + inputs + " --json " + dir.file("d4.json") + " -q"), 0);
  const nlohmann::json d5 = read_json(dir.file("d5.json")), d4 = read_json(dir.file("d4.json"));
  EXPECT_EQ(d5["copied_tows"], 1);
  EXPECT_EQ(d5["intersecting_pairs"], d4["intersecting_pairs"]);
  EXPECT_EQ(d5["curve_length"], d4["curve_length"]);
  // check: the same finding.
  ASSERT_EQ(run_cli("check" + inputs + " " + again + " --json " + dir.file("c.json") + " -q"), 3);
  EXPECT_EQ(read_json(dir.file("c.json"))["copied_tows"], 1);
  EXPECT_EQ(read_json(dir.file("c.json"))["copies"][0]["copy_of_name"], "yarn_1");
  // Moved by an ulp: no copy (it crosses yarn_1 at rounding level instead).
  run_cli("detect" + inputs + " " + almost + " --json " + dir.file("d6.json") + " -q");
  EXPECT_EQ(read_json(dir.file("d6.json"))["copied_tows"], 0);
}

// A tow whose every triangle lies on one point (a far translation collapsed
// it in float32): every pair of its triangles' boxes overlaps, so the
// detection took seconds and gigabytes per tow. It is refused before any
// collision now: the run is quick and says why.
TEST(RepairCli, TowCollapsedOntoOnePointIsRefusedBeforeTheBroadPhase) {
  test::TempDir dir("repair_cli_point_tow");
  std::string inputs;
  for (int t = 0; t < 4; ++t) {
    Tow tow;
    tow.name = "p" + std::to_string(t);
    tow.vertices = {Vec3(1e8, 1e8, 1e8)};
    tow.triangles.assign(3000, Tri{0, 0, 0});
    // (STL can carry it: three equal corners per facet.)
    const std::string path = dir.file(tow.name + ".stl");
    io::write_mesh_file(path, tow, io::MeshFormat::kStl);
    inputs += " " + path;
  }
  ASSERT_EQ(run_cli("repair" + inputs + " -o " + dir.file("o.h5") + " --json " + dir.file("o.json") + " -q"), 3);
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_EQ(j["unusable_tows"], 4);
  EXPECT_EQ(j["refused_tows"].size(), 4u);
  EXPECT_EQ(j["candidate_triangle_pairs"], 0);
  EXPECT_NE(j["input_validation"]["tows"][0]["reasons"].dump().find("repeated vertex index"), std::string::npos);
}

}  // namespace
}  // namespace rve::parallel

namespace rve {
namespace {

// Node tag -> coordinate text, and the dim-3 element blocks (entity, type,
// count), of an MSH 4.1 ASCII file.
struct MshNodes {
  std::map<int64_t, std::string> coords;
  std::vector<std::array<int64_t, 3>> volume_blocks;
};

MshNodes read_msh_nodes(const std::string& path) {
  std::ifstream in(path);
  MshNodes m;
  std::string line;
  while (std::getline(in, line)) {
    if (line == "$Nodes") {
      int64_t blocks = 0, total = 0, lo = 0, hi = 0;
      in >> blocks >> total >> lo >> hi;
      for (int64_t b = 0; b < blocks; ++b) {
        int64_t dim = 0, ent = 0, param = 0, n = 0;
        in >> dim >> ent >> param >> n;
        std::vector<int64_t> tags(static_cast<size_t>(n));
        for (int64_t& t : tags) in >> t;
        std::getline(in, line);
        for (int64_t t : tags) std::getline(in, m.coords[t]);
      }
    } else if (line == "$Elements") {
      int64_t blocks = 0, total = 0, lo = 0, hi = 0;
      in >> blocks >> total >> lo >> hi;
      for (int64_t b = 0; b < blocks; ++b) {
        int64_t dim = 0, ent = 0, type = 0, n = 0;
        in >> dim >> ent >> type >> n;
        std::getline(in, line);
        for (int64_t e = 0; e < n; ++e) std::getline(in, line);
        if (dim == 3) m.volume_blocks.push_back({ent, type, n});
      }
    }
  }
  return m;
}

// --gmsh: the repaired (resolved) TexGen plain weave as a Gmsh mesh. Every
// constraint vertex pair is two nodes written at the same place, under the
// tags the header documents (the used vertices' ranks); where Gmsh is
// installed (scripts/setup.sh installs it), `gmsh -3` meshes all four tows
// with tetrahedra from the .geo beside it.
// `gmsh -3 geo -o out`, its output in dir/gmsh.log: the exit status and the log.
std::pair<int, std::string> gmsh_volumes(const test::TempDir& dir, const std::string& geo, const std::string& out) {
  const std::string cmd = "gmsh -3 '" + geo + "' -o '" + out + "' > '" + dir.file("gmsh.log") + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(dir.file("gmsh.log"));
  return {rc, std::string((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>())};
}

// Every file and folder below `dir` (what a refused or failed run must not leave).
std::vector<std::string> files_under(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) out.push_back(e.path().string());
  return out;
}

// Two outputs naming one file are refused before anything runs (exit code
// 1), whichever options name them; nothing is written. Until 0.4.14
// `-o c_ties.inp --gmsh c.msh` ran and the ties replaced the HDF5 output.
TEST(RepairCli, OutputsNamingOneFileAreRefusedBeforeAnythingRuns) {
  test::TempDir dir("repair_clash");
  const std::string in = test::texgen_files("plain_weave_2x2", 1)[0];
  const std::string w = dir.file("w");  // every output goes here: it must stay empty
  std::filesystem::create_directories(w);
  auto at = [&](const std::string& name) { return w + "/" + name; };
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"repair", in, "-o", at("c_ties.inp"), "--gmsh", at("c.msh")}, "c_ties.inp' is also -o"},
      {{"repair", in, "-o", at("c.h5"), "--json", at("c.geo"), "--gmsh", at("c.msh")}, "c.geo' is also --json"},
      {{"repair", in, "-o", at("c.h5"), "--json", at("c.xmf")}, "is also the .xmf beside -o"},
      {{"repair", in, "-o", at("c.h5"), "--json", at("./c.h5")}, "is also -o"},
      {{"repair", in, "-o", at("e/tow_0.obj"), "--export-dir", at("e"), "--export-format", "obj"},
       "may be one of the files --export-dir writes"},
      {{"repair", in, "-o", at("c.h5"), "--gmsh", at("c.vtk")}, "a Gmsh file must end in .msh"},
      {{"repair", in, "-o", at("c.h5"), "--gmsh", at("a\"b.msh")}, "may not hold a double quote"},
      {{"detect", in, "--json", at("k.h5"), "--curves", at("k.h5")}, "is also --json"},
      {{"check", in, "--fix", "-o", at("f.h5"), "--json", at("f.xmf")}, "is also --json"},
      {{"generate", "--preset", "default", "-o", at("g.h5"), "--json", at("g.xmf")}, "is also the .xmf beside -o"},
      // Through symbolic links that name a file not made yet (the write
      // follows them: until 0.4.16 the JSON replaced the HDF5 output).
      {{"repair", in, "-o", at("c.h5"), "--json", dir.file("links/j.json")}, "j.json' is also -o"},
      {{"repair", in, "-o", dir.file("links/o.h5"), "--export-dir", at("e"), "--export-format", "obj"},
       "may be one of the files --export-dir writes"},
      {{"detect", in, "--json", dir.file("links/k2.json"), "--curves", dir.file("links/k2.h5")}, "is also --json"},
  };
  std::filesystem::create_directories(dir.file("links"));
  std::filesystem::create_symlink(at("c.h5"), dir.file("links/j.json"));
  std::filesystem::create_symlink(at("e/tow_0.obj"), dir.file("links/o.h5"));
  std::filesystem::create_symlink("k2.h5.target", dir.file("links/k2.json"));  // (relative, to one another)
  std::filesystem::create_symlink("k2.h5.target", dir.file("links/k2.h5"));
  for (const auto& [args, expect] : cases) {
    std::vector<std::string> a = {"-q"};
    a.insert(a.end(), args.begin(), args.end());
    const test::CliResult r = test::run_program(RVE_CLI, dir, a);
    EXPECT_EQ(r.rc, 1) << args[0] << " " << expect << "\n" << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
  }
  // What the write would refuse at the end, refused first: exit code 4 for
  // the places (a missing folder, a folder, an input), 1 for options.
  std::filesystem::create_directories(at("adir.h5"));
  const std::string folder = std::filesystem::path(in).parent_path().string();
  const std::vector<std::tuple<std::vector<std::string>, int, std::string>> late = {
      {{"repair", in, "-o", at("nodir/x.h5")}, 4, "the output folder does not exist"},
      {{"repair", in, "-o", at("adir.h5")}, 4, "is a folder, not a file"},
      {{"repair", in, "-o", in}, 4, "refusing to overwrite an input file"},
      {{"repair", folder, "-o", at("c.h5"), "--json", at("nodir/r.json")}, 4, "the output folder does not exist"},
      {{"repair", folder, "-o", at("c.h5"), "--export-dir", folder}, 1, "is an input folder"},
      {{"detect", in, "--curves", at("nodir/c.h5")}, 4, "the output folder does not exist"},
      {{"check", in, "-o", at("f.h5")}, 1, "give --fix too"},
      {{"-t", "100000000", "check", in}, 1, "is not a number in [0, 65536]"},
  };
  for (const auto& [args, rc, expect] : late) {
    std::vector<std::string> a = {"-q"};
    a.insert(a.end(), args.begin(), args.end());
    const test::CliResult r = test::run_program(RVE_CLI, dir, a);
    EXPECT_EQ(r.rc, rc) << expect << "\n" << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
  }
  std::filesystem::remove(at("adir.h5"));
  // An export file linked to another output (written through the link: a
  // tow_0.obj linking to the --json file lost one of the two until 0.4.16).
  std::filesystem::create_directories(dir.file("lx/exp"));
  std::filesystem::create_symlink("../r.json", dir.file("lx/exp/tow_0.obj"));
  const test::CliResult linked = test::run_program(
      RVE_CLI, dir, {"-q", "repair", in, "-o", dir.file("lx/c.h5"), "--json", dir.file("lx/r.json"), "--export-dir",
                     dir.file("lx/exp"), "--export-format", "obj"});
  EXPECT_EQ(linked.rc, 4) << linked.err;
  EXPECT_NE(linked.err.find("an export file that is a link to --json"), std::string::npos) << linked.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("lx/c.h5")));
  const std::vector<std::string> left = files_under(w);
  EXPECT_TRUE(left.empty()) << left.size() << " files written, the first " << left[0];
}

// Outputs may go into the folder the run creates (--export-dir), and a bare
// file name (no folder part: the working folder) is compared with the export
// folder's files too (0.4.14's first check took its folder for none, and
// `--json tow_0.obj --export-dir .` lost the export).
TEST(RepairCli, OutputsMayGoIntoTheExportFolderButNotOverItsFiles) {
  test::TempDir dir("repair_made_folder");
  const std::string in = test::texgen_files("plain_weave_2x2", 1)[0];
  const std::string w = dir.file("w");
  std::filesystem::create_directories(w);
  auto in_w = [&](const std::vector<std::string>& args) {
    std::string cmd = "cd " + test::shell_quoted(w) + " && exec " + test::shell_quoted(RVE_CLI);
    for (const std::string& a : args) cmd += " " + test::shell_quoted(a);
    return test::run_program("/bin/sh", dir, {"-c", cmd});
  };
  const test::CliResult ok = in_w({"-q", "repair", in, "-o", "r.h5", "--export-dir", "newexp", "--export-format", "obj",
                                   "--gmsh", "newexp/r.msh", "--json", "newexp/r.json"});
  EXPECT_EQ(ok.rc, 0) << ok.err;
  for (const char* f : {"r.h5", "newexp/tow_0.obj", "newexp/r.msh", "newexp/r.json"}) {
    EXPECT_TRUE(std::filesystem::exists(w + "/" + f)) << f;
  }
  const test::CliResult clash =
      in_w({"-q", "repair", in, "-o", "r2.h5", "--json", "tow_0.obj", "--export-dir", ".", "--export-format", "obj"});
  EXPECT_EQ(clash.rc, 1) << clash.err;
  EXPECT_NE(clash.err.find("may be one of the files --export-dir writes"), std::string::npos) << clash.err;
  EXPECT_FALSE(std::filesystem::exists(w + "/r2.h5"));
  // Paths compare normalised: a trailing separator, a ".." past a folder
  // that does not exist (both slipped through the first check).
  const test::CliResult slash = in_w({"-q", "repair", in, "-o", "r3.h5", "--export-dir", "t1/", "--json", "t1/r.json"});
  EXPECT_EQ(slash.rc, 0) << slash.err;
  EXPECT_TRUE(std::filesystem::exists(w + "/t1/r.json"));
  const std::string folder = std::filesystem::path(in).parent_path().string();
  const test::CliResult dotdot = in_w({"-q", "repair", folder, "-o", "r4.h5", "--export-dir", folder + "/nosuch/.."});
  EXPECT_EQ(dotdot.rc, 1) << dotdot.err;
  EXPECT_NE(dotdot.err.find("is an input folder"), std::string::npos) << dotdot.err;
  // -o is written before the export folder is made: it cannot go into it.
  const test::CliResult early = in_w({"-q", "repair", in, "-o", "e1/r.h5", "--export-dir", "e1"});
  EXPECT_EQ(early.rc, 4) << early.err;
  EXPECT_NE(early.err.find("the output folder does not exist"), std::string::npos) << early.err;
  EXPECT_FALSE(std::filesystem::exists(w + "/e1"));
}

// A file name that is not UTF-8 (Latin-1 "lat\xe9x") names its tow with
// U+FFFD for the byte: the report, the HDF5 @name and the .xmf hold valid
// UTF-8. Until 0.4.14 the report's JSON threw (exit code 5, nothing written).
// An output name the .xmf cannot name (':' is where XDMF readers split a
// data path) is refused before anything runs.
TEST(RepairCli, ANonUtf8FileNameNamesItsTowAndTheOutputsStayReadable) {
  test::TempDir dir("repair_latin1");
  const std::vector<std::string> yarns = test::texgen_files("plain_weave_2x2", 2);
  const std::string latin1 = dir.file("lat\xe9x.stl");
  std::filesystem::copy_file(yarns[1], latin1);
  const test::CliResult r = test::run_program(
      RVE_CLI, dir, {"-q", "repair", yarns[0], latin1, "-o", dir.file("o.h5"), "--json", dir.file("o.json")});
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string fffd = "\xEF\xBF\xBD";
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  bool named = false;
  for (const auto& t : j["tows_repair"]) named = named || t["name"] == "lat" + fffd + "x";
  EXPECT_TRUE(named) << j["tows_repair"].dump();
  EXPECT_EQ(io::read_repaired_hdf5(dir.file("o.h5")).rve.tows[1].name, "lat" + fffd + "x");
  const std::string xmf = test::read_bytes(dir.file("o.xmf"));
  EXPECT_NE(xmf.find("lat" + fffd + "x"), std::string::npos);
  EXPECT_TRUE(io::detail::is_valid_utf8(xmf));
  const test::CliResult colon =
      test::run_program(RVE_CLI, dir, {"-q", "repair", yarns[0], "-o", dir.file("run:1.h5")});
  EXPECT_EQ(colon.rc, 1) << colon.err;
  EXPECT_NE(colon.err.find("XDMF readers split at ':'"), std::string::npos) << colon.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("run:1.h5")));
}

// A write that fails for want of space (here the file size limit: with
// SIGXFSZ ignored by the shell as by the program, write() then fails as on a
// full disk) is an output error, exit code 4, naming the file and the
// system's reason, with no temporary file left. Until 0.4.14 HDF5's shutdown
// at exit crashed after the failed close (signal 11), in repair and generate
// alike; until 0.4.15, with SIGXFSZ at its default (as batch schedulers
// leave it), the limit killed the program (exit status 153) and left the
// temporary file.
TEST(RepairCli, AFullDiskIsAnOutputErrorNotACrash) {
  test::TempDir dir("repair_full");
  const std::string w = dir.file("w");
  std::filesystem::create_directories(w);
  for (const std::string script : {"trap '' XFSZ; ulimit -f 100; exec \"$0\" \"$@\"",
                                   "trap - XFSZ; ulimit -f 100; exec \"$0\" \"$@\""})
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"repair", test::texgen_files("plain_weave_2x2", 4)[0], "-o", w + "/x.h5"},
        std::vector<std::string>{"generate", "--preset", "default", "-o", w + "/g.h5"}}) {
    std::vector<std::string> args = {"-c", script, RVE_CLI, "-q"};
    args.insert(args.end(), cmd.begin(), cmd.end());
    const test::CliResult r = test::run_program("/bin/sh", dir, args);
    EXPECT_EQ(r.rc, 4) << cmd[0] << ": " << r.err;
    EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(cmd.back()), std::string::npos) << r.err;
  }
  const std::vector<std::string> left = files_under(w);
  EXPECT_TRUE(left.empty()) << left.size() << " files left, the first " << left[0];
}

// A refused tow (here a copy of another) took no part in the resolution: its
// @resolve_status and the report's resolve status say "left_out" (until
// 0.4.14 "resolved"), and it counts as no failure.
TEST(RepairCli, ARefusedTowIsLeftOutOfTheResolutionNotResolved) {
  test::TempDir dir("repair_left_out");
  const std::vector<std::string> yarns = test::texgen_files("plain_weave_2x2", 2);
  const std::string copy = dir.file("copy.stl");
  std::filesystem::copy_file(yarns[1], copy);
  const test::CliResult r = test::run_program(
      RVE_CLI, dir, {"-q", "repair", yarns[0], yarns[1], copy, "-o", dir.file("o.h5"), "--json", dir.file("o.json")});
  EXPECT_EQ(r.rc, 3) << r.err;  // (the copy is a finding)
  const io::RepairedRve rep = io::read_repaired_hdf5(dir.file("o.h5"));
  ASSERT_EQ(rep.resolve_status.size(), 3u);
  EXPECT_EQ(rep.resolve_status[0], "resolved");
  EXPECT_EQ(rep.resolve_status[1], "resolved");
  EXPECT_EQ(rep.resolve_status[2], "left_out");
  EXPECT_EQ(rep.repair_status[2], "refused");
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_EQ(j["resolve"]["tows"][2]["status"], "left_out");
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_EQ(r.err.find("was not resolved"), std::string::npos) << r.err;
}

// An unusable input tow (here open: a cube missing a face), written
// unchanged, gets no volume in the .geo (a warning and a comment say why),
// so Gmsh meshes the others without an error; until 0.4.14 it was a volume
// and `gmsh -3` failed on it.
TEST(RepairCli, GmshLeavesAnUnusableTowWithoutAVolume) {
  test::TempDir dir("repair_gmsh_open");
  auto cube_obj = [](double x0, bool open) {
    std::string s;
    for (int k = 0; k < 8; ++k) {
      s += "v " + std::to_string(x0 + (k & 1)) + " " + std::to_string((k >> 1) & 1) + " " + std::to_string(k >> 2) + "\n";
    }
    const int f[12][3] = {{1, 3, 4}, {1, 4, 2}, {5, 6, 8}, {5, 8, 7}, {1, 2, 6}, {1, 6, 5},
                          {3, 7, 8}, {3, 8, 4}, {1, 5, 7}, {1, 7, 3}, {2, 4, 8}, {2, 8, 6}};
    for (int i = open ? 2 : 0; i < 12; ++i) {
      s += "f " + std::to_string(f[i][0]) + " " + std::to_string(f[i][1]) + " " + std::to_string(f[i][2]) + "\n";
    }
    return s;
  };
  const std::string open = dir.write("open.obj", cube_obj(0, true)), good = dir.write("good.obj", cube_obj(3, false));
  const test::CliResult r = test::run_program(
      RVE_CLI, dir, {"repair", open, good, "-o", dir.file("o.h5"), "--gmsh", dir.file("o.msh")});
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("--gmsh: tow 0 'open' gets no volume"), std::string::npos) << r.err;
  std::ifstream in(dir.file("o.geo"));
  const std::string geo((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(geo.find("// tow 0 (tow0_open): no volume, not usable ("), std::string::npos) << geo;
  EXPECT_EQ(geo.find("Volume(1)"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Physical Volume(\"tow1_good\", 2) = {2};"), std::string::npos) << geo;
  if (std::system("command -v gmsh > /dev/null 2>&1") != 0) GTEST_SKIP() << "gmsh is not installed";
  const auto [rc, text] = gmsh_volumes(dir, dir.file("o.geo"), dir.file("vol.msh"));
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(text.find("Error"), std::string::npos) << text;
}

TEST(RepairCli, GmshOutputOfTheTexGenPlainWeaveMeshesEveryTow) {
  test::TempDir dir("repair_gmsh");
  std::vector<std::string> args = {"-q", "repair"};
  for (const std::string& f : test::texgen_files("plain_weave_2x2", 4)) args.push_back(f);
  const std::string out = dir.file("o.h5"), msh = dir.file("o.msh");
  for (const std::string& a : {std::string("-o"), out, std::string("--gmsh"), msh}) args.push_back(a);
  const test::CliResult r = test::run_program(RVE_CLI, dir, args);
  ASSERT_EQ(r.rc, 0) << r.err;
  ASSERT_TRUE(std::filesystem::exists(dir.file("o.geo")));
  const io::RepairedRve rep = io::read_repaired_hdf5(out);
  std::vector<std::vector<int64_t>> tag(rep.rve.tows.size());
  int64_t next = 0;
  for (size_t t = 0; t < rep.rve.tows.size(); ++t) {
    tag[t].assign(rep.rve.tows[t].vertices.size(), 0);
    for (const Tri& tr : rep.rve.tows[t].triangles) {
      for (int32_t v : tr) tag[t][v] = 1;
    }
    for (int64_t& x : tag[t]) x = x ? ++next : 0;
  }
  const MshNodes m = read_msh_nodes(msh);
  EXPECT_EQ(static_cast<int64_t>(m.coords.size()), next);
  size_t pairs = 0;
  for (const PairConstraints& c : rep.constraints) {
    for (const auto& [va, vb] : c.vertex_pairs) {
      const int64_t ta = tag[c.tow_a][va], tb = tag[c.tow_b][vb];
      ASSERT_GT(ta, 0);
      ASSERT_GT(tb, 0);
      EXPECT_EQ(m.coords.at(ta), m.coords.at(tb)) << ta << " " << tb;
      ++pairs;
    }
  }
  EXPECT_GT(pairs, 100u);
  // The same bytes at 1 thread (the run above took every core; under the
  // same file names in another folder, since the .geo and the ties name
  // the .msh), in all three files.
  std::filesystem::create_directories(dir.file("one"));
  std::vector<std::string> one = {"-q", "-t", "1", "repair"};
  for (const std::string& f : test::texgen_files("plain_weave_2x2", 4)) one.push_back(f);
  for (const std::string& a : {std::string("-o"), dir.file("one/o.h5"), std::string("--gmsh"), dir.file("one/o.msh")}) {
    one.push_back(a);
  }
  ASSERT_EQ(test::run_program(RVE_CLI, dir, one).rc, 0);
  auto bytes = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  for (const char* f : {"o.msh", "o.geo", "o_ties.inp"}) {
    EXPECT_FALSE(bytes(dir.file(f)).empty()) << f;
    EXPECT_TRUE(bytes(dir.file(f)) == bytes(dir.file(std::string("one/") + f))) << f;
  }
  if (std::system("command -v gmsh > /dev/null 2>&1") != 0) GTEST_SKIP() << "gmsh is not installed";
  const auto [rc, text] = gmsh_volumes(dir, dir.file("o.geo"), dir.file("vol.msh"));
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(text.find("Error"), std::string::npos) << text;
  const MshNodes vol = read_msh_nodes(dir.file("vol.msh"));
  std::set<int64_t> meshed;
  for (const auto& [ent, type, n] : vol.volume_blocks) {
    if (type == 4 && n > 0) meshed.insert(ent);
  }
  EXPECT_EQ(meshed.size(), 4u);  // the four tows, one shell each

  // CalculiX on the deck Gmsh writes, with the ties included: the tows held
  // at x = min and pulled by 0.01 at x = max, CalculiX parses the deck and
  // the ties, solves, and every tied node moves as its group's smallest node
  // (without the ties included they move apart, by up to 0.016 here).
  if (std::system("command -v ccx > /dev/null 2>&1") != 0) GTEST_SKIP() << "CalculiX (ccx) is not installed";
  const std::string inp_cmd = "gmsh -3 '" + dir.file("o.geo") + "' -format inp -o '" + dir.file("vol.inp") +
                              "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(inp_cmd.c_str()), 0);
  std::map<int64_t, Vec3> node;
  std::set<std::string> sets;
  {
    std::ifstream in(dir.file("vol.inp"));
    std::string l;
    bool nodes = false;
    while (std::getline(in, l)) {
      if (!l.empty() && l[0] == '*') {
        nodes = l == "*NODE";
        if (l.rfind("*ELSET,ELSET=", 0) == 0) sets.insert(l.substr(13));
        continue;
      }
      if (!nodes) continue;
      int64_t n = 0;
      double x = 0, y = 0, z = 0;
      ASSERT_EQ(std::sscanf(l.c_str(), "%ld, %lf, %lf, %lf", &n, &x, &y, &z), 4) << l;
      node[n] = Vec3(x, y, z);
    }
  }
  ASSERT_EQ(sets.size(), 4u);
  for (const std::string& e : sets) {  // valid Abaqus labels: a letter first, no '.'
    EXPECT_TRUE(std::isalpha(static_cast<unsigned char>(e[0])) && e.find('.') == std::string::npos) << e;
  }
  std::map<int64_t, int64_t> master;  // dependent node -> its group's smallest
  {
    std::ifstream in(dir.file("o_ties.inp"));
    std::string l;
    while (std::getline(in, l)) {
      int64_t n = 0, d = 0, r = 0, e = 0;
      if (std::sscanf(l.c_str(), "%ld, %ld, 1., %ld, %ld, -1.", &n, &d, &r, &e) == 4) master[n] = r;
    }
  }
  EXPECT_GT(master.size(), 100u);
  double xmin = INFINITY, xmax = -INFINITY;
  for (const auto& [n, p] : node) xmin = std::min(xmin, p.x()), xmax = std::max(xmax, p.x());
  auto nset = [&](const std::string& name, bool bc, auto&& pick) {
    std::string out = "*NSET, NSET=" + name + "\n";
    int k = 0;
    for (const auto& [n, p] : node) {
      if (!pick(p) || (bc && master.count(n))) continue;  // (a dependent node takes no boundary condition)
      out += std::to_string(n) + (++k % 12 ? ", " : ",\n");
    }
    return out + "\n";
  };
  std::string deck = "*INCLUDE, INPUT=vol.inp\n*INCLUDE, INPUT=o_ties.inp\n";
  deck += nset("FIXED", true, [&](const Vec3& p) { return p.x() <= xmin + 1e-6; });
  deck += nset("PULLED", true, [&](const Vec3& p) { return p.x() >= xmax - 1e-6; });
  deck += nset("EVERY", false, [](const Vec3&) { return true; });
  deck += "*MATERIAL, NAME=M\n*ELASTIC\n1000., 0.3\n";
  for (const std::string& e : sets) deck += "*SOLID SECTION, ELSET=" + e + ", MATERIAL=M\n";
  deck += "*STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 3, 0.\nPULLED, 1, 1, 0.01\n*NODE PRINT, NSET=EVERY\nU\n*END STEP\n";
  { std::ofstream(dir.file("deck.inp")) << deck; }
  const std::string ccx = "cd '" + dir.path() + "' && ccx deck > ccx.log 2>&1";
  ASSERT_EQ(std::system(ccx.c_str()), 0);
  std::ifstream clog(dir.file("ccx.log"));
  const std::string ctext((std::istreambuf_iterator<char>(clog)), std::istreambuf_iterator<char>());
  EXPECT_EQ(ctext.find("ERROR"), std::string::npos) << ctext;
  EXPECT_EQ(ctext.find("WARNING"), std::string::npos) << ctext;
  std::map<int64_t, Vec3> u;
  {
    std::ifstream in(dir.file("deck.dat"));
    std::string l;
    while (std::getline(in, l)) {
      int64_t n = 0;
      double x = 0, y = 0, z = 0;
      if (std::sscanf(l.c_str(), "%ld %lf %lf %lf", &n, &x, &y, &z) == 4) u[n] = Vec3(x, y, z);
    }
  }
  ASSERT_EQ(u.size(), node.size());
  double umax = 0;
  for (const auto& [n, v] : u) umax = std::max(umax, v.cwiseAbs().maxCoeff());
  EXPECT_GE(umax, 0.01 * (1 - 1e-6));
  EXPECT_LT(umax, 1.0);
  for (const auto& [n, r] : master) {
    EXPECT_LE((u.at(n) - u.at(r)).cwiseAbs().maxCoeff(), 1e-9 * umax) << n << " tied to " << r;
  }
}

// --verbose: the versions of the program and its libraries and the command
// first, each stage's wall time as it ends, and one line per tow before the
// summary, whose figures are the report's (0.4.15; before, two debug lines).
TEST(RepairCli, VerboseNamesTheVersionsTheStagesAndEveryTow) {
  test::TempDir dir("repair_cli_verbose");
  const std::string in = test::data_path("texgen/twill_2_2_4x4");
  const test::CliResult r = test::run_program(
      RVE_CLI, dir, {"-v", "repair", in, "-o", dir.file("o.h5"), "--json", dir.file("r.json")});
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* part : {"debug rverepair " RVE_VERSION " (CGAL ", ", Embree ", ", HDF5 ", ", TBB ", "debug command: "}) {
    EXPECT_NE(r.err.find(part), std::string::npos) << part << "\n" << r.err;
  }
  for (const char* stage : {"broad phase", "narrow phase", "curves", "repair: sub-meshing", "repair: coarsening",
                            "repair: improve", "repair: check"}) {
    EXPECT_NE(r.err.find(std::string("debug ") + stage + ": "), std::string::npos) << stage << "\n" << r.err;
  }
  const nlohmann::json j = test::read_json_file(dir.file("r.json"));
  ASSERT_EQ(j["tows_repair"].size(), 8u);
  for (const nlohmann::json& t : j["tows_repair"]) {
    // "<tow> <name> <input triangles> <status> <inserted vertices> ..."
    std::ostringstream line;
    line << t["tow"].get<int>();
    const size_t at = r.out.find("\n" + line.str() + " ");
    ASSERT_NE(at, std::string::npos) << t["tow"] << "\n" << r.out;
    std::istringstream row(r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1));
    std::string name, status;
    int tow = -1;
    int64_t triangles = 0, inserted = 0;
    row >> tow >> name >> triangles >> status >> inserted;
    EXPECT_EQ(name, t["name"].get<std::string>());
    EXPECT_EQ(status, t["status"].get<std::string>());
    EXPECT_EQ(inserted, t["inserted_vertices"].get<int64_t>());
    EXPECT_GT(triangles, 0);
  }
  // Without --verbose: neither.
  const test::CliResult plain =
      test::run_program(RVE_CLI, dir, {"repair", in, "-o", dir.file("p.h5")});
  ASSERT_EQ(plain.rc, 0) << plain.err;
  EXPECT_EQ(plain.err.find("debug"), std::string::npos) << plain.err;
  EXPECT_EQ(plain.out.find("tow  name "), std::string::npos) << plain.out;
}

}  // namespace
}  // namespace rve
