// `rverepair generate` end to end: same parameters give the same bytes at any
// thread count; the exported per-tow files equal the HDF5 tows bit for bit;
// the generated RVE passes `check` and, with overlap > 0, `detect` finds
// crossing pairs (none with a gap); bad parameters are a usage error.
#include "cli_run.h"
#include "io/h5_store.h"
#include "io/mesh_formats.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace rve {
namespace {

using nlohmann::json;

test::CliResult run(const test::TempDir& dir, const std::vector<std::string>& args) {
  return test::run_program(RVE_CLI, dir, args);
}

json read_json(const std::string& path) { return test::read_json_file(path); }

// A small plain weave: 4 x 4 yarns, coarse sections.
std::vector<std::string> small_plain(const std::string& out, const std::string& overlap) {
  return {"generate", "--weave", "plain", "--warp", "4", "--weft", "4", "--points-per-section", "12",
          "--sections-per-spacing", "8", "--width", "0.6", "--overlap", overlap, "-o", out};
}

TEST(CliGenerate, SameBytesAtOneAndTwoThreadsAndExportsMatch) {
  test::TempDir dir("gen_bytes");
  std::vector<std::string> a1 = small_plain(dir.file("a.h5"), "0.1");
  std::vector<std::string> a2 = small_plain(dir.file("b.h5"), "0.1");
  a1.insert(a1.end(), {"-t", "1", "--export-dir", dir.file("tows"), "--export-format", "ply"});
  a2.insert(a2.end(), {"-t", "2", "--json", dir.file("g.json")});
  const test::CliResult r1 = run(dir, a1);
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(run(dir, a2).rc, 0);
  EXPECT_EQ(test::read_bytes(dir.file("a.h5")), test::read_bytes(dir.file("b.h5")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("a.xmf")));

  const Rve rve = io::read_rve_hdf5(dir.file("a.h5"));
  ASSERT_EQ(rve.tows.size(), 8u);  // 4 warps + 4 wefts
  EXPECT_TRUE(rve.periodic[0] && rve.periodic[1]);
  EXPECT_FALSE(rve.provenance.parameters.empty());
  for (size_t i = 0; i < rve.tows.size(); ++i) {
    const std::string f = dir.file("tows/" + rve.tows[i].name + ".ply");  // named by tow
    const std::vector<Tow> back = io::read_mesh_file(f);
    ASSERT_EQ(back.size(), 1u) << f;
    Tow expect = rve.tows[i];
    expect.name = back[0].name;  // the file names the tow after its stem
    EXPECT_TRUE(test::same_bits(expect, back[0])) << f;
  }
  const json j = read_json(dir.file("g.json"));
  EXPECT_EQ(j["tows"].get<int>(), 8);
  EXPECT_EQ(j["triangles"].get<int64_t>(), int64_t(rve.num_triangles()));
}

TEST(CliGenerate, OverlapMakesCrossingsAndAGapMakesNone) {
  test::TempDir dir("gen_overlap");
  ASSERT_EQ(run(dir, small_plain(dir.file("over.h5"), "0.1")).rc, 0);
  ASSERT_EQ(run(dir, small_plain(dir.file("gap.h5"), "-0.1")).rc, 0);
  ASSERT_EQ(run(dir, {"check", dir.file("over.h5"), "--self-intersections"}).rc, 0);

  const test::CliResult over = run(dir, {"detect", dir.file("over.h5"), "--json", dir.file("o.json")});
  EXPECT_EQ(over.rc, 0) << over.err;
  const json o = read_json(dir.file("o.json"));
  // Every warp crosses every weft once in a plain weave: 16 pairs, each one
  // closed curve.
  EXPECT_EQ(o["intersecting_pairs"].get<int>(), 16);
  EXPECT_EQ(o["closed_curves"].get<int>(), o["curves"].get<int>());
  for (const json& p : o["pairs"]) {
    if (p["status"] == "intersecting") EXPECT_GT(p["max_depth"].get<double>(), 0) << p;
  }

  const test::CliResult gap = run(dir, {"detect", dir.file("gap.h5"), "--json", dir.file("g.json")});
  EXPECT_EQ(gap.rc, 0) << gap.err;
  const json g = read_json(dir.file("g.json"));
  EXPECT_EQ(g["intersecting_pairs"].get<int>(), 0);
  EXPECT_EQ(g["curves"].get<int>(), 0);
}

TEST(CliGenerate, BadParametersAreUsageErrors) {
  test::TempDir dir("gen_bad");
  EXPECT_EQ(run(dir, {"generate", "--weave", "basket", "-o", dir.file("x.h5")}).rc, 1);
  EXPECT_EQ(run(dir, {"generate", "--weave", "plain", "--warp", "3", "-o", dir.file("x.h5")}).rc, 1);
  EXPECT_EQ(run(dir, {"generate"}).rc, 1);  // -o is required
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.h5")));
  const test::CliResult nodir = run(dir, {"generate", "-o", dir.file("missing/x.h5")});
  EXPECT_EQ(nodir.rc, 4) << nodir.err;
}

}  // namespace
}  // namespace rve
