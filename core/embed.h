// Conforming insertion of curve points and segments into one tow's mesh
// (the sub-meshing step of the method, issue 4).
//
// The caller gathers, for one tow, every curve point that lies on it (from all
// tow pairs it belongs to, each point once) and every curve segment between
// two such points. embed_curves splits the edges that carry points (every
// triangle at such an edge gets the nodes, so no hanging nodes), adds interior
// nodes, and re-triangulates every crossed triangle with a constrained
// Delaunay triangulation in its plane that honours every segment on it.
// Afterwards each segment is an edge, or a chain of edges where it is split by
// crossings with other segments or by points lying on it, of the mesh.
//
// Notation: V, F the tow's vertex and triangle counts; P, S the numbers of
// points and segments. A triangle is "crossed" when it gets a point on one of
// its edges or inside, or an interior segment; only crossed triangles are
// re-triangulated. A segment is "interior" to its face when its two points do
// not lie on a common edge of that face (a segment along an edge is realised
// by the split edge itself).
//
// Method, per crossed triangle (core/embed_cdt.cpp): the triangle is projected
// to 2D by dropping the dominant axis of its normal (the kept coordinates are
// the vertices' own bits; the two axes are ordered so the triangle is counter-
// clockwise). Its boundary is the chain corner, edge points, corner, ...; edge
// points are placed at their parameter along the edge, so each edge's points
// stay ordered. Crossings of interior segments are decided with exact
// orientation predicates and become vertices; the boundary and every
// (split) segment are inserted as constraints of a CGAL constrained Delaunay
// triangulation, and the faces inside the boundary are kept. The result is
// checked (Euler count of the triangulated disk, every constraint an edge,
// orientation) before it is used, so a rounding-level near-degeneracy gives
// kFailed, never a wrong mesh. Most crossed triangles (99 % on the default
// RVE: segments that neither cross nor touch, forming chains from boundary
// point to boundary point) skip CGAL: their chains cut the boundary polygon,
// the pieces are ear-clipped and flipped to constrained Delaunay with the
// same exact predicates, which gives CGAL's triangles exactly (the
// triangulation is unique where no flip test ties; a tie, or anything that
// needs a crossing vertex, goes to CGAL). 30 % of the embedding's time.
//
// Coinciding points are merged before anything else (exact periodic copies
// of tows make them: curve points symbolically inside an edge or triangle
// whose coordinates round onto one of its corners, or onto another point):
// a point whose bits are those of a corner of its simplex is that vertex, a
// point in a triangle exactly on one of its edges (collinear in 3D, between
// the ends) is on that edge; points with equal bits are one vertex on the largest face their simplices
// share (the smallest of nested simplices, the common edge of two
// triangles; a common vertex only when the bits are the vertex's). Points
// with equal bits and no common face stay apart.
//
// Near-degenerate places that are meshed, not refused (each changes only the
// 2D place used for the triangulation; 3D bits are always the inputs'): an
// edge point whose parameter rounds to (or beyond) an end of its edge is
// placed 2^-40 of the edge from that end, and distinct points of one edge
// whose parameters are equal or closer than 2^-40 are spread to 2^-40 apart,
// in the order of their parameter, then their coordinate along the edge; an
// interior point on or outside the boundary chain in 2D, or at the 2D place
// of another vertex (distinct only across the plane), is moved towards the
// centroid by 2^-44 .. 2^-20 of the distance. A sub-triangle whose area is
// below 2^-40 of its parent's is kept whatever its sign (a rounding-level
// sliver, e.g. between two points that coincide in 3D).
//
// Thread-safety: reentrant; may run on many tows at once, each call with its
// own EmbedWorkspace (or none).
#pragma once

#include "core/rve.h"
#include "core/simplex.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rve {

struct EmbedPoint {
  Simplex where;  // on this tow: vertex (dim 0), edge (dim 1, a < b), triangle (dim 2)
  Vec3 position;  // the same bits on every tow that shares the point; for a
                  // vertex point it must equal that vertex's coordinates
};

struct EmbedSegment {
  int32_t p = -1, q = -1;  // indices into EmbedInput::points; p == q (or two copies of
                           // one point) is a zero-length segment: a one-vertex chain
  int32_t face = -1;       // a triangle of this tow that contains the segment
                           // (it may lie on that triangle's boundary)
};

