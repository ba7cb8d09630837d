// `rverepair repair --resolve priority` on a constructed case of three boxes
// written as STL files: a unit cube a, a flat box b through its face x = 1 and
// a thin box c through its top face, with b and c crossing inside a. All
// coordinates are dyadic (exact in STL's float32). The overlaps are boxes, so
// the volume each tow gives up is known exactly:
//   default order (input order: a, b, c): b gives up b n a = 0.5 x 0.5 x 0.25;
//   c gives up c n (a u b) = c n a = 0.375 x 0.125 x 0.5 (b n c lies inside
//   a); a keeps its shape.
//   --priority-order box_c (c first, then a and b by index): a gives up
//   a n c; b gives up b n (a u c) = b n a.
// Each pair's own overlap (the report's pairs) is a box too, b n c included.
// Checked on every output: the HDF5 file reads back (its validation covers
// parent_triangle / source_tow ranges), every tow is closed, manifold,
// consistently oriented and outward (core/validate.h), each tie interface
// pairs vertices with the same coordinate bits, `rverepair detect` on the
// output finds no intersecting pair, the report's volumes and volume
// fractions match the analytic values, and the HDF5 bytes are the same at
// 1 and 2 threads.
#include "core/error.h"
#include "core/improve.h"
#include "core/quality.h"
#include "core/validate.h"
#include "io/mesh_formats.h"
#include "io/repair_store.h"
#include "cgal_boolean.h"
#include "cli_run.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <array>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <string>
#include <sys/wait.h>
#include <vector>

