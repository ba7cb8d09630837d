#include "core/validate.h"

#include "core/improve.h"
#include "core/mesh_fix.h"

#include "cgal_validate.h"
#include "defect_meshes.h"
#include "mesh_checks.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <limits>
#include <random>
#include <string>

namespace rve {
namespace {

bool has_reason(const TowValidation& v, const std::string& text) {
  for (const std::string& r : v.reasons) {
    if (r.find(text) != std::string::npos) return true;
  }
  return false;
}

TEST(Validate, CubeIsClosedManifoldOutward) {
  const Tow cube = test::make_cube(Vec3(10, 20, 30), 1.0);
  const TowValidation v = validate_tow(cube);
  EXPECT_TRUE(v.usable);
  EXPECT_TRUE(v.reasons.empty());
  EXPECT_TRUE(v.topology_checked);
  EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward);
  EXPECT_EQ(v.vertices, 8);
  EXPECT_EQ(v.triangles, 12);
  EXPECT_EQ(v.edges, 18);
  EXPECT_EQ(v.boundary_edges, 0);
  EXPECT_EQ(v.nonmanifold_edges, 0);
  EXPECT_EQ(v.nonmanifold_vertices, 0);
  EXPECT_EQ(v.inconsistent_edges, 0);
  EXPECT_EQ(v.shells, 1);
  EXPECT_EQ(v.inward_shells, 0);
  EXPECT_EQ(v.zero_area_triangles, 0);
  EXPECT_EQ(v.duplicate_triangles, 0);
  EXPECT_EQ(v.unreferenced_vertices, 0);
  EXPECT_DOUBLE_EQ(v.volume, 1.0);
  EXPECT_DOUBLE_EQ(v.area, 6.0);
  ASSERT_EQ(v.shell_stats.size(), 1u);
  EXPECT_EQ(v.shell_stats[0].triangles, 12);
  EXPECT_EQ(v.shell_stats[0].first_triangle, 0);
  EXPECT_DOUBLE_EQ(v.shell_stats[0].signed_volume, 1.0);
  EXPECT_EQ(v.bounds.min, Vec3(10, 20, 30));
  EXPECT_EQ(v.bounds.max, Vec3(11, 21, 31));
}

// A closed, manifold, outward surface that encloses no volume: a box
// squashed onto a sheet, onto a line, onto a point. Such a tow passed (a
// geometry fuzz, 2026-12-24: every vertex of a yarn on one line, volume
// 1.4e-18 of noise) and its self-check met every pair of its triangles.
// A box 1e-6 thin (of 1: volume 1e-6 x area x diagonal) is no such shell.
TEST(Validate, FlatShellsAreRefused) {
  auto squashed = [](const Vec3& scale) {
    Tow t = test::make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), "squashed");
    for (Vec3& v : t.vertices) v = Vec3(v.x() * scale.x(), v.y() * scale.y(), v.z() * scale.z()) + Vec3(0.3, 0.7, 0.1);
    return t;
  };
  for (const Vec3& scale : {Vec3(1, 1, 0), Vec3(2, 0, 0), Vec3(0, 0, 0)}) {
    const TowValidation v = validate_tow(squashed(scale));
    EXPECT_EQ(v.flat_shells, 1) << scale.transpose();
    EXPECT_FALSE(v.usable) << scale.transpose();
    EXPECT_TRUE(has_reason(v, "1 flat shell (enclosing no volume")) << scale.transpose();
  }
  // Nearly a line, as rounding leaves one: still flat.
  Tow line = squashed(Vec3(2, 0, 0));
  for (size_t k = 0; k < line.vertices.size(); ++k) line.vertices[k].y() += 1e-16 * static_cast<double>(k);
  EXPECT_EQ(validate_tow(line).flat_shells, 1);
  const TowValidation thin = validate_tow(squashed(Vec3(1, 1, 1e-6)));
  EXPECT_EQ(thin.flat_shells, 0);
  EXPECT_TRUE(thin.usable);
  // Each shell on its own scale: a stray vertex far away, or a second shell
  // a million times smaller, makes no shell flat.
  Tow stray = squashed(Vec3(1, 1, 1));
  stray.vertices.push_back(Vec3(1e5, 0, 0));
  EXPECT_EQ(validate_tow(stray).flat_shells, 0);
  EXPECT_TRUE(validate_tow(stray).usable);
  Tow two = squashed(Vec3(1, 1, 1));
  const Tow tiny = test::make_cube(Vec3(5, 5, 5), 1e-6, "tiny");
  const auto off = static_cast<int32_t>(two.vertices.size());
  two.vertices.insert(two.vertices.end(), tiny.vertices.begin(), tiny.vertices.end());
  for (Tri f : tiny.triangles) two.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  const TowValidation tv = validate_tow(two);
  EXPECT_EQ(tv.shells, 2);
  EXPECT_EQ(tv.flat_shells, 0);
  EXPECT_TRUE(tv.usable);
  // The limit can be lifted like the others.
  const TowValidation lifted = validate_tow(squashed(Vec3(1, 1, 0)), {.max_inward_shells = 1, .max_flat_shells = 1});
  EXPECT_EQ(lifted.flat_shells, 1);
  EXPECT_TRUE(lifted.usable) << (lifted.reasons.empty() ? "" : lifted.reasons[0]);
}

