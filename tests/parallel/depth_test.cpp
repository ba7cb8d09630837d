// Penetration depth: exact answers on constructed cases, an independent CGAL
// oracle (Side_of_triangle_mesh for inside, AABB_tree for the distance) on
// spheres and on the TexGen sets, TexGen's own figures, and the same result at
// 1 and 2 threads.
#include "parallel/depth.h"

#include "core/error.h"
#include "core/inside.h"
#include "parallel/detect.h"
#include "result_compare.h"
#include "test_common.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <array>
#include <cfenv>
#include <algorithm>
#include <random>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

using test::make_cube;
using test::make_sphere;

// --- CGAL oracle -----------------------------------------------------------------

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, CGAL::AABB_face_graph_triangle_primitive<Mesh>>>;

Mesh to_mesh(const Tow& t) {
  Mesh m;
  std::vector<Mesh::Vertex_index> v;
  for (const Vec3& p : t.vertices) v.push_back(m.add_vertex(K::Point_3(p.x(), p.y(), p.z())));
  for (const Tri& f : t.triangles) EXPECT_NE(m.add_face(v[f[0]], v[f[1]], v[f[2]]), Mesh::null_face());
  return m;
}

struct Side {
  int64_t inside = 0;  // vertices strictly inside (CGAL's exact side test)
  int64_t near = 0;    // vertices inside or on the boundary within 1e-12 of the surface
  double depth = 0;
};

// Every vertex of a classified against b by CGAL; depth over the inside ones.
Side oracle_side(const Tow& a, const Tow& b) {
  Mesh mb = to_mesh(b);
  Tree tree(faces(mb).first, faces(mb).second, mb);
  tree.accelerate_distance_queries();
  CGAL::Side_of_triangle_mesh<Mesh, K> side(tree);
  Side s;
  for (const Vec3& p : a.vertices) {
    const K::Point_3 q(p.x(), p.y(), p.z());
    const CGAL::Bounded_side where = side(q);
    if (where == CGAL::ON_UNBOUNDED_SIDE) continue;
    const double d = std::sqrt(tree.squared_distance(q));
    if (d < 1e-12) ++s.near;
    if (where != CGAL::ON_BOUNDED_SIDE) continue;
    ++s.inside;
    s.depth = std::max(s.depth, d);
  }
  return s;
}

// Vertices within rounding of the surface may be counted either way (a
// vertex touching the other surface off every curve counts as inside for us,
// see core/inside.cpp); every other vertex must agree.
void expect_count(int64_t ours, const Side& o, const std::string& what) {
  EXPECT_LE(std::abs(ours - o.inside), o.near) << what << ": ours " << ours << ", CGAL " << o.inside;
}

// --- Data ------------------------------------------------------------------------

// Binary STL, corners welded by exact coordinate equality (the parallel tests
// do not link the io library; this is io's welding rule).
Tow read_stl(const std::string& path) { return test::read_binary_stl(path); }

std::vector<Tow> read_texgen(const std::string& set, int count) {
  std::vector<Tow> tows = test::read_texgen_stl(set);
  EXPECT_EQ(tows.size(), size_t(count)) << set;
  return tows;
}

// The curves of a single pair (a, b) = tows 0 and 1, from detection.
PairCurves curves_of(const Tow& a, const Tow& b) {
  DetectResult r = detect({a, b});
  return r.pairs.empty() ? PairCurves{} : r.pairs[0];
}

// --- Constructed cases -----------------------------------------------------------

TEST(Depth, OffsetCubesHaveDepthHalf) {
  const Tow a = make_cube(Vec3(0, 0, 0), 1.0), b = make_cube(Vec3(0.5, 0.5, 0.5), 1.0);
  const PairCurves c = curves_of(a, b);
  ASSERT_EQ(c.status, PairStatus::kIntersecting);
  const PairDepth d = pair_depth(a, b, c);
  // Corner (1,1,1) of a is the one vertex of a inside b, 0.5 from b's three
  // faces through (0.5,0.5,0.5); corner (0.5,0.5,0.5) of b likewise.
  EXPECT_EQ(d.inside_a, 1);
  EXPECT_EQ(d.inside_b, 1);
  EXPECT_EQ(a.vertices[d.deepest_a], Vec3(1, 1, 1));
  EXPECT_EQ(b.vertices[d.deepest_b], Vec3(0.5, 0.5, 0.5));
  EXPECT_DOUBLE_EQ(d.depth_a, 0.5);
  EXPECT_DOUBLE_EQ(d.depth_b, 0.5);
  EXPECT_DOUBLE_EQ(d.max_depth, 0.5);
  EXPECT_EQ(d.undecided, 0);
  // detect() writes the same value into the pair.
  DetectResult r = detect({a, b});
  ASSERT_EQ(r.pairs.size(), 1u);
  EXPECT_DOUBLE_EQ(r.pairs[0].max_depth, 0.5);
}

