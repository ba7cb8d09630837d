// Field-by-field equality of detection and repair results (doubles bit for
// bit), for the serialization, distributed and thread-count tests, and the
// detect-then-repair run they compare. Timings are not
// compared. Each returns a gtest AssertionResult naming the first field that
// differs.
#pragma once

#include "parallel/detect.h"
#include "parallel/repair.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstring>
#include <string>
#include <vector>

namespace rve::parallel::test_compare {

// detect() then repair() with their defaults at `threads` threads: what the
// tests compare between thread counts.
struct Outcome {
  DetectResult det;
  RepairResult rep;
};

inline Outcome detect_and_repair(const std::vector<Tow>& tows, int threads) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  Outcome r;
  r.det = detect(tows);
  r.rep = repair(tows, r.det);
  return r;
}

inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

inline bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(Vec3)) == 0; }

inline bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!same_bits(a[i], b[i])) return false;
  }
  return true;
}

inline bool same_bits(const Box3& a, const Box3& b) { return same_bits(a.min, b.min) && same_bits(a.max, b.max); }

#define RVE_FIELD(cond, what)                                          \
  do {                                                                 \
    if (!(cond)) return ::testing::AssertionFailure() << where << what; \
  } while (0)

inline ::testing::AssertionResult equal(const Curve& a, const Curve& b, const std::string& where) {
  RVE_FIELD(a.points == b.points, ": curve points");
  RVE_FIELD(a.segments == b.segments, ": curve segments");
  RVE_FIELD(a.closed == b.closed, ": closed");
  RVE_FIELD(a.open_reason == b.open_reason, ": open_reason");
  RVE_FIELD(same_bits(a.length, b.length), ": length");
  RVE_FIELD(same_bits(a.box, b.box), ": box");
  RVE_FIELD(a.crossed_a == b.crossed_a && a.crossed_b == b.crossed_b, ": crossed triangles");
  return ::testing::AssertionSuccess();
}

inline ::testing::AssertionResult equal(const PairCurves& a, const PairCurves& b, const std::string& where) {
  RVE_FIELD(a.tow_a == b.tow_a && a.tow_b == b.tow_b, ": tows " << a.tow_a << "," << a.tow_b << " vs " << b.tow_a
                                                                << "," << b.tow_b);
  RVE_FIELD(a.points == b.points, ": points");
  RVE_FIELD(same_bits(a.positions, b.positions), ": positions");
  RVE_FIELD(a.segments.size() == b.segments.size(), ": #segments");
  for (size_t i = 0; i < a.segments.size(); ++i) {
    const CurveSegment &x = a.segments[i], &y = b.segments[i];
    RVE_FIELD(x.p == y.p && x.q == y.q && x.tri_a == y.tri_a && x.tri_b == y.tri_b, ": segment " << i);
  }
  RVE_FIELD(a.curves.size() == b.curves.size(), ": #curves");
  for (size_t i = 0; i < a.curves.size(); ++i) {
    if (auto r = equal(a.curves[i], b.curves[i], where + ": curve " + std::to_string(i)); !r) return r;
  }
  RVE_FIELD(a.contacts == b.contacts, ": contacts");
  RVE_FIELD(a.point_contacts == b.point_contacts, ": point_contacts");
  RVE_FIELD(a.degenerate == b.degenerate, ": degenerate");
  RVE_FIELD(a.touching_edge_segments == b.touching_edge_segments, ": touching_edge_segments");
  RVE_FIELD(a.status == b.status, ": status");
  RVE_FIELD(a.crossed_a == b.crossed_a && a.crossed_b == b.crossed_b, ": crossed");
  RVE_FIELD(same_bits(a.max_depth, b.max_depth), ": max_depth " << a.max_depth << " vs " << b.max_depth);
  return ::testing::AssertionSuccess();
}