// A copy of a tow (one file exported twice, or under two names) has the
// same surface whatever its vertex numbering,
// unused vertices, triangle order and the corner each triangle starts at;
// one vertex moved by an ulp, one triangle turned over, or one triangle
// fewer is not the same surface.
TEST(Validate, CopiedTowsHaveTheSameSurfaceInAnyNumbering) {
  const Tow a = test::read_texgen_stl("plain_weave_2x2").at(1);
  std::mt19937 rng(7);
  Tow b;
  // Vertices shuffled, with unused ones among them; triangles shuffled, each
  // starting at another corner.
  std::vector<int32_t> to(a.vertices.size());
  for (size_t v = 0; v < to.size(); ++v) to[v] = static_cast<int32_t>(v);
  std::shuffle(to.begin(), to.end(), rng);
  b.vertices.assign(a.vertices.size() + 5, Vec3(9, 9, 9));
  for (size_t v = 0; v < to.size(); ++v) b.vertices[to[v] + 5] = a.vertices[v];
  for (const Tri& t : a.triangles) {
    const int r = static_cast<int>(rng() % 3);
    b.triangles.push_back({to[t[r]] + 5, to[t[(r + 1) % 3]] + 5, to[t[(r + 2) % 3]] + 5});
  }
  std::shuffle(b.triangles.begin(), b.triangles.end(), rng);
  EXPECT_TRUE(same_surface(a, b));
  EXPECT_TRUE(same_surface(b, a));
  // -0 is 0.
  Tow z = a;
  z.vertices.push_back(Vec3(-0.0, 0, 0));
  z.triangles.push_back({0, 1, static_cast<int32_t>(z.vertices.size() - 1)});
  Tow zp = a;
  zp.vertices.push_back(Vec3(0.0, 0, 0));
  zp.triangles.push_back({0, 1, static_cast<int32_t>(zp.vertices.size() - 1)});
  EXPECT_TRUE(same_surface(z, zp));
  // A zero-area triangle with two corners at the same coordinates (two
  // vertices there), started at another corner: the same triangle.
  Tow rep = a;
  rep.vertices.push_back(a.vertices[0]);
  const auto twin = static_cast<int32_t>(rep.vertices.size() - 1);
  Tow rep2 = rep;
  rep.triangles.push_back({0, twin, 5});
  rep2.triangles.push_back({twin, 5, 0});
  EXPECT_TRUE(same_surface(rep, rep2));
  // Not copies.
  Tow moved = a;
  moved.vertices[17][0] = std::nextafter(moved.vertices[17][0], 1e300);
  EXPECT_FALSE(same_surface(moved, a));
  Tow flipped = a;
  std::swap(flipped.triangles[3][1], flipped.triangles[3][2]);
  EXPECT_FALSE(same_surface(flipped, a));
  Tow fewer = a;
  fewer.triangles.pop_back();
  EXPECT_FALSE(same_surface(fewer, a));
  // Another tow of the set.
  EXPECT_FALSE(same_surface(test::read_texgen_stl("plain_weave_2x2").at(0), a));
}

TEST(Validate, VolumeFarFromOriginKeepsItsDigits) {
  // Relative to the box centre, a cube at 1e7 has the same volume bits.
  const TowValidation v = validate_tow(test::make_cube(Vec3::Constant(1e7), 0.5));
  EXPECT_EQ(v.volume, 0.125);
  EXPECT_EQ(v.area, 1.5);
}

TEST(Validate, SphereMatchesCgal) {
  const Tow s = test::make_sphere(Vec3(1, 2, 3), 2.0, 24, 48);
  const TowValidation v = validate_tow(s);
  EXPECT_TRUE(test::is_closed_manifold_outward(s));
  const test::CgalSurfaceFacts c = test::cgal_surface_facts(s);
  ASSERT_TRUE(c.error.empty()) << c.error;
  ASSERT_EQ(c.component_volumes.size(), 1u);
  EXPECT_NEAR(v.volume, c.component_volumes[0], 1e-12 * std::fabs(v.volume));
  EXPECT_NEAR(v.area, c.area, 1e-12 * v.area);
  EXPECT_EQ(v.edges, 3 * v.triangles / 2);
}