TEST(Depth, OffsetBoxesAsymmetric) {
  // a = [0,1]^3, b = [0.7,2] x [0.2,0.9] x [-1,2]: a's vertices (1,*,*) lie
  // outside b in y; b's vertices (0.7, {0.2,0.9}, *) lie outside a in z. No
  // vertex of either is inside the other: depth 0 although the pair crosses.
  const Tow a = make_cube(Vec3(0, 0, 0), 1.0);
  const Tow b = test::make_box(Vec3(0.7, 0.2, -1), Vec3(2, 0.9, 2));
  const PairCurves c = curves_of(a, b);
  ASSERT_EQ(c.status, PairStatus::kIntersecting);
  const PairDepth d = pair_depth(a, b, c);
  EXPECT_EQ(d.inside_a + d.inside_b, 0);
  EXPECT_EQ(d.max_depth, 0);
  // Shrink b in z into a: its 4 corners at x = 0.7 are inside a, nearest face
  // of a is x = 1 (0.3 away) or y / z faces: (0.7, 0.2, 0.4) -> min(0.3, 0.2, 0.4) = 0.2.
  const Tow b2 = test::make_box(Vec3(0.7, 0.2, 0.4), Vec3(2, 0.9, 0.8));
  const PairDepth d2 = pair_depth(a, b2, curves_of(a, b2));
  EXPECT_EQ(d2.inside_a, 0);
  EXPECT_EQ(d2.inside_b, 4);
  EXPECT_NEAR(d2.depth_b, 0.2, 1e-15);  // (0.7,0.2,0.4),(0.7,0.9,0.4): 0.2; z = 0.8: 0.1 / 0.2
}

TEST(Depth, DisjointIsZero) {
  const Tow a = make_cube(Vec3(0, 0, 0), 1.0), b = make_cube(Vec3(2, 0.2, 0.1), 1.0);
  const PairDepth d = pair_depth(a, b, PairCurves{});
  EXPECT_EQ(d.max_depth, 0);
  EXPECT_EQ(d.inside_a + d.inside_b, 0);
  EXPECT_EQ(d.ray_tests, 0);  // boxes do not overlap: nothing to test
  // Face-sharing cubes touch (contact): no vertex strictly inside.
  const Tow c = make_cube(Vec3(1, 0, 0), 1.0);
  const PairCurves cc = curves_of(a, c);
  EXPECT_NE(cc.status, PairStatus::kIntersecting);
  EXPECT_EQ(pair_depth(a, c, cc).max_depth, 0);
}

// A tow wholly inside another has no curve. pair_depth measures it (one
// region, one ray test); detect() finds the pair by its boxes (here no
// triangle boxes overlap, so it is not among `pairs` at all) and reports it
// in `nested`, in either input order, with the same depth.
TEST(Depth, NestedTowFoundByDetect) {
  const Tow big = make_cube(Vec3(0, 0, 0), 1.0), small = make_cube(Vec3(0.25, 0.3, 0.35), 0.4);
  const PairDepth d = pair_depth(small, big, PairCurves{});
  EXPECT_EQ(d.inside_a, 8);
  EXPECT_EQ(d.inside_b, 0);
  EXPECT_EQ(d.ray_tests, 1);  // small's one region; no vertex of big lies in small's box
  // Corners: x in {0.25, 0.65}, y in {0.3, 0.7}, z in {0.35, 0.75}; a
  // corner's distance is min over axes of min(x, 1 - x): the deepest corner
  // is (0.65, y, 0.35) at min(0.35, 0.3, 0.35) = 0.3.
  EXPECT_NEAR(d.depth_a, 0.3, 1e-15);
  const DetectResult r = detect({small, big});
  EXPECT_EQ(r.intersecting_pairs(), 0);
  for (const PairCurves& p : r.pairs) EXPECT_EQ(p.max_depth, 0);
  ASSERT_EQ(r.nested.size(), 1u);
  EXPECT_EQ(r.nested[0].tow_a, 0);
  EXPECT_EQ(r.nested[0].tow_b, 1);
  EXPECT_EQ(r.nested[0].depth.inside_a, 8);
  EXPECT_EQ(r.nested[0].depth.inside_b, 0);
  EXPECT_EQ(r.nested[0].depth.depth_a, d.depth_a);
  EXPECT_EQ(r.max_depth(), d.depth_a);
  const DetectResult q = detect({big, small});
  ASSERT_EQ(q.nested.size(), 1u);
  EXPECT_EQ(q.nested[0].depth.inside_a, 0);
  EXPECT_EQ(q.nested[0].depth.inside_b, 8);
  EXPECT_EQ(q.nested[0].depth.depth_b, d.depth_a);
  // Side by side, or far apart: nothing nested.
  EXPECT_TRUE(detect({big, make_cube(Vec3(1, 0, 0), 1.0)}).nested.empty());
  EXPECT_TRUE(detect({big, make_cube(Vec3(3, 0, 0), 0.4)}).nested.empty());
}

