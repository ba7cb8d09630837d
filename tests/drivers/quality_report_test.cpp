// The repair report's quality figures (drivers/quality_report.h) on
// constructed triangles with known angles: the count of new slivers judges
// each output triangle against its parent in the tow the parent belongs to
// (source_tow, the resolved meshes of --resolve), and the counts, extremes
// and ring selection match the triangles' exact shapes.
#include "drivers/quality_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace rve::cli {
namespace {

// One triangle per entry: (0,0,0), (1,0,0), (0.5, h, 0). h = 0.5: the right
// isosceles (min angle 45 degrees); h = 0.01: a sliver (about 1.15 degrees).
Tow triangles(const std::vector<double>& heights) {
  Tow t;
  for (double h : heights) {
    const auto base = static_cast<int32_t>(t.vertices.size());
    t.vertices.push_back(Vec3(0, 0, 0));
    t.vertices.push_back(Vec3(1, 0, 0));
    t.vertices.push_back(Vec3(0.5, h, 0));
    t.triangles.push_back({base, base + 1, base + 2});
  }
  return t;
}

constexpr double kGood = 0.5, kSliver = 0.01;

TEST(RepairQuality, NewSliversAreJudgedAgainstTheParentsOwnTow) {
  // Input: tow 0's triangle 0 is a sliver, tow 1's triangle 0 is not.
  const std::vector<Tow> in = {triangles({kSliver, kGood}), triangles({kGood, kGood})};
  // Output tow 0: two slivers, both with parent triangle 0; the second was
  // borrowed from tow 1 (resolution), the first is tow 0's own.
  const Tow out0 = triangles({kSliver, kSliver}), out1 = triangles({kGood, kGood});
  const std::vector<const Tow*> out = {&out0, &out1};
  const std::vector<int32_t> parent0 = {0, 0}, parent1 = {0, 1};
  const std::vector<const std::vector<int32_t>*> parent = {&parent0, &parent1};
  const std::vector<std::vector<char>> ring = {{1, 0}, {0, 0}};
  const std::vector<int32_t> source0 = {0, 1}, none;
  const RepairQuality with = repair_quality(in, out, parent, ring, 100, {&source0, &none});
  EXPECT_EQ(with.new_min_angle_below_5, 1);  // only the borrowed one: its parent (tow 1) was good
  // Without source_tow every parent is the tow's own: both slivers had a sliver parent.
  const RepairQuality own = repair_quality(in, out, parent, ring, 100);
  EXPECT_EQ(own.new_min_angle_below_5, 0);
  // A source naming the tow itself is the same as none.
  const std::vector<int32_t> self0 = {0, 0};
  EXPECT_EQ(repair_quality(in, out, parent, ring, 100, {&self0, nullptr}).new_min_angle_below_5, 0);

  // The other figures do not depend on the sources.
  for (const RepairQuality* q : {&with, &own}) {
    EXPECT_EQ(q->input.triangles, 4);
    EXPECT_EQ(q->input.min_angle_below[0], 1);
    EXPECT_EQ(q->output.triangles, 4);
    EXPECT_EQ(q->output.min_angle_below[0], 2);
    EXPECT_EQ(q->output_ring.triangles, 1);
    EXPECT_NEAR(q->output.max_angle_deg, 180 - 2 * 1.1457628, 1e-6);
    EXPECT_NEAR(q->output.min_angle_deg, 1.1457628, 1e-6);
    EXPECT_NEAR(q->input.min_angle_deg, 1.1457628, 1e-6);
    // The sliver's aspect R / 2r: R = abc / 4A = 0.2501 / 0.02, r = A / s
    // with s = 0.5 + sqrt(0.2501) (about 1250.6).
    EXPECT_NEAR(q->output.max_aspect_ratio, (0.2501 / 0.02) / (2 * 0.005 / (0.5 + std::sqrt(0.2501))), 1e-9);
    EXPECT_EQ(q->triangles_above_max_aspect, 2);
  }
  EXPECT_EQ(repair_quality(in, out, parent, ring, 1251).triangles_above_max_aspect, 0);
}

}  // namespace
}  // namespace rve::cli