TEST(Validate, OpenCubeHasFourBoundaryEdges) {
  const TowValidation v = validate_tow(test::make_open_cube());
  EXPECT_EQ(v.triangles, 10);
  EXPECT_EQ(v.edges, 17);
  EXPECT_EQ(v.boundary_edges, 4);
  EXPECT_EQ(v.nonmanifold_edges, 0);
  EXPECT_EQ(v.nonmanifold_vertices, 0);
  EXPECT_EQ(v.inconsistent_edges, 0);
  EXPECT_FALSE(v.closed);
  EXPECT_TRUE(v.manifold);
  EXPECT_TRUE(v.consistently_oriented);
  // The missing face's cone from the centre is 1/6 of the cube.
  EXPECT_NEAR(v.volume, 5.0 / 6.0, 1e-15);
  EXPECT_TRUE(v.outward);
  EXPECT_FALSE(v.usable);
  ASSERT_EQ(v.reasons.size(), 1u);
  // Edges in order: (1, 3) is the first boundary edge, of triangle 0's cube face (0, 3, 1).
  EXPECT_EQ(v.reasons[0], "4 boundary edges; first: edge (1, 3) is used by 1 triangle: 1");
  EXPECT_FALSE(test::is_closed(test::make_open_cube()));
}

TEST(Validate, BoundaryEdgesCanBeTolerated) {
  ValidationOptions opt;
  opt.max_boundary_edges = 4;
  EXPECT_TRUE(validate_tow(test::make_open_cube(), opt).usable);
  opt.max_boundary_edges = 3;
  EXPECT_FALSE(validate_tow(test::make_open_cube(), opt).usable);
}

TEST(Validate, BowTieHasOneNonManifoldVertex) {
  const TowValidation v = validate_tow(test::make_tets_sharing_vertex());
  EXPECT_EQ(v.edges, 12);
  EXPECT_EQ(v.boundary_edges, 0);
  EXPECT_EQ(v.nonmanifold_edges, 0);
  EXPECT_EQ(v.nonmanifold_vertices, 1);
  EXPECT_EQ(v.inconsistent_edges, 0);
  EXPECT_EQ(v.shells, 1);  // joined through the shared vertex
  EXPECT_NEAR(v.volume, 1.0 / 3.0, 1e-15);
  EXPECT_TRUE(v.closed);
  EXPECT_FALSE(v.manifold);
  EXPECT_FALSE(v.usable);
  ASSERT_EQ(v.reasons.size(), 1u);
  EXPECT_EQ(v.reasons[0], "1 non-manifold vertex; first: vertex 0 has 2 separate triangle fans");
}

TEST(Validate, TetsSharingAnEdgeHaveOneNonManifoldEdge) {
  const TowValidation v = validate_tow(test::make_tets_sharing_edge());
  EXPECT_EQ(v.edges, 11);
  EXPECT_EQ(v.nonmanifold_edges, 1);
  EXPECT_EQ(v.nonmanifold_vertices, 0);
  EXPECT_EQ(v.boundary_edges, 0);
  EXPECT_EQ(v.inconsistent_edges, 0);
  EXPECT_FALSE(v.manifold);
  ASSERT_EQ(v.reasons.size(), 1u);
  EXPECT_EQ(v.reasons[0], "1 non-manifold edge; first: edge (0, 1) is used by 4 triangles: 0, 1, 4, 5");
}

TEST(Validate, FlippedTriangleGivesThreeInconsistentEdges) {
  for (int f = 0; f < 12; ++f) {
    const TowValidation v = validate_tow(test::make_cube_with_flipped_triangle(f));
    EXPECT_EQ(v.inconsistent_edges, 3) << "triangle " << f;
    EXPECT_TRUE(v.closed);
    EXPECT_TRUE(v.manifold);
    EXPECT_FALSE(v.consistently_oriented);
    EXPECT_FALSE(v.usable);
  }
  const TowValidation v = validate_tow(test::make_cube_with_flipped_triangle(5));
  // Triangle 5 (0, 5, 4) reversed is (0, 4, 5); edge (0, 4) is shared with triangle 8 (0, 4, 6).
  EXPECT_TRUE(has_reason(v, "3 inconsistently oriented edges; first: edge (0, 4) is used in the "
                            "direction 0 -> 4 by triangles 5 and 8"));
}

TEST(Validate, InvertedCubeIsNotOutward) {
  const TowValidation v = validate_tow(test::make_inverted_cube());
  EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented);
  EXPECT_FALSE(v.outward);
  EXPECT_EQ(v.inward_shells, 1);
  EXPECT_DOUBLE_EQ(v.volume, -1.0);
  EXPECT_DOUBLE_EQ(v.area, 6.0);
  ASSERT_EQ(v.reasons.size(), 1u);
  EXPECT_EQ(v.reasons[0],
            "1 shell with signed volume <= 0; first: shell 0 (from triangle 0, 12 triangles) has "
            "signed volume -1.000000");
}

