// Vertices of one tow inside another, and how deep they lie: the penetration
// depth of a tow pair (issue 3).
//
// Notation: A, B two tows (closed, outward-oriented surfaces); V(A) the
// vertices of A; dist(v, B) the distance from v to the surface of B. The depth
// of A in B is max dist(v, B) over the v in V(A) strictly inside B (0 when
// there is none); the pair's depth is the larger of A in B and B in A.
//
// Method (see inside.cpp for the argument):
//   - candidates: the vertices of A in box(A) ^ box(B) (a vertex outside
//     box(B) is outside B);
//   - regions: the candidates joined by the edges of A that do not meet the
//     surface of B. An edge that crosses B's surface carries a curve point
//     (edge of A meets a triangle, edge or vertex of B), so the pair's curve
//     points name every cut edge; a vertex of A lying on B is a curve point
//     too and belongs to no region. Every region lies wholly inside or wholly
//     outside B;
//   - one inside test per region: a region with an uncut edge to a vertex
//     outside box(B) is outside; any other gets one exact ray-parity test
//     (classify_point) from its first vertex;
//   - distances: for each vertex of an inside region, the distance to B's
//     surface through a tree over B's triangles (closest point per triangle,
//     best-first, warm-started from the previous vertex's nearest triangle).
//     Only the maximum is wanted, so each search stops as soon as it finds a
//     triangle nearer than the running maximum (that vertex cannot raise it).
// The cost is proportional to the candidates and the few tested regions, not
// to all of A and B.
//
// Thread-safety: reentrant; trees are read-only after building, so many
// threads may query one tree. Scratch buffers belong to one thread.
#pragma once

