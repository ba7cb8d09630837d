// Validation of the real TexGen RVEs in tests/data/texgen (raw and clipped),
// checked against what tests/data/texgen/README.md documents and against CGAL
// (PMP on a Surface_mesh, exact rational zero-area test) on the same tows.
//
// Documented facts (README of the data):
//   raw:     each yarn_<i>.stl, welded by exact coordinate equality, is one
//            closed, consistently oriented, outward 2-manifold shell;
//   clipped: still closed, but a file can hold 2-3 disjoint shells, and some
//            fills contain zero-area triangles (three collinear points).
// Here because it needs the mesh reader (rve_io) and validation (rve_core).
#include "core/validate.h"

#include "cgal_validate.h"
#include "io/mesh_formats.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

namespace rve {
namespace {

namespace fs = std::filesystem;

struct TexGenSet {
  const char* folder;
  int tows;
  int64_t raw_triangles, clipped_triangles;  // totals from the data's README
  // Clipped set, measured once and cross-checked per tow with CGAL below:
  // tows of more than one shell, and zero-area triangles in all tows.
  int64_t clipped_multi_shell_tows, clipped_zero_area;
};

constexpr TexGenSet kSets[] = {
    {"plain_weave_2x2", 4, 11952, 13806, 4, 0},
    {"twill_2_2_4x4", 8, 27808, 28576, 0, 24},
    {"plain_weave_2x2_texgen_refined", 4, 11936, 12400, 0, 0},
};

std::vector<Tow> read_set(const std::string& dir, int tows) {
  std::vector<Tow> out;
  for (int i = 0; i < tows; ++i) {
    const fs::path p = test::data_path(dir + "/yarn_" + std::to_string(i) + ".stl");
    std::vector<Tow> t = io::read_mesh_file(p.string());
    EXPECT_EQ(t.size(), 1u) << p;
    out.push_back(std::move(t.at(0)));
  }
  return out;
}

class TexGenValidation : public ::testing::TestWithParam<TexGenSet> {};

// Every raw tow is one closed, manifold, outward shell with no defect, and
// CGAL agrees on closedness, components, orientation, area and volume.
TEST_P(TexGenValidation, RawTowsAreSingleClosedOutwardShells) {
  const TexGenSet s = GetParam();
  const std::vector<Tow> tows = read_set(std::string("texgen/") + s.folder, s.tows);
  int64_t triangles = 0;
  for (const Tow& t : tows) {
    SCOPED_TRACE(t.name);
    const TowValidation v = validate_tow(t);
    triangles += v.triangles;
    EXPECT_TRUE(v.usable);
    EXPECT_TRUE(v.closed);
    EXPECT_TRUE(v.manifold);
    EXPECT_TRUE(v.consistently_oriented);
    EXPECT_TRUE(v.outward);
    EXPECT_EQ(v.shells, 1);
    EXPECT_EQ(v.boundary_edges, 0);
    EXPECT_EQ(v.duplicate_triangles, 0);
    EXPECT_EQ(v.zero_area_triangles, test::cgal_count_zero_area_exact(t));
    EXPECT_EQ(v.unreferenced_vertices, 0);

    const test::CgalSurfaceFacts c = test::cgal_surface_facts(t);
    ASSERT_TRUE(c.error.empty()) << c.error;
    EXPECT_TRUE(c.closed);
    EXPECT_EQ(c.components, 1);
    ASSERT_EQ(c.component_volumes.size(), 1u);
    EXPECT_TRUE(c.component_outward[0]);
    EXPECT_NEAR(v.volume, c.component_volumes[0], 1e-12 * std::abs(c.component_volumes[0]));
    EXPECT_NEAR(v.area, c.area, 1e-12 * c.area);
  }
  EXPECT_EQ(triangles, s.raw_triangles);
}

// Clipped tows stay closed and outward; in the plain weave every tow falls
// into 2-3 shells, and the twill's fills hold 24 zero-area triangles. Shell, zero-area and volume figures agree with
// CGAL (components through edges; exact rational collinearity).
TEST_P(TexGenValidation, ClippedTowsAreClosedMultiShellWithZeroAreaFills) {
  const TexGenSet s = GetParam();
  const std::vector<Tow> tows = read_set(std::string("texgen/") + s.folder + "/clipped", s.tows);
  int64_t triangles = 0, multi_shell_tows = 0, zero_area = 0;
  for (const Tow& t : tows) {
    SCOPED_TRACE(t.name);
    const TowValidation v = validate_tow(t);
    triangles += v.triangles;
    EXPECT_TRUE(v.usable) << (v.reasons.empty() ? "" : v.reasons[0]);
    EXPECT_TRUE(v.closed);
    EXPECT_TRUE(v.consistently_oriented);
    EXPECT_TRUE(v.outward);
    EXPECT_GE(v.shells, 1);
    EXPECT_LE(v.shells, 3);
    multi_shell_tows += v.shells > 1;
    EXPECT_EQ(v.zero_area_triangles, test::cgal_count_zero_area_exact(t));
    zero_area += v.zero_area_triangles;

    const test::CgalSurfaceFacts c = test::cgal_surface_facts(t);
    ASSERT_TRUE(c.error.empty()) << c.error;
    EXPECT_TRUE(c.closed);
    // Our shells join triangles through shared vertices, CGAL's components
    // through edges: equal on manifold tows.
    if (v.manifold) EXPECT_EQ(c.components, v.shells);
    double cgal_volume = 0;
    for (double vol : c.component_volumes) cgal_volume += vol;
    EXPECT_NEAR(v.volume, cgal_volume, 1e-12 * std::abs(cgal_volume));
  }
  EXPECT_EQ(triangles, s.clipped_triangles);
  EXPECT_EQ(multi_shell_tows, s.clipped_multi_shell_tows);
  EXPECT_EQ(zero_area, s.clipped_zero_area);
  std::cout << s.folder << " clipped: " << multi_shell_tows << " multi-shell tows, " << zero_area
            << " zero-area triangles\n";
}

INSTANTIATE_TEST_SUITE_P(Sets, TexGenValidation, ::testing::ValuesIn(kSets),
                         [](const auto& info) { return std::string(info.param.folder); });

// The zero-area fills exist somewhere in the clipped data (the README's
// hard case), and validation finds each one the exact CGAL test finds.
TEST(TexGenValidationAll, ClippedDataHoldsZeroAreaTriangles) {
  int64_t total = 0;
  for (const TexGenSet& s : kSets) {
    for (const Tow& t : read_set(std::string("texgen/") + s.folder + "/clipped", s.tows)) {
      total += validate_tow(t).zero_area_triangles;
    }
  }
  EXPECT_GT(total, 0);
}

}  // namespace
}  // namespace rve
