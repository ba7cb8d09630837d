// `rverepair detect` as a program: the JSON it writes at 1 and 2 threads (the
// same, timings aside, and the same as the library's detect on the same
// files), its exit codes (0 ok, 1 bad usage, 2 a missing or malformed input
// named in the message) and the /curves HDF5 file of --curves.
//
// The binary is the one built beside this test (RVE_CLI, see
// tests/CMakeLists.txt); it runs through std::system with its output in a
// scratch folder.
#include "io/h5_handle.h"
#include "io/mesh_formats.h"
#include "io/read_inputs.h"
#include "io_test_util.h"
#include "parallel/detect.h"
#include "cli_run.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace rve {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using RunResult = test::CliResult;

RunResult run_cli(const test::TempDir& dir, const std::vector<std::string>& args) {
  return test::run_program(RVE_CLI, dir, args);
}

std::vector<std::string> texgen_files(const std::string& set, int tows) { return test::texgen_files(set, tows); }

json read_json(const std::string& path) { return test::read_json_file(path); }

json without_timings(json j) {
  EXPECT_TRUE(j.contains("timings_s"));
  EXPECT_TRUE(j.contains("resources"));
  j.erase("timings_s");
  j.erase("resources");  // (the run's, as the timings)
  return j;
}

std::vector<std::string> detect_args(const std::vector<std::string>& files, const std::string& json,
                                     int threads) {
  std::vector<std::string> args = {"-q", "detect"};
  args.insert(args.end(), files.begin(), files.end());
  args.insert(args.end(), {"--json", json, "-t", std::to_string(threads)});
  return args;
}

// The JSON against the library's detect on the same files, read the same way.
void expect_matches_library(const json& j, const std::vector<std::string>& files) {
  const Rve rve = io::read_inputs(files);
  parallel::DetectResult r;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    r = parallel::detect(rve.tows);
  }
  EXPECT_EQ(j.at("tows").get<int64_t>(), static_cast<int64_t>(rve.tows.size()));
  EXPECT_EQ(j.at("triangles").get<int64_t>(), static_cast<int64_t>(rve.num_triangles()));
  EXPECT_EQ(j.at("candidate_tow_pairs").get<int64_t>(), r.candidate_tow_pairs);
  EXPECT_EQ(j.at("intersecting_pairs").get<int64_t>(), r.intersecting_pairs());
  EXPECT_EQ(j.at("contact_pairs").get<int64_t>(), r.contact_pairs());
  EXPECT_EQ(j.at("curves").get<int64_t>(), r.curves());
  EXPECT_EQ(j.at("closed_curves").get<int64_t>(), r.closed_curves());
  EXPECT_EQ(j.at("open_curves").get<int64_t>(), r.curves() - r.closed_curves());
  EXPECT_EQ(j.at("curve_length").get<double>(), r.curve_length());  // JSON doubles round-trip
  EXPECT_EQ(j.at("junctions").get<int64_t>(), static_cast<int64_t>(r.junctions.size()));
  EXPECT_EQ(j.at("max_depth").get<double>(), r.max_depth());
  EXPECT_EQ(j.at("nested_pairs").get<int64_t>(), static_cast<int64_t>(r.nested.size()));
  for (const char* k : {"read", "bvh", "broad", "self", "narrow", "curves", "depth", "total"}) {
    EXPECT_TRUE(j.at("timings_s").at(k).is_number()) << k;
    EXPECT_GE(j.at("timings_s").at(k).get<double>(), 0.0) << k;
  }
  // The self-check's time is its own stage (it was inside broad until 0.4.19):
  // it runs on every tow, so it takes some time, and the stages fit in the total.
  const json& ts = j.at("timings_s");
  EXPECT_GT(ts.at("self").get<double>(), 0.0);
  EXPECT_LE(ts.at("bvh").get<double>() + ts.at("broad").get<double>() + ts.at("self").get<double>() +
                ts.at("narrow").get<double>() + ts.at("curves").get<double>() + ts.at("depth").get<double>(),
            ts.at("total").get<double>());
  // The process holds at least the input's coordinates and indices.
  EXPECT_GT(j.at("resources").at("peak_memory_bytes").get<int64_t>(),
            static_cast<int64_t>(rve.num_vertices() * sizeof(Vec3) + rve.num_triangles() * sizeof(Tri)));
  EXPECT_GE(j.at("resources").at("threads").get<int>(), 1);
  // Every pair that is not disjoint, in order, with the library's figures.
  std::vector<const PairCurves*> listed;
  for (const PairCurves& p : r.pairs) {
    if (p.status != PairStatus::kDisjoint) listed.push_back(&p);
  }
  const json& pairs = j.at("pairs");
  ASSERT_EQ(pairs.size(), listed.size());
  for (size_t k = 0; k < listed.size(); ++k) {
    const PairCurves& p = *listed[k];
    const json& q = pairs[k];
    EXPECT_LT(q.at("a").get<int>(), q.at("b").get<int>());
    EXPECT_EQ(q.at("a").get<int>(), p.tow_a);
    EXPECT_EQ(q.at("b").get<int>(), p.tow_b);
    EXPECT_EQ(q.at("curves").get<int64_t>(), static_cast<int64_t>(p.curves.size()));
    EXPECT_EQ(q.at("closed_curves").get<int64_t>(), p.closed_curves());
    EXPECT_EQ(q.at("curve_length").get<double>(), p.length());
    EXPECT_EQ(q.at("crossed_triangles_a").get<int64_t>(), static_cast<int64_t>(p.crossed_a.size()));
    EXPECT_EQ(q.at("crossed_triangles_b").get<int64_t>(), static_cast<int64_t>(p.crossed_b.size()));
    EXPECT_EQ(q.at("max_depth").get<double>(), p.max_depth);
    EXPECT_EQ(q.at("status").get<std::string>(),
              p.status == PairStatus::kIntersecting ? "intersecting" : "contact");
  }
}

