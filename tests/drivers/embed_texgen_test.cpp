// Embedding end to end on the raw TexGen sets (tests/data/texgen): broad
// phase, narrow phase and curves per tow pair, then each tow embedded once
// with the points and segments of every pair it belongs to (what a repair
// does), and
//   - every output closed, manifold, oriented, area and volume preserved,
//     deterministic (tests/common/embed_checks.h);
//   - per pair, every curve point a vertex pair with bitwise-equal
//     coordinates in both tows, every curve segment a chain of edges in both
//     meshes with bitwise-equal coordinates, except where a curve of another
//     pair crosses it on one of the two tows: that crossing (a triple point
//     of three tows) is computed on each tow separately and splits the
//     segment on that side only. Such segments are counted (at most two per
//     crossing) and only their ends compared. KNOWN GAP: triple points need
//     one canonical position shared by the three tows (see the embed report);
//   - CGAL edges are compared by "covered" (endpoint match, or midpoint on an
//     edge of the other side), since junction crossings split ours;
//   - CGAL's PMP::corefine on the pair (pairs without contacts) marks as
//     constrained exactly our curve edges of that pair, to 1e-12 x the RVE
//     size; corefine on our two embedded tows inserts only vertices within
//     1e-9 x the RVE size of our curve vertices (the count is printed);
//   - the embed throughput (crossed triangles per second) is printed.
//
// Here because it reads meshes (rve_io) and runs the broad phase
// (rve_parallel), which only tests/drivers links together.
#include "cgal_corefine.h"
#include "core/curves.h"
#include "core/embed.h"
#include "core/tri_tri.h"
#include "embed_checks.h"
#include "io/mesh_formats.h"
#include "parallel/broad_phase.h"
#include "test_common.h"
#include "texgen_data.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <tuple>

