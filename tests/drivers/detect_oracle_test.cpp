// Detection against CGAL's PMP::surface_intersection, tow pair by tow pair, on
// constructed cases and the raw TexGen sets; detection alone on the clipped
// TexGen sets (CGAL throws or crashes there); and the same result, field by
// field and bit by bit, at 1 and 2 threads.
//
// Here because it needs detect (rve_parallel) and the mesh reader (rve_io),
// which only tests/drivers links together.
//
// The comparison rules (see tests/common/cgal_intersection.h for CGAL's side):
//   - a pair is excluded when its surfaces touch along a line or a region:
//     coplanar triangle pairs (counted here with the narrow phase over the
//     broad phase's candidates, since PairCurves::contacts does not separate
//     them from point contacts) or our touching_edge_segments > 0. CGAL
//     returns such contact as polylines of positive length and we do not, so
//     the lengths are not comparable;
//   - every other pair whose boxes overlap is compared, point contacts
//     included: a curve through a vertex or across an edge of the other tow
//     makes triangle pairs that touch at one point (PairCurves::contacts > 0),
//     and CGAL's zero-length polylines add nothing to its length. Our curve
//     length equals the total length of CGAL's polylines within 1e-9 relative,
//     and our closed-curve count equals CGAL's closed loops once its polylines
//     are joined end to end; our curves of such a pair are all closed (closed,
//     manifold tows). A pair without curves on our side has none on CGAL's;
//     it is a contact pair exactly when CGAL returned contact points.
#include "parallel/detect.h"

#include "cgal_intersection.h"
#include "core/generator.h"
#include "core/error.h"
#include "core/tri_tri.h"
#include "parallel/broad_phase.h"
#include "parallel/generate.h"
#include "io/mesh_formats.h"
#include "test_common.h"
#include "texgen_data.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace rve::parallel {
namespace {

namespace fs = std::filesystem;

// --- Data ----------------------------------------------------------------------

// The tows of one TexGen folder: yarn_<i>.stl in order of i, one tow per file.
std::vector<Tow> load_texgen(const std::string& folder) { return test::read_texgen(folder); }

DetectResult detect_with_threads(const std::vector<Tow>& tows, int threads) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  return detect(tows);
}

// --- Comparison with CGAL ------------------------------------------------------

struct OracleReport {
  int64_t overlapping = 0;        // tow pairs whose boxes overlap (all run through CGAL)
  int64_t compared_crossing = 0;  // compared, both report a crossing
  int64_t compared_with_points = 0;  // of those, with point contacts on our side
  int64_t compared_contact = 0;   // compared, no crossing, point contacts on both sides
  int64_t compared_disjoint = 0;  // compared, neither reports anything
  int64_t excluded = 0;           // excluded: coplanar triangles or touching edge segments
  int64_t ours_crossing = 0;      // pairs with curves (compared or not)
  int64_t cgal_crossing = 0;      // pairs with polylines of positive length (compared or not)
  double max_rel_diff = 0;        // over the compared crossing pairs
};

std::ostream& operator<<(std::ostream& os, const OracleReport& r) {
  return os << r.overlapping << " overlapping pairs: " << r.compared_crossing
            << " compared crossing (" << r.compared_with_points << " with point contacts) + "
            << r.compared_contact << " compared contact + " << r.compared_disjoint
            << " compared disjoint, " << r.excluded
            << " excluded (line or coplanar contact); crossing pairs: ours " << r.ours_crossing
            << ", CGAL " << r.cgal_crossing << "; max relative length difference "
            << r.max_rel_diff;
}

// Coplanar triangle pairs per tow pair (a < b), from the same broad and narrow
// phase detect uses.
std::map<std::pair<int32_t, int32_t>, int64_t> coplanar_counts(const std::vector<Tow>& tows) {
  std::map<std::pair<int32_t, int32_t>, int64_t> out;
  const BroadPhaseResult bp = broad_phase(tows);
  for (const TowPairCandidates& c : bp.pairs) {
    std::vector<int32_t> ta, tb;
    for (const CandidatePair& p : c.pairs) ta.push_back(p.tri_a), tb.push_back(p.tri_b);
    std::vector<PairHit> hits;
    intersect_candidates(tows[c.tow_a], tows[c.tow_b], ta.data(), tb.data(), ta.size(), hits);
    for (const PairHit& h : hits) out[{c.tow_a, c.tow_b}] += h.result.kind == TriTriKind::kCoplanar;
  }
  return out;
}