// A tow with a cavity (what the overlap resolution makes of a tow that an
// outranking tow lies in): an inward shell inside the outward one is sound,
// counted as a cavity, not as inward, and --fix keeps it; the same inward
// cube outside the outer one is inward, unusable, and --fix turns it. An
// island inside the cavity (outward again) is sound as well.
TEST(Validate, CavityInsideItsTowIsSoundAndKeptByTheFix) {
  auto with = [](Tow t, const Tow& more, bool reversed) {
    const auto off = static_cast<int32_t>(t.vertices.size());
    t.vertices.insert(t.vertices.end(), more.vertices.begin(), more.vertices.end());
    for (const Tri& f : more.triangles) {
      t.triangles.push_back(reversed ? Tri{f[0] + off, f[2] + off, f[1] + off} : Tri{f[0] + off, f[1] + off, f[2] + off});
    }
    return t;
  };
  const Tow outer = test::make_cube(Vec3::Zero(), 1.0);
  const Tow hollow = with(outer, test::make_cube(Vec3(0.25, 0.3, 0.35), 0.5), true);
  TowValidation v = validate_tow(hollow);
  EXPECT_TRUE(v.usable) << (v.reasons.empty() ? "" : v.reasons[0]);
  EXPECT_TRUE(v.outward);
  EXPECT_EQ(v.shells, 2);
  EXPECT_EQ(v.cavity_shells, 1);
  EXPECT_EQ(v.inward_shells, 0);
  EXPECT_DOUBLE_EQ(v.volume, 1.0 - 0.125);
  Tow fixed = hollow;
  FixReport f = fix_mesh(fixed);
  EXPECT_EQ(f.cavities_kept, 1);
  EXPECT_EQ(f.patches_flipped_outward, 0);
  EXPECT_EQ(fixed.triangles, hollow.triangles);

  const Tow island = with(hollow, test::make_cube(Vec3(0.4, 0.45, 0.5), 0.2), false);
  v = validate_tow(island);
  EXPECT_TRUE(v.usable) << (v.reasons.empty() ? "" : v.reasons[0]);
  EXPECT_EQ(v.shells, 3);
  EXPECT_EQ(v.cavity_shells, 1);
  EXPECT_EQ(v.inward_shells, 0);

  const Tow beside = with(outer, test::make_cube(Vec3(2, 0, 0), 0.5), true);
  v = validate_tow(beside);
  EXPECT_FALSE(v.usable);
  EXPECT_FALSE(v.outward);
  EXPECT_EQ(v.cavity_shells, 0);
  EXPECT_EQ(v.inward_shells, 1);
  fixed = beside;
  f = fix_mesh(fixed);
  EXPECT_EQ(f.cavities_kept, 0);
  EXPECT_EQ(f.patches_flipped_outward, 1);
  EXPECT_TRUE(validate_tow(fixed).usable);
  // A tow that is all cavity (one inverted cube) has nothing around it.
  EXPECT_EQ(validate_tow(test::make_inverted_cube()).cavity_shells, 0);
}

// A box [lo, hi] whose faces are n x n grids (two triangles a square), one
// vertex per lattice point, outward or inward; the triangles of its x = lo
// face first or last.
Tow grid_box(const Vec3& lo, const Vec3& hi, int n, bool inward, bool x_lo_face_first) {
  Tow t;
  std::map<std::array<int, 3>, int32_t> id;
  auto vertex = [&](std::array<int, 3> q) {
    auto [it, fresh] = id.try_emplace(q, static_cast<int32_t>(t.vertices.size()));
    if (fresh) {
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = lo[k] + (hi[k] - lo[k]) * q[k] / n;
      t.vertices.push_back(p);
    }
    return it->second;
  };
  std::vector<Tri> first, rest;
  for (int d = 0; d < 3; ++d) {
    for (int side = 0; side < 2; ++side) {
      const int u = (d + 1) % 3, v = (d + 2) % 3;
      for (int a = 0; a < n; ++a) {
        for (int b = 0; b < n; ++b) {
          auto at = [&](int da, int db) {
            std::array<int, 3> q{};
            q[d] = side * n, q[u] = a + da, q[v] = b + db;
            return vertex(q);
          };
          const int32_t p00 = at(0, 0), p10 = at(1, 0), p11 = at(1, 1), p01 = at(0, 1);
          // (e_u x e_v = e_d: counterclockwise seen from +d.)
          const bool ccw = (side == 1) != inward;
          std::vector<Tri>& out = d == 0 && side == 0 ? first : rest;
          out.push_back(ccw ? Tri{p00, p10, p11} : Tri{p00, p11, p10});
          out.push_back(ccw ? Tri{p00, p11, p01} : Tri{p00, p01, p11});
        }
      }
    }
  }
  t.triangles = x_lo_face_first ? first : rest;
  const std::vector<Tri>& more = x_lo_face_first ? rest : first;
  t.triangles.insert(t.triangles.end(), more.begin(), more.end());
  return t;
}

