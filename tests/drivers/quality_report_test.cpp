// The repair report's quality figures (drivers/quality_report.h) on
// constructed triangles with known angles: the count of new slivers judges
// each output triangle against its parent in the tow the parent belongs to
// (source_tow, the resolved meshes of --resolve), and the counts, extremes
// and ring selection match the triangles' exact shapes.
#include "drivers/quality_report.h"

#include "core/error.h"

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

// The input's share computed beforehand (InputQuality, as the CLI does while
// it detects) gives the same figures, bit for bit, as the one-pass call, and
// both equal rve_quality's of the input, the output and the ring (whole-tow
// metrics, QualityMetrics): on meshes where some output triangles keep their
// parent's corners and others are new.
bool same(const RveQuality& a, const RveQuality& b) {
  return a.triangles == b.triangles && a.degenerate == b.degenerate && a.min_angle_deg == b.min_angle_deg &&
         a.max_angle_deg == b.max_angle_deg && a.max_aspect_ratio == b.max_aspect_ratio &&
         a.p50_aspect_ratio == b.p50_aspect_ratio && a.p99_aspect_ratio == b.p99_aspect_ratio &&
         a.p999_aspect_ratio == b.p999_aspect_ratio && a.aspect_above[0] == b.aspect_above[0] &&
         a.aspect_above[1] == b.aspect_above[1] && a.aspect_above[2] == b.aspect_above[2] &&
         a.min_angle_below[0] == b.min_angle_below[0] && a.min_angle_below[1] == b.min_angle_below[1] &&
         a.aspect_histogram == b.aspect_histogram && a.min_angle_histogram == b.min_angle_histogram;
}

TEST(RepairQuality, InputFiguresComputedBeforehandGiveTheSameBits) {
  std::vector<double> h0, h1;
  for (int i = 0; i < 200; ++i) h0.push_back(0.002 + 0.01 * i), h1.push_back(0.9 - 0.004 * i);
  const std::vector<Tow> in = {triangles(h0), triangles(h1)};
  // Output: every other triangle of tow 0 kept as it was, the others lowered
  // (new shapes); tow 1 as it was, with two triangles borrowed from tow 0.
  Tow out0 = in[0], out1 = in[1];
  for (size_t f = 1; f < out0.triangles.size(); f += 2) out0.vertices[out0.triangles[f][2]].y() *= 0.5;
  std::vector<int32_t> parent0(out0.triangles.size()), parent1(out1.triangles.size()), src1(out1.triangles.size(), 1);
  for (size_t f = 0; f < parent0.size(); ++f) parent0[f] = static_cast<int32_t>(f);
  for (size_t f = 0; f < parent1.size(); ++f) parent1[f] = static_cast<int32_t>(f);
  src1[3] = 0, src1[10] = 0;
  const std::vector<const Tow*> out = {&out0, &out1};
  const std::vector<const std::vector<int32_t>*> parent = {&parent0, &parent1};
  std::vector<std::vector<char>> ring = {std::vector<char>(out0.triangles.size(), 0), std::vector<char>(out1.triangles.size(), 1)};
  for (size_t f = 0; f < ring[0].size(); f += 3) ring[0][f] = 1;
  const std::vector<int32_t> none;
  const std::vector<const std::vector<int32_t>*> source = {&none, &src1};
  const RepairQuality one = repair_quality(in, out, parent, ring, 20, source);
  const RepairQuality two = repair_quality(in, InputQuality(in), out, parent, ring, 20, source);
  EXPECT_TRUE(same(one.input, two.input));
  EXPECT_TRUE(same(one.output, two.output));
  EXPECT_TRUE(same(one.output_ring, two.output_ring));
  EXPECT_EQ(one.new_min_angle_below_5, two.new_min_angle_below_5);
  EXPECT_EQ(one.triangles_above_max_aspect, two.triangles_above_max_aspect);
  EXPECT_GT(one.new_min_angle_below_5, 0);  // the lowered ones made new slivers
  EXPECT_TRUE(same(one.input, rve_quality({&in[0], &in[1]})));
  EXPECT_TRUE(same(one.output, rve_quality(out)));
  EXPECT_TRUE(same(one.output_ring, rve_quality(out, ring)));
  // An InputQuality of other tows, or none, is refused.
  EXPECT_THROW(repair_quality(in, InputQuality({in[0]}), out, parent, ring, 20, source), Error);
  EXPECT_THROW(repair_quality(in, InputQuality(), out, parent, ring, 20, source), Error);
}

// Output triangles whose corners have the bits of their parent's, in the same
// order, take the parent's figures (drivers/quality_report.cpp); the others
// are computed. Either way the figures are those of the output's own corners:
// here with the vertices renumbered, corners rotated, a corner moved by one
// ulp, and a parent index naming a triangle of another shape.
TEST(RepairQuality, KeptCornersGiveTheOutputsOwnFigures) {
  std::vector<double> h;
  for (int i = 0; i < 120; ++i) h.push_back(0.003 + 0.0075 * i);
  const std::vector<Tow> in = {triangles(h)};
  Tow out0;
  const auto nv = static_cast<int32_t>(in[0].vertices.size());
  for (int32_t v = nv - 1; v >= 0; --v) out0.vertices.push_back(in[0].vertices[v]);  // reversed numbering
  for (const Tri& t : in[0].triangles) out0.triangles.push_back({nv - 1 - t[0], nv - 1 - t[1], nv - 1 - t[2]});
  std::vector<int32_t> parent0(out0.triangles.size());
  for (size_t f = 0; f < parent0.size(); ++f) parent0[f] = static_cast<int32_t>(f);
  for (size_t f = 5; f < out0.triangles.size(); f += 9) {  // rotated corners
    Tri& t = out0.triangles[f];
    t = {t[1], t[2], t[0]};
  }
  Vec3& moved = out0.vertices[out0.triangles[9][2]];
  moved.y() = std::nextafter(moved.y(), 1.0);  // a sliver's corner, one ulp away
  parent0[0] = 100;                               // a sliver whose parent is a good triangle: new
  const std::vector<const Tow*> out = {&out0};
  const std::vector<const std::vector<int32_t>*> parent = {&parent0};
  const std::vector<std::vector<char>> ring = {std::vector<char>(out0.triangles.size(), 1)};
  const RepairQuality q = repair_quality(in, InputQuality(in), out, parent, ring, 20);
  EXPECT_TRUE(same(q.output, rve_quality(out)));
  EXPECT_TRUE(same(q.output_ring, rve_quality(out, ring)));
  EXPECT_TRUE(same(q.input, rve_quality({&in[0]})));
  EXPECT_EQ(q.new_min_angle_below_5, 1);
  // The input's slivers are the output's (same shapes): triangles 0 .. 11
  // have heights below tan(5 degrees) / 2 = 0.0437.
  EXPECT_EQ(q.output.min_angle_below[0], 6);
  EXPECT_EQ(q.input.min_angle_below[0], q.output.min_angle_below[0]);
}

}  // namespace
}  // namespace rve::cli
