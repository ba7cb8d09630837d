// Conforming insertion of curve points and segments into one tow's mesh
// (the sub-meshing step of the method, issue 4).
//
// The caller gathers, for one tow, every curve point that lies on it (from all
// tow pairs it belongs to, each point once) and every curve segment between
// two such points. embed_curves splits the edges that carry points (both
// triangles at such an edge get the node, so no hanging nodes), adds interior
// nodes, and re-triangulates every crossed triangle with a constrained
// triangulation in its plane that honours every segment on it. Afterwards each
// segment is an edge (or a chain of edges, where segments cross) of the mesh.
//
// Thread-safety: reentrant; may run on many tows at once.
#pragma once

#include "core/rve.h"
#include "core/simplex.h"

#include <cstdint>
#include <string>
#include <vector>

namespace rve {

struct EmbedPoint {
  Simplex where;  // on this tow: vertex (dim 0), edge (dim 1, a < b), triangle (dim 2)
  Vec3 position;  // the same bits on every tow that shares the point
};

struct EmbedSegment {
  int32_t p = -1, q = -1;  // indices into EmbedInput::points, p != q
  int32_t face = -1;       // a triangle of this tow that contains the segment
                           // (it may lie on that triangle's boundary)
};

struct EmbedInput {
  std::vector<EmbedPoint> points;      // distinct; vertex points name existing vertices
  std::vector<EmbedSegment> segments;  // distinct
};

struct EmbedOptions {
  bool check_orientation = true;  // verify each sub-triangle keeps its parent's orientation
};

enum class EmbedStatus { kOk, kInvalidInput, kFailed };

struct EmbedResult {
  EmbedStatus status = EmbedStatus::kOk;
  std::string message;                   // why, when status != kOk (names the triangle)
  Tow mesh;                              // vertices: the input's, same indices, then new ones
  std::vector<int32_t> parent_triangle;  // #mesh.triangles: the input triangle each came from
  std::vector<int32_t> point_vertex;     // #points: the vertex of `mesh` at each input point
  int64_t inserted_vertices = 0;         // vertices appended
  int64_t retriangulated_triangles = 0;  // input triangles replaced by sub-meshes
};

// New vertices are appended in a deterministic order: first the input points
// that are not existing vertices, in the order of `in.points`, then any
// vertices created where two segments cross, ordered by (triangle, position).
EmbedResult embed_curves(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt = {});

}  // namespace rve
