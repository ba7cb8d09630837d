// Overlap resolution (issue 7): after conforming repair, the tows of an
// intersecting pair share their curves as chains of vertices; the chains cut
// each tow surface into patches that lie wholly inside or wholly outside the
// other tow. The inside patches of both tows bound the overlap volume.
//
// Notation: a pair (x, y) with its PairConstraints c (x = c.tow_a,
// y = c.tow_b, meshes as repair output them). A patch of a tow is a connected
// component of its triangles, two triangles joined when they share an edge
// that is not a chain edge of the pair (an edge between consecutive chain
// vertices, and last-first on a closed curve). Patches are numbered by their
// smallest triangle.
//
// Classification: a patch has no crossing with the other tow's surface (every
// crossing is on a curve, every curve is a chain), so one exact inside test
// (core/inside.h classify_point) decides it. The point is a vertex of the
// patch that is on no chain of the pair (exact: a mesh vertex), first by
// triangle then corner order, skipping vertices the test finds on the other
// surface (contact); only a patch whose every vertex is a chain vertex or on
// the other surface falls back to triangle centroids (rounded; fine unless a
// triangle is a sliver thinner than the rounding). A patch whose box misses
// the other tow's box is outside without a test.
//
// `priority` (winner w, loser l): l's new surface is l's outside patches plus
// w's inside-l patches with reversed orientation, i.e. the surface of l minus
// w. The borrowed patches share the chain vertices with l bit for bit, so the
// result is closed when every chain vertex is shared (c.unshared_a ==
// c.unshared_b == 0). It is then validated (core/validate.h): closed,
// manifold, consistently oriented; shells outward except the cavities left by
// whole shells of w inside l (patches with no chain edge). A winner shell
// wholly inside l becomes such a cavity; a loser shell wholly inside w is
// dropped. A loser wholly inside the winner has no curves, hence no
// constraints, and is not handled here.
//
// Three or more tows: resolve pairs one after another in a fixed order of
// priority p0 > p1 > p2 ...: p1 -= p0, then p2 -= p0 and p2 -= p1 (the new
// p1), and so on. Each step needs the pair's constraints on the current
// meshes: remap_constraints() rewrites the constraints of a later pair
// through source_vertex after one of its tows was replaced. This works while
// the overlaps of different pairs are disjoint. It fails, with a status, where
// three tows share a region: there the curves of (p0, p1) and (p0, p2) cross
// on triangles of p0, the crossing vertices are unshared (kUnsharedChain), and
// a chain of (p1, p2) lies inside p0, so it has no vertices left on the new p1
// (remap_constraints fails). Such a region needs the pair (p1', p2) detected
// and repaired again, and the new p1 carries p0's surface there, which meets
// p2's new surface in coplanar contact (not handled by detection as a curve).
//
// Thread-safety: reentrant; inputs are read-only.
#pragma once

#include "core/constraints.h"
#include "core/inside.h"
#include "core/rve.h"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace rve {

// The undirected chain edges (u, v), u < v, of one side of c (side 0: tow_a's
// chains, 1: tow_b's), sorted, unique.
std::vector<std::array<int32_t, 2>> chain_edges(const PairConstraints& c, int side);

// The chain vertices of one side of c, sorted, unique.
std::vector<int32_t> chain_vertices(const PairConstraints& c, int side);

struct Patches {
  std::vector<int32_t> patch;           // #F: patch of each triangle, in [0, count)
  int32_t count = 0;
  std::vector<int32_t> first_triangle;  // #count: smallest triangle of each patch
  std::vector<uint8_t> has_cut_edge;    // #count: 1 when the patch borders a cut edge
  int64_t missing_cut_edges = 0;        // cut edges that are not edges of the mesh
};

// The patches of `tow` separated by `cut_edges` ((u, v), u < v, sorted,
// unique; indices into tow.vertices). Triangles across a non-manifold
// (valence > 2) uncut edge are all joined. Throws rve::Error (EdgeMap) on an
// index out of range.
Patches compute_patches(const Tow& tow, std::span<const std::array<int32_t, 2>> cut_edges);