namespace rve {
namespace {

namespace fs = std::filesystem;

int run_cli(const std::string& args) {
  const std::string cmd = std::string(RVE_CLI) + " -q " + args + " > /dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// `generate GENERATE_ARGS` then `repair` with the default settings in `dir`;
// the repair's report (empty when either command failed, after a test
// failure).
nlohmann::json generated_then_repaired(const test::TempDir& dir, const std::string& generate_args) {
  EXPECT_EQ(run_cli("generate " + generate_args + " -o " + dir.file("g.h5")), 0);
  const int rc = run_cli("repair " + dir.file("g.h5") + " -o " + dir.file("o.h5") + " --json " + dir.file("o.json"));
  EXPECT_EQ(rc, 0);
  return rc == 0 ? test::read_json_file(dir.file("o.json")) : nlohmann::json::object();
}

std::vector<Tow> three_boxes() {
  return {test::make_cube(Vec3(0, 0, 0), 1.0, "box_a"),
          test::make_box(Vec3(0.5, 0.25, 0.375), Vec3(1.5, 0.75, 0.625), "box_b"),
          test::make_box(Vec3(0.3125, 0.4375, 0.5), Vec3(0.6875, 0.5625, 1.375), "box_c")};
}

constexpr double kVolA = 1.0, kVolB = 1.0 * 0.5 * 0.25, kVolC = 0.375 * 0.125 * 0.875;
constexpr double kDomain = 1.5 * 1.0 * 1.375;  // the tows' bounds (STL inputs carry no cell)
constexpr double kAB = 0.5 * 0.5 * 0.25, kAC = 0.375 * 0.125 * 0.5, kBC = 0.1875 * 0.125 * 0.125;

std::string write_case(const test::TempDir& dir) {
  const std::vector<Tow> tows = three_boxes();
  fs::create_directories(dir.file("in"));
  for (size_t t = 0; t < tows.size(); ++t) {
    io::write_mesh_file(dir.file("in/" + tows[t].name + ".stl"), tows[t], io::MeshFormat::kStl);
  }
  return dir.file("in");
}

// Every invariant of the header comment on `out`; given_up: #3 expected
// volumes each tow gives up.
void check_resolved(const test::TempDir& dir, const std::string& out, const nlohmann::json& j,
                    const std::vector<double>& given_up) {
  const io::RepairedRve r = io::read_repaired_hdf5(out);
  ASSERT_EQ(r.rve.tows.size(), 3u);
  EXPECT_EQ(r.resolve_mode, "priority");
  ASSERT_EQ(r.resolve_status.size(), 3u);
  for (size_t t = 0; t < 3; ++t) {
    EXPECT_EQ(r.resolve_status[t], "resolved") << t;
    const TowValidation v = validate_tow(r.rve.tows[t]);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward) << "tow " << t;
    const double volume[3] = {kVolA, kVolB, kVolC};
    EXPECT_NEAR(v.volume, volume[t] - given_up[t], 1e-9) << "tow " << t;
    // A tow that gave up volume borrowed triangles of another tow.
    const bool lost = given_up[t] > 0;
    EXPECT_EQ(!r.source_tow[t].empty(), lost) << "tow " << t;
    if (lost) {
      int64_t borrowed = 0;
      for (int32_t s : r.source_tow[t]) borrowed += s != static_cast<int32_t>(t);
      EXPECT_GT(borrowed, 0) << "tow " << t;
    }
  }
  // Tie interfaces: one per (winner, loser) that share surface, same bits on both sides.
  int64_t losers_with_interface = 0;
  for (const io::TieInterface& ti : r.interfaces) {
    EXPECT_GT(given_up[ti.loser], 0) << ti.winner << " " << ti.loser;
    EXPECT_FALSE(ti.vertex_pairs.empty());
    for (const auto& [w, l] : ti.vertex_pairs) {
      ASSERT_TRUE(r.rve.tows[ti.winner].vertices[w] == r.rve.tows[ti.loser].vertices[l])
          << ti.winner << ":" << w << " " << ti.loser << ":" << l;
    }
    // The facets: every triangle the loser borrowed from this winner, once,
    // with the winner triangle it copies (parent_triangle names it too).
    int64_t borrowed = 0;
    for (int32_t s : r.source_tow[ti.loser]) borrowed += s == ti.winner;
    EXPECT_EQ(static_cast<int64_t>(ti.triangle_pairs.size()), borrowed);
    for (const auto& [fw, fl] : ti.triangle_pairs) {
      ASSERT_EQ(r.source_tow[ti.loser][fl], ti.winner);
      EXPECT_EQ(r.parent_triangle[ti.loser][fl], r.parent_triangle[ti.winner][fw]);
      const Tri& a = r.rve.tows[ti.winner].triangles[fw];
      const Tri& b = r.rve.tows[ti.loser].triangles[fl];
      int same = 0;
      for (int32_t x : a) {
        for (int32_t y : b) same += r.rve.tows[ti.winner].vertices[x] == r.rve.tows[ti.loser].vertices[y];
      }
      EXPECT_EQ(same, 3) << fw << " " << fl;
    }
  }
  for (size_t t = 0; t < 3; ++t) {
    bool found = false;
    for (const io::TieInterface& ti : r.interfaces) found = found || ti.loser == static_cast<int32_t>(t);
    losers_with_interface += found;
    EXPECT_EQ(found, given_up[t] > 0) << "tow " << t;
  }
  EXPECT_EQ(losers_with_interface, 2);
  // The report.
  const nlohmann::json& res = j["resolve"];
  EXPECT_EQ(res["mode"], "priority");
  EXPECT_EQ(res["failed_tows"], 0);
  const double before = kVolA + kVolB + kVolC, after = before - given_up[0] - given_up[1] - given_up[2];
  EXPECT_NEAR(res["domain_volume"].get<double>(), kDomain, 1e-12);
  EXPECT_NEAR(res["tow_volume_before"].get<double>(), before, 1e-9);
  EXPECT_NEAR(res["tow_volume_after"].get<double>(), after, 1e-9);
  EXPECT_NEAR(res["volume_fraction_before"].get<double>(), before / kDomain, 1e-9);
  EXPECT_NEAR(res["volume_fraction_after"].get<double>(), after / kDomain, 1e-9);
  ASSERT_EQ(res["tows"].size(), 3u);
  for (size_t t = 0; t < 3; ++t) {
    const nlohmann::json& jt = res["tows"][t];
    EXPECT_EQ(jt["status"], "resolved");
    EXPECT_EQ(jt["resolved"], given_up[t] > 0);
    EXPECT_NEAR(jt["volume_given_up"].get<double>(), given_up[t], 1e-9) << "tow " << t;
  }
  // The resolved RVE has no intersecting pair left (the tows touch).
  const std::string dj = dir.file(fs::path(out).stem().string() + "_detect.json");
  EXPECT_EQ(run_cli("detect " + out + " --json " + dj), 0);
  const nlohmann::json d = test::read_json_file(dj);
  EXPECT_EQ(d["tows"], 3);
  EXPECT_EQ(d["intersecting_pairs"], 0) << d.dump();
}

// The report's pairs: (0,1), (0,2), (1,2), each with its analytic overlap and
// the expected (winner, loser).
void check_pair_volumes(const nlohmann::json& j, const std::vector<std::array<int, 2>>& winner_loser) {
  const nlohmann::json& pairs = j["resolve"]["pairs"];
  ASSERT_EQ(pairs.size(), 3u);
  const double overlap[3] = {kAB, kAC, kBC};
  const int ab[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(pairs[k]["a"], ab[k][0]);
    EXPECT_EQ(pairs[k]["b"], ab[k][1]);
    EXPECT_EQ(pairs[k]["winner"], winner_loser[k][0]) << k;
    EXPECT_EQ(pairs[k]["loser"], winner_loser[k][1]) << k;
    EXPECT_EQ(pairs[k]["overlap_status"], "resolved") << k;
    EXPECT_NEAR(pairs[k]["overlap_volume"].get<double>(), overlap[k], 1e-12) << k;
  }
}

TEST(ResolveCli, PriorityInputOrderAnalyticVolumes) {
  test::TempDir dir("resolve_cli_priority");
  const std::string in = write_case(dir);
  for (const char* quality : {"all", "none"}) {
    SCOPED_TRACE(quality);
    const std::string out = dir.file(std::string("o_") + quality + ".h5");
    const std::string js = dir.file(std::string("r_") + quality + ".json");
    ASSERT_EQ(run_cli("repair " + in + " -o " + out + " --json " + js + " --resolve priority --pair-volumes --quality " + quality), 0);
    const nlohmann::json j = test::read_json_file(js);
    check_resolved(dir, out, j, {0.0, kAB, kAC});
    check_pair_volumes(j, {{0, 1}, {0, 2}, {1, 2}});
  }
}

TEST(ResolveCli, PriorityOrderByName) {
  test::TempDir dir("resolve_cli_order");
  const std::string in = write_case(dir);
  const std::string out = dir.file("o.h5"), js = dir.file("r.json");
  ASSERT_EQ(run_cli("repair " + in + " -o " + out + " --json " + js + " --resolve priority --pair-volumes --priority-order box_c"), 0);
  const nlohmann::json j = test::read_json_file(js);
  EXPECT_EQ(j["resolve"]["tows"][2]["rank"], 0);
  EXPECT_EQ(j["resolve"]["tows"][0]["rank"], 1);
  check_resolved(dir, out, j, {kAC, kAB, 0.0});
  check_pair_volumes(j, {{0, 1}, {2, 0}, {2, 1}});
}

// The format 2 additions (source_tow, @resolve_status, /interfaces) round
// trip, and the writer refuses them when inconsistent (nothing written).
TEST(ResolveCli, StoreRoundTripAndRefusals) {
  test::TempDir dir("resolve_cli_store");
  const std::string in = write_case(dir);
  ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("o.h5") + " --resolve priority"), 0);
  const io::RepairedRve r = io::read_repaired_hdf5(dir.file("o.h5"));
  ASSERT_EQ(r.interfaces.size(), 2u);  // (a, b) and (a, c): c took no surface of b
  io::write_repaired_hdf5(dir.file("w.h5"), r, {});
  const io::RepairedRve w = io::read_repaired_hdf5(dir.file("w.h5"));
  EXPECT_EQ(w.source_tow, r.source_tow);
  EXPECT_EQ(w.parent_triangle, r.parent_triangle);
  EXPECT_EQ(w.resolve_status, r.resolve_status);
  EXPECT_EQ(w.resolve_mode, r.resolve_mode);
  ASSERT_EQ(w.interfaces.size(), r.interfaces.size());
  for (size_t k = 0; k < r.interfaces.size(); ++k) {
    EXPECT_EQ(w.interfaces[k].winner, r.interfaces[k].winner);
    EXPECT_EQ(w.interfaces[k].loser, r.interfaces[k].loser);
    EXPECT_EQ(w.interfaces[k].vertex_pairs, r.interfaces[k].vertex_pairs);
    EXPECT_EQ(w.interfaces[k].triangle_pairs, r.interfaces[k].triangle_pairs);
    EXPECT_FALSE(w.interfaces[k].triangle_pairs.empty());
  }
  auto refused = [&](io::RepairedRve bad, const char* what) {
    EXPECT_THROW(io::write_repaired_hdf5(dir.file("bad.h5"), bad, {}), Error) << what;
    EXPECT_FALSE(fs::exists(dir.file("bad.h5"))) << what;
  };
  io::RepairedRve bad = r;
  bad.source_tow[1][0] = 3;
  refused(bad, "source tow out of range");
  bad = r;
  bad.source_tow[1].pop_back();
  refused(bad, "source_tow length");
  bad = r;
  bad.interfaces[0].vertex_pairs[0][1] = static_cast<int32_t>(r.rve.tows[bad.interfaces[0].loser].vertices.size());
  refused(bad, "interface vertex out of range");
  bad = r;
  bad.interfaces[0].triangle_pairs[0][0] = static_cast<int32_t>(r.rve.tows[bad.interfaces[0].winner].triangles.size());
  refused(bad, "interface triangle out of range");
  bad = r;
  ASSERT_GE(bad.interfaces[0].triangle_pairs.size(), 2u);
  std::swap(bad.interfaces[0].triangle_pairs[0], bad.interfaces[0].triangle_pairs[1]);
  refused(bad, "interface triangles unsorted");
  bad = r;
  std::swap(bad.interfaces[0], bad.interfaces[1]);
  refused(bad, "interfaces unsorted");
  bad = r;
  bad.resolve_status.pop_back();
  refused(bad, "resolve_status length");
  bad = r;
  bad.resolve_mode.clear();
  refused(bad, "interfaces without a mode");
}

TEST(ResolveCli, SameBytesAtOneAndTwoThreads) {
  test::TempDir dir("resolve_cli_threads");
  const std::string in = write_case(dir);
  for (int t : {1, 2}) {
    const std::string s = std::to_string(t);
    ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("o" + s + ".h5") + " --resolve priority -t " + s), 0);
  }
  const std::string h1 = test::read_bytes(dir.file("o1.h5")), h2 = test::read_bytes(dir.file("o2.h5"));
  EXPECT_FALSE(h1.empty());
  EXPECT_TRUE(h1 == h2) << "HDF5 files differ (" << h1.size() << " and " << h2.size() << " bytes)";
}