// A cavity touching its outer shell along a whole face (its first corners
// all lie on the outer surface): a cavity in either triangle order, and
// --fix keeps it (2026-12-24 review: only the first triangles' corners were
// tested, so the verdict depended on the order and --fix turned the cavity
// outward). An inverted cube crossing the outer one is no cavity, whichever
// of its corners comes first.
TEST(Validate, CavityTouchingItsTowAndCrossingShells) {
  auto join = [](Tow t, const Tow& more) {
    const auto off = static_cast<int32_t>(t.vertices.size());
    t.vertices.insert(t.vertices.end(), more.vertices.begin(), more.vertices.end());
    for (const Tri& f : more.triangles) t.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
    return t;
  };
  for (bool face_first : {true, false}) {
    const Tow outer = grid_box(Vec3(0, 0, 0), Vec3(1, 1, 1), 8, false, face_first);
    const Tow hollow = join(outer, grid_box(Vec3(0, 0.25, 0.25), Vec3(0.5, 0.75, 0.75), 8, true, face_first));
    ASSERT_TRUE(validate_tow(outer).usable);
    const TowValidation v = validate_tow(hollow);
    EXPECT_TRUE(v.usable) << face_first << ": " << (v.reasons.empty() ? "" : v.reasons[0]);
    EXPECT_EQ(v.cavity_shells, 1) << face_first;
    EXPECT_EQ(v.inward_shells, 0) << face_first;
    EXPECT_NEAR(v.volume, 1.0 - 0.125, 1e-12);
    Tow fixed = hollow;
    const FixReport f = fix_mesh(fixed);
    EXPECT_EQ(f.cavities_kept, 1) << face_first;
    EXPECT_EQ(fixed.triangles, hollow.triangles) << face_first;
  }
  const Tow cube = test::make_cube(Vec3::Zero(), 1.0);
  for (const Vec3& at : {Vec3(0.5, 0.5, 0.5), Vec3(-0.5, -0.5, -0.5)}) {
    Tow inverted = test::make_cube(at, 1.0);
    for (Tri& f : inverted.triangles) std::swap(f[1], f[2]);
    const TowValidation v = validate_tow(join(cube, inverted));
    EXPECT_FALSE(v.usable) << at.transpose();
    EXPECT_EQ(v.cavity_shells, 0) << at.transpose();
    EXPECT_EQ(v.inward_shells, 1) << at.transpose();
  }
}

// An outward cube inside an outward cube of the same tow: material inside
// material (no crossing, so no self-intersection either), refused with the
// shell named; inverted, it is a cavity. (Accepted until 0.4.6.)
TEST(Validate, OutwardShellInsideItsTowIsRefused) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  const Tow inner = test::make_cube(Vec3(0.25, 0.3, 0.35), 0.5);
  for (const Vec3& p : inner.vertices) t.vertices.push_back(p);
  for (const Tri& f : inner.triangles) t.triangles.push_back({f[0] + 8, f[1] + 8, f[2] + 8});
  const TowValidation v = validate_tow(t);
  EXPECT_FALSE(v.usable);
  EXPECT_TRUE(v.outward);
  EXPECT_EQ(v.nested_shells, 1);
  EXPECT_EQ(v.cavity_shells, 0);
  ASSERT_EQ(v.reasons.size(), 1u);
  EXPECT_EQ(v.reasons[0],
            "1 outward shell inside the tow's own volume (its material counted twice); first: shell 1 (from "
            "triangle 12, 12 triangles)");
  for (size_t f = 12; f < t.triangles.size(); ++f) std::swap(t.triangles[f][1], t.triangles[f][2]);
  const TowValidation c = validate_tow(t);
  EXPECT_TRUE(c.usable);
  EXPECT_EQ(c.nested_shells, 0);
  EXPECT_EQ(c.cavity_shells, 1);
}

TEST(Validate, DuplicateTriangleEitherOrientation) {
  for (const bool reversed : {false, true}) {
    const TowValidation v = validate_tow(test::make_cube_with_duplicate(7, reversed));
    EXPECT_EQ(v.duplicate_triangles, 1);
    EXPECT_EQ(v.nonmanifold_edges, 3);
    EXPECT_EQ(v.edges, 18);
    EXPECT_FALSE(v.usable);
    EXPECT_TRUE(has_reason(v, "1 duplicate triangle; first: triangle 12 has the vertices of triangle 7"));
  }
}

TEST(Validate, DuplicatesAreFoundInAnyOrder) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  const Tri a = t.triangles[3];
  t.triangles.insert(t.triangles.begin(), {a[1], a[2], a[0]});  // same as triangle 4 now
  t.triangles.push_back({a[2], a[1], a[0]});
  EdgeMap em(t.triangles, 8);
  std::vector<std::array<int32_t, 2>> d;
  find_duplicate_triangles(t.triangles, em, d);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0], (std::array<int32_t, 2>{4, 0}));
  EXPECT_EQ(d[1], (std::array<int32_t, 2>{13, 0}));
}

