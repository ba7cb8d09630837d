// Local improvement of one repaired tow mesh around its intersection curves
// (issue 5): snapping, edge flips and tangential smoothing of the free
// vertices near the curves, the curves themselves kept fixed.
//
// Why: inserting an exact curve into a tow mesh makes slivers wherever the
// curve passes close to an existing vertex (tiny or needle triangles at that
// vertex) or runs close to an edge (a strip of needles between the edge and
// the curve). The curve vertices are shared bit for bit with the other tow of
// the pair, so they must not move; the vertices that cause the slivers are
// the tow's own ("free") vertices next to the curve, and those may move.
//
// Notation: V, F the vertex and triangle counts of the mesh given (the output
// of embed_curves); "locked" vertices are the curve vertices (every vertex of
// a constraint chain of the tow), "locked" edges the chain edges; the other
// vertices are free. L(v) is the mean length of the edges at v other than the
// one being collapsed. The ring is the set of triangles within two edges of a
// locked vertex; only ring triangles change.
//
// Operations (each accepted only when it creates no zero-area triangle, keeps
// every new triangle's normal within max_normal_turn_deg of its input
// triangle's (a new sliver, min angle < 5 degrees, need only keep the
// orientation), keeps the tow's total |volume change| within
// max_volume_change (the flips within max_flip_volume_change and the moves
// within max_smooth_volume_change, on top),
// and improves the quality: see CollapseEval::improves for
// collapses; flips and moves must raise the smallest angle they touch):
//   curve   (MeshImprover::curve_collapse, driven by parallel/coarsen.h for
//           both tows of a pair) merge a curve vertex into its neighbour along
//           the curve: the curve coarsening of the method's first plan.
//   twins   merge two curve vertices of one chain at bitwise the same
//           coordinates (two coinciding curve points: one vertex on the other
//           tow) and drop the zero-area triangles between them; no geometry
//           changes, so this needs no partner on the other tow.
//   snap    collapse a free vertex v into an adjacent locked vertex c when
//           |v - c| <= snap_tolerance * L(v) (the link condition holds, so the
//           mesh stays a 2-manifold). Candidates are processed by increasing
//           |v - c| / L(v), then v, then c, so the result is deterministic.
//           This removes the slivers of a curve passing near a vertex; for a
//           curve along an edge both ends collapse and flips finish the job.
//   flip    Lawson-style flips of free edges (not chain edges) between two
//           triangles, when the min angle of the pair rises and the two
//           surfaces deviate by at most flip_deviation * the longer diagonal
//           (distance between the two diagonals).
//   smooth  one sweep over the free ring vertices at a triangle under
//           5 degrees (they come first to the moves' budget), then
//           smooth_iterations Gauss-Seidel passes over those
//           whose star has a triangle under 25 degrees (improve_work.h
//           is_poor), in index order: move v to the mean of its neighbours
//           projected to the closest point of the input triangles its star
//           came from, so v stays on the input surface (but for a
//           volume-keeping shift: keep_star_volume below).
//           Where the mean leaves
//           a triangle of the star under 5 degrees, steps of 0.1, 0.2, 0.35
//           and 0.5 of the way to each neighbour are tried as well (projected
//           likewise; a needle's tip moves towards the short edge it faces)
//           and the position that lifts the star's smallest angle most is
//           taken (ties: the first). The moves have their own volume budget
//           (max_smooth_volume_change); no star triangle turns beyond
//           max_normal_turn_deg of its input triangle's normal, or further
//           where it already was (a triangle across a crease of the input).
//           Measured on the default RVE, new
//           triangles under 5 degrees: 373 -> 259 with the search alone, 122
//           with its budget too (--resolve split); 655 -> 580 -> 305
//           (--resolve none).
//   refine  (core/refine.cpp; after snap, before flip and smooth, while the
//           input triangles' regions are flat) a triangle under
//           refine_angle_deg whose input triangle is not gets Steiner
//           points: inserted inside it (or, for a long chain edge next to
//           a close corner, at the apex above that edge, in a neighbour), on
//           its input triangle's plane, with Delaunay flips among the
//           triangles on or within 1e-4 of that plane (chain edges never
//           flipped or split), so the curves stay what they are, the surface
//           moves by at most twice that tolerance (the volume of the flips
//           that are not exactly planar is charged to their budget,
//           max_flip_volume_change, and their normals stay within
//           max_normal_turn_deg) and the stage's crossing check sees every
//           new triangle. These are the fans a dense curve
//           leaves across a large input triangle, and the triangles between
//           two curves leaving a junction. New vertices come after the given
//           ones (source_vertex -1), in a fixed order.
//   final snap  (ImproveOptions::final_snap) a snap pass after the flips
//           and moves, under the same rules, then a flip pass. A snap
//           judged before them can lower its star's worst angle where a
//           later flip would have lifted it (a free vertex next to a curve
//           that runs along a crease: the snap first leaves three nearly
//           collinear corners that a flip then removes); afterwards the same
//           snap raises it. Measured (new triangles under 5 degrees, largest
//           aspect ratio, --resolve none): default RVE 29 -> 27, the default
//           RVE at 100 k triangles 27 -> 26 and 3557 -> 168; the same counts
//           on the 5 M RVE, the raw TexGen sets, the generated weaves, 18
//           random rotations of the TexGen weaves; interlock 181 either way,
//           whose snaps there find the merge budget spent by the coarsening.
//   final refine  (ImproveOptions::final_refine) a refinement pass after
//           the final snap, then a flip pass. The flips and moves leave
//           poor triangles of their own at the curves (a short curve edge
//           facing a far corner that a flip made its neighbour), and a
//           smoothed free vertex may now lie on a neighbouring input
//           triangle, off its parent's plane: the pass takes a plane
//           tolerance of 3e-4 instead of 1e-4 (its points still lie on the
//           current surface; a flip that is not exactly planar is still
//           charged and turn-checked). Measured (new triangles under
//           5 degrees, --resolve split / none): default RVE 2 -> 0 /
//           27 -> 26, 5 M RVE 4 -> 0 / 4 -> 0, clipped TexGen twill
//           354 -> 348 / 345 -> 339, clipped plain weave 894 -> 886; the
//           others the same.
// Frozen vertices (optional, e.g. from a check that found a new crossing
// with another tow) take part in no operation, in any role; vertices marked
// kNoSnap (parallel/improve.h: after a first crossing, which the snaps made
// on the generated weaves) in no snap, in either role.
//
// Guarantees: free operations leave the curve vertices where they are and
// the chain edges edges, so conformity with the other tows is kept; a curve
// merge keeps it when the other tow does the same merge (parallel/coarsen.h
// sees to that). The mesh stays closed, 2-manifold and oriented. Whether the
// changed triangles cross another tow is not decided here (core has one tow
// only): parallel/improve.h checks that and freezes where it finds one.
//
// Thread-safety: reentrant; one MeshImprover per tow, many tows at once.
#pragma once

