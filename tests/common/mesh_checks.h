// Invariant checkers for every algorithm's tests, built on rve::validate_tow.
//
// Each returns a gtest AssertionResult whose failure message names the tow
// and the first offending element (validate_tow's reasons), so
//   EXPECT_TRUE(test::is_closed(tow));
// fails with e.g. "tow 'yarn_0': 4 boundary edges; first: edge (1, 3) is used
// by 1 triangle: 7".
#pragma once

#include "core/rve.h"

#include <gtest/gtest.h>

namespace rve::test {

// Valid indices and every edge used by exactly two triangles.
::testing::AssertionResult is_closed(const Tow& tow);
// No edge used by more than two triangles, no vertex with several fans.
::testing::AssertionResult is_manifold(const Tow& tow);
// Every two-triangle edge is used once in each direction.
::testing::AssertionResult is_consistently_oriented(const Tow& tow);
// Every shell has positive signed volume.
::testing::AssertionResult is_outward(const Tow& tow);
// All of the above, finite coordinates, and no duplicate or repeated-index
// triangle: a tow the pipeline accepts (zero-area triangles allowed).
::testing::AssertionResult is_closed_manifold_outward(const Tow& tow);

// Same number of vertices and every coordinate bit-for-bit equal, in order.
::testing::AssertionResult vertices_bitwise_equal(const Tow& a, const Tow& b);
// `after` begins with the vertices of `before`, bit-for-bit (algorithms that
// append vertices keep the old ones).
::testing::AssertionResult keeps_vertices_bitwise(const Tow& before, const Tow& after);
// The sets of coordinate bit patterns are equal (order and repeats ignored).
::testing::AssertionResult same_vertex_set_bitwise(const Tow& a, const Tow& b);

}  // namespace rve::test
