// The distributed pipeline (parallel/distributed.h) with its ranks simulated
// in one process: each rank's share is computed, serialized and read back,
// and the merge must equal detect() / repair() field by field (doubles bit
// for bit) for 1, 2, 3 and 5 ranks, and for random assignments of the work
// to ranks (so the result cannot depend on the plan heuristic), on TexGen
// sets, a generated RVE, and constructed cases with a self-intersecting tow
// whose pairs another rank computes. The MPI transport itself is tested
// through the CLI in tests/drivers/mpi_test.cpp.
#include "parallel/distributed.h"

#include "core/error.h"
#include "io_test_util.h"
#include "parallel/generate.h"
#include "parallel/serialize.h"
#include "result_compare.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <numeric>
#include <random>

namespace rve::parallel {
namespace {

using test_compare::equal;

// Reads tests/data/texgen/<set>/yarn_<i>.stl with the STL reader's welding
// (the test links rve_parallel only, so the meshes are loaded by the tests'
// own small binary STL reader).
std::vector<Tow> load_texgen(const std::string& set) { return test::read_texgen_stl(set); }

std::vector<Tow> generated(int warp, int weft) {
  WeaveParams p;
  p.warp_count = warp;
  p.weft_count = weft;
  p.sections_per_spacing = 4;
  p.points_per_section = 8;
  return generate_rve(p).tows;
}

// Two overlapping cubes in one tow (self-intersecting), a bar through it, a
// ball crossing its top, and a crossing pair elsewhere.
std::vector<Tow> with_twin() {
  Tow twin = test::make_cube(Vec3(0, 0, 0), 1.0, "twin");
  const Tow second = test::make_cube(Vec3(0.37, 0.29, 0.43), 1.0);
  const auto off = static_cast<int32_t>(twin.vertices.size());
  twin.vertices.insert(twin.vertices.end(), second.vertices.begin(), second.vertices.end());
  for (Tri f : second.triangles) twin.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  return {twin, test::make_box(Vec3(-0.5, 0.11, 0.13), Vec3(0.5, 0.23, 0.19), "bar"),
          test::make_sphere(Vec3(0.5, 0.5, 1.0), 0.3, 8, 12, "ball"), test::make_cube(Vec3(3, 0.1, 0.2), 1.0, "x"),
          test::make_box(Vec3(3.5, 0.31, 0.27), Vec3(4.7, 0.62, 0.71), "y")};
}

// Every rank's share through the bytes, then the merge.
DetectResult simulated_detect(const std::vector<Tow>& tows, const DetectOptions& opt, const DetectPlan& plan) {
  std::vector<DetectShare> shares;
  for (int r = 0; r < plan.ranks; ++r) {
    shares.push_back(deserialize_share(serialize_share(detect_share(tows, opt, plan, r))));
  }
  return merge_detect(tows, opt, std::move(shares));
}

RepairResult simulated_repair(const std::vector<Tow>& tows, const DetectResult& det, const RepairPlan& plan,
                              int ranks) {
  std::vector<TowEmbedding> all;
  for (int r = 0; r < ranks; ++r) {
    ByteWriter w;
    for (const TowEmbedding& e : repair_tows(tows, det, tows_of(plan, r))) {
      write_tow_embedding_delta(w, e, tows[e.tow]);  // as ranks > 0 send them
    }
    ByteReader rd(w.bytes());
    while (!rd.at_end()) all.push_back(read_tow_embedding_delta(rd, tows));
  }
  std::reverse(all.begin(), all.end());  // any order
  return repair_from_embeddings(tows, det, std::move(all));
}

void expect_same_at_rank_counts(const std::vector<Tow>& tows, const DetectOptions& opt = {}) {
  const DetectResult det = detect(tows, opt);
  const RepairResult rep = repair(tows, det);
  for (int k : {1, 2, 3, 5}) {
    const DetectPlan plan = plan_detect(tows, opt, k);
    EXPECT_EQ(plan.candidate_tow_pairs, det.candidate_tow_pairs);
    const DetectResult d = simulated_detect(tows, opt, plan);
    EXPECT_TRUE(equal(det, d, "detect at " + std::to_string(k) + " ranks"));
    const RepairResult r = simulated_repair(tows, d, plan_repair(tows, d, k), k);
    EXPECT_TRUE(equal(rep, r, "repair at " + std::to_string(k) + " ranks"));
  }
}

TEST(Distributed, TexGenTwillSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = load_texgen("twill_2_2_4x4");
  ASSERT_EQ(tows.size(), 8u);
  expect_same_at_rank_counts(tows);
}

TEST(Distributed, TexGenPlainSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = load_texgen("plain_weave_2x2");
  ASSERT_FALSE(tows.empty());
  expect_same_at_rank_counts(tows);
}

TEST(Distributed, GeneratedRveSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = generated(4, 4);
  const DetectResult det = detect(tows);
  ASSERT_GT(det.intersecting_pairs(), 8);
  expect_same_at_rank_counts(tows);
}

TEST(Distributed, WithoutSelfCheckSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  DetectOptions opt;
  opt.check_self = false;
  expect_same_at_rank_counts(with_twin(), opt);
}

// Tows the caller refuses (DetectOptions::refuse, e.g. unusable by the
// input validation): nothing of theirs is collided, their box pairs are
// listed and skipped, repair() copies them unchanged; the same at any rank
// count.
TEST(Distributed, RefusedTowsSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = load_texgen("twill_2_2_4x4");
  DetectOptions opt;
  opt.refuse.assign(tows.size(), std::string());
  opt.refuse[1] = "not usable (test)";
  opt.refuse[6] = "also not usable";
  const DetectResult plain = detect(tows);
  const DetectResult det = detect(tows, opt);
  ASSERT_EQ(det.refused_tows.size(), 2u);
  EXPECT_EQ(det.refused_tows[1].tow, 6);
  EXPECT_EQ(det.refused_tows[1].reason, "also not usable");
  // The pairs: the same list as without refusals, less the other pairs of
  // the refused tows' candidates; each pair of a refused tow skipped and empty.
  EXPECT_EQ(det.candidate_tow_pairs, plain.candidate_tow_pairs);
  int64_t refused_pairs = 0;
  for (size_t k = 0; k < det.pairs.size(); ++k) {
    const PairCurves& p = det.pairs[k];
    const bool refused = p.tow_a == 1 || p.tow_b == 1 || p.tow_a == 6 || p.tow_b == 6;
    const bool skipped = std::binary_search(det.skipped_pairs.begin(), det.skipped_pairs.end(), static_cast<int32_t>(k));
    EXPECT_EQ(skipped, refused) << p.tow_a << " " << p.tow_b;
    if (refused) EXPECT_TRUE(p.points.empty() && p.curves.empty()) << p.tow_a << " " << p.tow_b;
    refused_pairs += refused;
  }
  EXPECT_GT(refused_pairs, 4);
  EXPECT_LT(det.intersecting_pairs(), plain.intersecting_pairs());
  const RepairResult rep = repair(tows, det);
  for (int t : {1, 6}) {
    EXPECT_EQ(rep.tows[t].status, TowRepairStatus::kRefused);
    EXPECT_EQ(rep.tows[t].message, opt.refuse[t]);
    EXPECT_TRUE(equal(rep.tows[t].mesh, tows[t], "refused tow " + std::to_string(t)));
  }
  expect_same_at_rank_counts(tows, opt);
}

TEST(Distributed, OpenTowsSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  DetectOptions opt;
  opt.tow_closed = {true, true, false, true, true};  // depth skipped for the ball's pairs
  expect_same_at_rank_counts(with_twin(), opt);
}

// Nested tows (no curve, found after the merge): a cube inside a cube, beside
// a crossing pair, at any rank count.
TEST(Distributed, NestedTowsSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "outer"),
                                 test::make_cube(Vec3(0.3, 0.2, 0.1), 0.5, "inner"),
                                 test::make_cube(Vec3(0.6, 0.55, 0.45), 1.0, "crossing")};
  const DetectResult det = detect(tows);
  ASSERT_EQ(det.nested.size(), 1u);
  EXPECT_EQ(det.nested[0].tow_a, 0);
  EXPECT_EQ(det.nested[0].tow_b, 1);
  EXPECT_GE(det.intersecting_pairs(), 2);  // crossing crosses both
  expect_same_at_rank_counts(tows);
}