// Runs CGAL on every pair of tows whose boxes overlap and checks `ours` against
// it by the rules at the top of this file.
OracleReport compare_with_cgal(const std::vector<Tow>& tows, const DetectResult& ours,
                               const std::string& label) {
  std::map<std::pair<int32_t, int32_t>, const PairCurves*> by_pair;
  for (const PairCurves& p : ours.pairs) by_pair[{p.tow_a, p.tow_b}] = &p;
  EXPECT_TRUE(ours.skipped_pairs.empty()) << label;
  EXPECT_TRUE(ours.self_intersections.empty()) << label;
  const auto coplanar = coplanar_counts(tows);

  const PairCurves none;  // a pair without candidates: no curves, no contacts
  OracleReport rep;
  for (int32_t i = 0; i < static_cast<int32_t>(tows.size()); ++i) {
    for (int32_t j = i + 1; j < static_cast<int32_t>(tows.size()); ++j) {
      if (!tows[i].bounds().overlaps(tows[j].bounds())) continue;
      ++rep.overlapping;
      const std::string where = label + " pair (" + std::to_string(i) + ", " +
                                std::to_string(j) + ")";
      const auto it = by_pair.find({i, j});
      const PairCurves& p = it == by_pair.end() ? none : *it->second;
      const test::CgalIntersection c = test::cgal_surface_intersection(tows[i], tows[j]);
      if (!c.ok()) {  // CGAL gave no answer: a failure, and nothing to compare with
        ADD_FAILURE() << where << ": " << c.error;
        continue;
      }
      const bool ours_cross = !p.curves.empty();
      const bool cgal_cross = c.chains > 0;
      rep.ours_crossing += ours_cross;
      rep.cgal_crossing += cgal_cross;
      const auto cp = coplanar.find({i, j});
      const int64_t n_coplanar = cp == coplanar.end() ? 0 : cp->second;
      if (n_coplanar > 0 || p.touching_edge_segments > 0) {
        std::cout << "[excluded] " << where << ": " << n_coplanar << " coplanar triangle pairs, "
                  << p.touching_edge_segments << " touching edge segments; our length "
                  << p.length() << " in " << p.curves.size() << " curves, CGAL " << c.length
                  << " in " << c.polylines.size() << " polylines\n";
        ++rep.excluded;
        continue;
      }
      EXPECT_EQ(p.degenerate, 0) << where;
      EXPECT_EQ(ours_cross, cgal_cross) << where << ": our length " << p.length()
                                        << ", CGAL length " << c.length;
      if (!ours_cross && !cgal_cross) {
        const bool contact = p.contacts > 0;
        (contact ? rep.compared_contact : rep.compared_disjoint) += 1;
        EXPECT_EQ(c.length, 0.0) << where;
        EXPECT_EQ(contact, c.zero_length_polylines > 0)
            << where << ": our contacts " << p.contacts << ", CGAL points "
            << c.zero_length_polylines;
        EXPECT_EQ(p.status, contact ? PairStatus::kContact : PairStatus::kDisjoint) << where;
        continue;
      }
      ++rep.compared_crossing;
      rep.compared_with_points += p.contacts > 0;
      const double rel = std::abs(p.length() - c.length) / std::max(p.length(), c.length);
      rep.max_rel_diff = std::max(rep.max_rel_diff, rel);
      EXPECT_LE(rel, 1e-9) << where << ": our length " << p.length() << ", CGAL length "
                           << c.length;
      EXPECT_EQ(p.closed_curves(), c.closed_loops)
          << where << ": CGAL gave " << c.polylines.size() << " polylines, " << c.chains
          << " chains, " << c.open_chains << " open, " << c.branch_points << " branch points";
      EXPECT_EQ(p.closed_curves(), static_cast<int64_t>(p.curves.size())) << where;
      EXPECT_EQ(p.status, PairStatus::kIntersecting) << where;
    }
  }
  std::cout << "[oracle] " << label << ": " << rep << "\n";
  return rep;
}

// --- Same result at any thread count -------------------------------------------

uint64_t bits(double x) { return std::bit_cast<uint64_t>(x); }

void expect_same_bits(const Vec3& x, const Vec3& y, const std::string& where) {
  for (int k = 0; k < 3; ++k) EXPECT_EQ(bits(x[k]), bits(y[k])) << where << " coordinate " << k;
}