TEST(Validate, CollinearSliverIsZeroArea) {
  const Tow t = test::make_cube_with_collinear_sliver();
  const TowValidation v = validate_tow(t);
  EXPECT_EQ(v.triangles, 14);
  EXPECT_EQ(v.edges, 21);
  EXPECT_TRUE(v.closed && v.manifold && v.consistently_oriented && v.outward);
  EXPECT_EQ(v.zero_area_triangles, 1);
  EXPECT_EQ(v.repeated_index_triangles, 0);
  EXPECT_EQ(test::cgal_count_zero_area_exact(t), 1);
  EXPECT_DOUBLE_EQ(v.volume, 1.0);
  // Zero-area triangles are tolerated by default, refused on request.
  EXPECT_TRUE(v.usable);
  ValidationOptions strict;
  strict.max_zero_area_triangles = 0;
  const TowValidation s = validate_tow(t, strict);
  EXPECT_FALSE(s.usable);
  ASSERT_EQ(s.reasons.size(), 1u);
  EXPECT_EQ(s.reasons[0], "1 zero-area triangle; first: triangle 13 (0, 1, 8) has collinear vertices");
}

TEST(Validate, RepeatedIndexTriangle) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  t.triangles.push_back({0, 0, 7});  // 0 and 7 are opposite corners: (0, 7) is a new edge
  const TowValidation v = validate_tow(t);
  EXPECT_EQ(v.zero_area_triangles, 1);
  EXPECT_EQ(v.repeated_index_triangles, 1);
  EXPECT_EQ(v.edges, 19);
  EXPECT_EQ(v.nonmanifold_edges, 0);
  EXPECT_EQ(v.inconsistent_edges, 0);  // the triangle uses (0, 7) both ways
  EXPECT_EQ(v.nonmanifold_vertices, 2);  // 0 and 7 each get a second fan
  EXPECT_EQ(v.shells, 1);
  EXPECT_FALSE(v.usable);
  EXPECT_TRUE(has_reason(v, "1 triangle with a repeated vertex index"));
}

TEST(Validate, ExactZeroAreaDisagreesWithNaiveFloatingPoint) {
  const double e = std::ldexp(1.0, -52);
  // Cross product (1 + e)(1 - e) - 1 = -e^2: rounds to 0 in doubles, is not 0.
  const Vec3 a(0, 0, 0), b(1 + e, 1, 0), c(1, 1 - e, 0);
  EXPECT_EQ((b - a).cross(c - a).norm(), 0.0);
  EXPECT_FALSE(is_zero_area_exact(a, b, c));
  EXPECT_FALSE(test::cgal_zero_area_exact(a, b, c));
  EXPECT_TRUE(is_zero_area_exact(a, a, c));
  EXPECT_TRUE(is_zero_area_exact(Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.5), Vec3(3, 3, 3)));
}

TEST(Validate, ExactZeroAreaMatchesRationalArithmeticOnNearDegenerateTriples) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-10, 10);
  int collinear = 0, naive_wrong = 0;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 a(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    // Rounded points on the segment: some exactly collinear, most not.
    const double t = (i % 4 == 0) ? 0.5 : std::ldexp(static_cast<double>(i % 7 + 1), -3);
    Vec3 b = a + t * (c - a);
    if (i % 3 == 0) b = Vec3(a.x(), b.y(), c.z()) * 0 + (a + c) * 0.5;
    const bool exact = test::cgal_zero_area_exact(a, b, c);
    ASSERT_EQ(is_zero_area_exact(a, b, c), exact) << i;
    collinear += exact;
    naive_wrong += exact != ((b - a).cross(c - a).squaredNorm() == 0);
  }
  // The set exercises both answers and cases where plain doubles are wrong.
  EXPECT_GT(collinear, 100);
  EXPECT_LT(collinear, 19900);
  EXPECT_GT(naive_wrong, 0);
}

TEST(Validate, UnreferencedVerticesAreCountedNotRefused) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  t.vertices.insert(t.vertices.begin() + 3, Vec3(9, 9, 9));
  for (Tri& f : t.triangles) {
    for (int32_t& i : f) i += i >= 3;
  }
  t.vertices.emplace_back(5, 5, 5);
  const TowValidation v = validate_tow(t);
  EXPECT_EQ(v.unreferenced_vertices, 2);
  EXPECT_TRUE(v.usable);
  EXPECT_EQ(v.bounds.max, Vec3(9, 9, 9));  // the box covers every finite vertex
  ValidationOptions opt;
  opt.max_unreferenced_vertices = 1;
  const TowValidation s = validate_tow(t, opt);
  EXPECT_FALSE(s.usable);
  EXPECT_TRUE(has_reason(s, "2 unreferenced vertices; first: vertex 3"));
}

TEST(Validate, InvalidIndicesSkipTopology) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  t.triangles[4][1] = 99;
  t.triangles[6][0] = -1;
  const TowValidation v = validate_tow(t);
  EXPECT_EQ(v.invalid_index_triangles, 2);
  EXPECT_FALSE(v.topology_checked);
  EXPECT_FALSE(v.closed);
  EXPECT_FALSE(v.usable);
  EXPECT_EQ(v.edges, 0);
  ASSERT_FALSE(v.reasons.empty());
  EXPECT_EQ(v.reasons[0],
            "2 triangles with an index out of range; first: triangle 4 has vertex index 99 outside [0, 8)");
}