// Without --resolve the overlaps are split (issue 7's default): the report
// and the file say so, the tows no longer overlap; --resolve none keeps the
// conforming-only output, whose tows still cross.
TEST(ResolveCli, SplitIsTheDefault) {
  test::TempDir dir("resolve_cli_default");
  const std::string in = write_case(dir);
  ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("o.h5") + " --json " + dir.file("r.json")), 0);
  const nlohmann::json j = test::read_json_file(dir.file("r.json"));
  ASSERT_TRUE(j.contains("resolve"));
  EXPECT_EQ(j["resolve"]["mode"], "split");
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  const io::RepairedRve r = io::read_repaired_hdf5(dir.file("o.h5"));
  EXPECT_EQ(r.resolve_mode, "split");
  EXPECT_FALSE(r.interfaces.empty());
  EXPECT_EQ(run_cli("detect " + dir.file("o.h5") + " --json " + dir.file("d.json")), 0);
  EXPECT_EQ(test::read_json_file(dir.file("d.json"))["intersecting_pairs"].get<int64_t>(), 0);

  ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("n.h5") + " --json " + dir.file("n.json") + " --resolve none"), 0);
  EXPECT_FALSE(test::read_json_file(dir.file("n.json")).contains("resolve"));
  const io::RepairedRve n = io::read_repaired_hdf5(dir.file("n.h5"));
  EXPECT_TRUE(n.resolve_mode.empty());
  EXPECT_TRUE(n.interfaces.empty());
  EXPECT_EQ(run_cli("detect " + dir.file("n.h5") + " --json " + dir.file("d.json")), 0);
  EXPECT_GT(test::read_json_file(dir.file("d.json"))["intersecting_pairs"].get<int64_t>(), 0);
  EXPECT_EQ(run_cli("repair " + in + " -o " + dir.file("s.h5") + " --resolve halfway"), 1);  // usage error
  EXPECT_EQ(run_cli("repair " + in + " -o " + dir.file("s.h5") + " --resolve priority --priority-order a,,b"), 1);
}

// The clipped TexGen plain weave: the curves of other pairs cross the pairs
// of tow 0 on a triangle, so the chains of tows 1-3 are not shared and their
// resolution fails (core/resolve.h kUnsharedChain). Exit code 3, those tows
// are written as repaired (the same bits as without --resolve, both runs
// conforming only), their status
// says so, and the report counts them.
TEST(ResolveCli, FailedResolutionWritesTheRepairedTow) {
  test::TempDir dir("resolve_cli_failed");
  const std::string in = test::data_path("texgen/plain_weave_2x2/clipped");
  // (--quality none in both: with --resolve the snaps keep the crossings,
  // ImproveOptions::keep_crossings, so the quality stage differs.)
  ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("p.h5") + " --json " + dir.file("p.json") +
                    " --resolve priority --quality none"),
            3);
  ASSERT_EQ(run_cli("repair " + in + " -o " + dir.file("n.h5") + " --quality none --resolve none"), 3);  // open curves
  const nlohmann::json res = test::read_json_file(dir.file("p.json"))["resolve"];
  const io::RepairedRve p = io::read_repaired_hdf5(dir.file("p.h5")), n = io::read_repaired_hdf5(dir.file("n.h5"));
  ASSERT_EQ(p.rve.tows.size(), n.rve.tows.size());
  int64_t failed = 0;
  for (size_t t = 0; t < p.rve.tows.size(); ++t) {
    const nlohmann::json& jt = res["tows"][t];
    EXPECT_EQ(jt["status"], p.resolve_status[t]) << t;
    if (p.resolve_status[t] == "resolved") continue;
    ++failed;
    EXPECT_EQ(p.resolve_status[t], "unshared_chain") << t;
    EXPECT_FALSE(jt["message"].get<std::string>().empty());
    EXPECT_EQ(jt["resolved"], false);
    EXPECT_EQ(jt["volume_before"], jt["volume_after"]);
    EXPECT_TRUE(test::same_bits(n.rve.tows[t], p.rve.tows[t])) << "tow " << t;
    EXPECT_EQ(n.parent_triangle[t], p.parent_triangle[t]) << t;
    EXPECT_TRUE(p.source_tow[t].empty());
    for (const io::TieInterface& ti : p.interfaces) EXPECT_NE(ti.loser, static_cast<int32_t>(t));
  }
  EXPECT_EQ(failed, 3);
  EXPECT_EQ(res["failed_tows"], failed);
  // Pair volumes are reported only with --pair-volumes.
  ASSERT_FALSE(res["pairs"].empty());
  EXPECT_FALSE(res["pairs"][0].contains("overlap_volume"));
}

// `--resolve split` on two overlapping spheres written as OBJ (exact
// doubles): the report's keys, the lens shared by both tows (each gives up a
// part, the union's volume is kept), the interface bitwise shared in the
// file, moved vertices with source_vertex -1 and every other vertex traced
// to its input bits, valid outputs that detection finds touching only, and
// the same bytes at 1 and 2 threads.
// A coarse generated plain weave where snapping used to give both tows of a
// pair the same triangle on three shared curve vertices (a sheet where the
// surfaces coincide instead of crossing): the resolution then failed for 4
// tows with non-manifold results. With --resolve the snaps keep the
// crossings (ImproveOptions::keep_crossings): every tow resolves, every
// output tow is a valid closed surface, and CGAL finds no overlap volume
// between any two of them.
TEST(ResolveCli, SplitAfterSnappingOnACoarseWeave) {
  test::TempDir dir("resolve_cli_snap_split");
  ASSERT_EQ(run_cli("generate --weave plain --warp 4 --weft 4 --points-per-section 12 --sections-per-spacing 8 "
                    "--width 0.6 --overlap 0.12 -q -o " + dir.file("g.h5")),
            0);
  for (const std::string q : {"snap", "all"}) {
    SCOPED_TRACE(q);
    const std::string out = dir.file(q + ".h5"), json = dir.file(q + ".json");
    ASSERT_EQ(run_cli("repair " + dir.file("g.h5") + " -o " + out + " --json " + json + " --quality " + q +
                      " --resolve split -q"),
              0);
    const nlohmann::json res = test::read_json_file(json)["resolve"];
    EXPECT_EQ(res["failed_tows"], 0);
    EXPECT_LT(res["volume_fraction_after"].get<double>(), res["volume_fraction_before"].get<double>());
    const io::RepairedRve r = io::read_repaired_hdf5(out);
    double total = 0;
    for (const Tow& t : r.rve.tows) {
      const TowValidation v = validate_tow(t);
      EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented) << t.name;
      total += v.volume;
    }
    if (q != "all") continue;  // the oracle once (CGAL takes a few seconds)
    for (size_t a = 0; a < r.rve.tows.size(); ++a) {
      for (size_t b = a + 1; b < r.rve.tows.size(); ++b) {
        if (!r.rve.tows[a].bounds().overlaps(r.rve.tows[b].bounds())) continue;
        const test::CgalBoolean c = test::cgal_intersection_volume(r.rve.tows[a], r.rve.tows[b]);
        ASSERT_TRUE(c.ok()) << a << " " << b << ": " << c.error;
        EXPECT_LE(std::abs(c.volume), 1e-9 * total) << "tows " << a << " and " << b;
      }
    }
  }
}

