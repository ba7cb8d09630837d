// Parallel RVE generation: the same bytes at 1 and 2 threads, the RVE's
// metadata, and no tow of any weave (nor of the default RVE) intersects
// itself (parallel::find_self_intersections).
#include "parallel/generate.h"

#include "core/error.h"
#include "mesh_checks.h"
#include "parallel/detect.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>
#include <string>

namespace rve::parallel {
namespace {

Rve generate_at(const WeaveParams& p, int threads) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  return generate_rve(p);
}

WeaveParams small(WeaveKind kind) {
  WeaveParams p = preset_params(kind);
  p.points_per_section = 12;
  p.sections_per_spacing = 6;
  p.jitter = 0.01;
  return p;
}

TEST(GenerateRve, SameBytesAtOneAndTwoThreads) {
  for (WeaveKind kind : {WeaveKind::kPlain, WeaveKind::kSatin, WeaveKind::kOrthogonal, WeaveKind::kAngleInterlock}) {
    const WeaveParams p = small(kind);
    const Rve a = generate_at(p, 1), b = generate_at(p, 2);
    ASSERT_EQ(a.tows.size(), b.tows.size());
    ASSERT_EQ(int64_t(a.tows.size()), tow_count(p));
    for (size_t i = 0; i < a.tows.size(); ++i) {
      EXPECT_EQ(a.tows[i].name, b.tows[i].name);
      EXPECT_TRUE(test::vertices_bitwise_equal(a.tows[i], b.tows[i]));
      EXPECT_EQ(a.tows[i].triangles, b.tows[i].triangles);
    }
    EXPECT_EQ(int64_t(a.num_triangles()), triangle_count(p));
  }
}

TEST(GenerateRve, DomainPeriodicityUnitsAndProvenance) {
  const WeaveParams p = small(WeaveKind::kOrthogonal);
  const Rve r = generate_rve(p);
  const Box3 d = weave_domain(p);
  EXPECT_EQ(r.domain.min, d.min);
  EXPECT_EQ(r.domain.max, d.max);
  EXPECT_EQ(r.periodic, (std::array<bool, 3>{true, true, false}));
  EXPECT_EQ(r.units, "mm");
  EXPECT_EQ(r.provenance.parameters, format_params(p));
  EXPECT_EQ(format_params(parse_params(r.provenance.parameters)), format_params(p));
  for (const Tow& t : r.tows) EXPECT_TRUE(test::is_closed_manifold_outward(t));
}

TEST(GenerateRve, InvalidParametersThrow) {
  WeaveParams p = small(WeaveKind::kOrthogonal);
  p.binder_radius = 0.9;  // bends wider than half the spacing: every binder fails
  EXPECT_THROW(generate_rve(p), Error);
  p = small(WeaveKind::kPlain);
  p.weft_count = 5;
  EXPECT_THROW(generate_rve(p), Error);
}

TEST(GenerateRve, NoTowIntersectsItself) {
  for (WeaveKind kind :
       {WeaveKind::kPlain, WeaveKind::kTwill, WeaveKind::kSatin, WeaveKind::kOrthogonal, WeaveKind::kAngleInterlock}) {
    for (SectionKind s : {SectionKind::kEllipse, SectionKind::kLenticular, SectionKind::kPowerEllipse}) {
      WeaveParams p = small(kind);
      p.section = s;
      const Rve r = generate_rve(p);
      const auto self = find_self_intersections(r.tows);
      EXPECT_TRUE(self.empty()) << weave_name(kind) << " " << section_name(s) << ": tow "
                                << (self.empty() ? std::string() : r.tows[self[0].tow].name);
    }
  }
}

TEST(GenerateRve, DefaultRveIsAboutOneMillionCleanTriangles) {
  const Rve r = generate_rve(default_rve_params());
  EXPECT_GT(r.num_triangles(), 900'000u);
  EXPECT_LT(r.num_triangles(), 1'300'000u);
  EXPECT_TRUE(find_self_intersections(r.tows).empty());
  for (const Tow& t : r.tows) EXPECT_TRUE(test::is_closed_manifold_outward(t));
}

// Periodic copies: 9 x the cell's tows, each copy the base shifted by exactly
// one period (bit for bit: base + shift), named <tow>@i,j; with tows running
// past the cell faces, tows cross their neighbours' copies across the faces,
// and detection finds those pairs.
TEST(GenerateRve, PeriodicCopiesAreExactShiftsThatCrossTheCellFaces) {
  WeaveParams p = small(WeaveKind::kPlain);
  p.warp_count = p.weft_count = 4;
  p.end_extension = 0.37;  // warps and wefts reach into the neighbours (not symmetric: 0.5 puts
                          // cap vertices exactly on edges of the crossing tows)
  const Rve cell = generate_rve(p);
  p.periodic_copies = 1;
  const Rve block = generate_rve(p);
  const size_t n = cell.tows.size();
  ASSERT_EQ(block.tows.size(), 9 * n);
  const Vec3 period = cell.domain.max - cell.domain.min;
  const int shifts[8][2] = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  for (size_t k = 0; k < 8 * n; ++k) {
    const Tow& base = cell.tows[k % n];
    const Tow& copy = block.tows[n + k];
    const int si = shifts[k / n][0], sj = shifts[k / n][1];
    EXPECT_EQ(copy.name, base.name + "@" + std::to_string(si) + "," + std::to_string(sj));
    ASSERT_EQ(copy.triangles, base.triangles);
    for (size_t v = 0; v < base.vertices.size(); ++v) {
      ASSERT_EQ(copy.vertices[v], base.vertices[v] + Vec3(si * period.x(), sj * period.y(), 0.0));
    }
  }
  EXPECT_EQ(block.domain.min, cell.domain.min);
  EXPECT_EQ(block.domain.max, cell.domain.max);

  // Pairs (cell tow, copy of another tow) that cross: a warp of the cell
  // meets the extended ends of the wefts of the cells beside it, and vice
  // versa. (A tow and its own shifted copy overlap along their extensions:
  // coincident surfaces, reported as contact with open curves, each with its
  // reason.)
  const DetectResult det = detect(block.tows);
  int64_t across = 0;
  for (const PairCurves& pc : det.pairs) {
    const bool other_tow = size_t(pc.tow_a) % n != size_t(pc.tow_b) % n;
    if (pc.status == PairStatus::kIntersecting && pc.tow_a < int32_t(n) && pc.tow_b >= int32_t(n) && other_tow) {
      ++across;
      EXPECT_EQ(pc.closed_curves(), int64_t(pc.curves.size()))
          << pc.tow_a << " " << pc.tow_b << ": " << (pc.curves.empty() ? "" : pc.curves[0].open_reason);
    }
    for (const Curve& c : pc.curves) EXPECT_TRUE(c.closed || !c.open_reason.empty());
  }
  EXPECT_GT(across, 0);
}

}  // namespace
}  // namespace rve::parallel