TEST(Validate, NonFiniteCoordinates) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  t.vertices[6].y() = std::numeric_limits<double>::quiet_NaN();
  t.vertices[2].x() = std::numeric_limits<double>::infinity();
  const TowValidation v = validate_tow(t);
  EXPECT_EQ(v.nonfinite_vertices, 2);
  EXPECT_FALSE(v.usable);
  EXPECT_TRUE(v.closed);  // topology does not need coordinates
  EXPECT_TRUE(std::isfinite(v.volume));
  EXPECT_TRUE(std::isfinite(v.area));
  EXPECT_EQ(v.reasons[0], "2 vertices with a non-finite coordinate; first: vertex 2");
}

// Finite doubles beyond float32 (the readers refuse them; a tow made in code
// can hold them): counted apart, the tow refused, and its sums stay finite
// (those vertices are left out, as non-finite ones: 1e300 squared overflows).
TEST(Validate, CoordinatesBeyondTheFloatRange) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  t.vertices[5].z() = -1e300;
  t.vertices[3].x() = 4e38;
  TowValidation v = validate_tow(t);
  EXPECT_EQ(v.beyond_float_vertices, 2);
  EXPECT_EQ(v.nonfinite_vertices, 0);
  EXPECT_FALSE(v.usable);
  EXPECT_TRUE(broken_data(v));
  EXPECT_TRUE(v.closed);
  EXPECT_TRUE(std::isfinite(v.volume));
  EXPECT_TRUE(std::isfinite(v.area));
  EXPECT_LE(v.bounds.max.x(), 1.0);  // the box of the vertices kept
  ASSERT_FALSE(v.reasons.empty());
  EXPECT_EQ(v.reasons[0],
            "2 vertices with a coordinate beyond the float range (|x| > 3.4e38, more than the detection's float "
            "boxes hold); first: vertex 3");
  // FLT_MAX itself is within range.
  t = test::make_cube(Vec3::Zero(), 1.0);
  t.vertices[3].x() = std::numeric_limits<float>::max();
  v = validate_tow(t);
  EXPECT_EQ(v.beyond_float_vertices, 0);
  EXPECT_FALSE(broken_data(v));
}

// An unused vertex can lie anywhere (a placeholder at the origin of a model
// placed far from it; OBJ and PLY keep unused vertices): the validation's
// volumes are taken about the corners the triangles use, so it changes
// nothing there; signed_volume, about vertex 0 by definition, sums about a
// corner and carries the sum over (exact but for the rounding of the normals'
// sum, times the distance). Before 0.4.13 a stray vertex at 1e30 made a
// closed sphere "flat" (its volume, about the centre of a box reaching 1e30,
// lost every digit: refused as unusable), and signed_volume about a stray
// vertex 0 at the origin of a model at 1e5 gave the quality stage a relative
// volume change of 3.4 where it was 2e-4.
TEST(Validate, UnusedStrayVerticesDoNotTakeTheVolumesDigits) {
  const Tow cube = test::make_sphere(Vec3(1e5, -2e5, 3e4), 0.7, 24, 12);
  const TowValidation clean = validate_tow(cube);
  ASSERT_TRUE(clean.usable);
  for (const Vec3 stray : {Vec3(1e30, -1e30, 5), Vec3(0, 0, 0), Vec3(5e6, -5e6, 5)}) {
    // Appended, and as vertex 0 (the triangles renumbered).
    Tow last = cube;
    last.vertices.push_back(stray);
    Tow first = cube;
    first.vertices.insert(first.vertices.begin(), stray);
    for (Tri& t : first.triangles) t = {t[0] + 1, t[1] + 1, t[2] + 1};
    for (const Tow* t : {&last, &first}) {
      const TowValidation v = validate_tow(*t);
      EXPECT_EQ(v.unreferenced_vertices, 1);
      EXPECT_EQ(v.flat_shells, 0) << stray.transpose();
      EXPECT_TRUE(v.usable) << stray.transpose();
      // The same centre, so the same bits.
      EXPECT_EQ(std::memcmp(&v.volume, &clean.volume, sizeof v.volume), 0) << v.volume << " " << clean.volume;
      const double tv = tow_volume(*t);
      EXPECT_EQ(std::memcmp(&tv, &clean.volume, sizeof tv), 0);
      if (stray.norm() < 1e10) {
        EXPECT_NEAR(signed_volume(*t), clean.volume, 1e-10 * std::abs(clean.volume)) << stray.transpose();
      }
    }
  }
  // Where vertex 0 is used, signed_volume takes it, as before.
  const Vec3 o = cube.vertices[0];
  double s = 0;
  for (const Tri& t : cube.triangles) {
    s += (cube.vertices[t[0]] - o).dot((cube.vertices[t[1]] - o).cross(cube.vertices[t[2]] - o));
  }
  EXPECT_EQ(signed_volume(cube), s / 6.0);
}

TEST(Validate, EmptyTowIsNotUsable) {
  Tow t;
  t.name = "empty";
  const TowValidation v = validate_tow(t);
  EXPECT_FALSE(v.usable);
  EXPECT_FALSE(v.closed);
  ASSERT_EQ(v.reasons.size(), 1u);
  EXPECT_EQ(v.reasons[0], "tow has no triangles");
}