#include "core/quality.h"
#include "core/rve.h"

#include <array>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace rve {

struct ImproveOptions {
  bool snap = true;                  // collapse free vertices into nearby curve vertices
  bool flip = true;                  // flip free edges where the min angle rises
  bool smooth = true;                // move free ring vertices tangentially
  double snap_tolerance = 0.4;       // collapse when |v - c| <= this * L(v) (0.4: measured, README)
  bool keep_crossings = false;       // no snap or flip leaves a triangle with two curve edges (an
                                     // ear of a chain, which the other tow may also get on the same
                                     // shared vertices: the surfaces would coincide there instead
                                     // of crossing); set for the overlap resolution, which splits
                                     // crossings only. A snap may leave one whose curve edges
                                     // are all ImproveInput::ear_edges, unless it is one of
                                     // ImproveInput::partner_ears.
  double max_normal_turn_deg = 30;   // no operation turns a triangle's normal more than this
  double flip_deviation = 0.02;      // flip surface deviation bound, relative to the diagonal
  int smooth_iterations = 2;         // Gauss-Seidel passes
  double max_volume_change = 1e-4;   // sum of |volume change| of the snaps and curve merges,
                                     // relative to the tow's volume (refinement's flips are charged
                                     // to max_flip_volume_change)
  // The smoothing's own budget, on top of that: sum of |volume change| of its
  // moves, relative to the tow's volume. A tow's total stays within the sum
  // of the three budgets here (total_volume_change()). Separate, so that the snaps, which come
  // first, cannot spend the moves' share: with one budget of 1e-4 the
  // smoothing had no room left on most tows (measured on the default RVE:
  // new triangles under 5 degrees 259 with one budget of 1e-4, 117 with one
  // of 2e-4 and over, but the generated 4x4 plain weave then went from 44 to
  // 771, its snaps making new crossings; 122 and 46 with the budgets apart).
  double max_smooth_volume_change = 2e-4;
  // A smoothing move keeps its star's volume where the star's input
  // triangles form a smooth patch (each within max_normal_turn_deg of the
  // star's area-weighted normal): the position projected onto the input
  // surface is shifted along that normal by what the move would change, when
  // that shift is at most a tenth of the move (larger shifts are not made:
  // the move is then judged on the surface), so the move spends none of
  // max_smooth_volume_change. A move that would add volume is shifted inward
  // (the vertex then lies inside the input surface, on its own tow's side);
  // one that would remove volume outward, with keep_star_volume_outward, but
  // for the vertices ImproveInput::no_outward names. An outward shift can
  // reach a neighbour that the coarse chords keep clear of, which only the
  // stage's check against the other tows sees: the stage (parallel/improve.h,
  // improve_repaired) bars a tow from outward shifts once it blames a
  // triangle with a corner shifted so (ImproveResult::shifted_outward) and
  // no corner a snap merged into, and redoes it. Measurements at
  // core/improve.cpp try_move.
  bool keep_star_volume = true;
  bool keep_star_volume_outward = true;
  // The flips' own budget, likewise on top (sum of |volume change| of the
  // free-edge flips and refinement's Delaunay flips, relative to the tow's
  // volume). Separate, because the
  // flips come after the snaps and curve merges and found their share spent
  // where the mesh is coarse. Measured (new triangles under 5 degrees,
  // `--resolve split` / `none`, flips sharing 1e-4 -> their own 1e-4): TexGen
  // twill 27 -> 16 / 31 -> 18, generated orthogonal 3D weave 70 -> 29 /
  // 72 -> 29, interlock 4x4x2 404 -> 302 / 993 -> 592, default RVE
  // 122 -> 121 / 72 -> 58; generated satin 504 -> 510 / 530 -> 499; the
  // other sets the same. 5e-5 did less (default RVE 64, interlock 817, with
  // --resolve none), 2e-4 no more there (74, 612: more flips make more new
  // crossings, whose corners are then frozen; before a resolution 2e-4 is
  // better, kResolvingFlipVolumeChange).
  double max_flip_volume_change = 1e-4;  // (kResolvingFlipVolumeChange before a resolution)
  // The bound on a tow's relative volume change that the three budgets
  // make together (4e-4 by default; 5e-4 as the CLI resolves, with
  // kResolvingFlipVolumeChange).
  double total_volume_change() const { return max_volume_change + max_flip_volume_change + max_smooth_volume_change; }
  // Curve coarsening (parallel/improve.h: it edits both tows of a pair):
  bool coarsen = true;               // merge a curve point into a chain neighbour closer than
                                     // snap_tolerance * L (L: mean free edge length at it)
  double coarsen_deviation = 0.05;   // ... when the curve moves by at most this * L
  int coarsen_passes = 8;            // at most this many passes (merges of one pass do not interact)
  bool refine = true;                // Steiner points in flat regions where a triangle stays poor
  double refine_angle_deg = 5;       // ... a triangle under this smallest angle (degrees)
  bool final_snap = true;            // with snap and flip or smooth: a last snap pass after
                                     // them, then a flip pass (see "final snap" above)
  bool final_refine = true;          // with refine and flip or smooth: a last refinement pass
                                     // after them, then a flip pass (see "final refine" above)
};

