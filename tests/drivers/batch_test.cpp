// `rverepair batch` end to end: every job's outputs equal those of the direct
// subcommand byte for byte; a failing job is reported with its exit code and
// message while the others finish; a rerun skips complete jobs (outputs left
// untouched) and reruns a job whose input bytes or options changed; invalid
// job files are input errors; a job past --timeout is killed and reported;
// under mpirun the ranks share the jobs and rank 0 writes the merged report.
#include "cli_run.h"
#include "texgen_data.h"
#include "test_common.h"

#include "core/improve.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

namespace rve {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

test::CliResult run(const test::TempDir& dir, const std::vector<std::string>& args) {
  return test::run_program(RVE_CLI, dir, args);
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return in.good() ? json::parse(in) : json();
}

// A small plain weave (4 x 4 yarns, 16 crossing pairs); `overlap` changes the
// geometry, so two overlaps give two different inputs.
void generate(const test::TempDir& dir, const std::string& out, const std::string& overlap) {
  const test::CliResult r = run(dir, {"generate", "--weave", "plain", "--warp", "4", "--weft", "4",
                                      "--points-per-section", "12", "--sections-per-spacing", "8", "--width",
                                      "0.6", "--overlap", overlap, "-q", "-o", out});
  ASSERT_EQ(r.rc, 0) << r.err;
}

std::vector<std::string> names(const json& list) {
  std::vector<std::string> v;
  for (const json& e : list) v.push_back(e.get<std::string>());
  return v;
}

const json& job_named(const json& report, const std::string& name) {
  for (const json& j : report["jobs"]) {
    if (j["name"] == name) return j;
  }
  static const json none;
  ADD_FAILURE() << "no job " << name;
  return none;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// The three-job file of the main test: a, a missing input, b.
json three_jobs(const test::TempDir& dir, bool b_no_self_check = false) {
  json b = {{"name", "b"}, {"inputs", {dir.file("b.h5")}}, {"output", "out/b.h5"}, {"json", "out/b.json"}};
  if (b_no_self_check) b["no_self_check"] = true;
  return {{"defaults", {{"command", "repair"}}},
          {"jobs",
           {{{"name", "a"}, {"inputs", {dir.file("a.h5")}}, {"output", "out/a.h5"}},
            {{"name", "missing"}, {"inputs", {dir.file("no_such_input.h5")}}, {"output", "out/missing.h5"}},
            b}}};
}

TEST(CliBatch, RunsJobsLikeTheSubcommandsReportsFailuresAndSkipsCompleteOnes) {
  test::TempDir dir("batch_main");
  generate(dir, dir.file("a.h5"), "0.1");
  generate(dir, dir.file("b.h5"), "0.15");
  fs::create_directories(dir.file("out"));
  fs::create_directories(dir.file("direct"));
  write_text(dir.file("jobs.json"), three_jobs(dir).dump(1));

  // First run: two jobs succeed, the missing input fails with exit code 2,
  // the batch with 3.
  test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r1.json"), "-q"});
  ASSERT_EQ(r.rc, 3) << r.err;
  json rep = read_json(dir.file("r1.json"));
  EXPECT_EQ(names(rep["ok"]), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(names(rep["failed"]), std::vector<std::string>{"missing"});
  EXPECT_TRUE(rep["skipped"].empty());
  EXPECT_EQ(rep["exit_code"], 3);
  const json& missing = job_named(rep, "missing");
  EXPECT_EQ(missing["exit_code"], 2);
  EXPECT_NE(missing["message"].get<std::string>().find("no_such_input.h5"), std::string::npos) << missing;
  EXPECT_NE(missing["message"].get<std::string>().find("no such file"), std::string::npos) << missing;
  EXPECT_FALSE(fs::exists(dir.file("out/missing.h5")));
  EXPECT_FALSE(fs::exists(dir.file("out/missing.h5.done")));

  // The outputs are those of a direct `rverepair repair`, byte for byte.
  for (const std::string t : {"a", "b"}) {
    const test::CliResult d = run(dir, {"repair", dir.file(t + ".h5"), "-o", dir.file("direct/" + t + ".h5"), "-q"});
    ASSERT_EQ(d.rc, 0) << d.err;
    EXPECT_EQ(test::read_bytes(dir.file("out/" + t + ".h5")), test::read_bytes(dir.file("direct/" + t + ".h5")))
        << t;
    EXPECT_EQ(test::read_bytes(dir.file("out/" + t + ".xmf")), test::read_bytes(dir.file("direct/" + t + ".xmf")))
        << t;
    EXPECT_TRUE(fs::exists(dir.file("out/" + t + ".h5.done"))) << t;
  }
  EXPECT_EQ(read_json(dir.file("out/b.json"))["intersecting_pairs"], 16);
  // Each job's peak memory (its process's, wait4), at least what its own
  // report saw; a job that failed on its input has one too.
  EXPECT_GE(job_named(rep, "b")["peak_memory_bytes"].get<int64_t>(),
            read_json(dir.file("out/b.json"))["resources"]["peak_memory_bytes"].get<int64_t>());
  EXPECT_GT(job_named(rep, "a")["peak_memory_bytes"].get<int64_t>(), 0);
  EXPECT_GT(missing["peak_memory_bytes"].get<int64_t>(), 0);

  // Rerun: a and b are complete and skipped; their files are not rewritten
  // (their times stay: the products' as they were, the record's as set to
  // an old value; a product's time is part of the record since 0.4.15).
  const auto old = fs::file_time_type::clock::now() - std::chrono::hours(24);
  const std::vector<std::string> made = {"out/a.h5", "out/a.xmf", "out/b.h5", "out/b.json", "out/a.h5.done"};
  fs::last_write_time(dir.file("out/a.h5.done"), old);
  std::vector<fs::file_time_type> times;
  for (const std::string& f : made) times.push_back(fs::last_write_time(dir.file(f)));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r2.json"), "-q"});
  ASSERT_EQ(r.rc, 3) << r.err;
  rep = read_json(dir.file("r2.json"));
  EXPECT_EQ(names(rep["skipped"]), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(names(rep["failed"]), std::vector<std::string>{"missing"});
  EXPECT_TRUE(rep["ok"].empty());
  for (size_t k = 0; k < made.size(); ++k) EXPECT_EQ(fs::last_write_time(dir.file(made[k])), times[k]) << made[k];

  // New bytes in a's input: a runs again (and matches a direct repair of the
  // new input), b is still skipped.
  generate(dir, dir.file("a.h5"), "0.12");
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r3.json"), "-q"});
  ASSERT_EQ(r.rc, 3) << r.err;
  rep = read_json(dir.file("r3.json"));
  EXPECT_EQ(names(rep["ok"]), std::vector<std::string>{"a"});
  EXPECT_EQ(names(rep["skipped"]), std::vector<std::string>{"b"});
  EXPECT_NE(fs::last_write_time(dir.file("out/a.h5")), times[0]);
  ASSERT_EQ(run(dir, {"repair", dir.file("a.h5"), "-o", dir.file("direct/a.h5"), "-q"}).rc, 0);
  EXPECT_EQ(test::read_bytes(dir.file("out/a.h5")), test::read_bytes(dir.file("direct/a.h5")));

  // Changed options of b: b runs again. A product that went missing: a runs again.
  write_text(dir.file("jobs.json"), three_jobs(dir, true).dump(1));
  fs::remove(dir.file("out/a.xmf"));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r4.json"), "-q"});
  ASSERT_EQ(r.rc, 3) << r.err;
  rep = read_json(dir.file("r4.json"));
  EXPECT_EQ(names(rep["ok"]), (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(rep["skipped"].empty());
  EXPECT_TRUE(fs::exists(dir.file("out/a.xmf")));

  // --force runs complete jobs too; two at once give the same bytes.
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r5.json"), "-q", "--force", "--jobs", "2"});
  EXPECT_EQ(names(read_json(dir.file("r5.json"))["ok"]), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(test::read_bytes(dir.file("out/a.h5")), test::read_bytes(dir.file("direct/a.h5")));
}

// A product rewritten in place with the same size makes its job run again
// (until 0.4.15 only sizes were compared); files in the export folder that
// the run did not write are not its products: they are named in a warning,
// and changing them later leaves the job complete (until 0.4.15 every tow_*
// file there was a product, so a stale tow of an earlier run was one).
TEST(CliBatch, ProductsAreKnownBySizeAndTimeAndStaleExportsAreNotProducts) {
  test::TempDir dir("batch_products");
  generate(dir, dir.file("a.h5"), "0.1");
  fs::create_directories(dir.file("out/tows"));
  write_text(dir.file("out/tows/tow_99.obj"), "# a tow of an earlier run\n");
  const json jobs = {{{"name", "a"},
                      {"command", "repair"},
                      {"inputs", {dir.file("a.h5")}},
                      {"output", "out/a.h5"},
                      {"json", "out/a.json"},
                      {"export_dir", "out/tows"},
                      {"export_format", "obj"}}};
  write_text(dir.file("jobs.json"), jobs.dump(1));
  test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r1.json")});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("a: 1 file in " + dir.file("out/tows") + " not written by this run (first " +
                       dir.file("out/tows/tow_99.obj") + "): not its products"),
            std::string::npos)
      << r.err;
  const json done = read_json(dir.file("out/a.h5.done"));
  std::vector<std::string> products;
  for (const json& p : done["products"]) products.push_back(fs::path(p["path"].get<std::string>()).filename().string());
  EXPECT_EQ(std::count(products.begin(), products.end(), "tow_99.obj"), 0);
  EXPECT_EQ(std::count(products.begin(), products.end(), "tow_0.obj"), 1);
  EXPECT_EQ(std::count(products.begin(), products.end(), "a.json"), 1);

  // The stale file changes: still complete.
  write_text(dir.file("out/tows/tow_99.obj"), "# another tow of an earlier run\n");
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r2.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(names(read_json(dir.file("r2.json"))["skipped"]), std::vector<std::string>{"a"});

  // The report rewritten with the same bytes (the same size, a new time): run again.
  const std::string report = test::read_bytes(dir.file("out/a.json"));
  const auto before = fs::last_write_time(dir.file("out/a.json"));
  write_text(dir.file("out/a.json"), report);
  fs::last_write_time(dir.file("out/a.json"), before + std::chrono::seconds(1));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r3.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(names(read_json(dir.file("r3.json"))["ok"]), std::vector<std::string>{"a"});
  // (Rewritten by the run: the time moved on from the one set.)
  EXPECT_NE(fs::last_write_time(dir.file("out/a.json")), before + std::chrono::seconds(1));

  // Replaced by another file with the same bytes and the same time (a file
  // system keeping times to the second, within one): the inode tells.
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r4.json"), "-q"});
  ASSERT_EQ(names(read_json(dir.file("r4.json"))["skipped"]), std::vector<std::string>{"a"});
  const auto at = fs::last_write_time(dir.file("out/tows/tow_0.obj"));
  fs::copy_file(dir.file("out/tows/tow_0.obj"), dir.file("out/tows/copy.tmp"));
  fs::last_write_time(dir.file("out/tows/copy.tmp"), at);
  fs::rename(dir.file("out/tows/copy.tmp"), dir.file("out/tows/tow_0.obj"));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r5.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(names(read_json(dir.file("r5.json"))["ok"]), std::vector<std::string>{"a"});

  // An export_dir spelled with a trailing separator: its reruns are skipped
  // too (the first record of 0.4.15 compared folders as spelled).
  json slash = jobs;
  slash[0]["export_dir"] = "out/tows/";
  write_text(dir.file("jobs.json"), slash.dump(1));
  ASSERT_EQ(run(dir, {"batch", dir.file("jobs.json"), "-q"}).rc, 0);
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r6.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(names(read_json(dir.file("r6.json"))["skipped"]), std::vector<std::string>{"a"});
}

TEST(CliBatch, DetectAndCheckJobsMatchTheDirectCommands) {
  test::TempDir dir("batch_commands");
  generate(dir, dir.file("a.h5"), "0.1");
  const json jobs = json::array(
      {{{"command", "detect"}, {"inputs", dir.file("a.h5")}, {"json", "det.json"}, {"output", "curves.h5"}},
       {{"command", "check"}, {"inputs", {dir.file("a.h5")}}, {"json", "check.json"}, {"output", "fixed.h5"}},
       {{"command", "check"}, {"inputs", {dir.file("a.h5")}}, {"json", "check_only.json"}}});
  write_text(dir.file("jobs.json"), jobs.dump());
  test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err << r.out;
  EXPECT_EQ(read_json(dir.file("r.json"))["ok"].size(), 3u);

  ASSERT_EQ(run(dir, {"detect", dir.file("a.h5"), "--json", dir.file("d.json"), "--curves", dir.file("c.h5"), "-q"}).rc,
            0);
  ASSERT_EQ(run(dir, {"check", dir.file("a.h5"), "--json", dir.file("k.json"), "--fix", "-o", dir.file("f.h5"), "-q"})
                .rc,
            0);
  EXPECT_EQ(test::read_bytes(dir.file("curves.h5")), test::read_bytes(dir.file("c.h5")));
  EXPECT_EQ(test::read_bytes(dir.file("fixed.h5")), test::read_bytes(dir.file("f.h5")));
  json a = read_json(dir.file("det.json")), b = read_json(dir.file("d.json"));
  for (json* x : {&a, &b}) x->erase("timings_s"), x->erase("resources");
  EXPECT_EQ(a, b);
  ASSERT_EQ(run(dir, {"check", dir.file("a.h5"), "--json", dir.file("k_only.json"), "-q"}).rc, 0);
  json c = read_json(dir.file("check_only.json")), k = read_json(dir.file("k_only.json"));
  c.erase("timings_s");
  k.erase("timings_s");
  EXPECT_EQ(c, k);
  EXPECT_TRUE(fs::exists(dir.file("check_only.json.done")));  // no output: the record sits by the report

  // All three are complete on a rerun.
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r2.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(read_json(dir.file("r2.json"))["skipped"].size(), 3u);
}

TEST(CliBatch, ResolveJobsMatchTheDirectCommand) {
  test::TempDir dir("batch_resolve");
  generate(dir, dir.file("a.h5"), "0.1");
  fs::create_directories(dir.file("out"));
  write_text(dir.file("jobs.json"),
             json({{{"name", "split"}, {"inputs", {dir.file("a.h5")}}, {"output", "out/split.h5"}, {"resolve", "split"}},
                   {{"name", "priority"}, {"inputs", {dir.file("a.h5")}}, {"output", "out/priority.h5"},
                    {"resolve", "priority"}}})
                 .dump(1));
  const test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const std::string mode : {"split", "priority"}) {
    const std::string direct = dir.file("direct_" + mode + ".h5");
    const test::CliResult d = run(dir, {"repair", dir.file("a.h5"), "-o", direct, "--resolve", mode, "-q"});
    ASSERT_EQ(d.rc, 0) << d.err;
    EXPECT_EQ(test::read_bytes(dir.file("out/" + mode + ".h5")), test::read_bytes(direct)) << mode;
  }
  // The two modes give different tows (split moves the interfaces).
  EXPECT_NE(test::read_bytes(dir.file("out/split.h5")), test::read_bytes(dir.file("out/priority.h5")));
}

// --max-volume-change (and the job key): the bound is reported, kept, and the
// job gives the direct command's bytes; a tighter bound changes the output.
TEST(CliBatch, VolumeBoundJobsMatchTheDirectCommandAndHoldTheBound) {
  test::TempDir dir("batch_volume");
  generate(dir, dir.file("a.h5"), "0.1");
  fs::create_directories(dir.file("out"));
  write_text(dir.file("jobs.json"), json({{{"inputs", {dir.file("a.h5")}}, {"output", "out/tight.h5"},
                                           {"json", "out/tight.json"}, {"max_volume_change", 1e-5}}})
                                        .dump(1));
  const test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string direct = dir.file("direct.h5"), loose = dir.file("loose.h5");
  ASSERT_EQ(run(dir, {"repair", dir.file("a.h5"), "-o", direct, "--max-volume-change", "1e-5", "-q"}).rc, 0);
  EXPECT_EQ(test::read_bytes(dir.file("out/tight.h5")), test::read_bytes(direct));
  const json tight = test::read_json_file(dir.file("out/tight.json"));
  EXPECT_EQ(tight["improvement"]["volume_budget"].get<double>(), 1e-5);
  EXPECT_LE(tight["improvement"]["max_relative_volume_change"].get<double>(), 1e-5 * (1 + 1e-9));
  const test::CliResult d = run(dir, {"repair", dir.file("a.h5"), "-o", loose, "--json", dir.file("loose.json"), "-q"});
  ASSERT_EQ(d.rc, 0) << d.err;
  const json def = test::read_json_file(dir.file("loose.json"));
  ImproveOptions io;  // the CLI's default job resolves: the flips' share is kResolvingFlipVolumeChange
  io.max_flip_volume_change = kResolvingFlipVolumeChange;
  EXPECT_EQ(def["improvement"]["volume_budget"].get<double>(), io.total_volume_change());
  EXPECT_GT(def["improvement"]["max_relative_volume_change"].get<double>(), 1e-5);  // the bound binds
  EXPECT_NE(test::read_bytes(loose), test::read_bytes(direct));
  EXPECT_NE(run(dir, {"repair", dir.file("a.h5"), "-o", loose, "--max-volume-change", "0.5", "-q"}).rc, 0);
}

// A job's `gmsh` key: the files of a direct `repair --gmsh`, byte for byte;
// both are products (a rerun skips the job, and runs it again when the .geo
// is gone).
TEST(CliBatch, GmshJobsMatchTheDirectCommandAndCountTheGeoAsAProduct) {
  test::TempDir dir("batch_gmsh");
  generate(dir, dir.file("a.h5"), "0.1");
  const json jobs = json::array({{{"inputs", "a.h5"}, {"output", "o.h5"}, {"gmsh", "o.msh"}, {"resolve", "none"}}});
  write_text(dir.file("jobs.json"), jobs.dump());
  ASSERT_EQ(run(dir, {"batch", dir.file("jobs.json"), "-q"}).rc, 0);
  ASSERT_EQ(run(dir, {"-q", "repair", dir.file("a.h5"), "-o", dir.file("d.h5"), "--gmsh", dir.file("d.msh"), "--resolve",
                      "none"})
                .rc,
            0);
  EXPECT_EQ(test::read_bytes(dir.file("o.msh")), test::read_bytes(dir.file("d.msh")));
  std::string geo = test::read_bytes(dir.file("o.geo")), direct = test::read_bytes(dir.file("d.geo"));
  for (std::string* g : {&geo, &direct}) {  // (each names its own .msh)
    for (const char* name : {"o.msh", "o.geo", "d.msh", "d.geo"}) {
      for (size_t at; (at = g->find(name)) != std::string::npos;) g->replace(at, 5, "X");
    }
  }
  EXPECT_EQ(geo, direct);
  ASSERT_EQ(run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r.json"), "-q"}).rc, 0);
  EXPECT_EQ(read_json(dir.file("r.json"))["skipped"].size(), 1u);
  std::filesystem::remove(dir.file("o.geo"));
  ASSERT_EQ(run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r2.json"), "-q"}).rc, 0);
  EXPECT_TRUE(read_json(dir.file("r2.json"))["skipped"].empty());
  EXPECT_TRUE(std::filesystem::exists(dir.file("o.geo")));
}

TEST(CliBatch, InvalidJobFilesAreInputErrors) {
  test::TempDir dir("batch_invalid");
  std::filesystem::create_symlink("o.h5", dir.file("l.json"));  // (dangling: o.h5 is a product)
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{ not json", "not valid JSON"},
      {"[]", "lists no job"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "outptu": "p.h5"}])", "unknown key \"outptu\""},
      {R"([{"inputs": ["x.h5"]}])", "\"output\" is required"},
      {R"([{"command": "detect", "inputs": ["x.h5"], "export_dir": "e", "json": "j.json"}])", "not an option of detect"},
      {R"([{"command": "fix", "inputs": ["x.h5"], "output": "o.h5"}])", "unknown command"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5"}, {"inputs": ["y.h5"], "output": "o.h5"}])", "written by job 0 too"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "quality": "best"}])", "\"quality\" must be none, coarsen, snap, improve or all"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "tolerance": 0.9}])", "\"tolerance\" must be a number in [0, 0.5]"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "max_volume_change": -1}])",
       "\"max_volume_change\" must be a number in [0, 0.01]"},
      {R"([{"command": "detect", "inputs": ["x.h5"], "json": "j.json", "max_volume_change": 0.001}])",
       "not an option of detect"},
      {R"([{"command": "detect", "inputs": ["x.h5"], "json": "j.json", "quality": "none"}])", "not an option of detect"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "resolve": "halves"}])", "\"resolve\" must be none, priority or split"},
      {R"([{"command": "detect", "inputs": ["x.h5"], "json": "j.json", "gmsh": "g.msh"}])", "not an option of detect"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "priority_order": "binder,,warp"}])",
       "\"priority_order\" has an empty name substring: 'binder,,warp'"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "gmsh": "g.msh"}, {"inputs": ["y.h5"], "output": "p.h5", "gmsh": "g.msh"}])",
       "written by job 0 too"},
      // Within one job: the report over the .geo (the direct CLI refuses it too).
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "json": "g.geo", "gmsh": "g.msh"}])",
       "written twice by this job"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "json": "o.xmf"}])", "written twice by this job"},
      // Through a link to a product not made yet (l.json -> o.h5): the write
      // follows it (until 0.4.16 job 1's JSON replaced job 0's HDF5, exit 0).
      {R"([{"inputs": ["x.h5"], "output": "o.h5"}, {"command": "detect", "inputs": ["y.h5"], "json": "l.json"}])",
       "/l.json\" is written by job 0 too"},
      // Two jobs exporting into one folder (the same tow_<i> files).
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "export_dir": "e"}, {"inputs": ["y.h5"], "output": "p.h5", "export_dir": "e/"}])",
       "e/\" is job 0's too"},
      // A Gmsh name the .geo could not merge, refused before any job runs.
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "gmsh": "g.vtk"}])", "\"gmsh\": a Gmsh file must end in .msh"},
      {R"([{"inputs": ["x.h5"], "output": "o.h5", "gmsh": "a\"b.msh"}])", "may not hold a double quote"},
      // Nested past any job file: refused (100,000 levels crashed the copy
      // of the document before 0.4.13: a stack overflow).
      {std::string(100000, '[') + std::string(100000, ']'), "nested deeper than 64 levels"},
      {R"({"jobs": [{"inputs": ["x.h5"], "output": "o.h5", "name": )" + std::string(70, '[') +
           std::string(70, ']') + "}]}",
       "nested deeper than 64 levels"},
  };
  for (const auto& [text, expect] : cases) {
    write_text(dir.file("jobs.json"), text);
    const test::CliResult r = run(dir, {"batch", dir.file("jobs.json")});
    EXPECT_EQ(r.rc, 2) << text;
    EXPECT_NE(r.err.find(expect), std::string::npos) << text << "\n" << r.err;
    EXPECT_NE(r.err.find("jobs.json"), std::string::npos) << r.err;
  }
  EXPECT_EQ(run(dir, {"batch", dir.file("absent.json")}).rc, 2);
  EXPECT_EQ(run(dir, {"batch"}).rc, 1);
}