namespace rve {
namespace {

namespace fs = std::filesystem;

std::vector<Tow> load_texgen(const std::string& folder) { return test::read_texgen(folder); }

// One tow's embedding problem, merged over its pairs: a point is identified
// by (simplex on the tow, position bits), so a point two pairs share is
// given once.
struct TowInput {
  EmbedInput in;
  std::map<std::tuple<Simplex, double, double, double>, int32_t> index;
  int32_t add_point(const Simplex& s, const Vec3& x) {
    const auto key = std::make_tuple(s, x.x(), x.y(), x.z());
    const auto [it, fresh] = index.emplace(key, static_cast<int32_t>(in.points.size()));
    if (fresh) in.points.push_back({s, x});
    return it->second;
  }
};

// Where pair k's points and segments went in each of its two tows.
struct PairMap {
  std::vector<int32_t> point_a, point_b, segment_a, segment_b;
};

bool same_bits(const Vec3& x, const Vec3& y) { return std::memcmp(x.data(), y.data(), 24) == 0; }

bool has_coincident_vertices(const Tow& t) {
  std::vector<std::tuple<double, double, double>> p;
  for (const Vec3& v : t.vertices) p.emplace_back(v.x(), v.y(), v.z());
  std::sort(p.begin(), p.end());
  return std::adjacent_find(p.begin(), p.end()) != p.end();
}

void run_texgen(const std::string& folder) {
  SCOPED_TRACE(folder);
  const std::vector<Tow> tows = load_texgen(folder);
  ASSERT_FALSE(tows.empty());
  Box3 box;
  for (const Tow& t : tows) box.extend(t.bounds());
  const double size = box.diagonal();

  const parallel::BroadPhaseResult bp = parallel::broad_phase(tows);
  std::vector<PairCurves> pairs;
  for (const parallel::TowPairCandidates& c : bp.pairs) {
    std::vector<int32_t> ta, tb;
    for (const parallel::CandidatePair& p : c.pairs) {
      ta.push_back(p.tri_a);
      tb.push_back(p.tri_b);
    }
    std::vector<PairHit> hits;
    intersect_candidates(tows[c.tow_a], tows[c.tow_b], ta.data(), tb.data(), ta.size(), hits);
    PairCurves pc = build_curves(c.tow_a, c.tow_b, tows[c.tow_a], tows[c.tow_b], std::move(hits));
    if (!pc.segments.empty()) pairs.push_back(std::move(pc));
  }
  ASSERT_FALSE(pairs.empty());

  std::vector<TowInput> inputs(tows.size());
  std::vector<PairMap> maps(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    const PairCurves& pc = pairs[k];
    TowInput& ia = inputs[pc.tow_a];
    TowInput& ib = inputs[pc.tow_b];
    for (size_t i = 0; i < pc.points.size(); ++i) {
      maps[k].point_a.push_back(ia.add_point(pc.points[i].on_a, pc.positions[i]));
      maps[k].point_b.push_back(ib.add_point(pc.points[i].on_b, pc.positions[i]));
    }
    for (const CurveSegment& s : pc.segments) {
      maps[k].segment_a.push_back(static_cast<int32_t>(ia.in.segments.size()));
      ia.in.segments.push_back({maps[k].point_a[s.p], maps[k].point_a[s.q], s.tri_a});
      maps[k].segment_b.push_back(static_cast<int32_t>(ib.in.segments.size()));
      ib.in.segments.push_back({maps[k].point_b[s.p], maps[k].point_b[s.q], s.tri_b});
    }
  }

  // Embed every tow (timed, one workspace), then check.
  std::vector<EmbedResult> out(tows.size());
  EmbedWorkspace workspace;
  int64_t crossed = 0, inserted = 0, crossings = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t t = 0; t < tows.size(); ++t) {
    embed_curves(tows[t], inputs[t].in, {}, workspace, out[t]);
    crossed += out[t].retriangulated_triangles;
    inserted += out[t].inserted_vertices;
    crossings += out[t].crossing_vertices;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << std::flush;
  std::cout << folder << ": embed " << tows.size() << " tows, " << pairs.size()
            << " crossing pairs: " << crossed << " crossed triangles, " << inserted
            << " inserted vertices (" << crossings << " crossings) in " << seconds << " s = "
            << crossed / seconds << " crossed triangles per second\n";
  for (size_t t = 0; t < tows.size(); ++t) {
    EXPECT_TRUE(test::embed_output_valid(tows[t], inputs[t].in, out[t], 1e-12, 1e-9))
        << "tow " << t;
    EXPECT_EQ(test::result_bytes(out[t]), test::result_bytes(embed_curves(tows[t], inputs[t].in)))
        << "tow " << t << " not deterministic";
  }
  for (const EmbedResult& r : out) ASSERT_EQ(r.status, EmbedStatus::kOk) << r.message;

  // Conformity per pair, and the CGAL oracle.
  int64_t compared = 0, excluded = 0, corefine_inserted = 0, vertex_pairs = 0, zero_length = 0;
  int64_t junction_split = 0, matched = 0, cgal_edges = 0, skipped_output = 0;
  double max_endpoint_error = 0, max_inserted_distance = 0, cgal_seconds = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const PairCurves& pc = pairs[k];
    const std::string where = "pair (" + std::to_string(pc.tow_a) + ", " +
                              std::to_string(pc.tow_b) + ")";
    const EmbedResult& ra = out[pc.tow_a];
    const EmbedResult& rb = out[pc.tow_b];
    for (size_t i = 0; i < pc.points.size(); ++i) {
      const int32_t va = ra.point_vertex[maps[k].point_a[i]];
      const int32_t vb = rb.point_vertex[maps[k].point_b[i]];
      EXPECT_TRUE(same_bits(ra.mesh.vertices[va], rb.mesh.vertices[vb])) << where << " point " << i;
      ++vertex_pairs;
    }
    std::vector<test::Segment3> ours;  // the same places on both sides
    std::vector<Vec3> curve_vertices;
    for (size_t s = 0; s < pc.segments.size(); ++s) {
      const std::vector<Vec3> ca = test::chain_coordinates(ra, maps[k].segment_a[s]);
      const std::vector<Vec3> cb = test::chain_coordinates(rb, maps[k].segment_b[s]);
      zero_length += ca.size() == 1;
      // Its end places are the pair's points (bitwise equal, checked above).
      // Inside, a crossing with a curve of another pair on this tow splits it
      // on one side only (a triple point: see the file comment).
      if (ca.size() != cb.size() || ca.size() > 2) {
        ++junction_split;
        EXPECT_TRUE(same_bits(ca.front(), cb.front()) && same_bits(ca.back(), cb.back())) << where;
      } else {
        for (size_t j = 0; j < ca.size(); ++j) {
          EXPECT_TRUE(same_bits(ca[j], cb[j])) << where << " segment " << s << " vertex " << j;
        }
      }
      for (size_t j = 0; j < ca.size(); ++j) {
        curve_vertices.push_back(ca[j]);
        if (j > 0) ours.emplace_back(ca[j - 1], ca[j]);
      }
      curve_vertices.insert(curve_vertices.end(), cb.begin(), cb.end());
    }
    if (pc.contacts > 0 || pc.touching_edge_segments > 0) {
      ++excluded;  // CGAL cuts coplanar contact up its own way (NOTES.md)
      continue;
    }
    ++compared;
    const test::CgalCorefine c1 = test::cgal_corefine(tows[pc.tow_a], tows[pc.tow_b]);
    ASSERT_TRUE(c1.ok()) << where << ": " << c1.error;
    cgal_seconds += c1.seconds;
    for (const auto& [cgal, ours, side] :
         {std::tuple{&c1.constrained_a, &ours, "a"}, std::tuple{&c1.constrained_b, &ours, "b"}}) {
      const test::EdgeComparison c = test::compare_edges(*cgal, *ours, 1e-12 * size);
      EXPECT_EQ(c.cgal_covered, c.cgal_edges) << where << " tow " << side;
      EXPECT_EQ(c.ours_covered, c.our_edges) << where << " tow " << side;
      matched += c.cgal_matched;
      cgal_edges += c.cgal_edges;
      EXPECT_NEAR(c.cgal_length, c.our_length, 1e-12 * size * std::max<int64_t>(1, c.our_edges))
          << where << " tow " << side;
      max_endpoint_error = std::max(max_endpoint_error, c.max_endpoint_error);
    }
    // corefine loops forever on meshes with two vertices at one place (as a
    // zero-length curve segment leaves on one side): such pairs are skipped.
    if (has_coincident_vertices(ra.mesh) || has_coincident_vertices(rb.mesh)) {
      ++skipped_output;
      continue;
    }
    const test::CgalCorefine c2 = test::cgal_corefine(ra.mesh, rb.mesh);
    ASSERT_TRUE(c2.ok()) << where << ": " << c2.error;
    for (const std::vector<Vec3>* ins : {&c2.inserted_a, &c2.inserted_b}) {
      const test::NearestReport n = test::nearest_distances(*ins, curve_vertices, 1e-9 * size);
      EXPECT_EQ(n.farther_than_tol, 0) << where << ": farthest " << n.max_distance;
      corefine_inserted += n.points;
      max_inserted_distance = std::max(max_inserted_distance, n.max_distance);
    }
  }
  std::cout << folder << ": " << vertex_pairs << " constraint vertex pairs, " << zero_length
            << " zero-length curve segments, " << junction_split
            << " segments split by a crossing on one side only; CGAL corefine on "
            << compared << " pairs (" << excluded << " with contact excluded, " << cgal_seconds
            << " s): " << matched << " of its " << cgal_edges
            << " constrained edges match ours end to end, the others lie on ours; max endpoint error " << max_endpoint_error
            << "; corefine on our output (" << skipped_output
            << " pairs skipped: coincident vertices) inserted " << corefine_inserted
            << " vertices, farthest " << max_inserted_distance << " from a curve vertex\n";
  EXPECT_GT(compared, 0);
  EXPECT_LE(junction_split, 2 * crossings);  // each crossing splits two segments of one tow
}

TEST(EmbedTexgen, PlainWeave) { run_texgen("plain_weave_2x2"); }
TEST(EmbedTexgen, Twill) { run_texgen("twill_2_2_4x4"); }

}  // namespace
}  // namespace rve
