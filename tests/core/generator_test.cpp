// Textile generator: every tow of every weave is a closed, manifold, outward
// shell of the announced size; with overlap > 0 exactly the tows that cross
// in the weave intersect (CGAL PMP::do_intersect), with overlap < 0 none do;
// parameters round-trip through key=value pairs; invalid ones are refused.
#include "core/generator.h"

#include "cgal_do_intersect.h"
#include "core/error.h"
#include "core/validate.h"
#include "mesh_checks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace rve {
namespace {

using Pairs = std::set<std::pair<int32_t, int32_t>>;

// Coarse weaves of each kind: one or two repeats, ~200-700 triangles a tow.
WeaveParams coarse(WeaveKind kind) {
  WeaveParams p;
  p.weave = kind;
  p.points_per_section = 8;
  p.sections_per_spacing = 4;
  p.layers = 2;
  switch (kind) {
    case WeaveKind::kPlain:
      p.warp_count = p.weft_count = 4;
      break;
    case WeaveKind::kTwill:
      p.twill_over = 2, p.twill_under = 1, p.warp_count = p.weft_count = 3;
      break;
    case WeaveKind::kSatin:
      p.satin_harness = 5, p.warp_count = p.weft_count = 5;
      break;
    case WeaveKind::kOrthogonal:
    case WeaveKind::kAngleInterlock:
      p.warp_count = p.weft_count = 4;
      break;
  }
  return p;
}

const WeaveKind kAllKinds[] = {WeaveKind::kPlain, WeaveKind::kTwill, WeaveKind::kSatin, WeaveKind::kOrthogonal,
                               WeaveKind::kAngleInterlock};

std::vector<Tow> all_tows(const WeaveParams& p) {
  std::vector<Tow> tows;
  for (int64_t i = 0; i < tow_count(p); ++i) tows.push_back(generate_tow(p, i));
  return tows;
}

// The tow pairs that cross somewhere in the weave (index pairs, sorted).
Pairs crossing_pairs(const WeaveParams& p) {
  Pairs out;
  const int32_t nw = p.warp_count, nf = p.weft_count, L = p.layers;
  auto add = [&](int32_t a, int32_t b) { out.emplace(std::min(a, b), std::max(a, b)); };
  if (p.weave == WeaveKind::kOrthogonal || p.weave == WeaveKind::kAngleInterlock) {
    const bool orth = p.weave == WeaveKind::kOrthogonal;
    const int32_t warps = nw * L, weft_layers = orth ? L + 1 : L + 2;
    auto weft = [&](int32_t k, int32_t j) { return warps + k * nf + j; };
    for (int32_t l = 0; l < L; ++l) {
      for (int32_t i = 0; i < nw; ++i) {
        for (int32_t j = 0; j < nf; ++j) {
          const int32_t warp = l * nw + i;
          const int32_t gap = orth ? l : l + (i + j) % 2;  // between weft layers gap, gap + 1
          add(warp, weft(gap, j));
          add(warp, weft(gap + 1, j));
        }
      }
    }
    if (orth) {
      const int32_t binder0 = warps + weft_layers * nf;
      for (int32_t i = 0; i < nw; ++i) {
        for (int32_t j = 0; j < nf; ++j) add(binder0 + i, weft((i + j) % 2 == 0 ? L : 0, j));
      }
    }
  } else {
    for (int32_t i = 0; i < nw; ++i) {
      for (int32_t j = 0; j < nf; ++j) add(i, nw + j);
    }
  }
  return out;
}

std::string describe(const Pairs& s, const std::vector<Tow>& tows) {
  std::string out;
  for (auto [a, b] : s) out += " (" + tows[a].name + ", " + tows[b].name + ")";
  return out;
}

TEST(Generator, TowCountsAndNames) {
  EXPECT_EQ(tow_count(coarse(WeaveKind::kPlain)), 8);
  EXPECT_EQ(tow_count(coarse(WeaveKind::kTwill)), 6);
  EXPECT_EQ(tow_count(coarse(WeaveKind::kSatin)), 10);
  EXPECT_EQ(tow_count(coarse(WeaveKind::kOrthogonal)), 4 * 2 + 4 * 3 + 4);
  EXPECT_EQ(tow_count(coarse(WeaveKind::kAngleInterlock)), 4 * 2 + 4 * 4);
  const WeaveParams p = coarse(WeaveKind::kOrthogonal);
  EXPECT_EQ(generate_tow(p, 0).name, "warp_0");
  EXPECT_EQ(generate_tow(p, 7).name, "warp_7");
  EXPECT_EQ(generate_tow(p, 8).name, "weft_0");
  EXPECT_EQ(generate_tow(p, 19).name, "weft_11");
  EXPECT_EQ(generate_tow(p, 20).name, "binder_0");
  EXPECT_EQ(generate_tow(p, 23).name, "binder_3");
  EXPECT_THROW(generate_tow(p, 24), Error);
  EXPECT_THROW(generate_tow(p, -1), Error);
}

TEST(Generator, EveryTowClosedManifoldOutwardOfAnnouncedSize) {
  for (WeaveKind kind : kAllKinds) {
    for (SectionKind section : {SectionKind::kEllipse, SectionKind::kLenticular, SectionKind::kPowerEllipse}) {
      WeaveParams p = coarse(kind);
      p.section = section;
      p.jitter = 0.01;
      SCOPED_TRACE(weave_name(kind) + " " + section_name(section));
      int64_t total = 0;
      for (int64_t i = 0; i < tow_count(p); ++i) {
        const Tow t = generate_tow(p, i);
        EXPECT_TRUE(test::is_closed_manifold_outward(t));
        const TowValidation v = validate_tow(t);
        EXPECT_EQ(v.shells, 1) << t.name;
        EXPECT_EQ(v.zero_area_triangles, 0) << t.name;
        EXPECT_EQ(v.unreferenced_vertices, 0) << t.name;
        EXPECT_EQ(int64_t(t.num_triangles()), tow_triangle_count(p, i)) << t.name;
        // S sections of P points plus two cap centres; 2 (S - 1) P + 2 P triangles.
        const int64_t np = p.points_per_section, s = (int64_t(t.num_vertices()) - 2) / np;
        EXPECT_EQ(int64_t(t.num_vertices()), s * np + 2) << t.name;
        EXPECT_EQ(int64_t(t.num_triangles()), 2 * (s - 1) * np + 2 * np) << t.name;
        total += int64_t(t.num_triangles());
      }
      EXPECT_EQ(total, triangle_count(p));
    }
  }
}

TEST(Generator, StraightStufferVolumeIsPolygonAreaTimesLength) {
  // Orthogonal stuffers without jitter are straight prisms: volume exact up to rounding.
  WeaveParams p = coarse(WeaveKind::kOrthogonal);
  const Tow t = generate_tow(p, 0);
  const double np = p.points_per_section, length = p.weft_count * p.spacing;
  const double area = np / 2 * std::sin(2 * std::numbers::pi / np) * (p.width / 2) * (p.thickness / 2);
  EXPECT_NEAR(validate_tow(t).volume, area * length, 1e-12);
}

TEST(Generator, OverlapPositiveCrossesExactlyTheWovenPairs) {
  for (WeaveKind kind : kAllKinds) {
    WeaveParams p = coarse(kind);
    p.width = 0.6;  // flanks clear, so only the crossovers meet
    p.overlap = 0.1;
    SCOPED_TRACE(weave_name(kind));
    const std::vector<Tow> tows = all_tows(p);
    const auto found = test::cgal_intersecting_pairs(tows);
    const Pairs got(found.begin(), found.end()), want = crossing_pairs(p);
    Pairs missing, extra;
    for (const auto& q : want) {
      if (!got.count(q)) missing.insert(q);
    }
    for (const auto& q : got) {
      if (!want.count(q)) extra.insert(q);
    }
    EXPECT_TRUE(missing.empty()) << "woven pairs that do not cross:" << describe(missing, tows);
    EXPECT_TRUE(extra.empty()) << "pairs that cross but should not:" << describe(extra, tows);
  }
}

TEST(Generator, WideTowsWithOverlapStillCrossAtEveryCrossover) {
  // The default proportions (width 0.8 of the spacing) and the default RVE's overlap.
  for (WeaveKind kind : kAllKinds) {
    WeaveParams p = coarse(kind);
    SCOPED_TRACE(weave_name(kind));
    const std::vector<Tow> tows = all_tows(p);
    for (const auto& [a, b] : crossing_pairs(p)) {
      EXPECT_TRUE(test::cgal_do_intersect(tows[a], tows[b])) << tows[a].name << " " << tows[b].name;
    }
  }
}

TEST(Generator, OverlapNegativeLeavesEveryPairApart) {
  for (WeaveKind kind : kAllKinds) {
    WeaveParams p = coarse(kind);
    p.width = 0.6;
    p.overlap = -0.1;
    p.jitter = 0.005;
    // The interlock's double-height step must stay off the crossing weft's flank.
    if (kind == WeaveKind::kAngleInterlock) p.transition = 0.7;
    SCOPED_TRACE(weave_name(kind));
    const std::vector<Tow> tows = all_tows(p);
    const auto found = test::cgal_intersecting_pairs(tows);
    const Pairs got(found.begin(), found.end());
    EXPECT_TRUE(got.empty()) << "pairs that meet:" << describe(got, tows);
  }
}

TEST(Generator, TowsLieInTheDomainsThicknessAndTileInXAndY) {
  for (WeaveKind kind : kAllKinds) {
    WeaveParams p = coarse(kind);
    p.jitter = 0.01;
    SCOPED_TRACE(weave_name(kind));
    const Box3 dom = weave_domain(p);
    EXPECT_DOUBLE_EQ(dom.min.x(), 0);
    EXPECT_DOUBLE_EQ(dom.max.x(), p.weft_count * p.spacing);
    EXPECT_DOUBLE_EQ(dom.max.y(), p.warp_count * p.spacing);
    for (int64_t i = 0; i < tow_count(p); ++i) {
      const Tow t = generate_tow(p, i);
      const Box3 b = t.bounds();
      EXPECT_GE(b.min.z(), dom.min.z() - 1e-12) << t.name;
      EXPECT_LE(b.max.z(), dom.max.z() + 1e-12) << t.name;
      // Periodic extent: the last section is the first moved by one period.
      const int64_t np = p.points_per_section, s = (int64_t(t.num_vertices()) - 2) / np;
      const bool weft = t.name.rfind("weft_", 0) == 0;
      const Vec3 period = weft ? Vec3(0, dom.max.y(), 0) : Vec3(dom.max.x(), 0, 0);
      for (int64_t k = 0; k < np; ++k) {
        EXPECT_LT((t.vertices[(s - 1) * np + k] - t.vertices[k] - period).norm(), 1e-12) << t.name << " " << k;
      }
    }
  }
}

TEST(Generator, EndExtensionRunsWarpsAndWeftsPastTheDomain) {
  WeaveParams p = coarse(WeaveKind::kTwill);
  p.end_extension = 0.3;
  const Box3 dom = weave_domain(p);
  const Tow warp = generate_tow(p, 0), weft = generate_tow(p, p.warp_count);
  EXPECT_TRUE(test::is_closed_manifold_outward(warp));
  EXPECT_TRUE(test::is_closed_manifold_outward(weft));
  // Centre line from -0.3 to L + 0.3; the sections tilt with the crimp by a few hundredths.
  EXPECT_NEAR(warp.bounds().min.x(), -0.3, 0.05);
  EXPECT_NEAR(warp.bounds().max.x(), dom.max.x() + 0.3, 0.05);
  EXPECT_NEAR(weft.bounds().min.y(), -0.3, 0.05);
  EXPECT_NEAR(weft.bounds().max.y(), dom.max.y() + 0.3, 0.05);
  EXPECT_DOUBLE_EQ(warp.vertices[warp.num_vertices() - 2].x(), -0.3);  // start cap centre
}

TEST(Generator, JitterIsSeededAndDeterministic) {
  WeaveParams p = coarse(WeaveKind::kPlain);
  p.jitter = 0.02;
  const Tow a = generate_tow(p, 1), b = generate_tow(p, 1);
  EXPECT_TRUE(test::vertices_bitwise_equal(a, b));
  EXPECT_EQ(a.triangles, b.triangles);
  p.seed = 7;
  EXPECT_FALSE(test::vertices_bitwise_equal(a, generate_tow(p, 1)));
  p.jitter = 0;
  const Tow flat = generate_tow(p, 1);
  double max_dz = 0;
  for (size_t v = 0; v < a.num_vertices(); ++v)
    max_dz = std::max(max_dz, std::abs(a.vertices[v].z() - flat.vertices[v].z()));
  EXPECT_GT(max_dz, 0.002);
  EXPECT_LE(max_dz, 0.02 + 1e-12);
}

TEST(Generator, ParamsRoundTripThroughKeyValuePairs) {
  WeaveParams p = default_rve_params();
  p.weave = WeaveKind::kSatin;
  p.satin_harness = 8;
  p.satin_step = 3;
  p.width = 0.1 + 0.2;  // not a short decimal
  p.seed = 0xfedcba9876543210ULL;
  p.section = SectionKind::kPowerEllipse;
  const auto kv = format_params(p);
  const WeaveParams q = parse_params(kv);
  EXPECT_EQ(format_params(q), kv);
  EXPECT_EQ(q.width, p.width);
  EXPECT_EQ(q.seed, p.seed);
  EXPECT_EQ(q.weave, WeaveKind::kSatin);
  EXPECT_EQ(kv.front().first, "weave");
  EXPECT_THROW(parse_params({{"colour", "red"}}), Error);
  EXPECT_THROW(parse_params({{"spacing", "1.0x"}}), Error);
  EXPECT_THROW(parse_params({{"weave", "knit"}}), Error);
}

TEST(Generator, InvalidParametersAreRefused) {
  WeaveParams p = coarse(WeaveKind::kPlain);
  p.warp_count = 3;  // plain repeats every 2
  EXPECT_THROW(tow_count(p), Error);
  p = coarse(WeaveKind::kSatin);
  p.satin_step = 5;
  EXPECT_THROW(check_params(p), Error);
  p = coarse(WeaveKind::kPlain);
  p.thickness = -1;
  EXPECT_THROW(check_params(p), Error);
  p = coarse(WeaveKind::kPlain);
  p.points_per_section = 4;
  EXPECT_THROW(check_params(p), Error);
  // A crimp too tight for the tow: the error names the tow.
  p = coarse(WeaveKind::kAngleInterlock);
  p.thickness = 0.6;
  p.transition = 0.3;
  try {
    generate_tow(p, 0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().tow, "warp_0");
  }
  // Binder bends that do not fit the spacing.
  p = coarse(WeaveKind::kOrthogonal);
  p.binder_radius = 0.7;
  EXPECT_THROW(generate_tow(p, tow_count(p) - 1), Error);
}

TEST(Generator, TriangleTargetsAreMet) {
  for (WeaveKind kind : kAllKinds) {
    for (int64_t target : {int64_t(200'000), int64_t(5'000'000)}) {
      const WeaveParams p = params_for_triangles(kind, target);
      const double ratio = double(triangle_count(p)) / double(target);
      EXPECT_GT(ratio, 0.95) << weave_name(kind) << " " << target;
      EXPECT_LT(ratio, 1.05) << weave_name(kind) << " " << target;
      EXPECT_LE(tow_count(p), 1000);
    }
  }
  const WeaveParams d = default_rve_params();
  EXPECT_EQ(d.weave, WeaveKind::kOrthogonal);
  EXPECT_GT(triangle_count(d), 900'000);
  EXPECT_LT(triangle_count(d), 1'300'000);
}

}  // namespace
}  // namespace rve