inline ::testing::AssertionResult equal(const SelfIntersection& a, const SelfIntersection& b,
                                        const std::string& where) {
  RVE_FIELD(a.tow == b.tow, ": tow");
  RVE_FIELD(a.triangle_pairs == b.triangle_pairs, ": triangle_pairs");
  RVE_FIELD(a.examples == b.examples, ": examples");
  RVE_FIELD(a.contact_pairs == b.contact_pairs, ": contact_pairs");
  return ::testing::AssertionSuccess();
}

// Every field of DetectResult but the timings.
inline ::testing::AssertionResult equal(const DetectResult& a, const DetectResult& b,
                                        const std::string& where = "detect") {
  RVE_FIELD(a.candidate_tow_pairs == b.candidate_tow_pairs, ": candidate_tow_pairs");
  RVE_FIELD(a.candidate_triangle_pairs == b.candidate_triangle_pairs, ": candidate_triangle_pairs");
  RVE_FIELD(a.pairs.size() == b.pairs.size(), ": #pairs " << a.pairs.size() << " vs " << b.pairs.size());
  for (size_t k = 0; k < a.pairs.size(); ++k) {
    if (auto r = equal(a.pairs[k], b.pairs[k], where + ": pair " + std::to_string(k)); !r) return r;
  }
  RVE_FIELD(a.junctions.size() == b.junctions.size(), ": #junctions");
  for (size_t i = 0; i < a.junctions.size(); ++i) {
    const Junction &x = a.junctions[i], &y = b.junctions[i];
    RVE_FIELD(x.tow == y.tow && x.triangle == y.triangle && x.pair_1 == y.pair_1 && x.pair_2 == y.pair_2 &&
                  same_bits(x.position, y.position),
              ": junction " << i);
  }
  RVE_FIELD(a.self_intersections.size() == b.self_intersections.size(), ": #self_intersections");
  for (size_t i = 0; i < a.self_intersections.size(); ++i) {
    if (auto r = equal(a.self_intersections[i], b.self_intersections[i], where + ": self " + std::to_string(i)); !r)
      return r;
  }
  RVE_FIELD(a.self_contacts.size() == b.self_contacts.size(), ": #self_contacts");
  for (size_t i = 0; i < a.self_contacts.size(); ++i) {
    if (auto r = equal(a.self_contacts[i], b.self_contacts[i], where + ": self contact " + std::to_string(i)); !r)
      return r;
  }
  RVE_FIELD(a.skipped_pairs == b.skipped_pairs, ": skipped_pairs");
  RVE_FIELD(a.refused_tows.size() == b.refused_tows.size(), ": #refused_tows");
  for (size_t i = 0; i < a.refused_tows.size(); ++i) {
    RVE_FIELD(a.refused_tows[i].tow == b.refused_tows[i].tow && a.refused_tows[i].reason == b.refused_tows[i].reason,
              ": refused tow " << i);
  }
  RVE_FIELD(a.nested.size() == b.nested.size(), ": #nested");
  for (size_t i = 0; i < a.nested.size(); ++i) {
    const NestedPair &x = a.nested[i], &y = b.nested[i];
    RVE_FIELD(x.tow_a == y.tow_a && x.tow_b == y.tow_b && x.depth.inside_a == y.depth.inside_a &&
                  x.depth.inside_b == y.depth.inside_b && same_bits(x.depth.max_depth, y.depth.max_depth) &&
                  x.depth.deepest_a == y.depth.deepest_a && x.depth.deepest_b == y.depth.deepest_b,
              ": nested pair " << i);
  }
  return ::testing::AssertionSuccess();
}

inline ::testing::AssertionResult equal(const Tow& a, const Tow& b, const std::string& where) {
  RVE_FIELD(a.name == b.name, ": name");
  RVE_FIELD(same_bits(a.vertices, b.vertices), ": vertices");
  RVE_FIELD(a.triangles == b.triangles, ": triangles");
  return ::testing::AssertionSuccess();
}

