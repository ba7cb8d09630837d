// core/quality.h: per-triangle metrics against closed forms, the summaries
// against sorting, and the exact union percentiles against a sorted copy.
#include "core/quality.h"

#include "core/error.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <random>
#include <span>
#include <vector>

namespace rve {
namespace {

TEST(Quality, TriangleMetricsMatchClosedForms) {
  const TriangleQuality eq = triangle_quality({0, 0, 0}, {1, 0, 0}, {0.5, std::sqrt(3.0) / 2, 0});
  EXPECT_NEAR(eq.aspect, 1.0, 1e-12);
  EXPECT_NEAR(eq.min_angle, 60.0, 1e-9);
  EXPECT_NEAR(eq.max_angle, 60.0, 1e-9);
  // Right isosceles, legs 1: R = sqrt(2)/2, r = (2 - sqrt(2))/2, aspect R / (2r).
  const TriangleQuality ri = triangle_quality({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_NEAR(ri.aspect, (std::sqrt(2.0) / 2) / (2 - std::sqrt(2.0)), 1e-12);
  EXPECT_NEAR(ri.min_angle, 45.0, 1e-9);
  EXPECT_NEAR(ri.max_angle, 90.0, 1e-9);
  EXPECT_NEAR(ri.area, 0.5, 1e-15);
  // Collinear: zero area, infinite aspect, angles 0 and 180.
  const TriangleQuality flat = triangle_quality({0, 0, 0}, {1, 0, 0}, {2, 0, 0});
  EXPECT_TRUE(std::isinf(flat.aspect));
  EXPECT_EQ(flat.area, 0.0);
}

// compute_angles and triangle_cots give compute's bits (the repair report
// takes an unchanged triangle's figures from its parent, and computes the
// others with triangle_cots); without areas, the area accessors refuse.
TEST(Quality, AnglesOnlyAndPerTriangleGiveComputesBits) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  Tow t;
  t.name = "random";
  for (int i = 0; i < 300; ++i) t.vertices.emplace_back(u(rng), u(rng), u(rng));
  t.vertices.emplace_back(0, 0, 0), t.vertices.emplace_back(1, 0, 0), t.vertices.emplace_back(2, 0, 0);
  for (int i = 0; i + 2 < 300; i += 3) t.triangles.push_back({i, i + 1, i + 2});
  t.triangles.push_back({300, 301, 302});  // collinear: aspect +inf
  t.triangles.push_back({300, 300, 301});  // repeated corner
  QualityMetrics full, angles;
  full.compute(t);
  angles.compute_angles(t);
  ASSERT_EQ(full.size(), angles.size());
  for (int32_t f = 0; f < full.size(); ++f) {
    const Tri& tri = t.triangles[f];
    const TriangleCots c = triangle_cots(t.vertices[tri[0]], t.vertices[tri[1]], t.vertices[tri[2]]);
    EXPECT_TRUE(c.finite);
    for (const auto& [x, y] : {std::pair{full.aspect(f), angles.aspect(f)}, std::pair{full.aspect(f), c.aspect},
                               std::pair{full.cot_min(f), angles.cot_min(f)}, std::pair{full.cot_min(f), c.cot_min},
                               std::pair{full.cot_max(f), angles.cot_max(f)}, std::pair{full.cot_max(f), c.cot_max}}) {
      EXPECT_EQ(std::bit_cast<uint64_t>(x), std::bit_cast<uint64_t>(y)) << f;
    }
  }
  EXPECT_EQ(full.extremes(), angles.extremes());
  EXPECT_THROW(angles.area(0), Error);
  EXPECT_THROW(angles.median_area(), Error);
  EXPECT_THROW(angles.summarize(), Error);
  EXPECT_NO_THROW(full.summarize());
  angles.compute(t);  // areas again
  EXPECT_EQ(angles.median_area(), full.median_area());
  // Non-finite input: compute throws, triangle_cots says so.
  EXPECT_FALSE(triangle_cots({0, 0, 0}, {std::numeric_limits<double>::infinity(), 0, 0}, {0, 1, 0}).finite);
  EXPECT_FALSE(triangle_cots({0, 0, 0}, {1e300, 0, 0}, {0, 1e300, 0}).finite);  // overflow
}

// quality_extremes gives compute_angles + extremes bit for bit, skipping by
// its bounds or not: on the TexGen tows (raw, and clipped with zero-area
// triangles), on random slivers at scales 1e-40 .. 1e40 (outside the bounds'
// range too) in either order, and on an empty tow; its errors are compute's.
TEST(Quality, ExtremesWithoutMetricsAreExtremesBits) {
  auto same = [](const Tow& t) {
    QualityMetrics m;
    m.compute_angles(t);
    const std::array<double, 2> a = m.extremes(), b = quality_extremes(t);
    return std::bit_cast<uint64_t>(a[0]) == std::bit_cast<uint64_t>(b[0]) &&
           std::bit_cast<uint64_t>(a[1]) == std::bit_cast<uint64_t>(b[1]);
  };
  int64_t checked = 0;
  for (const char* set : {"plain_weave_2x2", "plain_weave_2x2/clipped", "twill_2_2_4x4/clipped"}) {
    for (const Tow& t : test::read_texgen_stl(set)) {
      EXPECT_TRUE(same(t)) << set << " " << t.name;
      ++checked;
    }
  }
  EXPECT_GE(checked, 16);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const double scale : {1e-40, 1e-20, 1.0, 1e20, 1e40}) {
    Tow t;
    t.name = "slivers";
    for (int i = 0; i < 3000; ++i) {
      const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
      const double thin = std::ldexp(1.0, -static_cast<int>(rng() % 40));  // needles and caps
      t.vertices.push_back(scale * a);
      t.vertices.push_back(scale * b);
      t.vertices.push_back(scale * (0.5 * (a + b) + thin * Vec3(u(rng), u(rng), u(rng))));
      t.triangles.push_back({3 * i, 3 * i + 1, 3 * i + 2});
    }
    EXPECT_TRUE(same(t)) << scale;
    std::reverse(t.triangles.begin(), t.triangles.end());
    EXPECT_TRUE(same(t)) << scale << " reversed";
    t.triangles.push_back({0, 0, 1});  // zero area: aspect +inf, angle 0
    EXPECT_TRUE(same(t)) << scale << " with a zero-area triangle";
  }
  // A running maximum above 1e154 (a needle, aspect 5e155), then a larger
  // one (a cap, 3.1e176): the bound's right side must not overflow into a
  // skip (found by a helper's review).
  Tow huge;
  huge.name = "huge";
  huge.vertices = {{0, 0, 0}, {1e-146, 0, 0}, {5e-147, 1e10, 0}, {5e29, 0, 0}, {2.5e29, 1e-59, 0}};
  huge.triangles = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_TRUE(same(huge));
  EXPECT_GT(quality_extremes(huge)[1], 1e176);
  EXPECT_EQ(quality_extremes(Tow{}), (std::array<double, 2>{0.0, 0.0}));
  // The errors are compute's, word for word (tow and triangle named).
  auto error_of = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "none";
  };
  Tow bad;
  bad.name = "bad";
  bad.vertices = {{0, 0, 0}, {1, 0, 0}, {0, std::numeric_limits<double>::infinity(), 0}, {0, 0, 1}};
  for (const std::vector<Tri>& tris : {std::vector<Tri>{{0, 1, 3}, {0, 1, 2}}, std::vector<Tri>{{0, 1, 3}, {0, 1, 4}}}) {
    bad.triangles = tris;
    QualityMetrics m;
    const std::string reference = error_of([&] { m.compute_angles(bad); });
    EXPECT_NE(reference, "none");
    EXPECT_NE(reference.find("triangle 1"), std::string::npos) << reference;
    EXPECT_EQ(error_of([&] { quality_extremes(bad); }), reference);
  }
}

// The angles come from cotangents; the threshold helpers agree with them.
TEST(Quality, CotangentThresholdsAgreeWithTheAngles) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Tow t;
  for (int i = 0; i < 3000; ++i) {
    const int32_t b = static_cast<int32_t>(t.vertices.size());
    for (int k = 0; k < 3; ++k) t.vertices.push_back({u(rng), u(rng), 0.01 * u(rng)});
    t.triangles.push_back({b, b + 1, b + 2});
  }
  QualityMetrics m;
  m.compute(t);
  double lo = 180, hi = 0;
  for (int32_t f = 0; f < m.size(); ++f) {
    EXPECT_DOUBLE_EQ(angle_from_cot_deg(m.cot_min(f)), m.min_angle(f));
    EXPECT_DOUBLE_EQ(angle_from_cot_deg(m.cot_max(f)), m.max_angle(f));
    for (const double deg : {1.0, 5.0, 10.0, 30.0}) {
      const double a = m.min_angle(f);
      if (std::abs(a - deg) < 1e-9) continue;  // at the edge itself rounding may go either way
      EXPECT_EQ(a < deg, m.cot_min(f) > cot_of_deg(deg)) << a << " vs " << deg;
    }
    lo = std::min(lo, m.min_angle(f));
    hi = std::max(hi, m.aspect(f));
  }
  const std::array<double, 2> e = m.extremes();
  EXPECT_EQ(e[0], lo);
  EXPECT_EQ(e[1], hi);
  const QualitySummary s = m.summarize();
  EXPECT_EQ(e[0], s.min_angle.min);
  EXPECT_EQ(e[1], s.aspect.max);
  EXPECT_EQ(cot_of_deg(90), 0.0);
}

