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
// triangle is a sliver thinner than the rounding), skipping centroids within
// 1e-6 of their triangle's longest edge of the other surface; a patch whose
// every centroid is so is outside (it lies on that surface: a touching
// contact the input's rounding turned into a tiny closed curve, the same
// triangle on both sides, which ray tests at the rounded centroids could put
// on opposite sides, leaving a hole). A patch whose box misses the other
// tow's box is outside without a test.
//
// `priority` (winner w, loser l): l's new surface is l's outside patches plus
// w's inside-l patches with reversed orientation, i.e. the surface of l minus
// w. The borrowed patches share the chain vertices with l bit for bit, so the
// result is closed when every chain vertex is shared (c.unshared_a ==
// c.unshared_b == 0). Vertices are merged through the vertex pairs: a vertex
// paired with two vertices of the other side (coincident vertices, where a
// curve runs along a zero-area triangle of the input) merges those two, and
// triangles left with a repeated index are dropped. It is then validated
// (core/validate.h): closed, manifold, consistently oriented; shells outward
// except the cavities left by whole shells of w inside l (patches with no
// chain edge). A winner shell wholly inside l becomes such a cavity; a loser
// shell wholly inside w is dropped (a loser with nothing left is refused:
// kInvalidResult). A tow wholly inside another has no curves, so repair
// lists no constraints for the pair; it is resolved only when the caller
// passes constraints without curves for it.
//
// Three or more tows: see resolve_priority_tow below (each tow minus the
// union of the tows that outrank it, from the repaired meshes).
//
// Thread-safety: reentrant; inputs are read-only.
#pragma once

#include "core/constraints.h"
#include "core/edge_map.h"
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
  int32_t far_patch = -1;               // with `far`: the one patch holding every far triangle
};

// The patches of `tow` separated by `cut_edges` ((u, v), u < v, sorted,
// unique; indices into tow.vertices). Triangles across a non-manifold
// (valence > 2) uncut edge are all joined. Throws rve::Error (EdgeMap) on an
// index out of range.
Patches compute_patches(const Tow& tow, std::span<const std::array<int32_t, 2>> cut_edges);

// The same with edges = EdgeMap of tow.triangles (built once by a caller that
// cuts one tow many ways). far: empty, or #F; triangles with far[f] != 0 all
// go into one patch (far_patch) and are not joined to the others, so the
// other patches are the parts of the real ones that avoid far triangles.
Patches compute_patches(const Tow& tow, const EdgeMap& edges, std::span<const std::array<int32_t, 2>> cut_edges,
                        std::span<const uint8_t> far = {});

enum class PatchSide : uint8_t { kOutside, kInside, kUndecided };

// "outside", "inside", "undecided".
const char* patch_side_name(PatchSide s);

struct PatchClassification {
  std::vector<PatchSide> side;  // #patches
  int64_t ray_tests = 0;        // classify_point calls
  int64_t box_outside = 0;      // patches decided outside by boxes alone
  int64_t centroid_tests = 0;   // tests at a centroid (no usable vertex)
  int64_t on_other = 0;         // patches with no usable vertex, every centroid on the other surface (outside)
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
  kLeftOut,         // took no part (the CLI's refused tows: unusable, copies, self-
                    // intersecting), written as they are; not a failure
};

// "resolved", "unshared_chain", "bad_constraints", "undecided_patch", "invalid_result", "left_out".
const char* resolve_status_name(ResolveStatus s);