// A sphere inside another, off centre: the inside count and the depth are
// CGAL's (Side_of_triangle_mesh, AABB distance), at 1 and 2 threads.
TEST(Depth, NestedSphereMatchesCgalOracle) {
  const Tow outer = make_sphere(Vec3(0, 0, 0), 1.0, 24, 40, "outer");
  const Tow inner = make_sphere(Vec3(0.2, -0.1, 0.15), 0.5, 12, 20, "inner");
  const Side o = oracle_side(inner, outer);
  ASSERT_EQ(o.inside, static_cast<int64_t>(inner.vertices.size()));
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    const DetectResult r = detect({outer, inner});
    ASSERT_EQ(r.nested.size(), 1u) << threads;
    const PairDepth& d = r.nested[0].depth;
    EXPECT_EQ(d.inside_a, 0);
    expect_count(d.inside_b, o, "inner in outer");
    EXPECT_NEAR(d.depth_b, o.depth, 1e-12);
    EXPECT_EQ(r.max_depth(), d.depth_b);
  }
}

// A shell nested while its tow's box is not: the tow holds a small cube
// inside `big` and another far outside. A tow sharing a face with `big` from
// inside (its fourth corner inside) is nested too; one sharing a face from
// outside is not. The shell counts given (DetectOptions::tow_shells) give the
// same answer as counting them; refusing `big` leaves no pair.
TEST(Depth, NestedShellFoundByDetect) {
  const Tow big = make_cube(Vec3(0, 0, 0), 1.0, "big");
  Tow two = make_cube(Vec3(0.3, 0.3, 0.3), 0.4, "two");
  const Tow far = make_cube(Vec3(3, 0, 0), 0.5);
  const auto off = static_cast<int32_t>(two.vertices.size());
  two.vertices.insert(two.vertices.end(), far.vertices.begin(), far.vertices.end());
  for (Tri f : far.triangles) two.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  // Tetrahedra on big's bottom face (z = 0), apex up (inside) or down (outside).
  auto tet = [](double apex_z, const std::string& name) {
    Tow t;
    t.name = name;
    t.vertices = {Vec3(0.1, 0.1, 0), Vec3(0.6, 0.1, 0), Vec3(0.1, 0.6, 0), Vec3(0.2, 0.2, apex_z)};
    t.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    if (apex_z < 0) {
      for (Tri& f : t.triangles) std::swap(f[1], f[2]);
    }
    return t;
  };
  const std::vector<Tow> tows = {big, two, tet(0.3, "up"), tet(-0.3, "down")};
  DetectOptions opt;
  const DetectResult r = detect(tows, opt);
  ASSERT_EQ(r.nested.size(), 2u);
  EXPECT_EQ(r.nested[0].tow_a, 0);
  EXPECT_EQ(r.nested[0].tow_b, 1);
  EXPECT_EQ(r.nested[0].depth.inside_b, 8);  // the small cube's corners, not the far one's
  EXPECT_NEAR(r.nested[0].depth.depth_b, 0.3, 1e-15);
  EXPECT_EQ(r.nested[1].tow_a, 0);
  EXPECT_EQ(r.nested[1].tow_b, 2);
  EXPECT_EQ(r.nested[1].depth.inside_b, 1);  // the apex; the base lies on big's face
  EXPECT_EQ(r.nested[1].depth.inside_a, 0);
  opt.tow_shells = {1, 2, 1, 1};
  EXPECT_TRUE(test_compare::equal(r, detect(tows, opt)));
  opt.tow_shells.clear();
  opt.refuse = {"refused", "", "", ""};
  EXPECT_TRUE(detect(tows, opt).nested.empty());
}

TEST(Depth, SphereIntoSphereMatchesAnalyticDepth) {
  // Unit spheres 1.5 apart along x: A's vertex (1,0,0) lies 0.5 inside B's
  // true sphere, the deepest; the meshes are inscribed, so the mesh answer is
  // slightly less, within the sagitta of the discretisation.
  const Tow a = make_sphere(Vec3(0, 0, 0), 1.0, 48, 96, "A");
  const Tow b = make_sphere(Vec3(1.5, 0, 0), 1.0, 48, 96, "B");
  const PairCurves c = curves_of(a, b);
  ASSERT_EQ(c.status, PairStatus::kIntersecting);
  const PairDepth d = pair_depth(a, b, c);
  EXPECT_NEAR(d.depth_a, 0.5, 0.5e-2);
  EXPECT_NEAR(d.depth_b, 0.5, 0.5e-2);
  EXPECT_LE(d.max_depth, 0.5);
  EXPECT_EQ(d.undecided, 0);
  const Side oa = oracle_side(a, b), ob = oracle_side(b, a);
  expect_count(d.inside_a, oa, "A in B");
  expect_count(d.inside_b, ob, "B in A");
  EXPECT_NEAR(d.depth_a, oa.depth, 1e-12);
  EXPECT_NEAR(d.depth_b, ob.depth, 1e-12);
}