// Oracle: the ranks of a sorted concatenation.
TEST(Quality, UnionRanksMatchASortedConcatenation) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::vector<double>> parts(1 + trial % 5);
    for (auto& p : parts) {
      const int n = static_cast<int>(rng() % 20000);  // some parts empty or tiny
      for (int i = 0; i < n; ++i) {
        const double x = u(rng);
        // Repeats, a narrow band (one top-radix bucket), negatives and infinities.
        p.push_back(trial % 4 == 0 ? std::floor(x * 8) : trial % 4 == 1 ? 1 + x * 1e-9 : trial % 4 == 2 ? x - 0.5 : x);
      }
      if (trial == 7 && !p.empty()) p[0] = std::numeric_limits<double>::infinity();
    }
    std::vector<double> all;
    std::vector<std::span<const double>> views;
    for (const auto& p : parts) {
      all.insert(all.end(), p.begin(), p.end());
      views.emplace_back(p);
    }
    if (all.empty()) continue;
    std::sort(all.begin(), all.end());
    const auto n = static_cast<int64_t>(all.size());
    const std::vector<int64_t> ranks = {0, n / 2, n - 1, nearest_rank(n, 99, 100) - 1, nearest_rank(n, 999, 1000) - 1, n / 2};
    const std::vector<double> got = select_union_ranks(views, ranks);
    ASSERT_EQ(got.size(), ranks.size());
    for (size_t j = 0; j < ranks.size(); ++j) EXPECT_EQ(got[j], all[ranks[j]]) << "trial " << trial << " rank " << ranks[j];
  }
  const std::vector<double> one = {3.0};
  const std::vector<std::span<const double>> v = {std::span<const double>(one)};
  EXPECT_THROW(select_union_ranks(v, std::vector<int64_t>{1}), Error);
  EXPECT_THROW(select_union_ranks(v, std::vector<int64_t>{-1}), Error);
}

// The summaries' percentiles are ranks of the tow's values.
TEST(Quality, SummaryPercentilesAreRanksOfTheValues) {
  const Tow s = test::make_sphere(Vec3::Zero(), 1.0, 30, 47, "sphere");
  QualityMetrics m;
  m.compute(s);
  std::vector<double> aspects;
  for (int32_t f = 0; f < m.size(); ++f) aspects.push_back(m.aspect(f));
  const QualitySummary q = m.summarize();
  std::vector<double> sorted = aspects;
  std::sort(sorted.begin(), sorted.end());
  const auto n = static_cast<int64_t>(sorted.size());
  EXPECT_EQ(q.aspect.p50, sorted[nearest_rank(n, 1, 2) - 1]);
  EXPECT_EQ(q.aspect.p99, sorted[nearest_rank(n, 99, 100) - 1]);
  EXPECT_EQ(q.aspect.p999, sorted[nearest_rank(n, 999, 1000) - 1]);
  EXPECT_EQ(q.aspect.p99, percentile_nearest_rank(aspects, 99, 100));
  int64_t total = 0;
  for (const int64_t h : q.aspect.histogram) total += h;
  EXPECT_EQ(total, n);
}

}  // namespace
}  // namespace rve