// A job past --timeout is stopped with SIGTERM, reported as "timeout" with
// exit_code 124, and leaves no completion record. (Until 0.4.14: SIGKILL and
// exit_code 5, as for a bug. That the stopped job removes its temporary files
// is tested on the handler itself, signal_test.cpp: here the signal comes
// before the job writes anything.)
// The batch report may not replace the job file, a job's product or input,
// and its folder must exist, all checked before any job runs. (Until 0.4.14
// `--json jobs.json` replaced the job file, `--json a.h5` a job's output.)
TEST(CliBatch, TheReportIsRefusedWhereItWouldReplaceAnotherFile) {
  test::TempDir dir("batch_report_place");
  generate(dir, dir.file("a.h5"), "0.1");
  json jobs = json::array();
  jobs.push_back({{"name", "a"}, {"inputs", dir.file("a.h5")}, {"output", "o.h5"}});
  write_text(dir.file("jobs.json"), jobs.dump());
  const std::string job_file = test::read_bytes(dir.file("jobs.json")), input = test::read_bytes(dir.file("a.h5"));
  const std::vector<std::tuple<std::string, int, std::string>> cases = {
      {dir.file("jobs.json"), 1, "is also --json"},
      {dir.file("o.h5"), 1, "a product of job 0"},
      {dir.file("o.xmf"), 1, "a product of job 0"},
      {dir.file("a.h5"), 4, "refusing to overwrite an input file"},
      {dir.file("nodir/r.json"), 4, "the output folder does not exist"},
  };
  // (and a kept log: job 0's is logs/0_a.log)
  EXPECT_EQ(run(dir, {"batch", dir.file("jobs.json"), "--log-dir", dir.file("logs"), "--json", dir.file("logs/0_a.log"),
                      "-q"})
                .rc,
            1);
  for (const auto& [report, rc, expect] : cases) {
    const test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "--json", report, "-q"});
    EXPECT_EQ(r.rc, rc) << report << "\n" << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("o.h5"))) << "a job ran: " << report;
  }
  EXPECT_EQ(test::read_bytes(dir.file("jobs.json")), job_file);
  EXPECT_EQ(test::read_bytes(dir.file("a.h5")), input);
}

