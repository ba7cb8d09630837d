#include "core/tri_tri.h"

#include "core/predicates.h"

#include <gtest/gtest.h>

#include <random>

namespace rve {
namespace {

struct Tri3 {
  Vec3 p[3];
  TriRef ref(int32_t base, int32_t f) const {
    return {{&p[0], &p[1], &p[2]}, {base, base + 1, base + 2}, f};
  }
};

TEST(Orient3d, SignConvention) {
  // d above the CCW (seen from +z) triangle abc -> +1.
  EXPECT_EQ(orient3d({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}), 1);
  EXPECT_EQ(orient3d({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, -1}), -1);
  EXPECT_EQ(orient3d({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.3, 0.3, 0}), 0);
}

TEST(TriTri, ProperCrossingHasEdgeFaceEndpointsOrderedAlongNormalCross) {
  Tri3 a{{{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}}};        // z = 0, normal +z
  Tri3 b{{{0.1, -0.5, -1}, {0.1, -0.5, 1}, {0.1, 0.5, 1}}};  // plane x = 0.1
  TriTriResult r = intersect_triangles(a.ref(0, 0), b.ref(10, 7));
  ASSERT_EQ(r.kind, TriTriKind::kCrossing);
  // Both endpoints: an edge of B piercing A's interior (B's interval lies inside A's).
  EXPECT_EQ(r.p.on_a, Simplex::face(0));
  EXPECT_EQ(r.q.on_a, Simplex::face(0));
  EXPECT_EQ(r.p.on_b.dim, 1);
  EXPECT_EQ(r.q.on_b.dim, 1);
  Vec3 va[3] = {a.p[0], a.p[1], a.p[2]};
  Tri fa[1] = {{0, 1, 2}};
  Vec3 vb[13];
  for (int i = 0; i < 3; ++i) vb[10 + i] = b.p[i];
  Tri fb[8];
  fb[7] = {10, 11, 12};
  Vec3 p = construct_point(r.p, va, fa, vb, fb);
  Vec3 q = construct_point(r.q, va, fa, vb, fb);
  // nA x nB = (0,0,1) x (nB) where nB points along -x or +x: the segment runs along y.
  Vec3 na = (a.p[1] - a.p[0]).cross(a.p[2] - a.p[0]);
  Vec3 nb = (b.p[1] - b.p[0]).cross(b.p[2] - b.p[0]);
  EXPECT_GT((q - p).dot(na.cross(nb)), 0);
  EXPECT_NEAR(p.z(), 0, 1e-15);
  EXPECT_NEAR(q.z(), 0, 1e-15);
  EXPECT_NEAR((q - p).norm(), 0.5, 1e-12);
}

TEST(TriTri, SeparatedAndCoplanarAndTouching) {
  Tri3 a{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}};
  Tri3 far{{{0, 0, 1}, {1, 0, 1}, {0, 1, 1}}};
  EXPECT_EQ(intersect_triangles(a.ref(0, 0), far.ref(3, 1)).kind, TriTriKind::kDisjoint);
  Tri3 cop{{{0.2, 0.2, 0}, {2, 0.2, 0}, {0.2, 2, 0}}};
  EXPECT_EQ(intersect_triangles(a.ref(0, 0), cop.ref(3, 1)).kind, TriTriKind::kCoplanar);
  Tri3 cop_far{{{2, 2, 0}, {3, 2, 0}, {2, 3, 0}}};
  EXPECT_EQ(intersect_triangles(a.ref(0, 0), cop_far.ref(3, 1)).kind, TriTriKind::kDisjoint);
  // A vertex of b exactly on a's face, b otherwise above: a touching point.
  Tri3 tip{{{0.25, 0.25, 0}, {0.25, 0.25, 1}, {1, 1, 1}}};
  EXPECT_EQ(intersect_triangles(a.ref(0, 0), tip.ref(3, 1)).kind, TriTriKind::kTouching);
}

TEST(TriTri, EdgeInOtherPlaneIsOnEdgeWithSide) {
  Tri3 a{{{0, 0, 0}, {1, 0, 0}, {0.5, 0, 1}}};  // edge (0,1) lies in plane z = 0
  Tri3 b{{{-1, -1, 0}, {2, -1, 0}, {0.5, 2, 0}}};
  TriTriResult r = intersect_triangles(a.ref(0, 0), b.ref(3, 1));
  ASSERT_EQ(r.kind, TriTriKind::kOnEdgeA);
  EXPECT_EQ(r.side, 1);  // a's third vertex above b's plane (b's normal is +z)
  EXPECT_EQ(r.p.on_a.dim, 0);
  EXPECT_EQ(r.q.on_a.dim, 0);
  EXPECT_EQ(r.p.on_b, Simplex::face(1));
}

TEST(TriTri, EdgeThroughEdgeGivesEdgeEdgePoint) {
  // b's edge (b0, b1) crosses a's edge (a0, a1) exactly at (0.5, 0, 0).
  Tri3 a{{{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}}};
  Tri3 b{{{0.5, 0, -1}, {0.5, 0, 1}, {0.5, 1, 0.5}}};
  TriTriResult r = intersect_triangles(a.ref(0, 0), b.ref(3, 1));
  ASSERT_EQ(r.kind, TriTriKind::kCrossing);
  SymPoint ee{Simplex::edge(0, 1), Simplex::edge(3, 4)};
  EXPECT_TRUE(r.p == ee || r.q == ee);
}

// Random triangle pairs: the exact answer agrees with a straightforward
// floating-point computation wherever that is far from degenerate.
TEST(TriTri, AgreesWithFloatingPointOnRandomPairs) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int crossings = 0;
  for (int it = 0; it < 20000; ++it) {
    Tri3 a, b;
    for (auto& p : a.p) p = {u(rng), u(rng), u(rng)};
    for (auto& p : b.p) p = {u(rng), u(rng), u(rng)};
    TriTriResult r = intersect_triangles(a.ref(0, 0), b.ref(3, 1));
    // Reference: clip b's plane line against both triangles numerically.
    Vec3 na = (a.p[1] - a.p[0]).cross(a.p[2] - a.p[0]);
    Vec3 nb = (b.p[1] - b.p[0]).cross(b.p[2] - b.p[0]);
    Vec3 d = na.cross(nb);
    auto interval = [&](const Tri3& t, const Vec3& n0, const Vec3& o) {
      double lo = 1e300, hi = -1e300;
      for (int i = 0; i < 3; ++i) {
        const Vec3 &x = t.p[i], &y = t.p[(i + 1) % 3];
        double sx = (x - o).dot(n0), sy = (y - o).dot(n0);
        if ((sx < 0) != (sy < 0)) {
          Vec3 q = x + (sx / (sx - sy)) * (y - x);
          lo = std::min(lo, q.dot(d));
          hi = std::max(hi, q.dot(d));
        }
      }
      return std::make_pair(lo, hi);
    };
    auto [alo, ahi] = interval(a, nb, b.p[0]);
    auto [blo, bhi] = interval(b, na, a.p[0]);
    bool fp_cross = alo <= ahi && blo <= bhi && std::max(alo, blo) < std::min(ahi, bhi);
    double margin = std::min(ahi, bhi) - std::max(alo, blo);
    if (std::abs(margin) < 1e-9 * d.norm()) continue;  // near-degenerate: no reference
    EXPECT_EQ(r.kind == TriTriKind::kCrossing, fp_cross) << "iteration " << it;
    if (fp_cross && r.kind == TriTriKind::kCrossing) {
      ++crossings;
      Vec3 va[3] = {a.p[0], a.p[1], a.p[2]};
      Vec3 vb[6];
      for (int i = 0; i < 3; ++i) vb[3 + i] = b.p[i];
      Tri fa[1] = {{0, 1, 2}}, fb[2] = {{0, 0, 0}, {3, 4, 5}};
      Vec3 p = construct_point(r.p, va, fa, vb, fb), q = construct_point(r.q, va, fa, vb, fb);
      EXPECT_NEAR(p.dot(d), std::max(alo, blo), 1e-9 * d.norm());
      EXPECT_NEAR(q.dot(d), std::min(ahi, bhi), 1e-9 * d.norm());
    }
  }
  EXPECT_GT(crossings, 1000);
}

}  // namespace
}  // namespace rve
