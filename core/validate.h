// Validation of one tow's surface mesh: is it a closed, manifold, consistently
// and outward oriented triangle surface, with sound data?
//
// What is checked (F: triangles, V: vertices, E: edges of core/edge_map.h):
//   data      indices outside [0, V); non-finite coordinates, and finite ones
//             beyond the float range; vertices no triangle uses
//   topology  boundary edges (valence 1; a closed tow has none); non-manifold
//             edges (valence > 2); non-manifold vertices (the triangles around
//             the vertex, joined through the edges at that vertex, form more
//             than one fan); inconsistent edges (valence 2, both triangles use
//             the edge in the same direction); shells (rve::compute_shells)
//   geometry  zero-area triangles, decided exactly: a repeated index, or three
//             exactly collinear points (rve::collinear3d behind a proven
//             floating-point filter); duplicate triangles (the vertex set of an
//             earlier triangle, either orientation); bounding box, area and
//             signed volume per shell and in total
// Volumes are sums of signed tetrahedra from the centre of the box of the
// tow's corners (the vertices its triangles use: a stray unused vertex does
// not move it), with compensated (Neumaier) summation, so they do not lose
// digits to the mesh's distance from the origin. A shell is outward when its
// signed volume is > 0; for an open shell the value depends on that centre
// and only its sign for nearly closed shells is meaningful. A closed shell
// with signed volume < 0 that lies inside the tow's other shells (an exact
// inside test of one of its vertices against them, core/inside.h) is a
// cavity: the tow is hollow there (what the overlap resolution makes of a
// tow that another, outranking tow lies in), which is sound, so it is counted
// apart (cavity_shells) and not as inward. An outward shell inside the other
// shells puts material inside material (nested_shells): refused.
//
// Topology checks need valid indices: when any index is out of range they are
// skipped (topology_checked = false) and the tow is not usable. Triangles
// with a non-finite vertex, or one beyond the float range, are left out of the
// geometric sums and tests.
//
// The result is deterministic: serial, fixed summation order, first offenders
// by smallest index.
//
// Thread-safety: reentrant; many tows may be validated at once, each with its
// own ValidationWorkspace (or none).
#pragma once

#include "core/edge_map.h"
#include "core/rve.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace rve {

inline constexpr int64_t kNoLimit = std::numeric_limits<int64_t>::max();

// A shell is flat when its area is at most this times D^2 or the volume it
// encloses at most this times its area times D (D: the diagonal of the box of
// the shell's corners): a closed surface folded onto a sheet, a line or a point (every
// vertex collinear, or a tow collapsed by a far translation in float32),
// whose self-check meets every pair of its triangles. A tow of 4 x 1 x 0.26
// has a volume of 0.02 x area x D.
inline constexpr double kFlatShell = 1e-9;

// How many of each defect a tow may have and still be usable. The defaults
// accept what the pipeline handles (zero-area triangles, stray vertices,
// several shells) and refuse the rest.
struct ValidationOptions {
  int64_t max_boundary_edges = 0;          // open surfaces refused
  int64_t max_nonmanifold_edges = 0;       // edges used by > 2 triangles
  int64_t max_nonmanifold_vertices = 0;    // vertices with > 1 fan
  int64_t max_inconsistent_edges = 0;      // neighbours with opposite orientation
  int64_t max_inward_shells = 0;           // shells with signed volume <= 0
  int64_t max_nested_shells = 0;           // outward shells inside the tow's other shells
  int64_t max_flat_shells = 0;             // shells enclosing (next to) no volume (kFlatShell)
  int64_t max_duplicate_triangles = 0;     // repeats of an earlier vertex set
  int64_t max_repeated_index_triangles = 0;  // triangles such as (a, a, b)
  int64_t max_zero_area_triangles = kNoLimit;  // exactly collinear corners (repeated ones included)
  int64_t max_unreferenced_vertices = kNoLimit;  // vertices no triangle uses
  int64_t max_shells = kNoLimit;           // connected components
  // Invalid indices, non-finite coordinates and an empty tow always refuse.
};

// One connected shell, numbered as rve::compute_shells numbers them.
struct ShellStats {
  int64_t triangles = 0;
  int32_t first_triangle = -1;  // smallest triangle index in the shell
  double area = 0;
  double signed_volume = 0;  // > 0: outward
};