void expect_same_box(const Box3& x, const Box3& y, const std::string& where) {
  expect_same_bits(x.min, y.min, where + " box min");
  expect_same_bits(x.max, y.max, where + " box max");
}

void expect_same_pair(const PairCurves& x, const PairCurves& y, const std::string& where) {
  EXPECT_EQ(x.tow_a, y.tow_a) << where;
  EXPECT_EQ(x.tow_b, y.tow_b) << where;
  EXPECT_EQ(x.points, y.points) << where;
  ASSERT_EQ(x.positions.size(), y.positions.size()) << where;
  for (size_t i = 0; i < x.positions.size(); ++i) {
    expect_same_bits(x.positions[i], y.positions[i], where + " position " + std::to_string(i));
  }
  ASSERT_EQ(x.segments.size(), y.segments.size()) << where;
  for (size_t i = 0; i < x.segments.size(); ++i) {
    const CurveSegment &s = x.segments[i], &t = y.segments[i];
    EXPECT_TRUE(s.p == t.p && s.q == t.q && s.tri_a == t.tri_a && s.tri_b == t.tri_b)
        << where << " segment " << i;
  }
  ASSERT_EQ(x.curves.size(), y.curves.size()) << where;
  for (size_t i = 0; i < x.curves.size(); ++i) {
    const Curve &c = x.curves[i], &d = y.curves[i];
    const std::string cw = where + " curve " + std::to_string(i);
    EXPECT_EQ(c.points, d.points) << cw;
    EXPECT_EQ(c.segments, d.segments) << cw;
    EXPECT_EQ(c.closed, d.closed) << cw;
    EXPECT_EQ(c.open_reason, d.open_reason) << cw;
    EXPECT_EQ(bits(c.length), bits(d.length)) << cw;
    expect_same_box(c.box, d.box, cw);
    EXPECT_EQ(c.crossed_a, d.crossed_a) << cw;
    EXPECT_EQ(c.crossed_b, d.crossed_b) << cw;
  }
  EXPECT_EQ(x.contacts, y.contacts) << where;
  EXPECT_EQ(x.degenerate, y.degenerate) << where;
  EXPECT_EQ(x.touching_edge_segments, y.touching_edge_segments) << where;
  EXPECT_EQ(x.status, y.status) << where;
  EXPECT_EQ(bits(x.max_depth), bits(y.max_depth)) << where;
  EXPECT_EQ(x.crossed_a, y.crossed_a) << where;
  EXPECT_EQ(x.crossed_b, y.crossed_b) << where;
}

void expect_same_result(const DetectResult& x, const DetectResult& y, const std::string& label) {
  EXPECT_EQ(x.candidate_tow_pairs, y.candidate_tow_pairs) << label;
  EXPECT_EQ(x.candidate_triangle_pairs, y.candidate_triangle_pairs) << label;
  ASSERT_EQ(x.pairs.size(), y.pairs.size()) << label;
  for (size_t k = 0; k < x.pairs.size(); ++k) {
    expect_same_pair(x.pairs[k], y.pairs[k], label + " pair #" + std::to_string(k));
  }
  ASSERT_EQ(x.junctions.size(), y.junctions.size()) << label;
  for (size_t k = 0; k < x.junctions.size(); ++k) {
    const Junction &u = x.junctions[k], &w = y.junctions[k];
    const std::string jw = label + " junction " + std::to_string(k);
    EXPECT_TRUE(u.tow == w.tow && u.triangle == w.triangle && u.pair_1 == w.pair_1 &&
                u.pair_2 == w.pair_2)
        << jw;
    expect_same_bits(u.position, w.position, jw);
  }
  ASSERT_EQ(x.self_intersections.size(), y.self_intersections.size()) << label;
  for (size_t k = 0; k < x.self_intersections.size(); ++k) {
    const SelfIntersection &u = x.self_intersections[k], &w = y.self_intersections[k];
    EXPECT_TRUE(u.tow == w.tow && u.triangle_pairs == w.triangle_pairs &&
                u.examples == w.examples)
        << label << " self-intersection " << k;
  }
  EXPECT_EQ(x.skipped_pairs, y.skipped_pairs) << label;
}

// --- The joining convention on constructed polylines ----------------------------

std::vector<Vec3> square_side(int side, double z = 0) {
  const Vec3 c[4] = {{0, 0, z}, {1, 0, z}, {1, 1, z}, {0, 1, z}};
  return {c[side], c[(side + 1) % 4]};
}