// Values of ImproveInput::frozen.
inline constexpr char kFrozen = 1;
inline constexpr char kNoSnap = 2;

// The flips' budget the CLI gives the stage when the overlap resolution
// follows (keep_crossings; with --max-volume-change it splits that value as
// always). Measured, new triangles under 5 degrees with `--resolve split`,
// flip budget 1e-4 -> 2e-4 (1.5e-4 the same but the clipped twill):
// default RVE 12 -> 7 (largest aspect 160 -> 84), generated orthogonal 3D
// weave 29 -> 0 (the flips its thin input triangles need ran out), clipped
// TexGen twill 872 -> 805, the others unchanged (TexGen sets, interlocks,
// generated plain, twill, satin, 4x4 plain weave, 5 M); the largest relative
// volume change 3.95e-4 -> 4.86e-4 (orthogonal weave); `--resolve priority`
// likewise (default RVE 12 -> 7, orthogonal 29 -> 0, clipped twill 892 ->
// 823, interlock 695 -> 689). Without the
// resolution 2e-4 made more flips cross other tows (default RVE 33 -> 55 new
// slivers, 28 -> 44 violations; interlock 592 -> 612), so the stage's own
// default stays 1e-4.
inline constexpr double kResolvingFlipVolumeChange = 2e-4;