TEST(Validate, TwoCubesAreTwoShellsAndReportsAreDeterministic) {
  Tow t = test::make_cube(Vec3::Zero(), 1.0);
  const Tow b = test::make_cube(Vec3(3, 0, 0), 2.0);
  for (const Vec3& p : b.vertices) t.vertices.push_back(p);
  for (const Tri& f : b.triangles) t.triangles.push_back({f[0] + 8, f[2] + 8, f[1] + 8});
  ValidationWorkspace ws;
  const TowValidation v = validate_tow(t, {}, &ws);
  EXPECT_EQ(v.shells, 2);
  ASSERT_EQ(v.shell_stats.size(), 2u);
  EXPECT_DOUBLE_EQ(v.shell_stats[0].signed_volume, 1.0);
  EXPECT_DOUBLE_EQ(v.shell_stats[1].signed_volume, -8.0);
  EXPECT_EQ(v.shell_stats[1].first_triangle, 12);
  EXPECT_EQ(v.inward_shells, 1);
  EXPECT_DOUBLE_EQ(v.volume, -7.0);
  ValidationOptions opt;
  opt.max_shells = 1;
  opt.max_inward_shells = 1;
  const TowValidation s = validate_tow(t, opt, &ws);
  ASSERT_EQ(s.reasons.size(), 1u);
  EXPECT_EQ(s.reasons[0], "2 shells, more than the 1 allowed");
  // Same answer with a reused workspace and a fresh one.
  const TowValidation again = validate_tow(t);
  EXPECT_EQ(again.reasons, v.reasons);
  EXPECT_EQ(again.volume, v.volume);
  EXPECT_EQ(again.edges, v.edges);
}

// tow_volume is validate_tow's volume, bit for bit, without the checks: on
// a multi-shell tow far from the origin (the centring matters), a jittered
// sphere, with non-finite corners, and 0 with an index out of range.
TEST(Validate, TowVolumeHasValidateTowsBits) {
  Tow two = test::make_cube(Vec3(1e3, -7, 2), 1.0);
  const Tow b = test::make_cube(Vec3(1e3 + 3.1, -7, 2), 2.0);
  for (const Vec3& p : b.vertices) two.vertices.push_back(p);
  for (const Tri& f : b.triangles) two.triangles.push_back({f[0] + 8, f[1] + 8, f[2] + 8});
  Tow sphere = test::make_sphere(Vec3(0.3, 0.1, -0.2), 0.7, 24, 12);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-1e-3, 1e-3);
  for (Vec3& p : sphere.vertices) p += Vec3(jitter(rng), jitter(rng), jitter(rng));
  Tow nonfinite = two;
  nonfinite.vertices[3].z() = std::numeric_limits<double>::infinity();
  Tow beyond = two;
  beyond.vertices[4].x() = -1e300;
  Tow stray = two;
  stray.vertices.push_back(Vec3(-5e6, 0, 0));
  for (const Tow* t : {&two, &sphere, &nonfinite, &beyond, &stray}) {
    const double v = validate_tow(*t).volume;
    EXPECT_EQ(std::memcmp(&v, std::array{tow_volume(*t)}.data(), sizeof v), 0) << v << " " << tow_volume(*t);
  }
  EXPECT_DOUBLE_EQ(tow_volume(two), 9.0);
  Tow bad = two;
  bad.triangles[2][1] = 99;
  EXPECT_EQ(tow_volume(bad), 0.0);
  EXPECT_EQ(validate_tow(bad).volume, 0.0);
  bad = two;
  bad.triangles[5][0] = -1;
  EXPECT_EQ(tow_volume(bad), 0.0);
  EXPECT_EQ(validate_tow(bad).volume, 0.0);
  Tow repeated = two;  // a repeated index: summed like any triangle (zero volume of its own)
  repeated.triangles[4][2] = repeated.triangles[4][1];
  const double vr = validate_tow(repeated).volume;
  EXPECT_EQ(std::memcmp(&vr, std::array{tow_volume(repeated)}.data(), sizeof vr), 0);
}

TEST(Validate, ForEachFieldListsScalarsInFixedOrder) {
  const TowValidation v = validate_tow(test::make_cube(Vec3::Zero(), 1.0, "c"));
  std::vector<std::string> names;
  int64_t triangles = -1;
  for_each_field(v, [&](const char* name, const auto& value) {
    names.push_back(name);
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, int64_t>) {
      if (std::string(name) == "triangles") triangles = value;
    }
  });
  EXPECT_EQ(names.front(), "name");
  EXPECT_EQ(names.back(), "bounds_max_z");
  EXPECT_EQ(names.size(), 33u);  // (flat_shells since 0.4.5, cavity_shells and nested_shells since 0.4.7)
  EXPECT_EQ(triangles, 12);
}

}  // namespace
}  // namespace rve