TEST(CliDetect, SameJsonAtOneAndTwoThreadsAndAsTheLibrary) {
  test::TempDir dir("cli_detect");
  for (const auto& [set, tows] :
       std::vector<std::pair<std::string, int>>{{"plain_weave_2x2", 4}, {"twill_2_2_4x4", 8}}) {
    const std::vector<std::string> files = texgen_files(set, tows);
    const std::string j1 = dir.file(set + "_t1.json"), j2 = dir.file(set + "_t2.json");
    const RunResult r1 = run_cli(dir, detect_args(files, j1, 1));
    EXPECT_EQ(r1.rc, 0) << set << ": " << r1.err;
    const RunResult r2 = run_cli(dir, detect_args(files, j2, 2));
    EXPECT_EQ(r2.rc, 0) << set << ": " << r2.err;
    const json a = read_json(j1), b = read_json(j2);
    EXPECT_EQ(without_timings(a), without_timings(b)) << set;
    EXPECT_GT(a.at("intersecting_pairs").get<int64_t>(), 0) << set;
    expect_matches_library(a, files);
  }
}

TEST(CliDetect, BothBroadPhaseEnginesGiveTheSameReportAndCurves) {
  test::TempDir dir("cli_detect_engines");
  for (const auto& [set, tows] :
       std::vector<std::pair<std::string, int>>{{"plain_weave_2x2", 4}, {"twill_2_2_4x4", 8}}) {
    const std::vector<std::string> files = texgen_files(set, tows);
    std::vector<json> reports;
    std::vector<std::string> curves;
    for (const std::string engine : {"trees", "embree"}) {
      const std::string js = dir.file(set + engine + ".json"), h5 = dir.file(set + engine + ".h5");
      std::vector<std::string> args = detect_args(files, js, 2);
      args.insert(args.end(), {"--broad-phase", engine, "--curves", h5});
      const RunResult r = run_cli(dir, args);
      ASSERT_EQ(r.rc, 0) << set << " " << engine << ": " << r.err;
      reports.push_back(without_timings(read_json(js)));
      curves.push_back(test::read_bytes(h5));
    }
    EXPECT_EQ(reports[0], reports[1]) << set;
    EXPECT_EQ(curves[0], curves[1]) << set;
    EXPECT_GT(reports[0].at("intersecting_pairs").get<int64_t>(), 0) << set;
  }
  EXPECT_EQ(run_cli(dir, {"detect", texgen_files("plain_weave_2x2", 4)[0], "--broad-phase", "octree"}).rc, 1);
}