TEST(Depth, GenericSpheresMatchCgalOracle) {
  const Tow a = make_sphere(Vec3(0, 0, 0), 1.0, 24, 40, "A");
  const Tow b = make_sphere(Vec3(0.9, 0.37, -0.21), 0.8, 30, 36, "B");
  const Tow c = make_sphere(Vec3(-0.3, -0.25, 0.4), 0.5, 16, 20, "C");  // partly inside A
  for (auto [x, y] : {std::pair{&a, &b}, std::pair{&a, &c}, std::pair{&b, &c}}) {
    const PairDepth d = pair_depth(*x, *y, curves_of(*x, *y));
    const Side ox = oracle_side(*x, *y), oy = oracle_side(*y, *x);
    expect_count(d.inside_a, ox, x->name + " in " + y->name);
    expect_count(d.inside_b, oy, y->name + " in " + x->name);
    EXPECT_NEAR(d.depth_a, ox.depth, 1e-12);
    EXPECT_NEAR(d.depth_b, oy.depth, 1e-12);
    EXPECT_EQ(d.undecided, 0);
  }
}

// The deepest vertex and its depth, bit for bit, against every vertex of A
// measured to the end (no early stop) and classified by CGAL: the visiting
// order (deepest layers first, searches stopped below the running maximum)
// must not change either, ties included (the smallest index wins).
TEST(Depth, DeepestVertexAndDepthEqualAFullScan) {
  // The deepest vertex of x in y by brute force: every vertex of x that CGAL
  // puts inside y, measured to the end.
  auto full_scan = [](const Tow& x, const Tow& y) {
    Mesh my = to_mesh(y);
    Tree tree(faces(my).first, faces(my).second, my);
    CGAL::Side_of_triangle_mesh<Mesh, K> side(tree);
    const TriangleTree ty = build_triangle_tree(y);
    std::pair<double, int32_t> best{0.0, -1};
    for (size_t v = 0; v < x.vertices.size(); ++v) {
      const Vec3& p = x.vertices[v];
      if (side(K::Point_3(p.x(), p.y(), p.z())) != CGAL::ON_BOUNDED_SIDE) continue;
      const double dist = distance_to_surface(y, ty, p);
      if (dist > best.first) best = {dist, static_cast<int32_t>(v)};
    }
    return best;
  };
  const Tow a = make_sphere(Vec3(0, 0, 0), 1.0, 24, 40, "A");
  const Tow c = make_cube(Vec3(0.3, -0.4, -0.45), 0.9);
  std::vector<Tow> others = {make_sphere(Vec3(0.9, 0.37, -0.21), 0.8, 30, 36, "B")};
  // Spheres at other depths and resolutions: shallow and deep overlaps,
  // coarser and finer than A.
  for (int k = 0; k < 8; ++k) {
    const double t = k / 7.0;
    others.push_back(make_sphere(Vec3(0.6 + 0.9 * t, 0.3 - 0.5 * t, 0.1 * k - 0.35), 0.5 + 0.4 * t, 10 + 4 * k,
                                 16 + 3 * k, "B" + std::to_string(k)));
  }
  others.push_back(c);
  int64_t bounded = 0;
  for (const Tow& o : others) {
    for (auto [x, y] : {std::pair{&a, &o}, std::pair{&o, &a}}) {
      const PairDepth d = pair_depth(*x, *y, curves_of(*x, *y));
      bounded += d.bounded;
      const auto [best, deepest] = full_scan(*x, *y);
      ASSERT_GT(deepest, -1) << x->name << " in " << y->name;
      EXPECT_EQ(d.depth_a, best) << x->name << " in " << y->name;
      EXPECT_EQ(d.deepest_a, deepest) << x->name << " in " << y->name;
    }
  }
  // The comparison covers vertices settled by a neighbour's bound, with no
  // search of their own.
  EXPECT_GT(bounded, 0);
  // Ties: a cube through a cube's face centre; the four corners of the
  // inner face lie equally deep: the smallest index is named.
  const Tow big = make_cube(Vec3(0, 0, 0), 1.0), probe = make_cube(Vec3(0.25, 0.25, 0.75), 0.5);
  const PairDepth t = pair_depth(probe, big, curves_of(probe, big));
  const TriangleTree tb = build_triangle_tree(big);
  int32_t first = -1;
  for (size_t v = 0; v < probe.vertices.size() && first < 0; ++v) {
    if (probe.vertices[v].z() < 1 && distance_to_surface(big, tb, probe.vertices[v]) == t.depth_a) {
      first = static_cast<int32_t>(v);
    }
  }
  EXPECT_EQ(t.depth_a, 0.25);
  EXPECT_EQ(t.deepest_a, first);
}

