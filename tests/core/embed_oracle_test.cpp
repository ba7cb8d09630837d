// core/embed.h against CGAL's PMP::corefine (tests/common/cgal_corefine.h) on
// constructed tow pairs:
//   1. the edges corefine marks as constrained on the input pair are our
//      curve edges, in each mesh: every CGAL edge has both endpoints within
//      1e-12 x the pair's size of one of ours (or its midpoint on one of
//      ours), every one of ours matches a CGAL edge, total lengths agree;
//   2. corefine on our two embedded meshes finds nothing new: every vertex it
//      inserts lies within 1e-9 x the pair's size of one of our curve
//      vertices (the count is printed), and the edges it marks are ours.
#include "cgal_corefine.h"
#include "core/embed.h"
#include "embed_checks.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <iostream>

namespace rve {
namespace {

std::vector<test::Segment3> our_segments(const EmbedResult& r) {
  std::vector<test::Segment3> s;
  for (const auto& [u, w] : test::curve_edges(r)) {
    s.emplace_back(r.mesh.vertices[u], r.mesh.vertices[w]);
  }
  return s;
}

void expect_matches(const test::EdgeComparison& c, double scale, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_GT(c.cgal_edges, 0);
  EXPECT_EQ(c.cgal_covered, c.cgal_edges);
  EXPECT_EQ(c.ours_matched, c.our_edges);
  EXPECT_NEAR(c.cgal_length, c.our_length, 1e-12 * std::max(1.0, c.our_length));
  EXPECT_LE(c.max_endpoint_error, 1e-12 * scale);
}

void check_against_corefine(const Tow& a, const Tow& b, const std::string& label) {
  SCOPED_TRACE(label);
  Box3 box = a.bounds();
  box.extend(b.bounds());
  const double scale = box.diagonal();
  const PairCurves pc = test::brute_force_curves(a, b);
  ASSERT_FALSE(pc.segments.empty());
  const EmbedInput in_a = test::embed_input_from_pair(pc, true);
  const EmbedInput in_b = test::embed_input_from_pair(pc, false);
  const EmbedResult ra = embed_curves(a, in_a), rb = embed_curves(b, in_b);
  ASSERT_TRUE(test::embed_output_valid(a, in_a, ra));
  ASSERT_TRUE(test::embed_output_valid(b, in_b, rb));
  ASSERT_TRUE(test::pair_conforms(pc, ra, rb));

  const test::CgalCorefine c1 = test::cgal_corefine(a, b);
  ASSERT_TRUE(c1.ok()) << c1.error;
  const test::EdgeComparison ca = test::compare_edges(c1.constrained_a, our_segments(ra), 1e-12 * scale);
  const test::EdgeComparison cb = test::compare_edges(c1.constrained_b, our_segments(rb), 1e-12 * scale);
  expect_matches(ca, scale, "tow a");
  expect_matches(cb, scale, "tow b");

  const test::CgalCorefine c2 = test::cgal_corefine(ra.mesh, rb.mesh);
  ASSERT_TRUE(c2.ok()) << c2.error;
  // It finds the intersection along our curve edges (already edges of both).
  expect_matches(test::compare_edges(c2.constrained_a, our_segments(ra), 1e-12 * scale), scale,
                 "our tow a");
  expect_matches(test::compare_edges(c2.constrained_b, our_segments(rb), 1e-12 * scale), scale,
                 "our tow b");
  std::vector<Vec3> curve_vertices;
  for (int32_t v : ra.segment_chain_vertices) curve_vertices.push_back(ra.mesh.vertices[v]);
  const test::NearestReport na = test::nearest_distances(c2.inserted_a, curve_vertices, 1e-9 * scale);
  const test::NearestReport nb = test::nearest_distances(c2.inserted_b, curve_vertices, 1e-9 * scale);
  EXPECT_EQ(na.farther_than_tol, 0) << "max distance " << na.max_distance;
  EXPECT_EQ(nb.farther_than_tol, 0) << "max distance " << nb.max_distance;
  std::cout << label << ": " << ca.cgal_edges << "/" << cb.cgal_edges
            << " CGAL constrained edges (a/b), ours " << ca.our_edges << "/" << cb.our_edges
            << ", max endpoint error " << std::max(ca.max_endpoint_error, cb.max_endpoint_error)
            << "; corefine on our output inserted " << na.points << " + " << nb.points
            << " vertices, farthest " << std::max(na.max_distance, nb.max_distance)
            << " from a curve vertex\n";
}

TEST(EmbedOracle, OffsetCubes) {
  check_against_corefine(test::make_cube(Vec3::Zero(), 1.0, "a"),
                         test::make_cube(Vec3(0.5, 0.3, 0.2), 1.0, "b"), "offset cubes");
}

TEST(EmbedOracle, BarThroughCube) {
  check_against_corefine(test::make_cube(Vec3::Zero(), 1.0, "a"),
                         test::make_box(Vec3(-1, 0.3, 0.3), Vec3(2, 0.7, 0.7), "b"),
                         "bar through cube");
}

TEST(EmbedOracle, TiltedCubeThroughCube) {
  Tow b = test::make_cube(Vec3(-0.5, -0.5, -0.5), 1.0, "b");
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(0.3, Vec3::UnitZ()) * Eigen::AngleAxisd(0.2, Vec3::UnitX())).matrix();
  for (Vec3& v : b.vertices) v = rot * v + Vec3(0.9, 0.55, 0.45);
  check_against_corefine(test::make_cube(Vec3::Zero(), 1.0, "a"), b, "tilted cube");
}

TEST(EmbedOracle, TwoSpheres) {
  check_against_corefine(test::make_sphere(Vec3::Zero(), 1.0, 12, 24, "a"),
                         test::make_sphere(Vec3(1.1, 0.13, 0.07), 0.8, 10, 17, "b"),
                         "two spheres");
}

TEST(EmbedOracle, FineSpheres) {
  check_against_corefine(test::make_sphere(Vec3::Zero(), 1.0, 40, 80, "a"),
                         test::make_sphere(Vec3(0.7, 0.31, -0.23), 0.9, 37, 71, "b"),
                         "fine spheres");
}

}  // namespace
}  // namespace rve