TEST(CliBatch, AJobPastTheTimeoutIsStoppedAndReported) {
  test::TempDir dir("batch_timeout");
  generate(dir, dir.file("a.h5"), "0.1");
  fs::create_directories(dir.file("out"));
  json jobs = json::array();
  jobs.push_back({{"name", "slow"}, {"inputs", dir.file("a.h5")}, {"output", "out/o.h5"}});
  write_text(dir.file("jobs.json"), jobs.dump());
  const test::CliResult r =
      run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r.json"), "-q", "--timeout", "0.001"});
  EXPECT_EQ(r.rc, 3) << r.err;
  const json rep = read_json(dir.file("r.json"));
  const json& j = job_named(rep, "slow");
  EXPECT_EQ(j["status"], "timeout");
  EXPECT_EQ(j["exit_code"], 124);
  EXPECT_NE(j["message"].get<std::string>().find("after the --timeout of 0.001 s"), std::string::npos) << j;
  EXPECT_FALSE(fs::exists(dir.file("out/o.h5.done")));
  EXPECT_TRUE(fs::is_empty(dir.file("out")));
}

// A job reading another's product (its output, or the folder it exports
// into) runs after it, even with --jobs 2 (until 0.4.15 both started at once
// and the reader met a missing file); when the first fails, the reader is
// not run and says why; a reader listed before the job it reads from is an
// error of the job file. Under mpirun the two run on one rank.
TEST(CliBatch, AJobReadingAnothersProductsRunsAfterIt) {
  test::TempDir dir("batch_after");
  generate(dir, dir.file("a.h5"), "0.1");
  fs::create_directories(dir.file("out"));
  const json repair_a = {{"name", "a"}, {"command", "repair"}, {"inputs", {dir.file("a.h5")}},
                         {"output", "out/a.h5"}, {"export_dir", "out/tows"}, {"export_format", "ply"}};
  const json check_a = {{"name", "check_a"}, {"command", "check"}, {"inputs", {"out/a.h5"}}, {"json", "out/ca.json"}};
  const json detect_tows = {{"name", "tows"}, {"command", "detect"}, {"inputs", {"out/tows"}}, {"json", "out/d.json"}};
  const json other = {{"name", "other"}, {"command", "detect"}, {"inputs", {dir.file("a.h5")}}, {"json", "out/o.json"}};
  write_text(dir.file("jobs.json"), json::array({repair_a, check_a, detect_tows, other}).dump(1));
  test::CliResult r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r.json"), "-q", "--jobs", "3"});
  ASSERT_EQ(r.rc, 0) << r.err;
  json rep = read_json(dir.file("r.json"));
  EXPECT_EQ(names(rep["ok"]), (std::vector<std::string>{"a", "check_a", "tows", "other"}));
  EXPECT_EQ(read_json(dir.file("out/ca.json"))["tows"].size(), 8u);
  EXPECT_EQ(read_json(dir.file("out/d.json"))["tows"], 8);
  EXPECT_EQ(read_json(dir.file("out/d.json"))["intersecting_pairs"], 0);  // (repaired and resolved: no crossing)

  // The first fails (its input is gone): the readers are not run, the other job is.
  fs::remove_all(dir.file("out"));
  fs::create_directories(dir.file("out"));
  json broken = repair_a;
  broken["inputs"] = {dir.file("missing.h5")};
  write_text(dir.file("jobs.json"), json::array({broken, check_a, detect_tows, other}).dump(1));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r2.json"), "-q", "--jobs", "3"});
  EXPECT_EQ(r.rc, 3) << r.err;
  rep = read_json(dir.file("r2.json"));
  EXPECT_EQ(names(rep["failed"]), std::vector<std::string>{"a"});
  EXPECT_EQ(names(rep["ok"]), std::vector<std::string>{"other"});
  for (const char* name : {"check_a", "tows"}) {
    const json& j = job_named(rep, name);
    EXPECT_EQ(j["status"], "not_run") << j;
    EXPECT_EQ(j["message"], "not run: job 0 (a), whose products it reads, failed") << j;
  }

  // A folder input and products another job writes into that folder (no
  // mesh file: nothing it reads): no order between them, in either order
  // (the first version made the reader wait for, or refused, such a job).
  fs::create_directories(dir.file("meshes"));
  for (const std::string& f : test::texgen_files("plain_weave_2x2", 4)) {
    fs::copy_file(f, dir.file("meshes/" + fs::path(f).filename().string()));
  }
  const json detect_meshes = {{"name", "dm"}, {"command", "detect"}, {"inputs", {"meshes"}}, {"json", "meshes/d.json"}};
  const json repair_meshes = {{"name", "rm"}, {"command", "repair"}, {"inputs", {"meshes"}}, {"output", "meshes/r.h5"}};
  write_text(dir.file("jobs.json"), json::array({detect_meshes, repair_meshes}).dump(1));
  r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file("r_m.json"), "-q", "--jobs", "2"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(names(read_json(dir.file("r_m.json"))["ok"]), (std::vector<std::string>{"dm", "rm"}));

  // Listed before the job it reads from: the job file is refused.
  write_text(dir.file("jobs.json"), json::array({check_a, repair_a}).dump(1));
  r = run(dir, {"batch", dir.file("jobs.json"), "-q"});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("is a product of job 1 (a), which comes after it: list that job first"), std::string::npos)
      << r.err;
  // A .vtm naming another job's exports reads them too: the same rule (a
  // .vtm written by hand beside the jobs, the exports not made yet).
  json export_vtp = repair_a;
  export_vtp["export_format"] = "vtp";
  write_text(dir.file("rve.vtm"),
             "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet file=\"out/tows/tow_0.vtp\"/>"
             "<DataSet file=\"out/tows/tow_1.vtp\"/></vtkMultiBlockDataSet></VTKFile>");
  // `reader` listed before the exporting job is refused; after it, it runs
  // and reads `tows` tows from the exports.
  auto expect_ordered = [&](const json& reader, const std::string& report, int tows) {
    write_text(dir.file("jobs.json"), json::array({reader, export_vtp}).dump(1));
    r = run(dir, {"batch", dir.file("jobs.json"), "-q"});
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("is a product of job 1 (a), which comes after it"), std::string::npos) << r.err;
    write_text(dir.file("jobs.json"), json::array({export_vtp, reader}).dump(1));
    fs::remove_all(dir.file("out"));
    fs::create_directories(dir.file("out"));
    r = run(dir, {"batch", dir.file("jobs.json"), "--json", dir.file(report), "-q", "--jobs", "2"});
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(read_json(dir.file(reader["json"].get<std::string>()))["tows"], tows);
  };
  expect_ordered({{"name", "vtm"}, {"command", "detect"}, {"inputs", {"rve.vtm"}}, {"json", "out/v.json"}}, "r_v.json", 2);
  // A .pvtp naming them as its pieces likewise (one tow: the two exports
  // joined where they share points, here nowhere).
  write_text(dir.file("rve.pvtp"),
             "<VTKFile type=\"PPolyData\"><PPolyData><Piece Source=\"out/tows/tow_0.vtp\"/>"
             "<Piece Source=\"out/tows/tow_1.vtp\"/></PPolyData></VTKFile>");
  expect_ordered({{"name", "pvtp"}, {"command", "detect"}, {"inputs", {"rve.pvtp"}}, {"json", "out/p.json"}}, "r_p.json", 1);

  // Two ranks: the chain on its first job's rank (a, job 1: rank 1; until
  // 0.4.15 check_a, job 2, went to rank 0), the other job on rank 0.
  if (std::system("command -v mpirun >/dev/null 2>&1") != 0) GTEST_SKIP() << "no mpirun";
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  fs::remove_all(dir.file("out"));
  fs::create_directories(dir.file("out"));
  write_text(dir.file("jobs.json"), json::array({other, repair_a, check_a}).dump(1));
  r = test::run_program("mpirun", dir,
                        {"--oversubscribe", "-np", "2", RVE_CLI, "batch", dir.file("jobs.json"), "--json",
                         dir.file("r3.json"), "-q"});
  ASSERT_EQ(r.rc, 0) << r.err;
  rep = read_json(dir.file("r3.json"));
  EXPECT_EQ(names(rep["ok"]), (std::vector<std::string>{"other", "a", "check_a"}));
  EXPECT_EQ(job_named(rep, "other")["rank"], 0);
  EXPECT_EQ(job_named(rep, "a")["rank"], 1);
  EXPECT_EQ(job_named(rep, "check_a")["rank"], 1);
  EXPECT_EQ(read_json(dir.file("out/ca.json"))["tows"].size(), 8u);
}