struct ImproveInput {
  const Tow* mesh = nullptr;                          // the embedded tow (V, F)
  const std::vector<int32_t>* parent_triangle = nullptr;  // #F: input triangle of each
  const Tow* input = nullptr;                         // the input tow (smoothing projects onto it)
  std::vector<char> locked;                           // #V: 1 for curve vertices
  std::vector<std::array<int32_t, 2>> locked_edges;   // chain edges (either order)
  // With ImproveOptions::keep_crossings: the chain edges along which a snap
  // may leave an ear (those of the pairs where this tow comes first: the
  // other tow's snaps and flips leave none there, so the two cannot make the
  // same one), and the triangles it may not leave as ears all the same
  // (vertex triples, any order: the other tow's triangles on three vertices
  // it shares with this one, in this tow's vertices). Both follow the curve
  // and twins merges (a merged vertex is renamed to its target), which the
  // other tow does alike.
  std::vector<std::array<int32_t, 2>> ear_edges;
  std::vector<std::array<int32_t, 3>> partner_ears;
  // Empty or #V: kFrozen takes part in no operation; kNoSnap in no snap (as
  // the snapped vertex or as the one it merges into), but in curve and twins
  // merges, flips, moves and refinement; 0 in everything.
  std::vector<char> frozen;
  // Empty or #V: 1 for the vertices whose smoothing moves are not shifted
  // outward (ImproveOptions::keep_star_volume_outward).
  std::vector<char> no_outward;
  // When set: the snaps of an earlier run on the same mesh (ImproveResult::
  // snaps), which made the same sequence of snap passes (prepare() called in
  // both or in neither). Each snap pass then replays its own part of them, those still
  // valid and improving (frozen vertices take part in none), in order,
  // instead of searching for candidates, so that a tow redone after a
  // crossing keeps its other snaps. A search would spend the volume budget
  // the frozen ones freed on snaps elsewhere: on a generated plain weave
  // those made new crossings every round (6, 12, 18, 24 violations) until
  // every tow was reverted.
  const std::vector<std::array<int32_t, 3>>* snaps = nullptr;
};