// A generated angle interlock (4 x 4 yarns, 2 layers, 37 k triangles) whose
// curves carry pairs of distinct curve points at rounding distance (1e-16
// apart): they made needles of aspect 1e15 on both tows, and where the
// quality stage gave up on a tow (reverted) they stayed and 2 tows failed to
// resolve. The coarsening now merges such points whatever else it drops
// (core/improve.h kRoundingDistance), also on reverted tows.
TEST(ResolveCli, RoundingDistanceCurvePointsAreMerged) {
  test::TempDir dir("resolve_cli_rounding");
  ASSERT_EQ(run_cli("generate --weave interlock --warp 4 --weft 4 --layers 2 --points-per-section 16 "
                    "--sections-per-spacing 12 --overlap 0.05 --jitter 0.01 --seed 26 -q -o " + dir.file("g.h5")),
            0);
  ASSERT_EQ(run_cli("repair " + dir.file("g.h5") + " -o " + dir.file("o.h5") + " --json " + dir.file("o.json")), 0);
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  // The written meshes, measured here: no needle (the worst is a few 1e4).
  const io::RepairedRve r = io::read_repaired_hdf5(dir.file("o.h5"));
  double worst = 0;
  for (const Tow& t : r.rve.tows) {
    const TowValidation v = validate_tow(t);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward) << t.name;
    QualityMetrics m;
    m.compute(t);
    for (int32_t f = 0; f < m.size(); ++f) worst = std::max(worst, m.aspect(f));
  }
  EXPECT_LT(worst, 1e6);
  EXPECT_EQ(j["max_aspect_ratio"].get<double>(), worst);
  EXPECT_EQ(run_cli("detect " + dir.file("o.h5") + " --json " + dir.file("d.json")), 0);
  EXPECT_EQ(test::read_json_file(dir.file("d.json"))["intersecting_pairs"], 0);
  // Conforming only, the same: the needles were the repair's, not the resolution's.
  ASSERT_EQ(run_cli("repair " + dir.file("g.h5") + " -o " + dir.file("n.h5") + " --json " + dir.file("n.json") +
                    " --resolve none"),
            0);
  EXPECT_LT(test::read_json_file(dir.file("n.json"))["max_aspect_ratio"].get<double>(), 1e6);
}

// A generated plain weave, default pipeline: the quality stage's snaps
// make crossings there on both tows at the same curve points; redoing a tow
// searched for new snaps with the volume budget the frozen ones freed, which
// made new crossings every round until every tow was reverted (the 4 x 4
// weave: 1,152 new triangles under 5 degrees). A redone tow now replays its
// other snaps (ImproveInput::snaps). The 4 x 4 weave no longer has crossings
// to redo since the snaps may leave ears on one tow of a pair (it has none
// left under 5 degrees), so this takes `generate --weave plain` as it comes
// (16 tows, 33 k triangles): 60 crossings in the first round, none left
// after, no new triangle under 5 degrees; with a search instead of the
// replay, 360 crossings over 5 rounds, all 16 tows reverted, 4,352.
TEST(ResolveCli, RedoneTowsKeepTheirOtherSnaps) {
  test::TempDir dir("resolve_cli_snap_replay");
  const nlohmann::json j = generated_then_repaired(dir, "--weave plain");
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_GT(j["improvement"]["violations_found"].get<int64_t>(), 0);  // the case this is about
  EXPECT_GT(j["improvement"]["collapses"].get<int64_t>(), 0);
  EXPECT_EQ(j["new_min_angle_below_5"].get<int64_t>(), 0);
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
}

// The default RVE with the default settings (the README's main job): with
// the resolution to follow, a snap may leave an ear of a chain only on the
// first tow of its pair and not one the second has (ImproveInput::ear_edges,
// partner_ears), instead of nowhere, and the flips have the larger budget
// (kResolvingFlipVolumeChange). No new triangle under 5 degrees: the
// issue's target (2 before the final refinement pass of 0.4.10, 4 before the
// refinement's apex points, 7 before the smoothing's outward volume-keeping
// shifts, 2026-12-24; 12 with the flips' budget of 1e-4, 121 with no ear
// from any snap, 2026-12-23). Every tow resolves and none is reverted.
TEST(ResolveCli, DefaultRveDefaultSettingsKeepsTheSnapsEars) {
  test::TempDir dir("resolve_cli_default_rve");
  const nlohmann::json j = generated_then_repaired(dir, "");
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["quality_mode"], "all");
  EXPECT_EQ(j["resolve"]["mode"], "split");
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_GT(j["improvement"]["collapses"].get<int64_t>(), 0);
  EXPECT_EQ(j["new_min_angle_below_5"].get<int64_t>(), 0);
  EXPECT_LT(j["max_aspect_ratio"].get<double>(), 1e3);  // measured 26 (2.3e4 before the ears)
  ImproveOptions io;
  io.max_flip_volume_change = kResolvingFlipVolumeChange;
  EXPECT_EQ(j["improvement"]["volume_budget"].get<double>(), io.total_volume_change());
  EXPECT_LE(j["improvement"]["max_relative_volume_change"].get<double>(), io.total_volume_change() * (1 + 1e-9));
}

// The interlock `generate --weave interlock` makes (64 coarse tows, 133,120
// triangles), default settings: the smoothing's volume budget is what binds
// on such coarse tows, and with the resolution to follow its moves keep
// their star's volume both ways (ImproveOptions::keep_star_volume_outward,
// set by the CLI when resolving). Measured 24 new triangles under 5
// degrees (202 before 0.4.10's moves of triangles already turned beyond the
// limit and its sliver-first sweep, core/improve.cpp smooth_pass; 2,969 with
// no shift, 1,811 with inward shifts only, 2026-12-24); the bound is that
// plus 4 %. Nothing is reverted and every tow's volume change stays within
// the budget.
TEST(ResolveCli, GeneratedInterlockSmoothingKeepsTheVolume) {
  test::TempDir dir("resolve_cli_interlock");
  const nlohmann::json j = generated_then_repaired(dir, "--weave interlock");
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_GT(j["improvement"]["smoothed_vertices"].get<int64_t>(), 0);
  EXPECT_LE(j["new_min_angle_below_5"].get<int64_t>(), 25);
  EXPECT_LE(j["improvement"]["max_relative_volume_change"].get<double>(),
            j["improvement"]["volume_budget"].get<double>() * (1 + 1e-9));
}