TEST(CliDetect, CurvesFileHoldsTheCurves) {
  test::TempDir dir("cli_detect_curves");
  const std::vector<std::string> files = texgen_files("plain_weave_2x2", 4);
  const std::string h5 = dir.file("curves.h5"), js = dir.file("report.json");
  std::vector<std::string> args = detect_args(files, js, 2);
  args.insert(args.end(), {"--curves", h5});
  const RunResult r = run_cli(dir, args);
  ASSERT_EQ(r.rc, 0) << r.err;
  const json j = read_json(js);
  const int64_t curves = j.at("curves").get<int64_t>();
  ASSERT_GT(curves, 0);
  EXPECT_TRUE(fs::exists(dir.file("curves.xmf")));

  const io::H5File f = io::H5File::open(h5);
  ASSERT_TRUE(f.is_group("/curves"));
  EXPECT_EQ(f.read_attribute<int64_t>("/curves", "num_curves"), std::vector<int64_t>{curves});
  std::vector<double> length(curves);
  f.read_dataset("/curves/curve_length", length.data(), length.size());
  std::vector<int8_t> closed(curves);
  f.read_dataset("/curves/curve_closed", closed.data(), closed.size());
  std::vector<int64_t> offsets(curves + 1);
  f.read_dataset("/curves/curve_offsets", offsets.data(), offsets.size());
  double total = 0;
  int64_t n_closed = 0;
  for (int64_t c = 0; c < curves; ++c) {
    total += length[c];
    n_closed += closed[c];
    EXPECT_GE(offsets[c + 1] - offsets[c], 3) << "curve " << c;  // closed curves: >= 3 points
  }
  EXPECT_EQ(n_closed, j.at("closed_curves").get<int64_t>());
  EXPECT_NEAR(total, j.at("curve_length").get<double>(), 1e-12 * total);
  const io::h5::DataInfo points = f.dataset_info("/curves/points");
  ASSERT_EQ(points.shape.size(), 2u);
  EXPECT_EQ(static_cast<int64_t>(points.shape[0]), offsets[curves]);
  EXPECT_EQ(points.shape[1], 3u);
}

TEST(CliDetect, MissingOrMalformedInputIsExitTwoNamingTheFile) {
  test::TempDir dir("cli_detect_bad");
  std::vector<std::string> files = texgen_files("plain_weave_2x2", 2);
  const std::string missing = dir.file("no_such_tow.stl");
  std::vector<std::string> with_missing = files;
  with_missing.push_back(missing);
  RunResult r = run_cli(dir, detect_args(with_missing, dir.file("a.json"), 1));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("no_such_tow.stl"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("a.json")));

  for (const std::string name : {"stl_truncated.stl", "obj_nan.obj", "ply_truncated_binary.ply"}) {
    std::vector<std::string> with_bad = files;
    with_bad.push_back(test::data_path("malformed/" + name));
    r = run_cli(dir, detect_args(with_bad, dir.file("b.json"), 1));
    EXPECT_EQ(r.rc, 2) << name << ": " << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << name << ": " << r.err;
    EXPECT_FALSE(fs::exists(dir.file("b.json"))) << name;
  }
}

