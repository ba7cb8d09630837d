// Self-intersection check of whole tows: every pair of triangles of one tow
// that share no vertex index and meet (core/tri_tri.h), without Embree.
//
// rtcCollide of a tow's BVH with itself reports every box-overlapping
// triangle pair, ~14 per triangle on a smooth tube, nearly all of them
// neighbours sharing a vertex, each through a callback. Here each tow gets its
// own small BVH instead (triangles in Morton order of their box centres, split
// at the highest differing Morton bit, leaves of up to 8 triangles), and one
// traversal of the tree against itself (self(N) = self(L) + self(R) +
// cross(L, R), so each triangle pair is met exactly once) tests the leaves'
// float boxes directly and drops neighbours by their vertex indices before any
// geometry. The pairs left go through the double box test (inclusive, as
// broad_phase does), core/tri_tri.h certainly_disjoint (float filters with
// certified bounds: nearby nearly coplanar neighbours, the exact test's slow
// path) and intersect_triangles.
//
// Projection pruning: a node whose triangles the projection along one
// coordinate axis maps one-to-one holds no two triangles that share no
// vertex and meet, so its traversal against itself is skipped. The test:
// every triangle of the node projects with the same strict orientation
// along that axis (exact signs); every edge of its triangles either pairs
// with its one other triangle, running the other way, inside the node, or
// lies on the node's boundary; and that boundary is one loop of distinct
// vertices whose projection is strictly star-shaped about the vertices' mean
// with winding number 1 (the argument is at injective_patch in
// self_check.cpp). On a smooth tube the patches are a Morton cell's piece of
// one wall: on the 5 M-triangle RVE 99 % of the triangles lie in pruned
// nodes, the box pairs left without a shared vertex go 5.2 M -> 1.5 M and the
// self-check 0.42 -> 0.33 s (2 threads); the edge mates it needs (lists of
// the half-edges out of each vertex, per tow) cost ~20 ns a triangle.
//
// The result is exactly the narrow phase (intersect_triangles, kept when not
// kDisjoint) over the self candidates broad_phase() lists with self_pairs
// (pairs whose double boxes overlap, no shared vertex index): the float boxes
// are rounded outward, so no such pair is missed, and the pairs skipped on
// the way are disjoint, for which intersect_triangles says kDisjoint (see
// certainly_disjoint; the pruned ones by the projection argument).
// tests/parallel/self_check_test.cpp compares the two, with and without the
// pruning.
//
// Memory: each thread reuses one workspace (boxes, order, tree) across tows,
// so pages are touched once per thread, not once per tow.
//
// Thread-safety: self_check may run on several threads at once; it runs on
// the calling thread's TBB arena (parallel over tows, and inside a large tow
// when there are few tows).
#pragma once

#include "core/inside.h"
#include "core/rve.h"
#include "core/tri_tri.h"

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace rve::parallel::detail {

// The triangle pairs of one tow that meet (self-check).
struct SelfHits {
  int32_t tow = -1;
  std::vector<PairHit> hits;  // sorted by (tri_a, tri_b), unique; tri_a < tri_b
};

// One tow's tree, kept for the pairs of distinct tows (collide_tow_trees in
// parallel/tow_bvh.h) and the depth stage (BroadPhaseResult::depth_trees):
// core/inside.h's tree, built by its Morton build (nodes in depth-first
// order, the left child right after its parent, leaves of up to 8
// triangles, float boxes rounded outward from the triangles' double boxes),
// the same as build_triangle_tree(tow). ~16 bytes per triangle.
using TowTree = TriangleTree;

struct SelfCheckStats {
  int64_t box_pairs = 0;    // pairs without a shared vertex whose float boxes overlap (outside pruned nodes)
  int64_t exact_pairs = 0;  // of those, sent to intersect_triangles (not settled by filters)
  int64_t pruned_nodes = 0;      // nodes shown free of meetings by a projection (no pair of theirs tested)
  int64_t pruned_triangles = 0;  // the triangles of those nodes
};

// Whether the closed polygon through points[loop[0]], points[loop[1]], ...
// projected by dropping coordinate `axis` (the other two in cyclic order, as
// orient2d_drop) turns strictly one way about c at every edge (exact signs:
// counterclockwise for sign +1, clockwise for -1) and winds about c exactly
// once: a strictly star-shaped polygon, hence a simple one. The pruning's
// test of a patch's boundary (loop.size() >= 3).
bool star_shaped_once(const Vec3* points, std::span<const int32_t> loop, const Vec3& c, int axis, int sign);

// One entry per tow of `ids` (in the order given), each with its tow's hits.
// Preconditions (checked by broad_phase's input checks, not here): vertex
// indices in range, used coordinates finite and within float range.
// `stats`, when given, receives totals (thread count independent).
// `prune` (the default) skips the nodes a projection shows free of meetings
// (see the file comment); false tests every pair (same result: tests and
// benchmarks compare the two).
// `tick`, when given, is called (on any thread) as each tow is done.
std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 SelfCheckStats* stats = nullptr, bool prune = true,
                                 const std::function<void()>& tick = {});

// The same, and in trees[i] (resized to #tows) the tree of every tow with
// keep[i] set (built for that alone when i is not in ids), so the pairs of
// distinct tows need no second tree.
std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 const std::vector<char>& keep, std::vector<TowTree>& trees,
                                 SelfCheckStats* stats = nullptr, bool prune = true,
                                 const std::function<void()>& tick = {});

// How many tows self_check works on: those of ids and those with keep[i].
size_t self_check_items(size_t num_tows, const std::vector<int32_t>& ids, const std::vector<char>& keep = {});

}  // namespace rve::parallel::detail