// The bound that lets a vertex skip its search is sound: every vertex of A
// inside B settled by a neighbour's bound is within that bound of B's
// surface (a full search from no hint), and the bound is below the maximum.
// Spheres at several depths and resolutions, each vertex classified on its
// own (per_vertex: no cut edges needed).
TEST(Depth, EveryBoundedVertexIsWithinItsBound) {
  const Tow a = make_sphere(Vec3(0, 0, 0), 1.0, 30, 48, "A");
  std::vector<Tow> others;
  for (int k = 0; k < 6; ++k) {
    const double t = k / 5.0;
    others.push_back(make_sphere(Vec3(0.7 + 0.8 * t, 0.2 - 0.3 * t, 0.05 * k), 0.45 + 0.5 * t, 12 + 5 * k,
                                 20 + 4 * k, "B" + std::to_string(k)));
  }
  int64_t checked = 0;
  for (const Tow& o : others) {
    for (auto [x, y] : {std::pair{&a, &o}, std::pair{&o, &a}}) {
      const TriangleTree tx = build_triangle_tree(*x), ty = build_triangle_tree(*y);
      InsideScratch scratch;
      std::vector<std::pair<int32_t, double>> log;
      scratch.bounded_log = &log;
      const InsideResult r = vertices_inside(*x, tx, *y, ty, {}, {}, scratch, true);
      EXPECT_EQ(r.bounded, static_cast<int64_t>(log.size()));
      for (const auto& [v, bound] : log) {
        EXPECT_LE(distance_to_surface(*y, ty, x->vertices[v]), bound) << x->name << " in " << y->name << ", vertex " << v;
        EXPECT_LT(bound, r.max_depth) << x->name << " in " << y->name << ", vertex " << v;
      }
      checked += static_cast<int64_t>(log.size());
    }
  }
  EXPECT_GT(checked, 100);
}

// A tree in another order (the self-check's, say) gives the same distances
// bit for bit and classifications; a list that is not a permutation is refused.
TEST(Inside, TreeInAGivenOrderGivesTheSameAnswers) {
  const Tow s = make_sphere(Vec3(0.1, -0.2, 0.3), 1.0, 20, 30, "S");
  const auto nf = static_cast<int32_t>(s.triangles.size());
  std::vector<int32_t> reversed(nf);
  for (int32_t f = 0; f < nf; ++f) reversed[f] = nf - 1 - f;
  const TriangleTree morton = build_triangle_tree(s), other = build_triangle_tree(s, reversed);
  EXPECT_EQ(other.order, reversed);
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(std::sin(0.37 * i) * 1.3, std::cos(0.91 * i) * 1.2, std::sin(1.7 * i + 0.2) * 1.1);
    EXPECT_EQ(distance_to_surface(s, morton, p), distance_to_surface(s, other, p)) << i;
    EXPECT_EQ(classify_point(s, morton, p), classify_point(s, other, p)) << i;
  }
  std::vector<int32_t> repeat = reversed;
  repeat[0] = repeat[1];
  EXPECT_THROW(build_triangle_tree(s, repeat), Error);
  EXPECT_THROW(build_triangle_tree(s, std::vector<int32_t>(reversed.begin(), reversed.end() - 1)), Error);
}

TEST(Inside, ClassifyPointOnCubeIncludingDegenerateRays) {
  const Tow cube = make_cube(Vec3(0, 0, 0), 1.0);
  const TriangleTree tree = build_triangle_tree(cube);
  EXPECT_EQ(classify_point(cube, tree, Vec3(0.5, 0.5, 0.5)), PointSide::kInside);
  EXPECT_EQ(classify_point(cube, tree, Vec3(1.5, 0.5, 0.5)), PointSide::kOutside);
  EXPECT_EQ(classify_point(cube, tree, Vec3(1.0, 0.5, 0.5)), PointSide::kOnSurface);
  EXPECT_EQ(classify_point(cube, tree, Vec3(1.0, 1.0, 1.0)), PointSide::kOnSurface);  // a corner
  EXPECT_EQ(classify_point(cube, tree, Vec3(0.5, 0.5, 1.0)), PointSide::kOnSurface);  // a diagonal
  // Points in the planes of faces, outside the cube.
  EXPECT_EQ(classify_point(cube, tree, Vec3(1.0, 2.0, 0.5)), PointSide::kOutside);
  EXPECT_EQ(classify_point(cube, tree, Vec3(0.5, 0.5, 0.999999)), PointSide::kInside);
  EXPECT_NEAR(distance_to_surface(cube, tree, Vec3(0.5, 0.5, 0.9)), 0.1, 1e-15);
  EXPECT_DOUBLE_EQ(distance_to_surface(cube, tree, Vec3(2.0, 0.5, 0.5)), 1.0);
}