// A VTK multiblock file is an input: its two cubes (the second moved by
// (0.5, 0.5, 0.5)) cross along one closed curve of length 3, exactly as
// the same cubes from their own files, and its block names name the tows.
// A bad .vtm is exit 2 naming it.
TEST(CliDetect, MultiblockInputIsItsDataSets) {
  test::TempDir dir("cli_detect_vtm");
  const std::string vtm = test::data_path("vtk_xml/rve.vtm");
  RunResult r = run_cli(dir, detect_args({vtm}, dir.file("m.json"), 2));
  ASSERT_EQ(r.rc, 0) << r.err;
  const json m = read_json(dir.file("m.json"));
  EXPECT_EQ(m["tows"], 2);
  EXPECT_EQ(m["intersecting_pairs"], 1);
  EXPECT_EQ(m["closed_curves"], 1);
  EXPECT_DOUBLE_EQ(m["curve_length"].get<double>(), 3.0);
  r = run_cli(dir, detect_args({test::data_path("vtk_xml/rve/a.vtp"), test::data_path("vtk_xml/rve/b.vtu")},
                               dir.file("f.json"), 1));
  ASSERT_EQ(r.rc, 0) << r.err;
  json f = read_json(dir.file("f.json"));
  // The same pairs; the tows named by the .vtm's blocks, not the files.
  ASSERT_EQ(m["pairs"].size(), 1u);
  EXPECT_EQ(m["pairs"][0]["name_a"], "warp_0");
  EXPECT_EQ(m["pairs"][0]["name_b"], "weft_0");
  f["pairs"][0]["name_a"] = "warp_0";
  f["pairs"][0]["name_b"] = "weft_0";
  EXPECT_EQ(m["pairs"], f["pairs"]);
  // Given twice: its two data sets are the repeated inputs, not the .vtm.
  r = run_cli(dir, detect_args({vtm, vtm}, dir.file("t.json"), 1));
  EXPECT_EQ(read_json(dir.file("t.json"))["repeated_inputs"], 2) << r.err;
  r = run_cli(dir, detect_args({test::data_path("vtk_xml/bad_missing.vtm")}, dir.file("b.json"), 1));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("bad_missing.vtm:4:"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("b.json")));
}

// A parallel VTK file is one tow read from its piece files: the cube of
// pcube.pvtp crosses rve/b.vtu exactly as rve/a.vtp (the same cube) does.
// Its piece files are inputs: an output may not replace one, and one also
// given alone is a repeated input.
TEST(CliDetect, ParallelInputIsOneTowFromItsPieces) {
  test::TempDir dir("cli_detect_pvtp");
  // (A copy: the outputs are written beside the inputs' copies, not into tests/data.)
  const std::string src = test::data_path("vtk_xml");
  fs::copy(src + "/pcube.pvtp", dir.file("pcube.pvtp"));
  fs::create_directories(dir.file("pcube"));
  for (const char* f : {"pcube_0.vtp", "pcube_1.vtp"}) fs::copy(src + "/pcube/" + f, dir.file(std::string("pcube/") + f));
  const std::string pvtp = dir.file("pcube.pvtp"), b = src + "/rve/b.vtu";
  RunResult r = run_cli(dir, detect_args({pvtp, b}, dir.file("p.json"), 2));
  ASSERT_EQ(r.rc, 0) << r.err;
  json p = read_json(dir.file("p.json"));
  r = run_cli(dir, detect_args({src + "/rve/a.vtp", b}, dir.file("a.json"), 1));
  ASSERT_EQ(r.rc, 0) << r.err;
  json a = read_json(dir.file("a.json"));
  EXPECT_EQ(p["tows"], 2);
  EXPECT_DOUBLE_EQ(p["curve_length"].get<double>(), 3.0);
  ASSERT_EQ(p["pairs"].size(), 1u);
  EXPECT_EQ(p["pairs"][0]["name_a"], "pcube");
  p["pairs"][0]["name_a"] = "a";
  EXPECT_EQ(p["pairs"], a["pairs"]);
  // An output onto a piece file is refused, the piece untouched.
  const std::string piece = dir.file("pcube/pcube_1.vtp");
  const std::string before = test::read_bytes(piece);
  r = run_cli(dir, detect_args({pvtp, b}, piece, 1));
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("refusing to overwrite an input file"), std::string::npos) << r.err;
  EXPECT_EQ(test::read_bytes(piece), before);
  // A piece also given alone lies on the tow it is part of: a repeat.
  r = run_cli(dir, detect_args({pvtp, piece}, dir.file("t.json"), 1));
  EXPECT_EQ(read_json(dir.file("t.json"))["repeated_inputs"], 1) << r.err;
}

