// Penetration depth of tow pairs (the depth stage of detection, issue 3).
//
// The depth of a pair (A, B) is the largest distance from a vertex of one tow
// lying strictly inside the other to the other's surface (0 when there is
// none). core/inside.h holds the serial method (one exact ray-parity test per
// region of vertices cut out by the pair's curves, then closest-triangle
// distances over a tree per tow); this file schedules it: one tree per tow
// involved, built in parallel, then one TBB task per pair. Each pair's answer
// is computed by one task from read-only data, so results are identical at any
// thread count. A pair whose surfaces also touch (PairCurves::contacts,
// degenerate or touching-edge meetings, e.g. coplanar cut faces of a clipped
// RVE) is classified vertex by vertex instead of by region (see
// core/inside.h), slower but not misled by contacts that carry no curve point.
//
// What detect() reports: the depth of every pair whose surfaces cross
// (PairStatus::kIntersecting). A tow nested wholly inside another without its
// surface crossing the other's has no curve; detect() reports no depth for it
// (its pair is disjoint or contact, or not listed at all when no triangle boxes
// overlap). pair_depth() called directly on such a pair does measure it (the
// whole shell is one region, classified by one ray test).
//
// Thread-safety: reentrant; runs on the calling thread's TBB arena.
#pragma once

#include "core/curves.h"
#include "core/inside.h"
#include "core/rve.h"

#include <cstdint>
#include <vector>

namespace rve::parallel {

struct PairDepth {
  double max_depth = 0;  // max(depth_a, depth_b)
  double depth_a = 0;    // deepest vertex of A inside B: its distance to B's surface
  double depth_b = 0;    // likewise for B inside A
  int32_t deepest_a = -1, deepest_b = -1;  // those vertices (-1: none)
  int64_t inside_a = 0;  // vertices of A strictly inside B
  int64_t inside_b = 0;  // vertices of B strictly inside A
  int64_t ray_tests = 0;  // exact inside tests run (one per region not settled by the box)
  int64_t undecided = 0;  // regions no ray direction classified (taken as outside)
  int64_t bounded = 0;    // inside vertices settled by a neighbour's bound, with no search
};

// One pair: `curves` is the pair's PairCurves (its points give the cut edges
// and the vertices on the other surface; a default PairCurves means no
// crossing). tows a and b must be closed for the result to mean anything.
PairDepth pair_depth(const Tow& a, const Tow& b, const PairCurves& curves);

struct DepthSummary {
  std::vector<PairDepth> pairs;  // #pairs; zero for pairs not computed
  int64_t pairs_computed = 0;
  int64_t inside_vertices = 0;   // sum of inside_a + inside_b
  int64_t ray_tests = 0;
  int64_t undecided = 0;
  double seconds = 0;
};

// The depth of every pairs[k] with compute[k] set (compute empty: every pair
// whose status is kIntersecting), written to pairs[k].max_depth; the details
// are returned. Tows are indexed by pairs[k].tow_a / tow_b.
// `given` (null, or per tow an empty tree or that tow's tree,
// BroadPhaseResult::depth_trees): used, and consumed, instead of building
// them; a tow with none (or one of another size) gets its tree built.
DepthSummary compute_depths(const std::vector<Tow>& tows, std::vector<PairCurves>& pairs,
                            const std::vector<char>& compute = {},
                            std::vector<TriangleTree>* given = nullptr);

}  // namespace rve::parallel