// The clipped TexGen twill, default settings: its cut faces' rims lie on
// the neighbours' cut faces (line contacts the embedded meshes already
// have), so the first round's flips and merges there meet them again or
// tilt a cut face through its neighbour's. Those meetings near the first
// round's violations are found, their corners frozen, and the stage starts
// again (improvement.pre_existing_contacts): measured 348 new triangles
// under 5 degrees (354 before the final refinement pass of 0.4.10, 374
// before the refinement's apex points, 750 when only coplanar meetings of
// tows with a line or area contact were looked for, 2026-12-24; the bound
// is that plus 4 %).
// No tow is reverted, every tow resolves, the same bytes at 1 and 2 threads.
TEST(ResolveCli, ClippedTexGenTwillFreezesTheMeetingsItAlreadyHas) {
  test::TempDir dir("resolve_cli_twill_meetings");
  std::string base = "repair";
  for (const std::string& f : test::texgen_files("twill_2_2_4x4", 8, true)) base += " " + f;
  ASSERT_EQ(run_cli(base + " -o " + dir.file("o1.h5") + " --json " + dir.file("o.json") + " -t 1"), 0);
  ASSERT_EQ(run_cli(base + " -o " + dir.file("o2.h5") + " -t 2"), 0);
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_GT(j["improvement"]["violations_found"].get<int64_t>(), 0);
  EXPECT_GT(j["improvement"]["pre_existing_contacts"].get<int64_t>(), 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_LE(j["new_min_angle_below_5"].get<int64_t>(), 362);
  EXPECT_TRUE(test::read_bytes(dir.file("o1.h5")) == test::read_bytes(dir.file("o2.h5")));
}

// The generated 4 x 4 x 2 angle interlock, without a resolution: some of the
// crossings the check finds have a corner that a smoothing move shifted
// outward and none that a snap merged into, so those tows are barred from
// outward shifts and redone (improvement.outward_barred_tows; measured 2,
// and 86 new triangles under 5 degrees, 2026-12-24, 80 since the
// refinement's apex points of 0.4.8, 58 since 0.4.10's smoothing changes;
// the bound is 58 plus 4 %). No tow is reverted, the same bytes at 1 and 2
// threads.
TEST(ResolveCli, GeneratedInterlockBarsOutwardShiftsWhereTheyCross) {
  test::TempDir dir("resolve_cli_interlock_bar");
  ASSERT_EQ(run_cli("generate --weave interlock --warp 4 --weft 4 --layers 2 --points-per-section 16 "
                    "--sections-per-spacing 12 --overlap 0.05 --jitter 0.01 --seed 26 -q -o " + dir.file("g.h5")),
            0);
  const std::string base = "repair " + dir.file("g.h5") + " --resolve none -q";
  ASSERT_EQ(run_cli(base + " -o " + dir.file("o1.h5") + " --json " + dir.file("o.json") + " -t 1"), 0);
  ASSERT_EQ(run_cli(base + " -o " + dir.file("o2.h5") + " -t 2"), 0);
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_GT(j["improvement"]["violations_found"].get<int64_t>(), 0);
  EXPECT_GT(j["improvement"]["outward_barred_tows"].get<int64_t>(), 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_LE(j["new_min_angle_below_5"].get<int64_t>(), 60);
  EXPECT_TRUE(test::read_bytes(dir.file("o1.h5")) == test::read_bytes(dir.file("o2.h5")));
}

// The twill `generate --weave twill` makes, without a resolution: its first
// round's crossings come from snaps (corners a snap merged into), which bar
// no tow from outward shifts, and no new sliver remains (109 when they
// barred, 2026-12-24: the redos without outward shifts dropped curve
// merges).
TEST(ResolveCli, GeneratedTwillSnapCrossingsBarNoOutwardShift) {
  test::TempDir dir("resolve_cli_twill_snaps");
  ASSERT_EQ(run_cli("generate --weave twill -o " + dir.file("g.h5")), 0);
  ASSERT_EQ(run_cli("repair " + dir.file("g.h5") + " -o " + dir.file("o.h5") + " --resolve none --json " +
                    dir.file("o.json")),
            0);
  const nlohmann::json j = test::read_json_file(dir.file("o.json"));
  EXPECT_GT(j["improvement"]["violations_found"].get<int64_t>(), 0);
  EXPECT_EQ(j["improvement"]["outward_barred_tows"], 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_EQ(j["new_min_angle_below_5"].get<int64_t>(), 0);
}

// The orthogonal 3D weave `generate` makes by default, default settings:
// its thin input triangles (smallest angle 15 degrees) need flips that the
// budget of 1e-4 ran out of (29 new triangles under 5 degrees); with the
// resolving budget (kResolvingFlipVolumeChange) none is left.
TEST(ResolveCli, GeneratedOrthogonalWeaveHasNoNewSliver) {
  test::TempDir dir("resolve_cli_orthogonal");
  const nlohmann::json j = generated_then_repaired(dir, "--weave orthogonal");
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["resolve"]["failed_tows"], 0);
  EXPECT_EQ(j["improvement"]["reverted_tows"], 0);
  EXPECT_GT(j["improvement"]["flips"].get<int64_t>(), 0);
  EXPECT_EQ(j["new_min_angle_below_5"].get<int64_t>(), 0);
}

TEST(ResolveCli, SplitTwoSpheres) {
  test::TempDir dir("resolve_cli_split");
  const std::vector<Tow> in = {test::make_sphere(Vec3(0, 0, 0), 1.0, 14, 20, "sphere_a"),
                               test::make_sphere(Vec3(1.1, 0.13, 0.07), 1.0, 12, 18, "sphere_b")};
  fs::create_directories(dir.file("in"));
  for (const Tow& t : in) io::write_mesh_file(dir.file("in/" + t.name + ".obj"), t, io::MeshFormat::kObj);
  const std::string base = "repair " + dir.file("in") + " --resolve split";
  ASSERT_EQ(run_cli(base + " -o " + dir.file("s1.h5") + " --json " + dir.file("s.json") + " -t 1"), 0);
  ASSERT_EQ(run_cli(base + " -o " + dir.file("s2.h5") + " -t 2"), 0);
  EXPECT_TRUE(test::read_bytes(dir.file("s1.h5")) == test::read_bytes(dir.file("s2.h5")));
  const nlohmann::json res = test::read_json_file(dir.file("s.json"))["resolve"];
  EXPECT_EQ(res["mode"], "split");
  for (const char* k : {"split_rounds", "split_violations", "split_fallback_pairs", "split_shared_pairs",
                        "max_vertex_displacement", "volume_fraction_before", "volume_fraction_after", "nested_pairs"}) {
    EXPECT_TRUE(res.contains(k)) << k;
  }
  ASSERT_EQ(res["pairs"].size(), 1u);
  const nlohmann::json& p = res["pairs"][0];
  ASSERT_TRUE(p.contains("split"));
  EXPECT_EQ(p["split"]["status"], "split");
  EXPECT_EQ(p["split"]["fraction"], 0.5);
  EXPECT_GT(p["split"]["free_vertices"].get<int64_t>(), 0);
  for (const char* k : {"halvings", "halved_vertices", "fixed_vertices", "frozen_vertices", "volume_returned",
                        "max_displacement", "shares_vertices_with"}) {
    EXPECT_TRUE(p["split"].contains(k)) << k;
  }
  EXPECT_EQ(p["split"]["halved_vertices"], 0);  // fraction 0.5 everywhere: nothing was halved
  const double lens = p["volume_given_up"].get<double>();
  EXPECT_GT(lens, 0);
  double before = 0, after = 0;
  for (const nlohmann::json& t : res["tows"]) {
    EXPECT_GT(t["volume_given_up"].get<double>(), 0.3 * lens) << t["tow"];
    EXPECT_GT(t["max_displacement"].get<double>(), 0) << t["tow"];
    before += t["volume_before"].get<double>();
    after += t["volume_after"].get<double>();
  }
  EXPECT_NEAR(after, before - lens, 1e-9 * before);
  EXPECT_EQ(res["max_vertex_displacement"], res["tows"][0]["max_displacement"]);

  const io::RepairedRve r = io::read_repaired_hdf5(dir.file("s1.h5"));
  EXPECT_EQ(r.resolve_mode, "split");
  ASSERT_EQ(r.interfaces.size(), 1u);
  const io::TieInterface& ti = r.interfaces[0];
  EXPECT_EQ(ti.winner, 0);
  EXPECT_EQ(ti.loser, 1);
  ASSERT_FALSE(ti.vertex_pairs.empty());
  for (const auto& [wv, lv] : ti.vertex_pairs) {
    ASSERT_TRUE(r.rve.tows[0].vertices[wv] == r.rve.tows[1].vertices[lv]);
  }
  // Every vertex the split moved is marked -1; one that keeps its input
  // vertex is where that vertex was, or where the quality stage's smoothing
  // put it (at most its largest displacement away, and no more of them than
  // it smoothed). Per tow of `out`: the vertices marked -1, and those with a
  // source that are not where it was (each within `reach` of it).
  struct Sources {
    int64_t marked = 0, displaced = 0;
  };
  auto sources_of = [&](const io::RepairedRve& out, size_t t, double reach) {
    Sources n;
    EXPECT_EQ(out.source_vertex[t].size(), out.rve.tows[t].vertices.size()) << t;
    for (size_t v = 0; v < out.source_vertex[t].size() && v < out.rve.tows[t].vertices.size(); ++v) {
      const int32_t sv = out.source_vertex[t][v];
      if (sv < 0) {
        ++n.marked;
      } else if (!(in[t].vertices[sv] == out.rve.tows[t].vertices[v])) {
        ++n.displaced;
        EXPECT_LE((in[t].vertices[sv] - out.rve.tows[t].vertices[v]).norm(), reach) << "tow " << t << " vertex " << v;
      }
    }
    return n;
  };
  const nlohmann::json report = test::read_json_file(dir.file("s.json"));
  const nlohmann::json& imp = report["improvement"];
  int64_t smoothed = 0;
  ASSERT_EQ(r.source_vertex.size(), 2u);
  for (size_t t = 0; t < 2; ++t) {
    const TowValidation v = validate_tow(r.rve.tows[t]);
    EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward) << "tow " << t;
    const Sources n = sources_of(r, t, imp["max_vertex_displacement"].get<double>());
    smoothed += n.displaced;
    EXPECT_GT(n.marked, p["split"]["free_vertices"].get<int64_t>() - 1) << t;
  }
  EXPECT_LE(smoothed, imp["smoothed_vertices"].get<int64_t>());
  // Without the smoothing (--quality snap: no move), strictly: a vertex that
  // keeps its input vertex is exactly where that vertex was, so every vertex
  // the split moved, however little, is marked -1.
  ASSERT_EQ(run_cli(base + " --quality snap -o " + dir.file("s3.h5") + " -t 2"), 0);
  const io::RepairedRve r3 = io::read_repaired_hdf5(dir.file("s3.h5"));
  ASSERT_EQ(r3.source_vertex.size(), 2u);
  for (size_t t = 0; t < 2; ++t) {
    const Sources n = sources_of(r3, t, 0.0);
    EXPECT_EQ(n.displaced, 0) << t;
    EXPECT_GT(n.marked, 0) << t;
  }
  EXPECT_FALSE(r.source_tow[1].empty());  // the loser borrowed a's (moved) surface
  EXPECT_EQ(run_cli("detect " + dir.file("s1.h5") + " --json " + dir.file("d.json")), 0);
  EXPECT_EQ(test::read_json_file(dir.file("d.json"))["intersecting_pairs"].get<int64_t>(), 0);
}

// The tows of a TexGen set, each vertex through `move`, written as OBJ (exact
// doubles; or binary STL, rounded to float) into `dir` with file names
// starting with `prefix`: their paths, each after a space (for a command
// line).
std::string moved_texgen(const test::TempDir& dir, const std::string& set, int tows, const std::string& prefix,
                         const std::function<void(Tow&)>& move, io::MeshFormat format = io::MeshFormat::kObj) {
  std::string inputs;
  for (const std::string& f : test::texgen_files(set, tows)) {
    Tow t = io::read_mesh_file(f).at(0);
    move(t);
    const std::string path = dir.file(prefix + t.name + (format == io::MeshFormat::kStl ? ".stl" : ".obj"));
    io::write_mesh_file(path, t, format);
    inputs += " " + path;
  }
  return inputs;
}

// The TexGen twill translated by 1e6 (double coordinates, OBJ): the split
// stage's volume bookkeeping summed tetrahedra about the origin, which at
// 1e6 lost every digit, found a tow with "no volume left" and failed the run
// with exit code 2 (2026-12-24, found by a geometry fuzz). It sums about a
// point near the moved triangles now: the run resolves every tow, and the
// volumes are those of the untranslated twill to 1e-6.
TEST(ResolveCli, FarFromTheOriginTheSplitKeepsItsVolumes) {
  test::TempDir dir("resolve_cli_far");
  const std::string inputs = moved_texgen(dir, "twill_2_2_4x4", 8, "", [](Tow& t) {
    for (Vec3& v : t.vertices) v += Vec3(1e6, -1e6, 1e6);
  });
  std::string near;
  for (const std::string& f : test::texgen_files("twill_2_2_4x4", 8)) near += " " + f;
  ASSERT_EQ(run_cli("repair" + inputs + " -o " + dir.file("o.h5") + " --json " + dir.file("o.json")), 0);
  ASSERT_EQ(run_cli("repair" + near + " -o " + dir.file("n.h5") + " --json " + dir.file("n.json")), 0);
  const nlohmann::json far = test::read_json_file(dir.file("o.json"))["resolve"];
  const nlohmann::json ref = test::read_json_file(dir.file("n.json"))["resolve"];
  EXPECT_EQ(far["failed_tows"], 0);
  EXPECT_NEAR(far["tow_volume_after"].get<double>(), ref["tow_volume_after"].get<double>(),
              1e-6 * ref["tow_volume_after"].get<double>());
  EXPECT_NEAR(far["tow_volume_before"].get<double>(), ref["tow_volume_before"].get<double>(),
              1e-6 * ref["tow_volume_before"].get<double>());
}

// The TexGen twill turned by a random rotation (double OBJ): its side-by-side
// neighbours, which touch in the axis-aligned model (contact pairs), now
// cross at rounding level, in closed curves of no length. Their chains cut
// no patch, and resolving them left the loser's new surface open
// (invalid_result on 1 to 5 of the 8 tows in each of 8 rotations,
// 2026-12-24). Such pairs are left out of the resolution now
// (resolve.negligible_pairs): every tow resolves, the output passes check.
// The verification after the resolution (0.4.6) found some of those pairs
// crossing again (one on the first rotation, two on the second, over curves
// 2e-6 to 2e-5 long with no vertex inside the other tow: the sub-meshing's
// rounding on nearly tangent surfaces), counted in negligible_crossings, not
// findings. Since 0.4.8 the coarsening takes such a closed curve of no
// length down to one point on both tows (a closed curve kept at least 3
// points before, and one embedded with 2 could not merge), and nothing
// crosses again: the new triangles under 5 degrees went 20 -> 0 and 33 -> 0,
// the largest aspect 1.1e15 -> 50.8 and 4.0e14 -> 50.7 (the axis-aligned
// twill's: 50.8). Exit code 0.
TEST(ResolveCli, RotatedTwillLeavesItsZeroLengthCurvesOut) {
  test::TempDir dir("resolve_cli_rotated_twill");
  const std::array<double, 4> quats[] = {
      {-0.3185828276437135, 0.21269536111609105, 0.4892992919575719, -0.7834869929871525},
      {0.43886513834611685, -0.6200355502112764, 0.6486912927348077, 0.04639949944436326},
  };
  int n = 0;
  for (const auto& q : quats) {
    const std::string inputs = moved_texgen(dir, "twill_2_2_4x4", 8, std::to_string(n) + "_",
                                            [&](Tow& t) { test::rotate(t, q); });
    const std::string out = dir.file(std::to_string(n) + ".h5"), js = dir.file(std::to_string(n) + ".json");
    ASSERT_EQ(run_cli("repair" + inputs + " -o " + out + " --json " + js), 0) << n;
    const nlohmann::json j = test::read_json_file(js);
    EXPECT_EQ(j["resolve"]["failed_tows"], 0) << n;
    const nlohmann::json& negligible = j["resolve"]["negligible_pairs"];
    EXPECT_GE(negligible.size(), 2u) << n;
    for (const nlohmann::json& p : negligible) {
      EXPECT_EQ(p[1].get<int>() - p[0].get<int>(), 1) << n << ": " << p;  // side-by-side neighbours
    }
    const nlohmann::json& verify = j["resolve"]["verify"];
    EXPECT_TRUE(verify["pairs"].empty()) << n;
    EXPECT_TRUE(verify["self_intersecting_tows"].empty()) << n;
    EXPECT_TRUE(verify["negligible_crossings"].empty()) << n;
    EXPECT_EQ(j["new_min_angle_below_5"].get<int64_t>(), 0) << n;
    EXPECT_LT(j["max_aspect_ratio"].get<double>(), 100) << n;
    EXPECT_EQ(run_cli("check " + out + " -q"), 0) << n;
    ++n;
  }
}

// The TexGen plain weave turned by three random rotations (double OBJ). Their
// embeddings left crossings at rounding level where no curve was embedded:
// the quality stage's redos kept meeting them, reverted 2 to 4 tows, and the
// resolution failed on 1 or 2 (2026-12-24). The meetings the embedded meshes
// already had near the first round's violations were then searched for and
// frozen (new triangles under 5 degrees: 46, 138, 52; 6, 121, 36 with the
// refinement's apex points), and the verification found what the priority
// step left on the second rotation (a pair crossing along 0.048, a tow
// crossing itself). Since 0.4.12 curve points within rounding of each other
// at the curves' magnitude are one point (core/curves.cpp, snap_coinciding):
// near a zero coordinate they lay 1e-17 apart and stayed two vertices. The
// embeddings now leave no such crossing: no pre-existing contact, nothing for
// the verification to find, no tow reverted, every tow resolved, 6, 2 and 4
// new triangles under 5 degrees.
TEST(ResolveCli, RotatedPlainWeaveLeavesNoCrossingAtRounding) {
  test::TempDir dir("resolve_cli_rotated_plain");
  const std::array<double, 4> quats[] = {
      {-0.34079861683160045, -0.09135351304263678, 0.8699026256857795, 0.34464512218428894},
      {0.017995102771955096, 0.7156132333662547, 0.6445509809996788, -0.2685663966315829},
      {0.4928923424945689, -0.8305902710039557, 0.2585031894236869, 0.018789398116315335},
  };
  int n = 0;
  for (const auto& q : quats) {
    const std::string inputs = moved_texgen(dir, "plain_weave_2x2", 4, std::to_string(n) + "_",
                                            [&](Tow& t) { test::rotate(t, q); });
    const std::string js = dir.file(std::to_string(n) + ".json");
    EXPECT_EQ(run_cli("repair" + inputs + " -o " + dir.file(std::to_string(n) + ".h5") + " --json " + js), 0) << n;
    const nlohmann::json j = test::read_json_file(js);
    const nlohmann::json& verify = j["resolve"]["verify"];
    EXPECT_TRUE(verify["pairs"].empty()) << n;
    EXPECT_TRUE(verify["self_intersecting_tows"].empty()) << n;
    EXPECT_EQ(j["improvement"]["reverted_tows"], 0) << n;
    EXPECT_EQ(j["improvement"]["pre_existing_contacts"], 0) << n;
    EXPECT_EQ(j["resolve"]["failed_tows"], 0) << n;
    EXPECT_LE(j["new_min_angle_below_5"].get<int64_t>(), 10) << n;
    if (n == 1) {  // --no-verify does not look
      const std::string skip = dir.file("skip.json");
      EXPECT_EQ(run_cli("repair" + inputs + " -o " + dir.file("skip.h5") + " --json " + skip + " --no-verify"), 0);
      EXPECT_FALSE(test::read_json_file(skip)["resolve"].contains("verify"));
    }
    ++n;
  }
}

// The TexGen plain weave and twill turned by a random rotation and written
// as binary STL (float coordinates, as TexGen writes them): every run failed
// to resolve 2 to 6 tows (2026-12-24, 10 of 10 plain weaves and 6 of 6
// twills). Two causes, both fixed:
//   - plain weave: the four tows meet at one place, and in float their four
//     planes' triple points lie 2.7e-8 apart (4.5e-6 of the segments there),
//     above the 1e-6 the junction finder allowed, so each tow computed its own
//     crossings (unshared_chain). It allows 1e-4 now;
//   - twill: a touching contact rounds into a closed curve of three points
//     (5e-7 across), one triangle on each side on the same three vertices.
//     Both were classified by a ray test from their centroids, which
//     disagreed: the loser dropped its triangle, the winner lent none, and the
//     new surface had a hole of three edges (invalid_result). A patch with no
//     usable vertex lying on the other surface is outside now on both sides.
// Moved by (1e3, -2e3, 5e2) as well, the plain weave's float steps (1.2e-4
// there) put its junctions' triple points 6e-4 apart, 0.1 of the segments:
// where every corner is a float, 8 float steps at the point are allowed too
// (0.4.6).
// Now every tow resolves, the outputs pass check, and nothing crosses.
TEST(ResolveCli, Float32RotatedTexGenSetsResolveEveryTow) {
  test::TempDir dir("resolve_cli_float_rotated");
  const struct {
    const char* set;
    int tows;
    std::array<double, 4> q;
    Vec3 shift;
  } cases[] = {
      {"plain_weave_2x2", 4, {0.21424427007839494, 0.5093606231982167, 0.20485384406841473, -0.8078898754434873},
       Vec3::Zero()},
      {"twill_2_2_4x4", 8, {0.017995102771955096, 0.7156132333662547, 0.6445509809996788, -0.2685663966315829},
       Vec3::Zero()},
      {"plain_weave_2x2", 4, {0.21424427007839494, 0.5093606231982167, 0.20485384406841473, -0.8078898754434873},
       Vec3(1e3, -2e3, 5e2)},
  };
  int n = 0;
  for (const auto& c : cases) {
    const std::string inputs = moved_texgen(
        dir, c.set, c.tows, std::to_string(n) + "_",
        [&](Tow& t) {
          test::rotate(t, c.q);
          for (Vec3& v : t.vertices) v += c.shift;
        },
        io::MeshFormat::kStl);
    const std::string out = dir.file(std::to_string(n) + ".h5"), js = dir.file(std::to_string(n) + ".json");
    ASSERT_EQ(run_cli("repair" + inputs + " -o " + out + " --json " + js + " -q"), 0) << c.set;
    const nlohmann::json j = test::read_json_file(js);
    EXPECT_EQ(j["resolve"]["failed_tows"], 0) << c.set;
    EXPECT_EQ(j["unshared_chain_vertices"], 0) << c.set;
    EXPECT_EQ(run_cli("check " + out + " -q"), 0) << c.set;
    const std::string dj = dir.file(std::to_string(n) + "_detect.json");
    EXPECT_EQ(run_cli("detect " + out + " --json " + dj + " -q"), 0) << c.set;
    EXPECT_EQ(test::read_json_file(dj)["intersecting_pairs"], 0) << c.set;
    ++n;
  }
}

// A tow inside another that shares a face with it: the pair only touches
// (no curve), and touching pairs were taken as not nested, so the overlap
// stayed with exit code 0 (2026-12-24, geometry fuzz). The nested test now
// sees it (the inner tow's vertices on the shared face are skipped, its
// apex is inside): nested_pairs 1, and the outcome is reported.
TEST(ResolveCli, NestedTowSharingAFaceIsFound) {
  test::TempDir dir("resolve_cli_nested_face");
  // Tetrahedra on the base (0,0,0), (1,0,0), (0,1,0), outward.
  auto tet = [&](const std::string& name, const char* apex) {
    const std::string path = dir.file(name + ".obj");
    std::ofstream f(path);
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv " << apex << "\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    return path;
  };
  const std::string outer = tet("outer", "0 0 1"), inner = tet("inner", "0.2 0.2 0.2");
  ASSERT_EQ(run_cli("check " + outer + " " + inner + " -q"), 0);  // both valid tows
  for (const char* mode : {"priority", "split"}) {
    const std::string js = dir.file(std::string(mode) + ".json");
    EXPECT_EQ(run_cli("repair " + outer + " " + inner + " -o " + dir.file(std::string(mode) + ".h5") + " --json " + js +
                      " --resolve " + mode + " -q"),
              3)
        << mode;
    EXPECT_EQ(test::read_json_file(js)["resolve"]["nested_pairs"], 1) << mode;
  }
}

// A cube wholly inside another (no curve): `detect` and the repair report it
// as nested; without a resolution it is a finding (exit 3) and stays as it
// is; with one, the inner cube gives itself up entirely when the outer one
// outranks it, which the resolution refuses by name (exit 3), or, ranked
// first, it hollows the outer cube (a cavity: volume 1 - 0.125), and the
// verification finds nothing nested or crossing afterwards (exit 0), and `check`
// accepts the hollow tow.
TEST(ResolveCli, NestedCubeIsReportedGivenUpOrHollowsItsOuterTow) {
  test::TempDir dir("resolve_cli_nested_cube");
  const std::string outer = dir.file("outer.obj"), inner = dir.file("inner.obj");
  io::write_mesh_file(outer, test::make_cube(Vec3(0, 0, 0), 1.0, "outer"), io::MeshFormat::kObj);
  io::write_mesh_file(inner, test::make_cube(Vec3(0.25, 0.25, 0.25), 0.5, "inner"), io::MeshFormat::kObj);
  auto repair = [&](const std::string& first, const std::string& second, const std::string& mode) {
    return test::run_program(RVE_CLI, dir,
                             {"-q", "repair", first, second, "-o", dir.file(mode + ".h5"), "--json",
                              dir.file(mode + ".json"), "--resolve", mode == "inner_first" ? "split" : mode});
  };
  test::CliResult r = repair(outer, inner, "none");
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("tow 1 'inner' lies inside tow 0 'outer' with no crossing curve (8 of its vertices, depth 0.25): "
                       "left so (--resolve none)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("1 nested tow pair"), std::string::npos) << r.err;
  EXPECT_EQ(test::read_json_file(dir.file("none.json"))["nested_pairs"], 1);

  r = repair(outer, inner, "split");
  EXPECT_EQ(r.rc, 3) << r.err;
  nlohmann::json j = test::read_json_file(dir.file("split.json"));
  EXPECT_EQ(j["nested_pairs"], 1);
  EXPECT_EQ(j["resolve"]["tows"][1]["status"], "invalid_result");
  EXPECT_NE(j["resolve"]["tows"][1]["message"].get<std::string>().find("lies wholly inside the tows that outrank it"),
            std::string::npos)
      << j["resolve"]["tows"][1]["message"];
  EXPECT_EQ(r.err.find("nested tow pair"), std::string::npos) << r.err;  // resolving: the failure is the finding

  r = repair(inner, outer, "inner_first");
  EXPECT_EQ(r.rc, 0) << r.err;
  j = test::read_json_file(dir.file("inner_first.json"));
  EXPECT_EQ(j["nested_pairs"], 1);  // (in the input)
  EXPECT_EQ(j["resolve"]["tows"][1]["status"], "resolved");
  EXPECT_NEAR(j["resolve"]["tows"][1]["volume_after"].get<double>(), 0.875, 1e-12);
  EXPECT_TRUE(j["resolve"]["verify"]["nested_pairs"].empty());
  EXPECT_TRUE(j["resolve"]["verify"]["pairs"].empty());
  // The hollow outer cube is a sound tow: `check` finds its cavity (0.4.7;
  // before, the cavity was an inward shell and the tow unusable).
  r = test::run_program(RVE_CLI, dir, {"-q", "check", dir.file("inner_first.h5"), "--json", dir.file("check.json")});
  EXPECT_EQ(r.rc, 0) << r.err;
  j = test::read_json_file(dir.file("check.json"));
  EXPECT_EQ(j["tows"][1]["cavity_shells"], 1);
  EXPECT_EQ(j["tows"][1]["inward_shells"], 0);

  // One shell of a two-shell tow inside the outer cube, the other far out:
  // the resolution finds it as detect does (by the shell's box), so the shell
  // goes (its tow keeps the far one), or, ranked first, hollows the outer one.
  Tow two = test::make_cube(Vec3(0.2, 0.2, 0.2), 0.2, "two");
  const Tow far = test::make_cube(Vec3(2, 2, 2), 1.0);
  for (const Tri& f : far.triangles) two.triangles.push_back({f[0] + 8, f[1] + 8, f[2] + 8});
  two.vertices.insert(two.vertices.end(), far.vertices.begin(), far.vertices.end());
  const std::string shells = dir.file("two.obj");
  io::write_mesh_file(shells, two, io::MeshFormat::kObj);
  r = test::run_program(RVE_CLI, dir, {"-q", "repair", outer, shells, "-o", dir.file("two.h5"), "--json", dir.file("two.json")});
  EXPECT_EQ(r.rc, 0) << r.err;
  j = test::read_json_file(dir.file("two.json"));
  EXPECT_EQ(j["resolve"]["nested_pairs"], 1);
  EXPECT_NEAR(j["resolve"]["tows"][1]["volume_after"].get<double>(), 1.0, 1e-12);  // the far cube alone
  EXPECT_TRUE(j["resolve"]["verify"]["nested_pairs"].empty());
  r = test::run_program(RVE_CLI, dir, {"-q", "repair", outer, shells, "-o", dir.file("two_first.h5"), "--json",
                                       dir.file("two_first.json"), "--priority-order", "two"});
  EXPECT_EQ(r.rc, 0) << r.err;
  j = test::read_json_file(dir.file("two_first.json"));
  EXPECT_NEAR(j["resolve"]["tows"][0]["volume_after"].get<double>(), 1.0 - 0.008, 1e-12);  // hollowed
  EXPECT_EQ(test::run_program(RVE_CLI, dir, {"-q", "check", dir.file("two_first.h5")}).rc, 0);
}

}  // namespace
}  // namespace rve