inline ::testing::AssertionResult equal(const TowRepair& a, const TowRepair& b, const std::string& where) {
  RVE_FIELD(a.status == b.status, ": status");
  RVE_FIELD(a.message == b.message, ": message");
  if (auto r = equal(a.mesh, b.mesh, where + ": mesh"); !r) return r;
  RVE_FIELD(a.parent_triangle == b.parent_triangle, ": parent_triangle");
  RVE_FIELD(a.source_vertex == b.source_vertex, ": source_vertex");
  RVE_FIELD(a.points == b.points && a.segments == b.segments, ": points/segments");
  RVE_FIELD(a.inserted_vertices == b.inserted_vertices && a.crossing_vertices == b.crossing_vertices &&
                a.retriangulated_triangles == b.retriangulated_triangles,
            ": counts");
  RVE_FIELD(same_bits(a.min_angle_deg, b.min_angle_deg) && same_bits(a.max_aspect_ratio, b.max_aspect_ratio),
            ": quality");
  return ::testing::AssertionSuccess();
}

// Every field of RepairResult but the timings (also those of the quality stage).
inline ::testing::AssertionResult equal(const RepairResult& a, const RepairResult& b,
                                        const std::string& where = "repair") {
  RVE_FIELD(a.tows.size() == b.tows.size(), ": #tows");
  for (size_t t = 0; t < a.tows.size(); ++t) {
    if (auto r = equal(a.tows[t], b.tows[t], where + ": tow " + std::to_string(t)); !r) return r;
  }
  RVE_FIELD(a.constraints.size() == b.constraints.size(), ": #constraints");
  for (size_t i = 0; i < a.constraints.size(); ++i) {
    const PairConstraints &x = a.constraints[i], &y = b.constraints[i];
    RVE_FIELD(x.tow_a == y.tow_a && x.tow_b == y.tow_b && x.vertex_pairs == y.vertex_pairs &&
                  x.chain_a == y.chain_a && x.chain_b == y.chain_b && x.chain_offsets_a == y.chain_offsets_a &&
                  x.chain_offsets_b == y.chain_offsets_b && x.chain_closed == y.chain_closed &&
                  x.unshared_a == y.unshared_a && x.unshared_b == y.unshared_b,
              ": constraints " << i);
  }
  RVE_FIELD(a.constraint_pair == b.constraint_pair, ": constraint_pair");
  RVE_FIELD(a.skipped_pairs.size() == b.skipped_pairs.size(), ": #skipped_pairs");
  for (size_t i = 0; i < a.skipped_pairs.size(); ++i) {
    RVE_FIELD(a.skipped_pairs[i].pair == b.skipped_pairs[i].pair && a.skipped_pairs[i].reason == b.skipped_pairs[i].reason,
              ": skipped pair " << i);
  }
  RVE_FIELD(a.contact_pairs == b.contact_pairs, ": contact_pairs");
  const ImproveStageReport &p = a.improvement, &q = b.improvement;
  RVE_FIELD(p.curve_points_merged == q.curve_points_merged && same_bits(p.curve_deviation, q.curve_deviation) &&
                p.collapses == q.collapses && p.flips == q.flips && p.smoothed_vertices == q.smoothed_vertices &&
                p.rounds == q.rounds && p.violations == q.violations && p.frozen_vertices == q.frozen_vertices &&
                p.outward_barred_tows == q.outward_barred_tows &&
                p.pre_existing_contacts == q.pre_existing_contacts &&
                p.reverted_tows == q.reverted_tows && p.improved_tows == q.improved_tows &&
                same_bits(p.max_displacement, q.max_displacement) &&
                same_bits(p.max_relative_volume_change, q.max_relative_volume_change),
            ": improvement (timings aside)");
  return ::testing::AssertionSuccess();
}

#undef RVE_FIELD

}  // namespace rve::parallel::test_compare