TEST(CgalPolylines, LoopSplitIntoPiecesIsOneClosedLoop) {
  test::CgalIntersection s;
  // A unit square in four pieces, given out of order and one of them reversed.
  std::vector<std::vector<Vec3>> pl = {square_side(2), square_side(0), square_side(3),
                                       square_side(1)};
  std::reverse(pl[1].begin(), pl[1].end());
  test::summarize_polylines(pl, 1e-12, s);
  EXPECT_EQ(s.chains, 1);
  EXPECT_EQ(s.closed_loops, 1);
  EXPECT_EQ(s.open_chains, 0);
  EXPECT_EQ(s.branch_points, 0);
  EXPECT_DOUBLE_EQ(s.length, 4.0);
}

TEST(CgalPolylines, EndsWithinToleranceJoinAndFartherDoNot) {
  std::vector<std::vector<Vec3>> pl = {square_side(0), square_side(1), square_side(2),
                                       square_side(3)};
  pl[3].back() += Vec3(5e-13, 0, 0);  // the loop's closing point, off by 5e-13
  test::CgalIntersection s;
  test::summarize_polylines(pl, 1e-12, s);
  EXPECT_EQ(s.closed_loops, 1);
  test::summarize_polylines(pl, 1e-13, s);
  EXPECT_EQ(s.closed_loops, 0);
  EXPECT_EQ(s.open_chains, 1);
}

TEST(CgalPolylines, SingleClosedPolylinePointsAndBranches) {
  // One polyline closing on itself; a contact point; a second loop through a
  // branch point: a square plus its diagonal (two points of degree 3).
  std::vector<std::vector<Vec3>> pl = {{{0, 0, 5}, {1, 0, 5}, {1, 1, 5}, {0, 0, 5}},
                                       {{3, 3, 3}},
                                       {{3, 3, 3}, {3, 3, 3}}};
  for (int k = 0; k < 4; ++k) pl.push_back(square_side(k, 9));
  pl.push_back({{0, 0, 9}, {1, 1, 9}});
  test::CgalIntersection s;
  test::summarize_polylines(pl, 1e-12, s);
  EXPECT_EQ(s.zero_length_polylines, 2);
  EXPECT_EQ(s.chains, 2);
  EXPECT_EQ(s.closed_loops, 1);
  EXPECT_EQ(s.branch_points, 2);
  EXPECT_EQ(s.open_chains, 0);
}

// --- Constructed cases ----------------------------------------------------------

// A tetrahedron with apex `apex` below a base triangle 0.6 higher, outward.
Tow make_down_tetra(const Vec3& apex) {
  Tow t;
  t.name = "tetra";
  t.vertices = {apex, apex + Vec3(-0.3, -0.2, 0.6), apex + Vec3(0.4, -0.1, 0.6),
                apex + Vec3(-0.1, 0.4, 0.6)};
  t.triangles = {{0, 2, 1}, {0, 3, 2}, {0, 1, 3}, {1, 2, 3}};
  // Outward: the signed volume of each face with the centroid is negative.
  const Vec3 c = (t.vertices[0] + t.vertices[1] + t.vertices[2] + t.vertices[3]) / 4;
  for (Tri& f : t.triangles) {
    const Vec3 &p = t.vertices[f[0]], &q = t.vertices[f[1]], &r = t.vertices[f[2]];
    if ((q - p).cross(r - p).dot(c - p) > 0) std::swap(f[1], f[2]);
  }
  return t;
}

