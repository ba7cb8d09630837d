// `mpirun -np K rverepair repair|detect ...` (parallel/distributed.h): for
// K = 1, 2, 3 (--oversubscribe: the machine may have fewer cores) the HDF5
// and XDMF files are the bytes of the plain single-process run, the JSON
// report is the same timings aside, the printed table and the exit code are
// the same; on a TexGen set, a generated RVE and a constructed input with a
// self-intersecting tow (exit code 3). Errors on the ranks end the job with
// the single-process exit code (input 2, output 4), printed once, no hang
// (every run is under `timeout`). Commands that are not distributed
// (generate) run on rank 0 alone.
//
// Needs `mpirun` on PATH; skipped with a message when it is not there.
#include "cli_run.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace rve {
namespace {

using nlohmann::json;

bool have_mpirun() { return std::system("command -v mpirun >/dev/null 2>&1") == 0; }

class Mpi : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_mpirun()) GTEST_SKIP() << "mpirun not found on PATH: MPI runs not tested";
    // OpenMPI refuses to start as root without these (ctest sets them too).
    setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
    setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  }
};

// ranks 0: the plain binary; otherwise under mpirun. Each run in its own
// folder of `dir` so the outputs have the same names (the .xmf names its .h5).
test::CliResult run_ranks(int ranks, const test::TempDir& dir, const std::vector<std::string>& args) {
  if (ranks == 0) return test::run_program(RVE_CLI, dir, args);
  std::vector<std::string> a = {"120", "mpirun", "--oversubscribe", "-np", std::to_string(ranks), RVE_CLI};
  a.insert(a.end(), args.begin(), args.end());
  return test::run_program("timeout", dir, a);
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  json j = json::parse(in);
  return j;
}

json without_timings(json j) {
  EXPECT_TRUE(j.contains("timings_s"));
  EXPECT_TRUE(j.contains("resources"));
  j.erase("timings_s");
  j.erase("resources");  // (the run's, as the timings)
  return j;
}

// Runs `command inputs... <outputs in k<K>/>` at 0 (plain), 1, 2, 3 ranks and
// compares everything with the plain run.
void expect_same_at_rank_counts(const std::string& command, const std::vector<std::string>& inputs,
                                int expected_rc, const std::string& tag) {
  test::TempDir dir("mpi_" + tag);
  const bool repair = command == "repair";
  std::string base_out, base_json, base_h5, base_xmf;
  for (int k : {0, 1, 2, 3}) {
    const std::string sub = dir.file("k" + std::to_string(k));
    std::filesystem::create_directories(sub);
    std::vector<std::string> args = {"-t", "1", command};
    args.insert(args.end(), inputs.begin(), inputs.end());
    const std::string h5 = sub + (repair ? "/out.h5" : "/curves.h5");
    args.insert(args.end(), {repair ? "-o" : "--curves", h5, "--json", sub + "/report.json"});
    const test::CliResult r = run_ranks(k, dir, args);
    ASSERT_EQ(r.rc, expected_rc) << tag << " at " << k << " ranks: " << r.err;
    const std::string xmf = h5.substr(0, h5.size() - 3) + ".xmf";
    const json j = read_json(sub + "/report.json");
    if (k == 0) {
      base_out = r.out, base_json = without_timings(j).dump(), base_h5 = test::read_bytes(h5);
      base_xmf = test::read_bytes(xmf);
      EXPECT_FALSE(j["timings_s"].contains("mpi"));
      EXPECT_GT(j["resources"]["peak_memory_bytes"].get<int64_t>(), 0);
      EXPECT_FALSE(j["resources"].contains("peak_memory_bytes_per_rank"));
      continue;
    }
    EXPECT_EQ(r.out, base_out) << tag << ": the table at " << k << " ranks";
    EXPECT_EQ(without_timings(j).dump(), base_json) << tag << ": the JSON at " << k << " ranks";
    EXPECT_TRUE(test::read_bytes(h5) == base_h5) << tag << ": the HDF5 bytes at " << k << " ranks";
    EXPECT_TRUE(test::read_bytes(xmf) == base_xmf) << tag << ": the XDMF bytes at " << k << " ranks";
    if (k > 1) {
      ASSERT_TRUE(j["timings_s"].contains("mpi")) << tag;
      EXPECT_EQ(j["timings_s"]["mpi"]["ranks"], k);
      EXPECT_EQ(j["timings_s"]["mpi"]["detect_busy"].size(), static_cast<size_t>(k));
      // Every rank's peak, and the largest as the run's.
      const json& res = j["resources"];
      ASSERT_EQ(res["peak_memory_bytes_per_rank"].size(), static_cast<size_t>(k)) << tag;
      EXPECT_EQ(res["ranks"], k);
      int64_t most = 0;
      for (const json& p : res["peak_memory_bytes_per_rank"]) {
        EXPECT_GT(p.get<int64_t>(), 0) << tag;
        most = std::max(most, p.get<int64_t>());
      }
      EXPECT_EQ(res["peak_memory_bytes"].get<int64_t>(), most) << tag;
    } else {
      EXPECT_FALSE(j["timings_s"].contains("mpi"));  // one rank: the plain path
    }
  }
}

TEST_F(Mpi, TexGenTwillSameFilesAtOneTwoThreeRanks) {
  const std::vector<std::string> files = test::texgen_files("twill_2_2_4x4", 8);
  expect_same_at_rank_counts("repair", files, 0, "twill_repair");
  expect_same_at_rank_counts("detect", files, 0, "twill_detect");
}