struct ImproveStats {
  int64_t curve_collapses = 0;    // curve vertices merged into a chain neighbour (MeshImprover::curve_collapse)
  int64_t collapses = 0;          // free vertices snapped into curve vertices
  int64_t flips = 0;              // free-edge flips, refinement's Delaunay flips included
  int64_t smoothed_vertices = 0;  // distinct vertices moved by smoothing
  int64_t steiner_vertices = 0;   // vertices added by refine (on the current surface)
  double max_displacement = 0;    // largest distance from a vertex's input position to its final one
  double volume_before = 0, volume_after = 0;  // signed, about the first vertex
};

struct ImproveResult {
  Tow mesh;                              // V' vertices (given ones first, then Steiner points), F' triangles
  std::vector<int32_t> parent_triangle;  // #F': input triangle of each (a flipped pair keeps theirs)
  std::vector<int32_t> vertex_map;       // #V: index in `mesh` of each given vertex (a snapped
                                         // vertex maps to the curve vertex it merged into)
  std::vector<int32_t> source_vertex;    // #V': the given vertex each output vertex is (-1: a Steiner point)
  std::vector<char> changed;             // #F': 1 when the triangle is not one of the given ones
  std::vector<std::array<int32_t, 3>> snaps;  // (v, c, pass): the snaps made, in order (pass: the snap pass)
  std::vector<int32_t> shifted_outward;       // given vertices a move shifted outward (ascending)
  ImproveStats stats;
};

// The smallest angle under which a triangle counts as poor (issue 5's target:
// no new triangle under 5 degrees), and how far a change that removes poor
// triangles from a star may lower its worst angle: to this fraction of it.
inline constexpr double kPoorAngleDeg = kMinAngleThresholds[0];  // core/quality.h: the report's 5 degrees
inline constexpr double kPoorAngleRad = kPoorAngleDeg * std::numbers::pi / 180;
inline constexpr double kPoorTradeFactor = 0.1;

// Whether the stars of a curve merge (the triangles it replaces and those it
// makes, both tows' together) may take it, as far as their worst angle goes: the worst angle does not drop (by more than 0.1 %: a
// sliver the change only moves keeps its angle up to rounding), or the star
// loses poor triangles and keeps its worst angle above kPoorTradeFactor of
// what it was. The second is what removes a short curve edge whose removal
// leaves a slightly worse sliver beside it. The angle deficit decides the
// rest (parallel/coarsen.cpp).
// Measured on the default RVE with --resolve none (README, "Element
// quality"): new triangles under 5 degrees 2,480 with the first rule and one
// coarsening round, 655 with both and two rounds. Judging each tow's star on
// its own (and letting a side that stays above 5 degrees lose margin) gave
// 438 there, but reverted 16 of the 24 tows of a generated interlock (new
// crossings; 6,654 against 2,706). In a one-round trial a factor of 0.2 left
// 1.6 times as many, 0.05 7 % fewer than 0.1, which keeps the worst angle
// further from zero.
inline bool worst_acceptable(double old_worst, double new_worst, int old_poor, int new_poor) {
  return new_worst >= 0.999 * old_worst || (new_poor < old_poor && new_worst >= kPoorTradeFactor * old_worst);
}

// Validity of collapsing a curve vertex into a chain neighbour (evaluated, not
// applied): the link condition, normals within max_normal_turn_deg of the
// input triangles', and the smallest angle of the star before and after.
struct CollapseEval {
  bool ok = false;
  double old_worst = 0, new_worst = 0;      // smallest angle of the star (radians)
  double old_deficit = 0, new_deficit = 0;  // sum over the star of max(0, 30 deg - min angle)
  int old_poor = 0, new_poor = 0;           // triangles of the star under kPoorAngleDeg
  double dvolume = 0;                       // signed volume change
  bool rounding = false;  // a move at rounding distance: the worst angles compared are both noise
  // A snap is taken when the worst angle does not drop (by more than 0.1 %:
  // a sliver the collapse only moves keeps its angle up to rounding) and the
  // deficit does (a star with two slivers loses one, the other may remain
  // for a later operation). At rounding distance the worst angles are those
  // of needles (1e-16 rad, noise): only the deficit counts. (Curve merges
  // may also trade, worst_acceptable; letting snaps trade too left 551 new
  // slivers on the default RVE with --resolve none instead of 655, but made
  // a needle of aspect 1e6 on the TexGen twill, where CGAL's is 2.3e6, and
  // 34 more slivers on the clipped plain weave.)
  bool improves() const {
    return ok && (rounding || new_worst >= 0.999 * old_worst) && new_deficit < old_deficit;
  }
};

