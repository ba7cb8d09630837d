// A zero-area triangle (three collinear corners, as in the fills of the
// clipped TexGen sets) lying in the plane of a proper triangle: kDegenerate
// (contact-like) only when the two share a point, kDisjoint otherwise.
//
// Found by the detection oracle: on twill_2_2_4x4/clipped, fill triangles
// whose boxes only touched a neighbour's box were reported as meeting it, and
// four tows were refused as self-intersecting because of that.
#include "core/tri_tri.h"

#include <gtest/gtest.h>

#include <array>

namespace rve {
namespace {

struct Tri3 {
  std::array<Vec3, 3> p;
  int32_t first_vertex;  // vertex ids first_vertex, +1, +2 (distinct between the two)
  TriRef ref() const {
    return {{&p[0], &p[1], &p[2]}, {first_vertex, first_vertex + 1, first_vertex + 2}, first_vertex};
  }
};

// The segment (0,0,0)-(2,0,0) as a zero-area triangle, its middle corner last.
const Tri3 kSegment{{Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, 0, 0)}, 0};

TriTriKind both_ways(const Tri3& z, const Tri3& t) {
  const TriTriKind k = intersect_triangles(z.ref(), t.ref()).kind;
  EXPECT_EQ(intersect_triangles(t.ref(), z.ref()).kind, k);
  return k;
}

TEST(TriTriDegenerate, SegmentInPlaneSeparatedByATriangleEdgeIsDisjoint) {
  // The clipped twill's case: the boxes touch at the segment's end point, the
  // triangle's long edge passes beside it.
  const Tri3 t{{Vec3(-1, 0, 0), Vec3(-1, -1, 0), Vec3(0, -1, 0)}, 10};
  EXPECT_EQ(both_ways(kSegment, t), TriTriKind::kDisjoint);
}

TEST(TriTriDegenerate, SegmentInPlaneSeparatedOnlyByItsOwnLineIsDisjoint) {
  // No edge of t separates it from the segment; the segment's line y = 0 does.
  const Tri3 t{{Vec3(-1, 1, 0), Vec3(3, 1, 0), Vec3(1, 0.1, 0)}, 10};
  EXPECT_EQ(both_ways(kSegment, t), TriTriKind::kDisjoint);
}

TEST(TriTriDegenerate, SegmentInPlaneThatMeetsTheTriangleIsDegenerate) {
  const Tri3 across{{Vec3(0.5, -1, 0), Vec3(1.5, -1, 0), Vec3(1, 1, 0)}, 10};
  EXPECT_EQ(both_ways(kSegment, across), TriTriKind::kDegenerate);
  const Tri3 at_end{{Vec3(2, 0, 0), Vec3(3, -1, 0), Vec3(3, 1, 0)}, 10};  // a common corner point
  EXPECT_EQ(both_ways(kSegment, at_end), TriTriKind::kDegenerate);
  const Tri3 on_edge{{Vec3(1, 0, 0), Vec3(1, -1, 0), Vec3(3, -1, 0)}, 10};  // middle corner on t
  EXPECT_EQ(both_ways(kSegment, on_edge), TriTriKind::kDegenerate);
}

TEST(TriTriDegenerate, SegmentOutOfPlaneIsUnchanged) {
  // Off the plane: disjoint; piercing the interior: a crossing connector.
  const Tri3 above{{Vec3(0, 0, 1), Vec3(2, 0, 1), Vec3(1, 0, 1)}, 0};
  const Tri3 t{{Vec3(0, -1, 0), Vec3(2, -1, 0), Vec3(1, 1, 0)}, 10};
  EXPECT_EQ(both_ways(above, t), TriTriKind::kDisjoint);
  const Tri3 vertical{{Vec3(1, 0, -1), Vec3(1, 0, 1), Vec3(1, 0, 0.5)}, 0};
  EXPECT_EQ(both_ways(vertical, t), TriTriKind::kCrossing);
}

}  // namespace
}  // namespace rve