struct PriorityResult {
  ResolveStatus status = ResolveStatus::kResolved;
  std::string message;          // empty when kResolved; else names the pair or tow
  int32_t loser = -1;           // tow index
  std::vector<int32_t> winners;  // tows it gives up volume to, ascending
  Tow mesh;                     // the loser's new surface (its name); empty unless kResolved
  // #mesh.vertices: the (tow, vertex) each came from: the loser's own vertex
  // (the shared chain vertices included) or a winner's. Loser vertices come
  // first, ascending, then each winner's (ascending tow, then vertex).
  std::vector<std::array<int32_t, 2>> source_vertex;
  // #mesh.triangles: (tow, triangle): the loser's triangle kept as it is, or
  // a winner's triangle borrowed reversed. Same order as the vertices.
  std::vector<std::array<int32_t, 2>> source_triangle;
  // The interfaces for ties: (winner tow, winner vertex, mesh vertex) for
  // every winner vertex that is a vertex of the new mesh (borrowed, or a
  // chain vertex shared with the loser), bitwise equal coordinates; sorted.
  std::vector<std::array<int32_t, 3>> interface;
  // (loser triangle, winner tow): every triangle of the loser dropped because
  // its patch lies inside a winner, with the first winner (ascending) found
  // containing it; ascending triangles. Lets a caller split the volume given
  // up among the winners (parallel/split_stage.h).
  std::vector<std::array<int32_t, 2>> removed_inside;
  int32_t patches_loser = 0, inside_loser = 0;         // patches of the loser; of them inside a winner
  int32_t patches_winners = 0, borrowed_patches = 0;   // patches of the winners; of them borrowed
  int64_t ray_tests = 0;
  int64_t borrowed_triangles = 0;   // winner triangles in `mesh`
  int64_t removed_triangles = 0;    // loser triangles not in `mesh` (collapsed ones included)
  int64_t collapsed_triangles = 0;  // zero-area triangles between coincident chain vertices, dropped
  double volume_before = 0;   // the loser's (validate_tow)
  double volume_after = 0;    // of `mesh` (0 unless kResolved)
  double overlap_volume = 0;  // volume_before - volume_after: the volume given up (0 unless kResolved)
};

// `priority` resolution of one pair: the winner keeps its surface, the loser
// gives up the whole overlap. tow_a, tow_b: the repaired meshes of c.tow_a and
// c.tow_b; winner_side 0: tow_a wins, 1: tow_b wins. Expected failures on
// user data come back as a status (never throws on bad constraints).
PriorityResult resolve_priority(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                                int winner_side = 0);

// --- Many tows ---
//
// Priority over many tows: with ranks (lower rank wins; equal ranks: lower
// index wins), every tow l becomes l minus the union of the tows W(l) that
// outrank it and share a pair with it, computed from the repaired meshes
// (not from the already resolved winners): l's patches are cut by the chains
// of every pair (l, w); each winner's patches by the chains of (w, l) and of
// (w, w') for the other winners w'. Kept: l's patches outside every winner;
// borrowed (reversed): the patches of a winner w inside l and outside every
// other winner. All chain vertices of the pairs among {l} + W(l) are merged
// (union of their vertex pairs), so where three tows share a region the
// borrowed patches of two winners meet along the winners' own curve, and the
// triple points (shared by repair) close the corners.
// Why this is consistent: with l' = l - U_{w in W(l)} w, two resolved tows
// t_i' (rank i) and t_k' (rank k > i) are disjoint (t_k' misses t_i, t_i'
// lies in t_i), and the surface t_k' borrows from t_i is outside every tow
// that outranks t_i, so t_i' keeps it: the interface is one set of triangles.
// Each tow depends only on the repaired input, so tows are independent tasks.
// Cost: a winner triangle with a vertex strictly outside l's box is in a
// patch outside l, so those triangles are set aside without a flood fill
// (compute_patches' far); the patches of a winner are then the parts of its
// patches near l, classified each by its own test point. Where a winner's
// surface passes from inside l to outside without a curve (coplanar or
// tangent contact, which TexGen data has) a near part may be classified
// otherwise than the whole patch would be; the result is validated either way.
// Fails (a status for that tow) where a pair (l, w) has unshared chain
// vertices, or where a pair of two winners does and its curve runs inside l
// (the result is then open: kInvalidResult). Not handled: a tow wholly inside a higher-ranked one, or
// one that contains it, with no curves between them (no pair, no constraints).