TEST(CliBatch, RanksShareTheJobsAndRankZeroMergesTheReport) {
  if (std::system("command -v mpirun >/dev/null 2>&1") != 0) GTEST_SKIP() << "no mpirun";
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  test::TempDir dir("batch_mpi");
  generate(dir, dir.file("a.h5"), "0.1");
  generate(dir, dir.file("b.h5"), "0.15");
  fs::create_directories(dir.file("out"));
  write_text(dir.file("jobs.json"), three_jobs(dir).dump());
  const test::CliResult r = test::run_program(
      "mpirun", dir,
      {"--oversubscribe", "-np", "2", RVE_CLI, "batch", dir.file("jobs.json"), "--json", dir.file("r.json"), "-q"});
  EXPECT_NE(r.rc, 0) << r.err;  // the missing input
  const json rep = read_json(dir.file("r.json"));
  EXPECT_EQ(rep["ranks"], 2);
  EXPECT_EQ(names(rep["ok"]), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(names(rep["failed"]), std::vector<std::string>{"missing"});
  ASSERT_EQ(rep["jobs"].size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(rep["jobs"][i]["rank"], i % 2) << rep["jobs"][i];
  for (const std::string t : {"a", "b"}) {
    ASSERT_EQ(run(dir, {"repair", dir.file(t + ".h5"), "-o", dir.file(t + "_direct.h5"), "-q"}).rc, 0);
    EXPECT_EQ(test::read_bytes(dir.file("out/" + t + ".h5")), test::read_bytes(dir.file(t + "_direct.h5"))) << t;
  }
}

}  // namespace
}  // namespace rve
