// Whether two triangles of different tows meet anywhere but at what they
// share: the exact check behind "the repair creates no new crossing" (issue 5,
// parallel/improve.h).
//
// In a conforming repair, two tows' meshes meet only at their shared curve
// vertices (bitwise-equal coordinates) and along the chain edges between
// them. Given triangles A and B, let S be their shared corners (corners with
// bitwise-equal coordinates). The triangles are fine when A ^ B is exactly S
// (S empty: disjoint; one corner: that point; two: that edge) and overlap
// otherwise. Every decision is an exact orientation sign (core/predicates.h):
//   |S| = 0: intersect_triangles (core/tri_tri.h) says disjoint;
//   |S| = 1, c: if A's other corners lie strictly on one side of plane(B) (or
//           B's of plane(A)), A ^ B = {c}. Otherwise plane(B) cuts A along a
//           segment [c, y], y on A's opposite edge, and A ^ B = {c} exactly
//           when y lies outside B's wedge at c; the side of y is taken with
//           orient3d(c, b_k, o, .), o an off-plane corner of A, which is
//           affine along that edge, so y is never constructed;
//   |S| = 2: fine when the triangles are not coplanar;
// and conservatively "overlap" for coplanar or zero-area cases and |S| = 3.
//
// Thread-safety: pure.
#pragma once

#include "core/types.h"

namespace rve {

// True when triangles (a0, a1, a2) and (b0, b1, b2) meet beyond their shared
// corners (see above).
bool meet_beyond_shared(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                        const Vec3& b1, const Vec3& b2);

}  // namespace rve