TEST(Inside, TreeOverManyTrianglesAgreesWithBruteForce) {
  const Tow s = make_sphere(Vec3(0.1, 0.2, 0.3), 1.0, 40, 64);  // 5000 triangles
  const TriangleTree tree = build_triangle_tree(s);
  EXPECT_GT(tree.nodes.size(), 200u);  // many levels
  std::vector<Vec3> points;
  for (int i = 0; i < 200; ++i) {
    points.emplace_back(std::sin(i * 1.3) * 1.5, std::cos(i * 0.7) * 1.5, std::sin(i * 0.31 + 1) * 1.5);
  }
  points.push_back(s.vertices[5]);  // on the surface: 0
  std::vector<double> brute(points.size(), std::numeric_limits<double>::infinity());
  for (const Tri& f : s.triangles) {
    Tow one;
    one.vertices = {s.vertices[f[0]], s.vertices[f[1]], s.vertices[f[2]]};
    one.triangles = {{0, 1, 2}};
    const TriangleTree t1 = build_triangle_tree(one);
    for (size_t i = 0; i < points.size(); ++i) {
      brute[i] = std::min(brute[i], distance_to_surface(one, t1, points[i]));
    }
  }
  for (size_t i = 0; i < points.size(); ++i) {
    int32_t hint = i % 7 == 0 ? -1 : 17;
    EXPECT_EQ(distance_to_surface(s, tree, points[i], &hint), brute[i]) << i;
    // A stop distance below the answer leaves it exact; one above it may end
    // the search early with any distance in [answer, stop).
    EXPECT_EQ(distance_to_surface(s, tree, points[i], nullptr, 0.5 * brute[i]), brute[i]) << i;
    EXPECT_EQ(distance_to_surface(s, tree, points[i], nullptr, brute[i]), brute[i]) << i;
    const double early = distance_to_surface(s, tree, points[i], nullptr, 2 * brute[i] + 1e-3);
    EXPECT_GE(early, brute[i]) << i;
    EXPECT_LT(early, 2 * brute[i] + 1e-3) << i;
    // A stop one ulp above the answer: whatever ends the search reads as
    // below the stop (never the stop itself), and only the answer is there.
    const double up = std::nextafter(brute[i], 1e300);
    const double r = distance_to_surface(s, tree, points[i], nullptr, up);
    EXPECT_LT(r, up) << i;
    EXPECT_EQ(r, brute[i]) << i;
  }
  EXPECT_EQ(brute.back(), 0.0);
}

// A tree's boxes are the triangles' double boxes rounded outward to floats:
// single-triangle tows (the root is the triangle's box) with coordinates of
// every kind: exact floats, doubles just above and below a float, halfway
// cases, tiny, subnormal and huge magnitudes, both signs, zeros. The oracle
// rounds with nextafter from the nearest float.
TEST(Inside, TreeBoxesAreTheOutwardRoundedBoxes) {
  auto down = [](double x) {
    float f = static_cast<float>(x);
    if (double{f} > x) f = std::nextafter(f, -INFINITY);
    return f;
  };
  auto up = [](double x) {
    float f = static_cast<float>(x);
    if (double{f} < x) f = std::nextafter(f, INFINITY);
    return f;
  };
  std::vector<double> values = {0.0, -0.0, 1.0, -1.0, 0.1, -0.1, 1e-40, -1e-40, 1e-46, -1e-46, 3e38, -3e38,
                                std::numeric_limits<float>::max(), -std::numeric_limits<float>::max()};
  for (double base : {1.0, 3.0, 1e-3, 12345.678, 1e20}) {
    const double f = static_cast<float>(base);
    const double ulp = std::nextafter(static_cast<float>(base), INFINITY) - f;
    for (double x : {f, std::nextafter(f, 0.0), std::nextafter(f, 1e300), f + ulp / 2, f - ulp / 2}) {
      values.push_back(x), values.push_back(-x);
    }
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int i = 0; i < 300; ++i) values.push_back(u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20));
  int64_t checked = 0;
  for (size_t i = 0; i + 8 < values.size(); ++i) {
    Tow t;
    t.vertices = {Vec3(values[i], values[i + 1], values[i + 2]), Vec3(values[i + 3], values[i + 4], values[i + 5]),
                  Vec3(values[i + 6], values[i + 7], values[i + 8])};
    t.triangles = {{0, 1, 2}};
    const TriangleTree tree = build_triangle_tree(t);
    ASSERT_EQ(tree.nodes.size(), 1u);
    for (int k = 0; k < 3; ++k) {
      const double lo = std::min({t.vertices[0][k], t.vertices[1][k], t.vertices[2][k]});
      const double hi = std::max({t.vertices[0][k], t.vertices[1][k], t.vertices[2][k]});
      EXPECT_EQ(std::bit_cast<uint32_t>(tree.root().lo[k]), std::bit_cast<uint32_t>(down(lo))) << i << " " << lo;
      EXPECT_EQ(std::bit_cast<uint32_t>(tree.root().hi[k]), std::bit_cast<uint32_t>(up(hi))) << i << " " << hi;
      ++checked;
    }
  }
  EXPECT_GT(checked, 900);
}