#include "core/rve.h"
#include "core/types.h"

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace rve {

// A bounding-box tree over a tow's triangles, binary: the triangles are put
// in Morton order of the centres of their float boxes (30-bit codes in the
// tow's box, one scale for all axes so cells are cubes; stable radix sort, so
// ties keep index order), then each node's slot range is split at the
// highest Morton bit that differs in it (a spatial cell boundary), or in the
// middle when all its codes are equal, down to leaves of at most kLeaf
// triangles. A node never straddles a cell boundary of its level: the fixed
// groups of 8 and 4 this replaced did, and their leaves' boxes were 5x
// larger on the 5 M-triangle RVE (summed area 37,500 against 9,700).
// Linear-time build (three radix passes); stored triangle order does not
// matter (TexGen writes strips along the whole tow, which made file-order
// leaves 30x too large). Boxes are float, rounded outward from the double
// coordinates. The self-check builds the same tree (parallel/self_check.h)
// and hands it on to the pairs' collisions and the depth stage.
struct TriangleTree {
  static constexpr int32_t kLeaf = 8;
  // Entries enough for any traversal stack or root-to-leaf path of such a
  // tree (the bound is argued at kStack in core/inside.cpp).
  static constexpr size_t kStack = 160;
  // A box of floats (lower, upper corner).
  struct FBox {
    float lo[3], hi[3];
  };
  struct Node {
    float lo[3], hi[3];
    int32_t begin, end;  // the node's slots: order[begin, end)
    int32_t right;       // right child (the left one is the next node); -1: leaf
  };
  std::vector<int32_t> order;  // #F: triangle at each slot
  std::vector<Node> nodes;     // depth first: root first, a left child right after its parent
  int32_t num_triangles = 0;

  bool empty() const { return num_triangles == 0; }
  const Node& root() const { return nodes.front(); }
};

// Preconditions: triangle indices valid and the coordinates of the vertices
// they use finite and within float range (as after the broad phase's
// checks; unused vertices do not matter). `order`, if not empty: the slot order to use instead of the Morton order
// (a permutation of the triangles; nodes are then split in the middle of
// their range; any order gives the same answers, a spatial one fast ones).
// Throws rve::Error when it is not a permutation.
TriangleTree build_triangle_tree(const Tow& tow, std::vector<int32_t> order = {});

namespace detail {

// The scratch of the Morton build, reused across tows by a caller that
// builds many (the self-check's per-thread workspace).
struct TreeBuild {
  std::vector<float> vertex;  // 6 per vertex: rounded down xyz, rounded up xyz
  std::vector<float> box;     // 6 per triangle in input order (lo xyz, hi xyz)
  std::vector<uint32_t> key, key_tmp;
  std::vector<int32_t> order_tmp;
  // Per slot (sorted order), the triangle's box, padded with `pad` entries
  // that overlap nothing (lo = FLT_MAX, hi = -FLT_MAX).
  std::vector<float> lo[3], hi[3];
};

// build_triangle_tree(tow) into `tree` (its vectors' capacity reused),
// leaving the sorted boxes in b.lo, b.hi (with `pad` padding entries).
// Preconditions: tow.triangles not empty, and those of build_triangle_tree.
// The tree does not depend on the caller's floating-point rounding mode,
// which is restored on return (the build converts in directed modes).
void build_morton_tree(const Tow& tow, TreeBuild& b, TriangleTree& tree, size_t pad = 0);

}  // namespace detail

enum class PointSide : uint8_t {
  kOutside,
  kInside,     // strictly inside the closed surface
  kOnSurface,  // on a triangle of the surface
  kUndecided,  // every ray direction tried met an edge or vertex of the surface
};

// Where p lies with respect to `tow` (closed; several disjoint shells allowed)
// by the parity of a ray's crossings, every decision an exact orient3d sign.
// A ray that meets an edge, a vertex or a triangle's plane degenerately is
// dropped and the next of a fixed list of directions is tried.
PointSide classify_point(const Tow& tow, const TriangleTree& tree, const Vec3& p);

// The point of the closed triangle (a, b, c) closest to p (Ericson,
// Real-Time Collision Detection 5.1.5); for a zero-area triangle, a point of
// its edges or corner a.
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

// The distance from p to the nearest triangle of `tow` (+inf for an empty
// tow). `hint`, if >= 0, is a triangle tried first (the nearest for a nearby
// point); on return it holds the nearest triangle found. With stop_below > 0
// the search ends as soon as a triangle nearer than stop_below is found and
// returns that (smaller) distance, always below stop_below: the result is
// exact whenever it is >= stop_below.
double distance_to_surface(const Tow& tow, const TriangleTree& tree, const Vec3& p,
                           int32_t* hint = nullptr, double stop_below = 0);

namespace detail {
// distance_to_surface with the hint given as a slot of tree.order (the
// depth pass's form; exported for tests): the hint's triangle, then the rest
// of its leaf, then upwards, each ancestor's other subtrees, best-first.
// `slot` (-1 or out of range: no hint, a search from the root) is updated to
// the slot the search ended on. The same contract as distance_to_surface's
// stop_below: exact at or above the stop distance, else some value below it.
double distance_from_slot(const Tow& tow, const TriangleTree& tree, const Vec3& p, int32_t& slot,
                          double stop_below);
}  // namespace detail

// Buffers reused across calls on one thread (contents never affect results).
struct InsideScratch {
  std::vector<int32_t> local;     // per vertex of A: candidate index, or a mark
  std::vector<int32_t> touched;   // vertices whose `local` entry was set
  std::vector<uint8_t> cut_end;   // per vertex of A: endpoint of a cut edge
  std::vector<int32_t> parent;    // union-find over candidates
  std::vector<int32_t> vertex;    // candidate -> vertex of A
  std::vector<uint8_t> flags;     // per candidate / per root
  std::vector<int32_t> leaves;    // leaves of A's tree met
  std::vector<int32_t> corners;   // per triangle met, 3 local codes of its corners
  std::vector<uint8_t> cut_bits;  // per triangle met: which of its edges are cut
  std::vector<int32_t> nearest;   // per candidate: slot in B's tree of the nearest triangle found (depth pass)
  std::vector<double> reach;      // per candidate: an upper bound of its distance to that triangle
  // When set (tests): every inside vertex settled by a neighbour's bound,
  // with that bound, is appended.
  std::vector<std::pair<int32_t, double>>* bounded_log = nullptr;
  std::vector<int32_t> level;     // per candidate: edges to its region's border (depth order)
  std::vector<int32_t> adj_begin, adj_fill, adj;  // edges among inside candidates
  std::vector<int32_t> queue;     // breadth-first order
};

struct InsideResult {
  double max_depth = 0;      // max dist(v, B) over the vertices v of A inside B
  int32_t deepest = -1;      // that vertex (smallest index among equals), -1 if none
  int64_t inside = 0;        // vertices of A strictly inside B
  int64_t candidates = 0;    // vertices of A in box(A) ^ box(B), not on B
  int64_t regions = 0;       // regions of candidates
  int64_t ray_tests = 0;     // classify_point calls
  int64_t undecided = 0;     // regions no ray direction could classify (taken as outside)
  int64_t searches = 0;      // distance searches that ran to the end (not stopped early)
  int64_t bounded = 0;       // inside vertices no search looked at: a neighbour's bound is below the maximum
};

// The vertices of A inside B and their largest distance to B's surface.
// cut_edges: edges (u, v), u < v, of A that meet B's surface, sorted, unique;
// surface_vertices: vertices of A lying on B's surface, sorted, unique (both
// from the pair's curve points). Supersets are allowed (an extra cut only
// splits a region), missing entries are not. B must be closed for "inside" to
// mean anything.
// per_vertex: every candidate is its own region (one ray test each). Needed
// where the surfaces also touch or overlap in a plane (coplanar cut faces of
// clipped RVEs): a surface can pass from inside B to outside along such a
// contact without a crossing, so no curve point cuts the edges there and
// regions would join both sides.
InsideResult vertices_inside(const Tow& a, const TriangleTree& tree_a, const Tow& b,
                             const TriangleTree& tree_b,
                             std::span<const std::pair<int32_t, int32_t>> cut_edges,
                             std::span<const int32_t> surface_vertices, InsideScratch& scratch,
                             bool per_vertex = false);

}  // namespace rve