// Preconditions beyond what is checked: an edge point lies on its edge and an
// interior point in its triangle (up to rounding: a point that rounds just
// outside its triangle in the projection is moved inside there, never in 3D);
// the tow is a closed, consistently oriented surface (edges used by one or by
// more than two triangles are split in all of them, but the guarantees below
// assume a closed 2-manifold).
struct EmbedInput {
  std::vector<EmbedPoint> points;      // #P; copies (the same simplex and bits, as two tow
                                       // pairs give them) share one vertex, and so do
                                       // coinciding points (see above)
  std::vector<EmbedSegment> segments;  // #S; a repeated segment is harmless
};

struct EmbedOptions {
  bool check_orientation = true;  // verify each sub-triangle's 3D normal agrees in sign
                                  // with its parent's (kFailed otherwise)
  bool cdt_only = false;          // every crossed triangle through CGAL's triangulation, without
                                  // the fast path for chains (the same result; for tests)
};

enum class EmbedStatus {
  kOk,
  kInvalidInput,  // the input breaks the contract: a simplex that does not exist, a vertex
                  // point off its vertex, a segment whose face does not contain both points
  kFailed,        // valid input the mesher could not handle (a zero-area triangle with
                  // interior points, points that coincide in a triangle's plane,
                  // near-concurrent crossings within rounding, a CGAL exception)
};

struct EmbedResult {
  EmbedStatus status = EmbedStatus::kOk;
  std::string message;  // why, when status != kOk: names the tow and the triangle,
                        // point or segment. On failure all fields below are empty.

  // Vertices: the input's, same indices and bits, then one per input point
  // that is not a vertex point (nor a copy of an earlier point, nor merged
  // with a vertex or an earlier point), in the order of EmbedInput::points (with the
  // point's bits), then the crossing vertices, by (triangle, pair of crossing
  // segments in input order).
  // Triangles: the untouched input triangles in input order, then the sub-
  // triangles of each crossed triangle, parents ascending; within a parent,
  // each sub-triangle is rotated to start at its smallest vertex id and they
  // are sorted lexicographically. Sub-triangles keep their parent's
  // orientation. The order does not depend on CGAL's internal storage.
  Tow mesh;
  std::vector<int32_t> parent_triangle;  // #mesh.triangles: the input triangle each came from
  std::vector<int32_t> point_vertex;     // #P: the vertex of `mesh` at each input point

  // Each segment as a chain of mesh edges (CSR): segment s runs through
  // segment_chain_vertices[segment_chain_offsets[s] .. segment_chain_offsets[s + 1]),
  // from point_vertex[p] to point_vertex[q]; consecutive vertices share an
  // edge of `mesh`. The inner vertices are crossings and points on the segment.
  std::vector<int64_t> segment_chain_offsets;  // #S + 1
  std::vector<int32_t> segment_chain_vertices;

  int64_t inserted_vertices = 0;         // vertices appended (points and crossings)
  int64_t crossing_vertices = 0;         // of which created where two segments cross
  int64_t retriangulated_triangles = 0;  // input triangles replaced by sub-meshes
  int64_t cdt_triangles = 0;  // of which meshed by CGAL's constrained triangulation; the others
                              // (most) by its fast path for chains (core/embed_cdt.cpp), or
                              // fanned (zero area): a diagnostic, the triangles are the same
};

// Scratch buffers (and the CGAL triangulation) reused across calls. A caller
// that embeds many tows keeps one per thread; it holds no results.
class EmbedWorkspace {
 public:
  EmbedWorkspace();
  ~EmbedWorkspace();
  EmbedWorkspace(EmbedWorkspace&&) noexcept;
  EmbedWorkspace& operator=(EmbedWorkspace&&) noexcept;

  struct Impl;  // defined in core/embed.cpp
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Embeds the points and segments of `in` into `tow`. Never throws: every
// problem is reported in the result's status and message.
//
// Cost: O(V + F) to copy the mesh and find the triangles at split edges (one
// pass over the triangles), O(P log P + S log S) to sort, and a small
// constrained triangulation per crossed triangle.
EmbedResult embed_curves(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt = {});

// The same, writing into `out` (whose buffers' capacity is reused) with the
// scratch of `workspace`.
void embed_curves(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt,
                  EmbedWorkspace& workspace, EmbedResult& out);

}  // namespace rve