// The tree build converts in directed rounding modes: it gives the same tree
// whatever the caller's mode and hands that mode back.
TEST(Inside, TreeBuildKeepsTheCallersRoundingMode) {
  const Tow s = make_sphere(Vec3(0.1, 0.2, 0.3), 1.0, 24, 40);
  ASSERT_EQ(std::fegetround(), FE_TONEAREST);
  const TriangleTree want = build_triangle_tree(s);
  EXPECT_EQ(std::fegetround(), FE_TONEAREST);
  for (const int mode : {FE_TOWARDZERO, FE_UPWARD, FE_DOWNWARD}) {
    std::fesetround(mode);
    const TriangleTree got = build_triangle_tree(s);
    const int after = std::fegetround();
    std::fesetround(FE_TONEAREST);
    EXPECT_EQ(after, mode);
    EXPECT_EQ(got.order, want.order);
    ASSERT_EQ(got.nodes.size(), want.nodes.size());
    for (size_t id = 0; id < got.nodes.size(); ++id) {
      EXPECT_EQ(std::memcmp(&got.nodes[id], &want.nodes[id], sizeof(TriangleTree::Node)), 0) << mode << " " << id;
    }
  }
}

// The depth pass's search from a hint slot (its leaf, then upwards through
// each ancestor's other subtrees) against brute force, from every kind of
// start: no hint, the first and last slots, slots in the middle of the
// tree, the nearest triangle's own slot; run to the end it finds the nearest
// distance bit for bit, and stopped it keeps the stop contract.
TEST(Inside, SearchUpwardsFromAHintSlotAgreesWithBruteForce) {
  const Tow s = make_sphere(Vec3(0.1, 0.2, 0.3), 1.0, 40, 64);  // 5000 triangles
  const TriangleTree tree = build_triangle_tree(s);
  ASSERT_GT(tree.nodes.size(), 200u);
  std::vector<int32_t> slot_of(s.triangles.size());
  for (int32_t at = 0; at < tree.num_triangles; ++at) slot_of[tree.order[at]] = at;
  // Brute force: each triangle as a tow of its own (as the test above).
  std::vector<Tow> ones(s.triangles.size());
  std::vector<TriangleTree> one_trees;
  for (size_t f = 0; f < s.triangles.size(); ++f) {
    const Tri& t = s.triangles[f];
    ones[f].vertices = {s.vertices[t[0]], s.vertices[t[1]], s.vertices[t[2]]};
    ones[f].triangles = {{0, 1, 2}};
    one_trees.push_back(build_triangle_tree(ones[f]));
  }
  int64_t checked = 0;
  for (int i = 0; i < 120; ++i) {
    // Points inside, outside and near the sphere.
    const double r = 0.2 + 0.012 * i;
    const Vec3 p = Vec3(0.1, 0.2, 0.3) + r * Vec3(std::sin(i * 1.3) * std::cos(i * 0.4),
                                                  std::sin(i * 1.3) * std::sin(i * 0.4), std::cos(i * 1.3));
    double brute = std::numeric_limits<double>::infinity();
    int32_t nearest = -1;
    for (size_t f = 0; f < ones.size(); ++f) {
      const double d = distance_to_surface(ones[f], one_trees[f], p);
      if (d < brute) brute = d, nearest = static_cast<int32_t>(f);
    }
    const int32_t n = tree.num_triangles;
    for (int32_t start : {-1, 0, n - 1, n / 2, (i * 977) % n, (i * 31 + 5) % n, slot_of[nearest]}) {
      int32_t slot = start;
      EXPECT_EQ(detail::distance_from_slot(s, tree, p, slot, 0), brute) << i << " from " << start;
      ASSERT_GE(slot, 0);
      ASSERT_LT(slot, n);
      slot = start;
      EXPECT_EQ(detail::distance_from_slot(s, tree, p, slot, brute), brute) << i << " from " << start;
      slot = start;
      const double up = std::nextafter(brute, 1e300);
      EXPECT_EQ(detail::distance_from_slot(s, tree, p, slot, up), brute) << i << " from " << start;
      slot = start;
      const double stop = 1.5 * brute + 1e-3;
      const double early = detail::distance_from_slot(s, tree, p, slot, stop);
      EXPECT_GE(early, brute) << i << " from " << start;
      EXPECT_LT(early, stop) << i << " from " << start;
      // The slot it ended on is a triangle, and the result bounds the
      // distance to it (the far-corner stop names the node's first one).
      ASSERT_GE(slot, 0);
      ASSERT_LT(slot, n);
      const auto f = static_cast<size_t>(tree.order[static_cast<size_t>(slot)]);
      EXPECT_LE(distance_to_surface(ones[f], one_trees[f], p), early * (1 + 1e-12)) << i << " from " << start;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 120 * 7);
}

// --- TexGen sets ------------------------------------------------------------------

struct SetFigures {
  double max_depth = 0;
  int64_t inside = 0;
  std::vector<PairDepth> pairs;
  std::vector<double> detect_depths;
};

SetFigures depths_of(const std::vector<Tow>& tows) {
  DetectResult r = detect(tows);
  SetFigures f;
  for (const PairCurves& p : r.pairs) f.detect_depths.push_back(p.max_depth);
  DepthSummary s = compute_depths(tows, r.pairs);
  f.inside = s.inside_vertices;
  f.pairs = s.pairs;
  for (const PairCurves& p : r.pairs) f.max_depth = std::max(f.max_depth, p.max_depth);
  EXPECT_EQ(s.undecided, 0);
  // Every pair against the CGAL oracle (pairs not computed must be so
  // because they do not cross; their oracle depth is then 0 as well here).
  for (size_t k = 0; k < r.pairs.size(); ++k) {
    const Tow& a = tows[r.pairs[k].tow_a];
    const Tow& b = tows[r.pairs[k].tow_b];
    const Side oa = oracle_side(a, b), ob = oracle_side(b, a);
    expect_count(s.pairs[k].inside_a, oa, "pair " + std::to_string(k) + " a in b");
    expect_count(s.pairs[k].inside_b, ob, "pair " + std::to_string(k) + " b in a");
    EXPECT_NEAR(s.pairs[k].depth_a, oa.depth, 1e-12) << k;
    EXPECT_NEAR(s.pairs[k].depth_b, ob.depth, 1e-12) << k;
  }
  return f;
}

void expect_same(const SetFigures& x, const SetFigures& y) {
  ASSERT_EQ(x.pairs.size(), y.pairs.size());
  EXPECT_EQ(x.detect_depths, y.detect_depths);
  for (size_t k = 0; k < x.pairs.size(); ++k) {
    EXPECT_EQ(x.pairs[k].depth_a, y.pairs[k].depth_a);
    EXPECT_EQ(x.pairs[k].depth_b, y.pairs[k].depth_b);
    EXPECT_EQ(x.pairs[k].inside_a, y.pairs[k].inside_a);
    EXPECT_EQ(x.pairs[k].inside_b, y.pairs[k].inside_b);
    EXPECT_EQ(x.pairs[k].deepest_a, y.pairs[k].deepest_a);
    EXPECT_EQ(x.pairs[k].deepest_b, y.pairs[k].deepest_b);
  }
}

// TexGen's interference check (surface points of one tow inside another):
// plain weave 0.1016 (4028 points), twill 0.090 (5428), refined 0.
TEST(DepthTexGen, MatchesTexGenAndOracleAtOneAndTwoThreads) {
  struct Case {
    std::string set;
    int tows;
    double texgen_depth;
  };
  for (const Case& c : {Case{"plain_weave_2x2", 4, 0.1016}, Case{"twill_2_2_4x4", 8, 0.090},
                        Case{"plain_weave_2x2_texgen_refined", 4, 0.0}}) {
    const std::vector<Tow> tows = read_texgen(c.set, c.tows);
    SetFigures one, two;
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
      one = depths_of(tows);
    }
    {
      tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
      two = depths_of(tows);
    }
    expect_same(one, two);
    std::printf("%s: max depth %.6f (TexGen %.4f), %lld vertices inside another tow\n",
                c.set.c_str(), one.max_depth, c.texgen_depth, static_cast<long long>(one.inside));
    if (c.texgen_depth == 0) {
      EXPECT_EQ(one.max_depth, 0);
    } else {
      EXPECT_NEAR(one.max_depth, c.texgen_depth, 0.05 * c.texgen_depth) << c.set;
    }
  }
}

}  // namespace
}  // namespace rve::parallel

