// Checks for core/embed.h outputs, shared by the embed tests (core and
// drivers): the invariants every EmbedResult must meet, the conversion of one
// tow pair's curves into the EmbedInput of either tow, and the conformity of
// the two embedded meshes along the pair's curves.
//
// CGAL-free; the CGAL oracle is tests/common/cgal_corefine.h.
#pragma once

#include "core/curves.h"
#include "core/embed.h"
#include "core/rve.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace rve::test {

// The unit corner tetrahedron, outward: face 0 {0,2,1} is z = 0, face 1
// {0,1,3} is y = 0, face 2 {0,3,2} is x = 0, face 3 {1,2,3} is x + y + z = 1.
inline Tow tetra() {
  Tow t;
  t.name = "tet";
  t.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  t.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return t;
}

// Curve points on a vertex, an edge and a face of t.
inline EmbedPoint vertex_point(const Tow& t, int32_t v) { return {Simplex::vertex(v), t.vertices[v]}; }
inline EmbedPoint edge_point(int32_t u, int32_t v, const Vec3& x) { return {Simplex::edge(u, v), x}; }
inline EmbedPoint face_point(int32_t f, const Vec3& x) { return {Simplex::face(f), x}; }

// Sum of triangle areas (|cross| / 2, in 3D).
double surface_area(const Tow& tow);
// Signed volume of a closed surface (divergence theorem, about the origin of
// the tow's box minimum so large offsets do not cost digits).
double signed_volume(const Tow& tow);

// Every invariant of a successful embed_curves(tow, in) call:
//   status kOk; sizes (#parent = #triangles, #point_vertex = #P, chain CSR
//   #S + 1); the input vertices kept with their indices and bits, one new
//   vertex per distinct non-vertex point, in input order (copies, with the
//   same simplex and bits, share it; a point with a corner's bits may be that
//   corner, one with an earlier point's bits its vertex) with the point's
//   bits at point_vertex;
//   parent indices valid, untouched triangles kept verbatim; closed,
//   manifold and consistently oriented whenever the input is; every
//   sub-triangle's normal agrees in sign with its parent's (non-degenerate
//   parents); area per parent preserved to `area_rel` and volume to
//   `volume_rel` (relative); every segment a chain of mesh edges from
//   point_vertex[p] to point_vertex[q], each chain vertex within 1e-9 x the
//   segment's length of the segment's 3D line; counters consistent.
::testing::AssertionResult embed_output_valid(const Tow& tow, const EmbedInput& in,
                                              const EmbedResult& r, double area_rel = 1e-12,
                                              double volume_rel = 1e-9);

// Every byte of a result (mesh, parents, point map, chains, counters,
// status, message), for determinism checks.
std::string result_bytes(const EmbedResult& r);

// The EmbedInput of tow a (side_a) or tow b of one pair: point i is
// pc.points[i]'s simplex on that side at pc.positions[i]; segment k is
// pc.segments[k] on tri_a (or tri_b). Indices therefore match the pair's.
EmbedInput embed_input_from_pair(const PairCurves& pc, bool side_a);

// All triangle pairs of two small tows whose boxes overlap, through
// intersect_candidates and build_curves.
PairCurves brute_force_curves(const Tow& a, const Tow& b, int32_t ia = 0, int32_t ib = 1);

// The coordinates along segment s's chain, consecutive bitwise-equal ones
// once (a zero-length curve segment is one vertex on one side and two
// vertices at one place on the other, when its points differ only there).
std::vector<Vec3> chain_coordinates(const EmbedResult& r, int32_t s);

// Conformity of one pair after embedding each side with
// embed_input_from_pair (ra for tow a, rb for tow b): every curve point's
// vertex in A and in B has bitwise-equal coordinates (the constraint vertex
// pairs); every curve segment is a chain in both meshes whose vertex
// coordinates (chain_coordinates) agree bitwise, in order. `pairs` receives the (a-vertex,
// b-vertex) pairs of the curve points, in point order.
::testing::AssertionResult pair_conforms(const PairCurves& pc, const EmbedResult& ra,
                                         const EmbedResult& rb,
                                         std::vector<std::pair<int32_t, int32_t>>* pairs = nullptr);

// The curve edges of one side: each chain link (u, w) of every segment whose
// ends differ in position, as vertex pairs u < w, sorted and unique.
std::vector<std::pair<int32_t, int32_t>> curve_edges(const EmbedResult& r);

}  // namespace rve::test
