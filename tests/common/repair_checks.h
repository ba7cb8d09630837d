// Checks for repair outputs (parallel/repair.h), shared by tests/parallel and
// tests/drivers. CGAL-free and TBB-free: they take core types only.
#pragma once

#include "core/constraints.h"
#include "core/curves.h"
#include "core/rve.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace rve::test {

// One output tow against its input: closed, 2-manifold, consistently and
// outward oriented (whenever the input is); the input's vertices kept with
// their indices and bits; #parent = #triangles and every parent in
// [0, #input triangles); every input triangle covered (area per parent equal
// to the parent's area within 1e-9 relative of the tow's area); total area
// and signed volume preserved to `rel` relative.
::testing::AssertionResult repaired_tow_valid(const Tow& in, const Tow& out,
                                              const std::vector<int32_t>& parent,
                                              double rel = 1e-9);

// The constraints of one pair against its curves and the two output meshes:
// every vertex pair's coordinates bitwise equal; one vertex pair per curve
// point position (sorted, each at its point's bits; points with equal bits
// are one vertex on each tow), any other vertex pair (a triple point) on
// both chains; one chain
// per curve on each side, each a chain of mesh edges (consecutive vertices,
// and last-first for closed curves, share an edge), passing through the
// curve's points in order with the vertices of vertex_pairs; unshared counts
// consistent with the chains.
::testing::AssertionResult constraints_valid(const PairCurves& pc, const Tow& out_a,
                                             const Tow& out_b, const PairConstraints& c);

}  // namespace rve::test