namespace rve::parallel {
namespace {

// The clipped sets (coplanar cut faces on the cell's faces, zero-area fill
// triangles, several shells per tow) run to the end, every region decided,
// the same at 1 and 2 threads; their deepest point is the raw set's (the
// clipping cuts crossings only at the cell faces), within the copies' rounding.
TEST(DepthTexGen, ClippedPlainWeaveRunsAndMatchesRaw) {
  std::vector<Tow> tows;
  for (int i = 0; i < 4; ++i) {
    tows.push_back(read_stl(test::data_path("texgen/plain_weave_2x2/clipped/yarn_" + std::to_string(i) + ".stl")));
  }
  DepthSummary one, two;
  double max_one = 0, max_two = 0;
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
    DetectResult r = detect(tows);
    one = compute_depths(tows, r.pairs);
    for (const PairCurves& p : r.pairs) max_one = std::max(max_one, p.max_depth);
  }
  {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 2);
    DetectResult r = detect(tows);
    two = compute_depths(tows, r.pairs);
    for (const PairCurves& p : r.pairs) max_two = std::max(max_two, p.max_depth);
  }
  EXPECT_EQ(one.undecided, 0);
  EXPECT_EQ(one.inside_vertices, two.inside_vertices);
  EXPECT_EQ(max_one, max_two);
  std::printf("clipped plain_weave_2x2: max depth %.6f, %lld inside vertices, %lld ray tests\n", max_one,
              static_cast<long long>(one.inside_vertices), static_cast<long long>(one.ray_tests));
  EXPECT_GT(one.inside_vertices, 0);
  EXPECT_NEAR(max_one, 0.101758, 0.002);
}

}  // namespace
}  // namespace rve::parallel