// Crossings with known answers, compared with CGAL. Some are degenerate on
// purpose: the bar's and the posts' long edges run through the cube's face
// diagonals (make_box splits each face along lo-hi), so the curves pass through
// edge-edge points where triangle pairs only touch; the contact cases touch at
// a vertex (compared: both sides report contact and no curve) or along a face
// (excluded: CGAL returns coplanar contact as polylines).
TEST(DetectOracle, ConstructedCasesAgreeWithCgal) {
  struct Case {
    std::string name;
    std::vector<Tow> tows;
    int64_t crossing_pairs;  // pairs with a crossing, known by construction
    int64_t closed_curves;   // in all, known by construction
    int64_t contact_pairs;   // pairs that only touch
    int64_t excluded;        // pairs that touch along a face
  };
  std::vector<Case> cases;
  cases.push_back({"offset cubes",
                   {test::make_cube(Vec3::Zero(), 1.0), test::make_cube(Vec3(0.5, 0.3, 0.2), 1.0)},
                   1, 1, 0, 0});
  cases.push_back({"bar through cube",
                   {test::make_cube(Vec3::Zero(), 1.0),
                    test::make_box(Vec3(-1, 0.3, 0.3), Vec3(2, 0.7, 0.7))},
                   1, 2, 0, 0});
  cases.push_back({"spheres",
                   {test::make_sphere(Vec3::Zero(), 1.0, 24, 48),
                    test::make_sphere(Vec3(1.0, 0.013, 0.021), 1.0, 24, 48)},
                   1, 1, 0, 0});
  // A cube crossed by two posts that also cross each other; a far sphere.
  cases.push_back({"posts",
                   {test::make_cube(Vec3::Zero(), 1.0),
                    test::make_box(Vec3(0.2, 0.2, 0.5), Vec3(0.6, 0.6, 1.5)),
                    test::make_box(Vec3(0.4, 0.4, 0.45), Vec3(0.8, 0.8, 1.55)),
                    test::make_sphere(Vec3(5, 5, 5), 0.5, 8, 16)},
                   3, 3, 0, 0});
  cases.push_back({"vertex on face",
                   {test::make_cube(Vec3::Zero(), 1.0), make_down_tetra(Vec3(0.5, 0.3, 1.0))},
                   0, 0, 1, 0});
  cases.push_back({"face-sharing cubes, one crossed",
                   {test::make_cube(Vec3::Zero(), 1.0), test::make_cube(Vec3(1, 0, 0), 1.0),
                    test::make_cube(Vec3(0.61, 0.23, 0.9), 0.2)},
                   1, 1, 1, 1});
  for (const Case& c : cases) {
    const DetectResult r = detect_with_threads(c.tows, 1);
    const OracleReport rep = compare_with_cgal(c.tows, r, c.name);
    EXPECT_EQ(rep.compared_crossing, c.crossing_pairs) << c.name;
    EXPECT_EQ(rep.excluded, c.excluded) << c.name;
    EXPECT_EQ(r.intersecting_pairs(), c.crossing_pairs) << c.name;
    EXPECT_EQ(r.contact_pairs(), c.contact_pairs) << c.name;
    EXPECT_EQ(r.closed_curves(), c.closed_curves) << c.name;
    EXPECT_EQ(r.curves(), c.closed_curves) << c.name;
    expect_same_result(r, detect_with_threads(c.tows, 2), c.name + " at 2 threads");
  }
}

// --- TexGen data ----------------------------------------------------------------

TEST(DetectOracle, RawPlainWeaveAgreesWithCgal) {
  const std::vector<Tow> tows = load_texgen("plain_weave_2x2");
  ASSERT_EQ(tows.size(), 4u);
  const DetectResult r = detect_with_threads(tows, 1);
  const OracleReport rep = compare_with_cgal(tows, r, "plain_weave_2x2");
  EXPECT_GE(rep.compared_crossing, 4);
  expect_same_result(r, detect_with_threads(tows, 2), "plain_weave_2x2 at 2 threads");
}

TEST(DetectOracle, RawTwillAgreesWithCgal) {
  const std::vector<Tow> tows = load_texgen("twill_2_2_4x4");
  ASSERT_EQ(tows.size(), 8u);
  const DetectResult r = detect_with_threads(tows, 1);
  const OracleReport rep = compare_with_cgal(tows, r, "twill_2_2_4x4");
  EXPECT_GE(rep.compared_crossing, 16);
  expect_same_result(r, detect_with_threads(tows, 2), "twill_2_2_4x4 at 2 threads");
}

TEST(DetectOracle, RefinedPlainWeaveHasNoCrossingOnEitherSide) {
  const std::vector<Tow> tows = load_texgen("plain_weave_2x2_texgen_refined");
  ASSERT_EQ(tows.size(), 4u);
  const DetectResult r = detect_with_threads(tows, 1);
  const OracleReport rep = compare_with_cgal(tows, r, "plain_weave_2x2_texgen_refined");
  EXPECT_EQ(r.intersecting_pairs(), 0);
  EXPECT_EQ(rep.ours_crossing, 0);
  EXPECT_EQ(rep.cgal_crossing, 0);
  expect_same_result(r, detect_with_threads(tows, 2), "refined at 2 threads");
}

// --- Generated RVEs ----------------------------------------------------------------

