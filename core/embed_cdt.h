// Internal to core/embed.cpp: the re-triangulation of one crossed triangle.
// CGAL stays in core/embed_cdt.cpp.
//
// Local vertices of the triangle being re-meshed, in this order:
//   [0, n_boundary)         the boundary chain, counter-clockwise as the triangle
//                           is oriented: corner 0, the points on edge (corner 0,
//                           corner 1) in order, corner 1, ..., corner 2, the
//                           points on edge (corner 2, corner 0)
//   [n_boundary, n_points)  the interior points (input points on the triangle)
//   [n_points, size)        crossing vertices, appended by the mesher
//
// Thread-safety: a TriangleMesher is used by one thread at a time.
#pragma once

#include "core/types.h"

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rve::embed_detail {

struct LocalSegment {
  int32_t p, q;   // local vertices
  int32_t input;  // index into EmbedInput::segments (for messages)
};

// One crossed triangle: filled by the caller, completed by the mesher. All
// vectors keep their capacity across triangles (clear() before each).
struct LocalTriangle {
  int32_t face = -1;                 // input triangle (for messages)
  std::array<int32_t, 3> corner{};   // local index of corners 0, 1, 2
  int32_t n_boundary = 0;
  int32_t n_points = 0;

  // Per local vertex. For a boundary point on an edge, lerp_from / lerp_to
  // are the local corners of the edge's smaller / larger vertex id and
  // lerp_t the point's parameter from the one to the other, so its 2D place
  // is lerp(from, to, t) (monotone in t); -1 for every other vertex.
  std::vector<Vec3> pos;
  std::vector<int32_t> lerp_from, lerp_to;
  std::vector<double> lerp_t;
  std::vector<int32_t> point;  // input point index, -1 for corners and crossings

  std::vector<LocalSegment> segments;  // interior segments on this triangle

  // Output of TriangleMesher::triangulate.
  std::vector<std::array<int32_t, 3>> triangles;  // local vertices, oriented as the parent
  std::vector<int32_t> chain_offsets;             // #segments + 1
  std::vector<int32_t> chain;                     // local vertices of each segment, p to q
  bool used_cdt = false;  // CGAL's triangulation was tried (the fast path for chains did not
                          // apply, and the triangle has area: no fan)

  void clear();
  int32_t add_vertex(const Vec3& p, int32_t input_point);
  int32_t size() const { return static_cast<int32_t>(pos.size()); }
};

class TriangleMesher {
 public:
  TriangleMesher();
  ~TriangleMesher();
  TriangleMesher(TriangleMesher&&) noexcept;
  TriangleMesher& operator=(TriangleMesher&&) noexcept;

  // Re-triangulates `t`: appends its crossing vertices (pos and point = -1)
  // and fills triangles and chains. Returns false with `error` set (without
  // the triangle's name, which the caller adds) when the triangle cannot be
  // meshed; `t`'s outputs are then unspecified. Never throws.
  bool triangulate(LocalTriangle& t, bool check_orientation, std::string& error);

  // On: every triangle through CGAL's constrained triangulation, without the
  // chains' fast path first (the same triangles; for the tests comparing the
  // two). Off by default.
  void set_cdt_only(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rve::embed_detail