// A tow wholly inside another crosses nothing, so no curve describes that
// overlap: the pair is reported as nested (JSON nested_pairs, nested[...],
// its depth in max_depth), named in a warning, and it is a finding (exit 3),
// in either order and at 1 and 2 threads. The same tows side by side are no
// finding.
TEST(CliDetect, NestedTowIsAFindingWithItsDepth) {
  test::TempDir dir("cli_detect_nested");
  const std::string outer = dir.file("outer.obj"), inner = dir.file("inner.obj"), beside = dir.file("beside.obj");
  io::write_mesh_file(outer, test::make_cube(Vec3(0, 0, 0), 1.0, "outer"), io::MeshFormat::kObj);
  io::write_mesh_file(inner, test::make_cube(Vec3(0.25, 0.25, 0.25), 0.5, "inner"), io::MeshFormat::kObj);
  io::write_mesh_file(beside, test::make_cube(Vec3(1, 0, 0), 1.0, "beside"), io::MeshFormat::kObj);
  for (int threads : {1, 2}) {
    for (bool inner_first : {false, true}) {
      const std::string js = dir.file("n" + std::to_string(threads) + std::to_string(inner_first) + ".json");
      const std::vector<std::string> files = inner_first ? std::vector{inner, outer} : std::vector{outer, inner};
      const RunResult r = run_cli(dir, detect_args(files, js, threads));
      EXPECT_EQ(r.rc, 3) << r.err;
      const std::string named = inner_first ? "tow 0 'inner' lies inside tow 1 'outer'" : "tow 1 'inner' lies inside tow 0 'outer'";
      EXPECT_NE(r.err.find(named), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("1 nested tow pair"), std::string::npos) << r.err;
      const json j = read_json(js);
      EXPECT_EQ(j.at("intersecting_pairs"), 0);
      EXPECT_EQ(j.at("curves"), 0);
      ASSERT_EQ(j.at("nested_pairs"), 1);
      const json& n = j.at("nested")[0];
      EXPECT_EQ(n.at("a"), 0);
      EXPECT_EQ(n.at("b"), 1);
      EXPECT_EQ(n.at(inner_first ? "inside_a" : "inside_b"), 8);
      EXPECT_EQ(n.at(inner_first ? "inside_b" : "inside_a"), 0);
      EXPECT_EQ(n.at(inner_first ? "name_a" : "name_b"), "inner");
      // The inner cube's corners lie 0.25 inside every face they are nearest to.
      EXPECT_NEAR(n.at("max_depth").get<double>(), 0.25, 1e-15);
      EXPECT_EQ(j.at("max_depth"), n.at("max_depth"));
    }
  }
  const std::string js = dir.file("beside.json");
  EXPECT_EQ(run_cli(dir, detect_args({outer, beside}, js, 2)).rc, 0);
  EXPECT_EQ(read_json(js).at("nested_pairs"), 0);
  // A vertex no triangle uses, far away, is not part of the inner tow's box
  // (the validation counts it; the tow stays usable): still nested.
  const std::string stray = dir.file("stray.obj");
  {
    std::ifstream in(inner);
    std::ofstream out(stray);
    out << in.rdbuf() << "v 5 5 5\n";
  }
  const std::string sj = dir.file("stray.json");
  EXPECT_EQ(run_cli(dir, detect_args({outer, stray}, sj, 2)).rc, 3);
  ASSERT_EQ(read_json(sj).at("nested_pairs"), 1);
  EXPECT_EQ(read_json(sj).at("nested")[0].at("inside_b"), 8);
}

TEST(CliDetect, BadUsageIsExitOne) {
  test::TempDir dir("cli_detect_usage");
  const std::string tow = test::data_path("texgen/plain_weave_2x2/yarn_0.stl");
  EXPECT_EQ(run_cli(dir, {"detect"}).rc, 1);                              // no input
  EXPECT_EQ(run_cli(dir, {"detect", tow, "--no-such-option"}).rc, 1);     // unknown option
  EXPECT_EQ(run_cli(dir, {"detect", tow, "-t", "-2"}).rc, 1);             // negative threads
  EXPECT_EQ(run_cli(dir, {"detect", tow, "-t", "two"}).rc, 1);            // not a number
  EXPECT_EQ(run_cli(dir, {"detect", tow, "--json"}).rc, 1);               // option without value
  EXPECT_EQ(run_cli(dir, {"no-such-command", tow}).rc, 1);
  EXPECT_EQ(run_cli(dir, {"-q", "detect", tow}).rc, 0);                   // and the same, well formed
}

}  // namespace
}  // namespace rve