// A sphere inside a cube touching its top face at its pole (a point contact,
// no curve): nested, the pole on the surface and not inside, at any rank
// count (the shares carry point_contacts: without it the merged pair looked
// like a contact along a line, 2026-12-24 review).
TEST(Distributed, TouchingNestedSphereSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "outer"),
                                 test::make_sphere(Vec3(0.5, 0.5, 0.75), 0.25, 6, 8, "ball")};
  ASSERT_EQ(tows[1].vertices[0], Vec3(0.5, 0.5, 1.0));  // the pole, on the top face
  const DetectResult det = detect(tows);
  ASSERT_EQ(det.pairs.size(), 1u);
  EXPECT_EQ(det.pairs[0].status, PairStatus::kContact);
  EXPECT_GT(det.pairs[0].point_contacts, 0);
  ASSERT_EQ(det.nested.size(), 1u);
  EXPECT_EQ(det.nested[0].depth.inside_b, static_cast<int64_t>(tows[1].vertices.size()) - 1);
  EXPECT_EQ(det.nested[0].depth.inside_a, 0);
  expect_same_at_rank_counts(tows);
}

// The refused tow's self pair and its pairs on different ranks: the pairs are
// computed speculatively there and rebuilt in the merge.
TEST(Distributed, RefusedTowWhosePairsAnotherRankComputed) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const std::vector<Tow> tows = with_twin();
  const DetectResult det = detect(tows);
  ASSERT_EQ(det.self_intersections.size(), 1u);
  ASSERT_EQ(det.skipped_pairs.size(), 2u);  // twin-bar, twin-ball
  DetectPlan plan = plan_detect(tows, {}, 2);
  for (size_t i = 0; i < plan.items.size(); ++i) plan.rank[i] = plan.items[i].tow_a == plan.items[i].tow_b ? 0 : 1;
  // Rank 1 alone sees the twin's pairs as crossing ones.
  const DetectShare s1 = detect_share(tows, {}, plan, 1);
  EXPECT_TRUE(std::any_of(s1.pairs.begin(), s1.pairs.end(), [](const PairCurves& p) {
    return p.tow_a == 0 && p.status == PairStatus::kIntersecting;
  }));
  const DetectResult d = simulated_detect(tows, {}, plan);
  EXPECT_TRUE(equal(det, d));
  EXPECT_TRUE(equal(repair(tows, det), simulated_repair(tows, d, plan_repair(tows, d, 3), 3)));
}