enum class PatchSide : uint8_t { kOutside, kInside, kUndecided };

// "outside", "inside", "undecided".
const char* patch_side_name(PatchSide s);

struct PatchClassification {
  std::vector<PatchSide> side;  // #patches
  int64_t ray_tests = 0;        // classify_point calls
  int64_t box_outside = 0;      // patches decided outside by boxes alone
  int64_t centroid_tests = 0;   // tests at a centroid (no usable vertex)
};

// Classifies every patch of `tow` against `other` (closed), as described at
// the top. on_curve: #tow.vertices, 1 for the chain vertices of the pair
// (never used as test points). other_tree: build_triangle_tree(other).
PatchClassification classify_patches(const Tow& tow, const Patches& patches,
                                     std::span<const uint8_t> on_curve, const Tow& other,
                                     const TriangleTree& other_tree);

enum class ResolveStatus : uint8_t {
  kResolved,
  kUnsharedChain,   // a chain vertex is not in vertex_pairs (curves of other pairs cross it)
  kBadConstraints,  // a chain edge is no mesh edge, an index is out of range, or a vertex
                    // pair's coordinates differ
  kUndecidedPatch,  // no test point of a patch could be classified
  kInvalidResult,   // the new surface failed validation (message: the reasons)
};

// "resolved", "unshared_chain", "bad_constraints", "undecided_patch", "invalid_result".
const char* resolve_status_name(ResolveStatus s);

struct PriorityResult {
  ResolveStatus status = ResolveStatus::kResolved;
  std::string message;       // empty when kResolved; else names the pair and the tows
  int32_t winner = -1, loser = -1;  // tow indices (from the constraints)
  Tow mesh;                  // the loser's new surface (loser's name); empty unless kResolved
  // #mesh.vertices: the loser's vertex v (>= 0, the shared chain vertices
  // included) or the winner's vertex -1 - v. Loser vertices come first, in
  // ascending order, then the winner's, ascending.
  std::vector<int32_t> source_vertex;
  // #mesh.triangles: the loser's triangle t (>= 0, kept as it is) or the
  // winner's triangle -1 - t (borrowed, reversed). Same order as the vertices.
  std::vector<int32_t> source_triangle;
  // The interface for a tie: (winner vertex, mesh vertex) for every vertex of
  // the borrowed patches, bitwise equal coordinates; sorted.
  std::vector<std::array<int32_t, 2>> interface_pairs;
  int32_t patches_winner = 0, patches_loser = 0;  // patch counts
  int32_t inside_winner = 0, inside_loser = 0;    // patches inside the other tow
  int64_t ray_tests = 0;
  int64_t borrowed_triangles = 0, removed_triangles = 0;
  double volume_before = 0;   // the loser's (validate_tow)
  double volume_after = 0;    // of `mesh` (0 unless kResolved)
  double overlap_volume = 0;  // volume_before - volume_after (0 unless kResolved)
};

// `priority` resolution of one pair: the winner keeps its surface, the loser
// gives up the whole overlap. tow_a, tow_b: the repaired meshes of c.tow_a and
// c.tow_b; winner_side 0: tow_a wins, 1: tow_b wins. Expected failures on
// user data come back as a status (never throws on bad constraints).
PriorityResult resolve_priority(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                                int winner_side = 0);

// Rewrites one side of `c` (side 0: tow_a, 1: tow_b) for a new mesh of that
// tow whose vertex i came from old vertex source_vertex[i] (>= 0; negative
// entries, vertices from elsewhere, are ignored), e.g.
// PriorityResult::source_vertex. False, with `why`, when a chain vertex has
// no new vertex (it was removed); c is then unchanged.
bool remap_constraints(PairConstraints& c, int side, std::span<const int32_t> source_vertex,
                       std::string* why = nullptr);

}  // namespace rve