// The editable mesh of one tow (see above). Callers coordinate the curve
// merges of the two tows of a pair (a curve vertex dropped on one tow must be
// dropped on the other): curve collapses come first, then improve(), then
// finish(), whose result keeps the vertices' relative order (removed ones
// dropped, Steiner points appended) and the triangles'. Indices are those of in.mesh; the input must
// outlive the object. The constructor throws rve::Error naming the tow when
// the input's sizes disagree (locked, frozen, parent_triangle) or an index is
// out of range.
// Two vertices closer than this times the local edge length coincide but
// for their last bits (distinct intersection points computed apart, or a
// modeller's -9.6e-17 for 0): merging them moves nothing that matters, so a
// collapse at that distance is judged by the angle deficit alone and need
// only keep each triangle's orientation (evaluate_curve_collapse, the snaps),
// and the coarsening merges such curve points whatever else it drops
// (parallel/coarsen.h). Left alone they make needles of aspect 1e15.
inline constexpr double kRoundingDistance = 1e-12;

class MeshImprover {
 public:
  MeshImprover(const ImproveInput& in, const ImproveOptions& opt);
  ~MeshImprover();
  MeshImprover(MeshImprover&&) noexcept;
  MeshImprover& operator=(MeshImprover&&) noexcept;

  // Merging curve vertex v into its chain neighbour c (see CollapseEval).
  // Not ok for a free v, a non-chain edge, a frozen or merged vertex, or a v
  // with more than two chain edges (a junction).
  CollapseEval evaluate_curve_collapse(int32_t v, int32_t c);
  // Applies it when still valid and within the volume budget; the chain
  // edge (v, w) becomes (c, w). Returns whether it was applied. rounding:
  // v lies at rounding distance from c (the merge moves nothing that
  // matters), so frozen vertices do not stop it.
  bool curve_collapse(int32_t v, int32_t c, bool rounding = false);
  // v and its neighbours, sorted (empty for a merged vertex).
  std::vector<int32_t> closed_neighbourhood(int32_t v);
  // The triangles at v (ids of in.mesh), sorted.
  std::vector<int32_t> star(int32_t v);
  // Mean length of the edges at v that are not chain edges (0 if none).
  // mean_free_edge and position may be called from several threads at once
  // while nothing edits the mesh; the other members may not.
  double mean_free_edge(int32_t v);
  Vec3 position(int32_t v) const;
  // Volume change still allowed by max_volume_change (absolute).
  double volume_room() const;
  // The length of the given mesh's box diagonal (the tow's size, for what
  // counts as rounding at its scale).
  double diagonal() const;

  // The passes between the curve coarsening's two rounds (parallel/coarsen.h):
  // the merge of coinciding curve points and, with opt.snap, the snap. A
  // snap takes the free vertices next to the curves away, so the second
  // round judges each curve point by the edges that remain. Optional:
  // improve() runs both again.
  void prepare(const ImproveOptions& opt);
  // The snap, flip, smooth and refine passes of `opt`.
  void improve(const ImproveOptions& opt);
  // The result; the object is spent.
  ImproveResult finish();

  class Work;

 private:
  bool in_range(int32_t v) const;
  std::unique_ptr<Work> work_;
};

// Signed volume enclosed by a closed tow (sum of signed tetrahedra about its
// first vertex; when no triangle uses that vertex, summed about a corner and
// carried over to it, so that a stray vertex far away does not take the
// digits).
double signed_volume(const Tow& tow);

}  // namespace rve
