// `rverepair check` end to end: the table, the JSON, the exit codes, --fix
// (never silent, never in place), --self-intersections, --quiet, bad input.
#include "cli_run.h"
#include "core/rve.h"
#include "io/mesh_formats.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <sys/stat.h>
#include <unistd.h>

namespace rve {
namespace {

using nlohmann::json;

test::CliResult run(const test::TempDir& dir, const std::vector<std::string>& args) {
  return test::run_program(RVE_CLI, dir, args);
}

json read_json(const std::string& path) { return test::read_json_file(path); }

std::string write_obj(const test::TempDir& dir, const std::string& name, const Tow& t) {
  const std::string path = dir.file(name);
  io::write_mesh_file(path, t, io::MeshFormat::kObj);
  return path;
}

TEST(CliCheck, TexGenTwillIsUsableAndJsonIsThreadIndependent) {
  test::TempDir dir("check_texgen");
  std::vector<std::string> args = test::texgen_files("twill_2_2_4x4", 8);
  args.insert(args.begin(), "check");
  std::vector<std::string> a1 = args, a2 = args;
  for (auto* a : {&a1, &a2}) a->insert(a->end(), {"--json", dir.file(a == &a1 ? "1.json" : "2.json")});
  a1.insert(a1.end(), {"-t", "1"});
  a2.insert(a2.end(), {"-t", "2"});
  const test::CliResult r1 = run(dir, a1);
  ASSERT_EQ(r1.rc, 0) << r1.err;
  EXPECT_NE(r1.out.find("8 tows, 8 usable"), std::string::npos) << r1.out;
  ASSERT_EQ(run(dir, a2).rc, 0);
  const json j = read_json(dir.file("1.json"));
  EXPECT_EQ(j, read_json(dir.file("2.json")));
  EXPECT_TRUE(j["usable"].get<bool>());
  ASSERT_EQ(j["tows"].size(), 8u);
  int64_t triangles = 0;
  for (const json& t : j["tows"]) {
    EXPECT_TRUE(t["closed"].get<bool>());
    EXPECT_TRUE(t["outward"].get<bool>());
    EXPECT_EQ(t["shells"].get<int>(), 1);
    EXPECT_GT(t["volume"].get<double>(), 0);
    EXPECT_GT(t["quality"]["min_angle_deg"].get<double>(), 0);
    triangles += t["triangles"].get<int64_t>();
  }
  EXPECT_EQ(triangles, 27808);  // the data README's figure
}

TEST(CliCheck, OpenCubeIsRefusedWithTheReason) {
  test::TempDir dir("check_open");
  Tow cube = test::make_cube(Vec3(0, 0, 0), 1.0);
  cube.triangles.pop_back();  // half of one face gone: 3 boundary edges
  const std::string obj = write_obj(dir, "open.obj", cube);
  const test::CliResult r = run(dir, {"check", obj, "--json", dir.file("r.json")});
  EXPECT_EQ(r.rc, 3) << r.err;
  const json j = read_json(dir.file("r.json"));
  EXPECT_FALSE(j["usable"].get<bool>());
  EXPECT_EQ(j["unusable_tows"].get<int>(), 1);
  const json& t = j["tows"][0];
  EXPECT_FALSE(t["closed"].get<bool>());
  EXPECT_EQ(t["boundary_edges"].get<int>(), 3);
  ASSERT_FALSE(t["reasons"].empty());
  EXPECT_NE(t["reasons"][0].get<std::string>().find("boundary"), std::string::npos) << t["reasons"];
  EXPECT_NE(r.out.find("boundary"), std::string::npos) << r.out;
}

TEST(CliCheck, FixFlipsOneTriangleIntoANewFileAndSaysSo) {
  test::TempDir dir("check_fix");
  Tow cube = test::make_cube(Vec3(0, 0, 0), 1.0);
  std::swap(cube.triangles[5][1], cube.triangles[5][2]);  // one triangle flipped
  const std::string obj = write_obj(dir, "flipped.obj", cube);
  const std::string before = test::read_bytes(obj);

  EXPECT_EQ(run(dir, {"check", obj}).rc, 3);
  EXPECT_EQ(run(dir, {"check", obj, "--fix"}).rc, 1);  // --fix needs -o: never in place
  const std::string fixed = dir.file("fixed.h5");
  const test::CliResult r = run(dir, {"check", obj, "--fix", "-o", fixed, "--json", dir.file("f.json")});
  EXPECT_EQ(r.rc, 0) << r.err;  // the report describes the fixed mesh
  const json j = read_json(dir.file("f.json"));
  EXPECT_EQ(j["tows"][0]["fixed"]["triangles_flipped"].get<int>(), 1);
  EXPECT_NE(r.out.find("fixed: 1 triangles flipped"), std::string::npos) << r.out;
  EXPECT_EQ(test::read_bytes(obj), before);  // the input is untouched

  const test::CliResult again = run(dir, {"check", fixed, "--json", dir.file("g.json")});
  EXPECT_EQ(again.rc, 0) << again.err;
  EXPECT_TRUE(read_json(dir.file("g.json"))["tows"][0]["consistently_oriented"].get<bool>());

  // An output that names an input is refused (exit 4), the input kept.
  const std::string h5_before = test::read_bytes(fixed);
  const test::CliResult clash = run(dir, {"check", fixed, "--fix", "-o", fixed});
  EXPECT_EQ(clash.rc, 4) << clash.err;
  EXPECT_EQ(test::read_bytes(fixed), h5_before);
}

TEST(CliCheck, SelfIntersectingTowIsReported) {
  test::TempDir dir("check_self");
  // Two overlapping cubes in one tow: closed and oriented, but it crosses itself.
  Tow t = test::make_cube(Vec3(0, 0, 0), 1.0);
  const Tow b = test::make_cube(Vec3(0.5, 0.5, 0.5), 1.0);
  const int32_t base = static_cast<int32_t>(t.vertices.size());
  t.vertices.insert(t.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (Tri f : b.triangles) t.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  const std::string obj = write_obj(dir, "self.obj", t);
  EXPECT_EQ(run(dir, {"check", obj}).rc, 0);  // without the flag only validation runs
  const test::CliResult r = run(dir, {"check", obj, "--self-intersections", "--json", dir.file("s.json")});
  EXPECT_EQ(r.rc, 3) << r.err;
  const json j = read_json(dir.file("s.json"));
  ASSERT_EQ(j["self_intersections"].size(), 1u);
  EXPECT_EQ(j["self_intersections"][0]["tow"].get<int>(), 0);
  EXPECT_GT(j["self_intersections"][0]["triangle_pairs"].get<int>(), 0);
  EXPECT_NE(r.out.find("intersects itself"), std::string::npos) << r.out;
}

TEST(CliCheck, MalformedInputNamesTheFileAndExitsTwo) {
  test::TempDir dir("check_bad");
  const std::string bad = test::data_path("malformed/obj_index_out_of_range.obj");
  const test::CliResult r = run(dir, {"check", bad});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("obj_index_out_of_range.obj"), std::string::npos) << r.err;
  const test::CliResult missing = run(dir, {"check", dir.file("nope.stl")});
  EXPECT_EQ(missing.rc, 2);
  EXPECT_NE(missing.err.find("nope.stl"), std::string::npos) << missing.err;
  EXPECT_EQ(run(dir, {"check"}).rc, 1);  // no input: usage
}

// A device or a FIFO given as an input (a link named yarn.stl to /dev/zero,
// a FIFO no one writes to) is refused at once, named; before 0.4.13 the
// input's hashing read /dev/zero forever, and opening the FIFO waited for a
// writer forever.
TEST(CliCheck, DeviceOrFifoInputIsRefusedNotReadForever) {
  test::TempDir dir("check_device");
  const std::string zero = dir.file("yarn.stl"), fifo = dir.file("pipe.obj");
  ASSERT_EQ(::symlink("/dev/zero", zero.c_str()), 0);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& in : {zero, fifo}) {
    const test::CliResult r = run(dir, {"check", in});
    EXPECT_EQ(r.rc, 2) << in;
    EXPECT_NE(r.err.find(in + ": not a regular file (a device, FIFO or socket)"), std::string::npos) << r.err;
  }
  // In a folder such entries are no mesh files: skipped.
  write_obj(dir, "cube.obj", test::make_cube(Vec3(0, 0, 0), 1.0));
  const test::CliResult folder = run(dir, {"check", dir.file("")});
  EXPECT_EQ(folder.rc, 0) << folder.err;
  EXPECT_NE(folder.out.find("1 tows, 1 usable"), std::string::npos) << folder.out;
}

// Option numbers: NaN is refused (CLI11's range checks let it through:
// `--tolerance nan` ran), and the message says what is wanted in words
// (CLI11 wrote the bound out as DBL_MAX in full).
TEST(CliCheck, OptionNumbersRefuseNanAndSayWhatIsWanted) {
  test::TempDir dir("check_numbers");
  const std::string obj = write_obj(dir, "cube.obj", test::make_cube(Vec3(0, 0, 0), 1.0));
  const std::string out = dir.file("o.h5");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"-t", "-1", "check", obj}, "--threads: '-1' is not a number in [0, 65536]"},
      {{"-t", "nan", "check", obj}, "--threads: 'nan' is not a number in [0, 65536]"},
      {{"--progress-interval", "0", "check", obj}, "--progress-interval: '0' is not a finite number > 0"},
      {{"repair", obj, "-o", out, "--tolerance", "nan"}, "--tolerance: 'nan' is not a number in [0, 0.5]"},
      {{"repair", obj, "-o", out, "--tolerance", "0.7"}, "--tolerance: '0.7' is not a number in [0, 0.5]"},
      {{"repair", obj, "-o", out, "--max-volume-change", "NaN"}, "'NaN' is not a number in [0, 0.01]"},
      {{"repair", obj, "-o", out, "--max-aspect", "inf"}, "--max-aspect: 'inf' is not a finite number > 0"},
      {{"repair", obj, "-o", out, "--max-aspect", "ten"}, "--max-aspect: 'ten' is not a number"},
      {{"repair", obj, "-o", out, "--gzip", "12"}, "--gzip: '12' is not a number in [0, 9]"},
  };
  for (const auto& [args, says] : cases) {
    const test::CliResult r = run(dir, args);
    EXPECT_EQ(r.rc, 1) << says;
    EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("179769313486"), std::string::npos) << r.err;  // no DBL_MAX written out
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  // The bounds themselves pass.
  EXPECT_EQ(run(dir, {"-q", "repair", obj, "-o", out, "--tolerance", "0.5", "--gzip", "9"}).rc, 0);
}

TEST(CliCheck, QuietPrintsNothingOnSuccess) {
  test::TempDir dir("check_quiet");
  const std::string obj = write_obj(dir, "cube.obj", test::make_cube(Vec3(0, 0, 0), 1.0));
  const test::CliResult r = run(dir, {"--quiet", "check", obj});
  EXPECT_EQ(r.rc, 0);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const test::CliResult after = run(dir, {"check", obj, "-q"});  // also after the command
  EXPECT_TRUE(after.out.empty()) << after.out;
}

}  // namespace
}  // namespace rve