// Any assignment of items to ranks, and of tows to ranks, gives the same.
TEST(Distributed, RandomAssignmentsSameAsOneProcess) {
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<Tow> tows = generated(4, 4);
  const DetectResult det = detect(tows);
  const RepairResult rep = repair(tows, det);
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 3; ++trial) {
    const int k = 2 + trial;
    DetectPlan plan = plan_detect(tows, {}, k);
    for (int32_t& r : plan.rank) r = static_cast<int32_t>(rng() % k);
    EXPECT_TRUE(equal(det, simulated_detect(tows, {}, plan)));
    RepairPlan rp = plan_repair(tows, det, k);
    for (int32_t& r : rp.rank) r = static_cast<int32_t>(rng() % k);
    EXPECT_TRUE(equal(rep, simulated_repair(tows, det, rp, k)));
  }
}

TEST(Distributed, PlansAreDeterministicCompleteAndBalanced) {
  const std::vector<Tow> tows = generated(8, 8);
  for (int k : {1, 2, 3, 4}) {
    const DetectPlan a = plan_detect(tows, {}, k), b = plan_detect(tows, {}, k);
    EXPECT_EQ(a.items, b.items);
    EXPECT_EQ(a.rank, b.rank);
    ASSERT_EQ(a.rank.size(), a.items.size());
    size_t listed = 0;
    for (int r = 0; r < k; ++r) listed += share_of(a, r).size();
    EXPECT_EQ(listed, a.items.size());  // every item on exactly one rank
    EXPECT_TRUE(std::all_of(a.rank.begin(), a.rank.end(), [&](int32_t r) { return r >= 0 && r < k; }));
    // Self pairs: one per tow with >= 2 triangles.
    EXPECT_EQ(static_cast<size_t>(std::count_if(a.items.begin(), a.items.end(),
                                                [](const TowPair& p) { return p.tow_a == p.tow_b; })),
              tows.size());
    // Greedy LPT: no rank is more than the largest item (plus its setup)
    // above the mean.
    const double mean = std::accumulate(a.load.begin(), a.load.end(), 0.0) / k;
    const double top = *std::max_element(a.load.begin(), a.load.end());
    double setup_bound = 0;
    for (const Tow& t : tows) setup_bound = std::max(setup_bound, 2e-6 * static_cast<double>(t.triangles.size()));
    EXPECT_LE(top, mean + *std::max_element(a.cost.begin(), a.cost.end()) + setup_bound) << k << " ranks";

    const DetectResult det = detect(tows);
    const RepairPlan rp = plan_repair(tows, det, k);
    EXPECT_EQ(rp.rank, plan_repair(tows, det, k).rank);
    size_t n = 0;
    for (int r = 0; r < k; ++r) n += tows_of(rp, r).size();
    EXPECT_EQ(n, tows.size());
  }
}