// l = `loser` resolved against every tow that outranks it. tows: the
// repaired meshes (#T); constraints: of the pairs (RepairResult::constraints,
// indices into tows); rank: #T. A tow no one outranks comes back unchanged
// (a copy, winners empty). trees: empty, or #T build_triangle_tree(tows[t])
// (entries of tows in no pair may be empty), so that a caller resolving many
// tows builds each tree once; edge_maps likewise (empty, or #T EdgeMaps of
// the tows' triangles; entries of tows in no pair may be empty). Throws rve::Error when rank, trees, loser or a
// constraint's tow indices are out of range.
// Cost: O(F) of l and of each winner (edge maps, patches), plus one ray test
// per patch that is near the other tow. Reentrant: tows may run as parallel
// tasks sharing `trees`; the result does not depend on the order.
PriorityResult resolve_priority_tow(const std::vector<Tow>& tows,
                                    const std::vector<PairConstraints>& constraints,
                                    std::span<const int32_t> rank, int32_t loser,
                                    std::span<const TriangleTree> trees = {},
                                    std::span<const EdgeMap> edge_maps = {});

// resolve_priority_tow for every tow, in index order, with the trees built
// once (serial; a caller may run the tows as parallel tasks instead).
std::vector<PriorityResult> resolve_priority_all(const std::vector<Tow>& tows,
                                                 const std::vector<PairConstraints>& constraints,
                                                 std::span<const int32_t> rank);

// --- `split` (two tows, first step) ---
//
// The overlap of a pair is divided by an interface I midway between the two
// inside patches, and both tows use I (with opposite orientations) in place
// of their inside patches, so each gives up about half the overlap:
//   1. resolve_priority with a winning: b' = b's outside patches + a's inside
//      patches P_a reversed (chain vertices merged, validated);
//   2. every vertex v of P_a that is on no chain moves by
//      d(v) = -fraction h(v) n(v), n(v) a's outward unit vertex normal
//      (area-weighted), h(v) the distance along -n(v) to the first triangle
//      of b's inside patches P_b (the closest distance to P_b where that ray
//      misses P_b); then `smoothing` rounds of d(v) <- (d(v) + mean of the
//      neighbours' d) / 2 over P_a, chain vertices fixed at d = 0;
//   3. a' = a with those vertices moved, b' the same moves;
//   4. exact check (core/shared_contact.h meet_beyond_shared): no moved
//      triangle meets another triangle of a' or of b' beyond their shared
//      corners (pairs that already "meet" before the move are not counted:
//      the test is conservative for zero-area and coplanar neighbours, which
//      TexGen meshes have); on a violation the fraction is halved and 2-4 repeat, at most
//      max_halvings times, then fraction 0: the priority result (a keeps all).
// Every vertex of I is a vertex of both a' and b' with the same bits.
// Not checked here: that I meets no third tow (needs every tow:
// parallel/split_stage.h does that for a whole RVE, with the interfaces of
// all pairs at once; it smooths over free neighbours only and freezes
// vertices at folds). A coarse patch with no free vertex (e.g. a flat face
// of a box pushed into another) cannot move: I is then P_a, as with
// priority, until the patch is refined.
struct SplitOptions {
  double fraction = 0.5;  // of the way from P_a towards P_b
  int smoothing = 3;      // averaging rounds of the displacements
  int max_halvings = 4;   // before falling back to fraction 0
};

struct SplitResult {
  ResolveStatus status = ResolveStatus::kResolved;
  std::string message;  // empty when kResolved
  Tow mesh_a, mesh_b;   // the new tows (names kept); empty unless kResolved
  // #mesh_b.vertices: as PriorityResult::source_vertex (a moved vertex of
  // a's names its vertex in a, whose index in mesh_a is the same).
  std::vector<std::array<int32_t, 2>> source_vertex_b;
  // (vertex of mesh_a, vertex of mesh_b) on the interface, chains included.
  std::vector<std::array<int32_t, 2>> interface;
  double fraction = 0;           // used in the end (0: priority)
  int32_t halvings = 0;
  int64_t moved_vertices = 0;
  int64_t violations = 0;        // triangle pairs found meeting, over all tries
  double max_displacement = 0;
  double volume_a_before = 0, volume_b_before = 0, volume_a_after = 0, volume_b_after = 0;
  double overlap_volume = 0;     // from the priority step: vol(b) - vol(b minus a)
};

// tow_a, tow_b: the repaired meshes of c.tow_a, c.tow_b. Failures of the
// priority step come back with its status.
SplitResult resolve_split(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                          const SplitOptions& options = {});

}  // namespace rve
