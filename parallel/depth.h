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
// (PairStatus::kIntersecting), in the pair; and the pairs whose surfaces do
// not cross while one tow (or a shell of it) lies inside the other
// (find_nested below: DetectResult::nested), with their depth there. Such a
// pair has no curve: it is disjoint or contact, or not listed at all when no
// triangle boxes overlap.
//
// Thread-safety: reentrant; runs on the calling thread's TBB arena.
#pragma once

#include "core/curves.h"
#include "core/inside.h"
#include "core/rve.h"

#include <array>
#include <cstdint>
#include <functional>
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
// `tick`, when given, is called (on any thread) as each pair is done.
DepthSummary compute_depths(const std::vector<Tow>& tows, std::vector<PairCurves>& pairs,
                            const std::vector<char>& compute = {},
                            std::vector<TriangleTree>* given = nullptr,
                            const std::function<void()>& tick = {});

// A pair of tows whose surfaces do not cross (no curve: PairStatus other than
// kIntersecting, or no candidate triangle pair at all) while vertices of one
// lie strictly inside the other: a tow, or a shell of one, nested wholly in
// the other (touching it or not), or surfaces that pass through each other
// only where they touch (coplanar patches). An overlap the curves do not
// describe.
struct NestedPair {
  int32_t tow_a = -1, tow_b = -1;  // a < b
  PairDepth depth;                 // inside_a: vertices of A strictly inside B; ...
};

struct NestedOptions {
  // #tows or empty: each tow's shell count where every vertex of it is used
  // by a triangle, else 0 (from validation: TowValidation::shells), so that a
  // tow of one shell skips the shell search (a union-find over its
  // vertices); empty or 0: searched.
  std::vector<int32_t> shells;
  // As compute_depths's `given`, but only read (a tow with no fitting tree
  // gets one built, once).
  const std::vector<TriangleTree>* trees = nullptr;
  // Pairs (a, b), a < b, sorted, never taken as nested (e.g. those whose
  // surfaces cross in another mesh of the same tows).
  std::vector<std::array<int32_t, 2>> skip;
  // Classify every vertex on its own, with no regions: for a caller whose
  // `pairs` hold no contacts (surfaces that touch without a curve point carry
  // no region boundary).
  bool every_vertex = false;
};

// The nested pairs among the tows with usable[t] (closed, not refused; #tows),
// sorted by (tow_a, tow_b). `pairs`: the detection's pairs, sorted by (tow_a,
// tow_b) (those kIntersecting are left out; a listed pair that touches is
// classified vertex by vertex, the others by regions as pair_depth does).
// Candidates are the pairs where the box of a shell of one lies within the
// other tow's box (the vertices no triangle uses left out).
// Reentrant; one TBB task per tow, then per candidate pair, each into its
// own slot, so the result does not depend on the thread count.
std::vector<NestedPair> find_nested(const std::vector<Tow>& tows, const std::vector<PairCurves>& pairs,
                                    const std::vector<char>& usable, const NestedOptions& opt = {});

}  // namespace rve::parallel