// Bad input fails in the plan on every rank with detect()'s error.
TEST(Distributed, BadTowFailsLikeDetect) {
  std::vector<Tow> tows = {test::make_cube(Vec3(0, 0, 0), 1.0, "ok"), test::make_cube(Vec3(0.5, 0, 0), 1.0, "bad"),
                           test::make_cube(Vec3(0, 0.5, 0), 1.0, "nan")};
  tows[1].triangles[5][1] = 99;
  tows[2].vertices[3].x() = std::numeric_limits<double>::quiet_NaN();
  for (int variant = 0; variant < 2; ++variant) {
    if (variant == 1) tows[1] = test::make_cube(Vec3(0.5, 0, 0), 1.0, "bad");  // only the NaN left
    std::string expected;
    try {
      detect(tows);
    } catch (const Error& e) {
      expected = e.what();
    }
    ASSERT_FALSE(expected.empty());
    try {
      plan_detect(tows, {}, 2);
      ADD_FAILURE() << "plan_detect accepted a bad tow";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), expected);
    }
  }
}

// The same holds where the order of the checks decides which error is named:
// two bad vertices used in the opposite order of their indices, and a bad
// vertex in an earlier triangle than a bad index.
TEST(Distributed, BadTowNamesTheSameElementAsDetect) {
  auto error_of = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::vector<Tow> cases;
  {
    Tow t = test::make_cube(Vec3(0, 0, 0), 1.0, "two_nans");
    t.triangles[0] = {4, 1, 3};
    t.triangles[1] = {2, 0, 1};
    t.vertices[2].x() = std::numeric_limits<double>::quiet_NaN();
    t.vertices[4].y() = std::numeric_limits<double>::quiet_NaN();
    cases.push_back(t);
  }
  {
    Tow t = test::make_cube(Vec3(0, 0, 0), 1.0, "nan_then_index");
    t.vertices[t.triangles[0][1]].z() = std::numeric_limits<double>::infinity();
    t.triangles[1][2] = 99;
    cases.push_back(t);
  }
  for (const Tow& bad : cases) {
    const std::vector<Tow> tows = {test::make_cube(Vec3(0.3, 0.2, 0.1), 1.0, "ok"), bad};
    const std::string expected = error_of([&] { detect(tows); });
    ASSERT_FALSE(expected.empty()) << bad.name;
    EXPECT_EQ(error_of([&] { plan_detect(tows, {}, 2); }), expected) << bad.name;
  }
}

TEST(Distributed, MalformedSharesRefused) {
  const std::vector<Tow> tows = with_twin();
  const DetectPlan plan = plan_detect(tows, {}, 1);
  DetectShare s = detect_share(tows, {}, plan, 0);
  // The same share twice: every pair found twice.
  EXPECT_THROW(merge_detect(tows, {}, {s, s}), Error);
  std::vector<int32_t> all = {0, 1, 2, 3, 4};
  const DetectResult det = detect(tows);
  std::vector<TowEmbedding> e = repair_tows(tows, det, all);
  e.pop_back();
  EXPECT_THROW(repair_from_embeddings(tows, det, e), Error);
  EXPECT_THROW(repair_tows(tows, det, {0, 0}), Error);
}

}  // namespace
}  // namespace rve::parallel