// Everything validate_tow finds. Plain data, so a driver can print it as a
// table or JSON; for_each_field lists the scalar fields in a fixed order.
// Counts are int64_t, lengths and volumes in the mesh's units.
struct TowValidation {
  std::string name;
  int64_t vertices = 0;
  int64_t triangles = 0;

  // Data.
  int64_t invalid_index_triangles = 0;  // triangles with an index outside [0, V)
  int64_t nonfinite_vertices = 0;       // vertices with a NaN or infinite coordinate
  int64_t beyond_float_vertices = 0;    // finite vertices with a coordinate beyond the float
                                        // range (|x| > FLT_MAX), which the detection's float
                                        // boxes cannot hold
  int64_t unreferenced_vertices = 0;    // vertices no triangle uses

  // Topology (all 0 when !topology_checked).
  bool topology_checked = false;
  int64_t edges = 0;
  int64_t boundary_edges = 0;        // valence 1
  int64_t nonmanifold_edges = 0;     // valence > 2
  int64_t nonmanifold_vertices = 0;  // more than one fan
  int64_t inconsistent_edges = 0;    // valence 2, same direction twice
  int64_t shells = 0;
  int64_t inward_shells = 0;         // signed volume <= 0, but for cavities
  int64_t cavity_shells = 0;         // signed volume < 0 and inside the tow's other shells (a hollow tow)
  int64_t nested_shells = 0;         // signed volume > 0 and inside the tow's other shells (material counted twice)
  int64_t flat_shells = 0;           // area or |signed volume| next to none (kFlatShell: a sheet, a line, a point)

  // Geometry.
  int64_t zero_area_triangles = 0;       // exact; includes repeated_index_triangles
  int64_t repeated_index_triangles = 0;  // two or three equal indices
  int64_t duplicate_triangles = 0;       // vertex set of an earlier triangle
  Box3 bounds;                           // of the finite vertices
  double area = 0;
  double volume = 0;  // sum of the shells' signed volumes
  std::vector<ShellStats> shell_stats;   // #shells

  // Verdicts.
  bool closed = false;                 // topology checked, no boundary edge
  bool manifold = false;               // no non-manifold edge or vertex
  bool consistently_oriented = false;  // no inconsistent edge
  bool outward = false;                // every shell has signed volume > 0 or is a cavity
  bool usable = false;                 // within ValidationOptions
  // Why not usable: one line per check that refused the tow, with the count
  // and the first offending element (findings within their limits are not
  // listed), e.g.
  // "1 non-manifold edge; first: edge (12, 40) is used by 3 triangles: 5, 9, 77".
  std::vector<std::string> reasons;
};

// Whether the tow's data cannot be processed at all (an index out of range, a
// coordinate that is not finite or beyond the float range): its geometry is
// not checked and nothing may run on it, --keep-unusable or not.
inline bool broken_data(const TowValidation& v) {
  return v.invalid_index_triangles > 0 || v.nonfinite_vertices > 0 || v.beyond_float_vertices > 0;
}

// Which parts of `tow` (label[f] in [0, parts) per triangle, e.g.
// Shells::shell) with candidate[s] set lie inside its other parts: an inward
// one is a cavity, an outward one material counted twice. A part does when the
// first 64 of its vertices that the exact inside test decides (core/inside.h
// classify_point: ray parity, so orientation does not matter) against the
// parts whose box holds its own all lie inside them, and one at least does.
// (Parts that do not cross one another: only a part whose box holds s's can
// enclose it. One tree per set of such parts, shared by the cavities of one
// outer shell.) Meaningful for a closed tow whose parts do not cross; a
// crossing part is caught when one of those vertices lies outside. With more
// than 2^26 (candidate, part) pairs none is taken as inside (the cost stays
// bounded on a tow of thousands of specks).
std::vector<char> inside_other_parts(const Tow& tow, const std::vector<int32_t>& label, int32_t parts,
                                     const std::vector<char>& candidate);

