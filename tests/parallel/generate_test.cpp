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

}  // namespace
}  // namespace rve::parallel
