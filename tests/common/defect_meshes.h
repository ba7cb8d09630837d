// Small constructed meshes with known defects, for validation and repair
// tests. Every mesh is built from test::make_cube or a tetrahedron, so the
// expected counts can be derived by hand (each function says what it has).
#pragma once

#include "core/rve.h"

#include <string>

namespace rve::test {

// Tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1) + offset: 4 vertices, 4
// outward triangles, 6 edges, volume 1/6.
Tow make_tetrahedron(const Vec3& offset = Vec3::Zero(), const std::string& name = "tet");

// Two tetrahedra meeting in one vertex (a bow-tie): 7 vertices, 8 triangles,
// 12 edges, closed, 1 shell, vertex 0 has 2 fans (non-manifold), volume 1/3.
Tow make_tets_sharing_vertex();

// Two tetrahedra sharing the edge (0, 1): 6 vertices, 8 triangles, 11 edges,
// edge (0, 1) has 4 triangles (non-manifold), no non-manifold vertex, volume 1/3.
Tow make_tets_sharing_edge();

// Unit cube without its x = 1 face (triangles 10 and 11 of make_cube): 8
// vertices, 10 triangles, 17 edges, 4 of them boundary edges.
Tow make_open_cube();

// Unit cube with triangle `f` reversed: its 3 edges are inconsistent.
Tow make_cube_with_flipped_triangle(int f);

// Unit cube with every triangle reversed: consistent, signed volume -1.
Tow make_inverted_cube();

// Unit cube plus a copy of triangle `f` appended as triangle 12, reversed
// when `reversed`: 1 duplicate; its 3 edges have 3 triangles each.
Tow make_cube_with_duplicate(int f, bool reversed);

// Unit cube whose edge (0, 1) carries its midpoint, vertex 8 = (0.5, 0, 0):
// triangle 4 (0, 1, 5) is split into (0, 8, 5) and (8, 1, 5) and the
// collinear triangle (0, 1, 8) closes the seam. 9 vertices, 14 triangles,
// 21 edges, closed, manifold, consistent, 1 zero-area triangle (13), volume 1.
Tow make_cube_with_collinear_sliver();

}  // namespace rve::test