// Buffers reused across calls (a caller validating many tows keeps one per
// thread, so memory is touched once).
struct ValidationWorkspace {
  EdgeMap edge_map;
  std::vector<int32_t> ints;                  // corner union-find
  std::vector<uint8_t> flags;                 // per-vertex use and fan counts
  std::vector<uint8_t> bad_vertex;            // per-vertex non-finite flag
  std::vector<std::array<int32_t, 2>> pairs;  // duplicate triangles
};

// Validates `tow`. Never throws on bad mesh data (that is what it reports);
// throws rve::Error only when the tow is too large for 32-bit half-edge ids.
TowValidation validate_tow(const Tow& tow, const ValidationOptions& options = {},
                           ValidationWorkspace* workspace = nullptr);

// The volume validate_tow(tow).volume reports (the same sums, so the same
// bits) without its checks: the shells' signed volumes about the centre of
// the box of its corners, triangles with a corner not finite or beyond the
// float range left out; 0 when a triangle has an index out of range
// (validate_tow does not sum then).
// For callers that need the volume of a mesh they know is valid.
double tow_volume(const Tow& tow);

// True when triangle (a, b, c) has zero area exactly: the three points are
// collinear or two coincide. Precondition: finite coordinates.
bool is_zero_area_exact(const Vec3& a, const Vec3& b, const Vec3& c);

// Pairs (later, first) of triangles with equal vertex sets (either
// orientation), `later` ascending and `first` the smallest index with that
// set. `edge_map` must have been built from `triangles`. Triangles with three
// equal indices are compared among themselves.
void find_duplicate_triangles(std::span<const Tri> triangles, const EdgeMap& edge_map,
                              std::vector<std::array<int32_t, 2>>& out);

// Copies among tows (two input files holding the same tow: exported twice,
// or listed under two names): whether two tows have exactly the same
// triangles, each as its corners' coordinate bits (-0 as 0) turned to the
// smallest of its three rotations (orientation kept), as multisets: independent of
// vertex numbering, unused vertices, triangle order and the corner each
// triangle starts at. Triangles with an index out of range are left out
// (validate_tow reports them). A copy moved by rounding (one file in float,
// the other in double) is not the same surface here. O(F log F).
bool same_surface(const Tow& a, const Tow& b);

// Calls f(name, value) for each scalar field of v in a fixed order; value is
// a const std::string&, int64_t, double or bool. Box corners are listed as
// bounds_min_x ... bounds_max_z (NaN-free: 0 when the box is empty).
template <class F>
void for_each_field(const TowValidation& v, F&& f) {
  f("name", v.name);
  f("vertices", v.vertices);
  f("triangles", v.triangles);
  f("usable", v.usable);
  f("closed", v.closed);
  f("manifold", v.manifold);
  f("consistently_oriented", v.consistently_oriented);
  f("outward", v.outward);
  f("topology_checked", v.topology_checked);
  f("edges", v.edges);
  f("boundary_edges", v.boundary_edges);
  f("nonmanifold_edges", v.nonmanifold_edges);
  f("nonmanifold_vertices", v.nonmanifold_vertices);
  f("inconsistent_edges", v.inconsistent_edges);
  f("shells", v.shells);
  f("inward_shells", v.inward_shells);
  f("cavity_shells", v.cavity_shells);
  f("nested_shells", v.nested_shells);
  f("flat_shells", v.flat_shells);
  f("zero_area_triangles", v.zero_area_triangles);
  f("repeated_index_triangles", v.repeated_index_triangles);
  f("duplicate_triangles", v.duplicate_triangles);
  f("unreferenced_vertices", v.unreferenced_vertices);
  f("invalid_index_triangles", v.invalid_index_triangles);
  f("nonfinite_vertices", v.nonfinite_vertices);
  f("area", v.area);
  f("volume", v.volume);
  const bool e = v.bounds.empty();
  const char* names[6] = {"bounds_min_x", "bounds_min_y", "bounds_min_z",
                          "bounds_max_x", "bounds_max_y", "bounds_max_z"};
  for (int i = 0; i < 3; ++i) f(names[i], e ? 0.0 : v.bounds.min[i]);
  for (int i = 0; i < 3; ++i) f(names[3 + i], e ? 0.0 : v.bounds.max[i]);
}

}  // namespace rve