// The clipped plain weave: the quality stage finds the contacts the embedded
// meshes already have and starts again (parallel/improve.cpp), a branch every
// rank must take alike. Exit code 3: open curves at the cut faces.
TEST_F(Mpi, ClippedPlainWeaveSameFilesAtOneTwoThreeRanks) {
  const std::vector<std::string> files = test::texgen_files("plain_weave_2x2", 4, true);
  expect_same_at_rank_counts("repair", files, 3, "clipped_repair");
}

TEST_F(Mpi, GeneratedRveSameFilesAtOneTwoThreeRanks) {
  test::TempDir dir("mpi_gen");
  const std::string rve = dir.file("plain.h5");
  const test::CliResult g =
      test::run_program(RVE_CLI, dir, {"-q", "generate", "--weave", "plain", "--warp", "4", "--weft", "4", "-o", rve});
  ASSERT_EQ(g.rc, 0) << g.err;
  // generate is not distributed: under mpirun rank 0 alone writes the file.
  const std::string rve2 = dir.file("plain_mpi.h5");
  const test::CliResult g2 =
      run_ranks(2, dir, {"-q", "generate", "--weave", "plain", "--warp", "4", "--weft", "4", "-o", rve2});
  ASSERT_EQ(g2.rc, 0) << g2.err;
  EXPECT_TRUE(test::read_bytes(rve2) == test::read_bytes(rve));
  expect_same_at_rank_counts("repair", {rve}, 0, "gen_repair");
  expect_same_at_rank_counts("detect", {rve}, 0, "gen_detect");
}

// One tow of two overlapping cubes (it intersects itself: refused, exit 3),
// a bar through it and a pair of crossing boxes elsewhere.
std::string obj_of(const std::vector<Tow>& parts) {
  std::string s;
  int32_t base = 1;
  for (const Tow& t : parts) {
    for (const Vec3& v : t.vertices) s += "v " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) + "\n";
    for (const Tri& f : t.triangles) {
      s += "f " + std::to_string(f[0] + base) + " " + std::to_string(f[1] + base) + " " + std::to_string(f[2] + base) + "\n";
    }
    base += static_cast<int32_t>(t.vertices.size());
  }
  return s;
}

TEST_F(Mpi, SelfIntersectingInputSameFindings) {
  test::TempDir dir("mpi_twin");
  const std::vector<std::string> files = {
      dir.write("a_twin.obj", obj_of({test::make_cube(Vec3(0, 0, 0), 1.0), test::make_cube(Vec3(0.375, 0.25, 0.5), 1.0)})),
      dir.write("b_bar.obj", obj_of({test::make_box(Vec3(-0.5, 0.125, 0.125), Vec3(0.5, 0.25, 0.1875))})),
      dir.write("c_x.obj", obj_of({test::make_cube(Vec3(3, 0.125, 0.25), 1.0)})),
      dir.write("d_y.obj", obj_of({test::make_box(Vec3(3.5, 0.3125, 0.25), Vec3(4.75, 0.625, 0.75))}))};
  expect_same_at_rank_counts("repair", files, 3, "twin_repair");
  expect_same_at_rank_counts("detect", files, 3, "twin_detect");
}

TEST_F(Mpi, InputErrorEndsEveryRankWithCodeTwoPrintedOnce) {
  test::TempDir dir("mpi_bad");
  const std::string bad = test::data_path("malformed/obj_index_out_of_range.obj");
  const test::CliResult plain = run_ranks(0, dir, {"repair", bad, "-o", dir.file("o.h5")});
  ASSERT_EQ(plain.rc, 2) << plain.err;
  const test::CliResult r = run_ranks(2, dir, {"repair", bad, "-o", dir.file("o.h5")});
  EXPECT_EQ(r.rc, 2) << r.err;
  // The message (it names the file) is printed by rank 0 only.
  const std::string name = "obj_index_out_of_range.obj";
  const size_t first = r.err.find(name);
  ASSERT_NE(first, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(name, first + 1), std::string::npos) << "printed twice: " << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o.h5")));
}

// A usage error found with the outputs (--export-dir naming the input
// folder) is exit code 1 under mpirun too (the first version of the
// rank-0 checks gave the other ranks a copy of it, exit code 5).
TEST_F(Mpi, AUsageErrorOfTheOutputsIsCodeOneOnEveryRank) {
  test::TempDir dir("mpi_usage");
  const std::string in = test::data_path("texgen/plain_weave_2x2");
  const std::vector<std::string> args = {"-q", "repair", in, "-o", dir.file("o.h5"), "--export-dir", in};
  const test::CliResult plain = run_ranks(0, dir, args);
  ASSERT_EQ(plain.rc, 1) << plain.err;
  const test::CliResult r = run_ranks(2, dir, args);
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o.h5")));
}

TEST_F(Mpi, OutputErrorEndsEveryRankWithCodeFour) {
  test::TempDir dir("mpi_out");
  const std::vector<std::string> files = test::texgen_files("twill_2_2_4x4", 8);
  std::vector<std::string> args = {"-q", "repair"};
  args.insert(args.end(), files.begin(), files.end());
  args.insert(args.end(), {"-o", dir.file("no_such_folder/o.h5")});
  const test::CliResult plain = run_ranks(0, dir, args);
  ASSERT_EQ(plain.rc, 4) << plain.err;
  const test::CliResult r = run_ranks(3, dir, args);
  EXPECT_EQ(r.rc, 4) << r.err;
}

}  // namespace
}  // namespace rve
