// The verification after `repair --resolve` (drivers/resolve_verify.h) on
// constructed "resolved" meshes: pairs that still cross, counted only when
// both tows were resolved; tows that cross themselves only when they did not
// in the input; pairs one inside the other; crossings of no length and the
// resolution's contacts left out as negligible. (On the TexGen sets and their
// random rotations the pipeline leaves nothing for it to find, so its
// findings are tested here.)
#include "drivers/resolve_verify.h"

#include "test_common.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace rve::cli {
namespace {

struct Case {
  Rve input;
  std::vector<Tow> resolved;
  std::vector<std::string> status;
  parallel::RepairResult rep;
  parallel::DetectResult before;
};

// `resolved` as the resolution's output of `input` (every tow repaired and
// resolved unless changed afterwards).
Case make_case(std::vector<Tow> input, std::vector<Tow> resolved) {
  Case c;
  c.input.tows = std::move(input);
  c.resolved = std::move(resolved);
  c.status.assign(c.resolved.size(), "resolved");
  c.rep.tows.resize(c.resolved.size());
  for (parallel::TowRepair& t : c.rep.tows) t.status = parallel::TowRepairStatus::kRepaired;
  c.before = parallel::detect(c.input.tows, {});
  return c;
}

Verification run(const Case& c, const std::vector<std::array<int32_t, 2>>& contacts = {}) {
  return verify_resolution(c.input, c.resolved, {}, c.status, c.rep, c.before, contacts);
}

TEST(ResolveVerify, CleanMeshesHaveNoFinding) {
  const std::vector<Tow> apart = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"), test::make_cube(Vec3(2, 0, 0), 1.0, "b")};
  const Verification v = run(make_case(apart, apart));
  EXPECT_EQ(v.crossing_pairs, 0);
  EXPECT_EQ(v.crossing_tows, 0);
  EXPECT_EQ(v.nested_pairs, 0);
  EXPECT_TRUE(v.json["pairs"].empty());
  EXPECT_EQ(v.json["intersecting_pairs"], 0);
}

TEST(ResolveVerify, PairStillCrossingIsAFindingWhenBothWereResolved) {
  const std::vector<Tow> crossing = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                     test::make_cube(Vec3(0.5, 0.25, 0.25), 1.0, "b")};
  Case c = make_case(crossing, crossing);
  Verification v = run(c);
  EXPECT_EQ(v.crossing_pairs, 1);
  ASSERT_EQ(v.json["pairs"].size(), 1u);
  EXPECT_EQ(v.json["pairs"][0]["a"], 0);
  EXPECT_EQ(v.json["pairs"][0]["b"], 1);
  EXPECT_TRUE(v.json["pairs"][0]["resolved"].get<bool>());
  // The curve: a closed hexagon along the edges of the overlap box
  // [0.5, 1] x [0.25, 1] x [0.25, 1] where a face of each cube meets: four
  // edges of 0.75 and two of 0.5.
  EXPECT_NEAR(v.json["pairs"][0]["curve_length"].get<double>(), 4.0, 1e-12);
  // A tow the resolution failed on is a finding of its own: listed, not counted.
  c.status[1] = "failed";
  v = run(c);
  EXPECT_EQ(v.crossing_pairs, 0);
  ASSERT_EQ(v.json["pairs"].size(), 1u);
  EXPECT_FALSE(v.json["pairs"][0]["resolved"].get<bool>());
  // Nor a tow the repair failed on.
  c.status[1] = "resolved";
  c.rep.tows[0].status = parallel::TowRepairStatus::kFailed;
  EXPECT_EQ(run(c).crossing_pairs, 0);
}

TEST(ResolveVerify, ContactsLeftOutByTheResolutionAreNegligibleWithoutDepth) {
  // Two cubes sharing a face: a contact, no crossing (nothing to report).
  const std::vector<Tow> touching = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"), test::make_cube(Vec3(1, 0, 0), 1.0, "b")};
  const Verification v = run(make_case(touching, touching), {{0, 1}});
  EXPECT_EQ(v.crossing_pairs, 0);
  EXPECT_TRUE(v.json["pairs"].empty());
  // A pair the resolution left out as a contact but that crosses with depth
  // is still a finding.
  const std::vector<Tow> crossing = {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
                                     test::make_cube(Vec3(0.5, 0.25, 0.25), 1.0, "b")};
  const Verification w = run(make_case(crossing, crossing), {{0, 1}});
  EXPECT_EQ(w.crossing_pairs, 1);
  EXPECT_TRUE(w.json["negligible_crossings"].empty());
  // Two bars crossing like a plus, no corner of either inside the other
  // (depth 0): negligible when the resolution left the pair out as a
  // contact, a finding when it did not.
  const std::vector<Tow> plus = {test::make_box(Vec3(0, 1, 0), Vec3(3, 2, 1), "a"),
                                 test::make_box(Vec3(1, 0, 0.5), Vec3(2, 3, 1.5), "b")};
  const Case c = make_case(plus, plus);
  const Verification left = run(c, {{0, 1}});
  EXPECT_EQ(left.crossing_pairs, 0);
  ASSERT_EQ(left.json["negligible_crossings"].size(), 1u);
  EXPECT_EQ(left.json["negligible_crossings"][0]["a"], 0);
  EXPECT_EQ(run(c).crossing_pairs, 1);
}

// One tow of two boxes that cross each other (two shells).
Tow crossing_shells() {
  Tow t = test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "t");
  const Tow u = test::make_box(Vec3(0.5, 0.3, 0.3), Vec3(1.5, 0.7, 0.7), "u");
  const auto base = static_cast<int32_t>(t.vertices.size());
  t.vertices.insert(t.vertices.end(), u.vertices.begin(), u.vertices.end());
  for (const Tri& f : u.triangles) t.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  return t;
}

TEST(ResolveVerify, TowCrossingItselfIsAFindingUnlessItDidInTheInput) {
  const Tow single = test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "t");
  Verification v = run(make_case({single}, {crossing_shells()}));
  EXPECT_EQ(v.crossing_tows, 1);
  ASSERT_EQ(v.json["self_intersecting_tows"].size(), 1u);
  EXPECT_EQ(v.json["self_intersecting_tows"][0]["tow"], 0);
  EXPECT_GT(v.json["self_intersecting_tows"][0]["triangle_pairs"].get<int64_t>(), 0);
  // Crossing itself in the input already: written unchanged, reported there.
  v = run(make_case({crossing_shells()}, {crossing_shells()}));
  EXPECT_EQ(v.crossing_tows, 0);
  EXPECT_TRUE(v.json["self_intersecting_tows"].empty());
}

TEST(ResolveVerify, TowLeftInsideAnotherIsAFinding) {
  const std::vector<Tow> nested = {test::make_cube(Vec3(0, 0, 0), 1.0, "outer"),
                                   test::make_cube(Vec3(0.25, 0.25, 0.25), 0.5, "inner")};
  const Verification v = run(make_case(nested, nested));
  EXPECT_EQ(v.crossing_pairs, 0);
  EXPECT_EQ(v.nested_pairs, 1);
  ASSERT_EQ(v.json["nested_pairs"].size(), 1u);
  EXPECT_EQ(v.json["nested_pairs"][0]["inside_b"], 8);  // the inner cube's corners
  EXPECT_TRUE(v.json["nested_pairs"][0]["resolved"].get<bool>());
}

}  // namespace
}  // namespace rve::cli