// Small versions of generated weaves: a plain weave and the default 3D
// orthogonal weave with binders, scaled down to a few tens of thousands of
// triangles.
TEST(DetectOracle, GeneratedRvesAgreeWithCgal) {
  struct Gen {
    std::string name;
    WeaveParams params;
  };
  const std::vector<Gen> gens = {
      {"generated plain", scale_to_triangles(preset_params(WeaveKind::kPlain), 30000)},
      {"generated orthogonal", scale_to_triangles(default_rve_params(), 150000)}};
  for (const Gen& g : gens) {
    const Rve rve = generate_rve(g.params);
    ASSERT_GE(rve.tows.size(), 4u) << g.name;
    const DetectResult r = detect_with_threads(rve.tows, 1);
    const OracleReport rep = compare_with_cgal(rve.tows, r, g.name);
    EXPECT_GT(rep.compared_crossing, 0) << g.name;
    EXPECT_EQ(r.intersecting_pairs(), rep.ours_crossing) << g.name;
    expect_same_result(r, detect_with_threads(rve.tows, 2), g.name + " at 2 threads");
  }
}

// The clipped sets: detection runs to the end with a consistent report. CGAL is
// not run here (it throws or crashes on this input).
TEST(DetectOracle, ClippedSetsRunToTheEndWithAClearReport) {
  for (const std::string set :
       {"plain_weave_2x2", "twill_2_2_4x4", "plain_weave_2x2_texgen_refined"}) {
    const std::string label = set + "/clipped";
    const std::vector<Tow> tows = load_texgen(label);
    ASSERT_FALSE(tows.empty()) << label;
    DetectResult r;
    ASSERT_NO_THROW(r = detect_with_threads(tows, 1)) << label;
    int64_t open = 0, contact_pairs = 0, degenerate = 0;
    std::vector<std::string> reasons;  // the first few, for the report
    for (const PairCurves& p : r.pairs) {
      const std::string where =
          label + " pair (" + std::to_string(p.tow_a) + ", " + std::to_string(p.tow_b) + ")";
      const bool contact = p.contacts > 0 || p.touching_edge_segments > 0;
      const PairStatus expected = !p.curves.empty() ? PairStatus::kIntersecting
                                  : contact         ? PairStatus::kContact
                                                    : PairStatus::kDisjoint;
      EXPECT_EQ(p.status, expected) << where;
      contact_pairs += contact;
      degenerate += p.degenerate;
      for (const Curve& c : p.curves) {
        if (c.closed) continue;
        ++open;
        EXPECT_FALSE(c.open_reason.empty()) << where;
        if (reasons.size() < 3) reasons.push_back(where + ": " + c.open_reason);
      }
    }
    // Pairs are skipped exactly when one of their tows intersects itself.
    std::vector<bool> refused(tows.size(), false);
    for (const SelfIntersection& si : r.self_intersections) {
      refused[si.tow] = true;
      EXPECT_GT(si.triangle_pairs, 0) << label;
      EXPECT_FALSE(si.examples.empty()) << label;
      std::cout << "[clipped] " << label << ": tow " << si.tow << " refused, "
                << si.triangle_pairs << " triangle pairs meet, e.g. (" << si.examples[0].first
                << ", " << si.examples[0].second << ")\n";
    }
    std::vector<int32_t> skipped;
    for (size_t k = 0; k < r.pairs.size(); ++k) {
      if (refused[r.pairs[k].tow_a] || refused[r.pairs[k].tow_b]) {
        skipped.push_back(static_cast<int32_t>(k));
      }
    }
    EXPECT_EQ(r.skipped_pairs, skipped) << label;
    for (const std::string& why : reasons) std::cout << "[clipped] open: " << why << "\n";
    std::cout << "[clipped] " << label << ": " << tows.size() << " tows, " << r.candidate_tow_pairs
              << " tow pairs with overlapping boxes, " << r.pairs.size()
              << " with candidate triangle pairs, " << r.intersecting_pairs() << " intersecting, "
              << r.contact_pairs() << " contact only, " << contact_pairs << " with contacts, "
              << r.curves() << " curves (" << r.closed_curves() << " closed, " << open
              << " open), length " << r.curve_length() << ", " << degenerate
              << " degenerate meetings, " << r.self_intersections.size()
              << " self-intersecting tows\n";
    DetectResult r2;
    ASSERT_NO_THROW(r2 = detect_with_threads(tows, 2)) << label;
    expect_same_result(r, r2, label + " at 2 threads");
  }
}

}  // namespace
}  // namespace rve::parallel
