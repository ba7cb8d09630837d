#include "core/shared_contact.h"

#include "core/fast_orient.h"
#include "core/tri_tri.h"

namespace rve {
namespace {

bool same_point(const Vec3& p, const Vec3& q) { return p.x() == q.x() && p.y() == q.y() && p.z() == q.z(); }

// One shared corner c; A = (c, a1, a2), B = (c, b1, b2) (orientation
// irrelevant).
bool beyond_one(const Vec3& c, const Vec3& a1, const Vec3& a2, const Vec3& b1, const Vec3& b2) {
  const int sa1 = fast_orient3d(c, b1, b2, a1), sa2 = fast_orient3d(c, b1, b2, a2);
  if (sa1 * sa2 > 0) return false;
  const int sb1 = fast_orient3d(c, a1, a2, b1), sb2 = fast_orient3d(c, a1, a2, b2);
  if (sb1 * sb2 > 0) return false;
  if (sa1 == 0 && sa2 == 0) return true;  // A in plane(B): conservative
  // y = A's far point on plane(B); o an off-plane corner of A.
  int side1, side2;
  const Vec3& o = sa1 != 0 ? a1 : a2;
  if (sa1 == 0 || sa2 == 0) {
    const Vec3& y = sa1 == 0 ? a1 : a2;
    side1 = fast_orient3d(c, b1, o, y);
    side2 = fast_orient3d(c, b2, o, y);
  } else {
    // fast_orient3d(c, b_k, a1, .) is affine along [a1, a2] and 0 at a1.
    side1 = fast_orient3d(c, b1, a1, a2);
    side2 = fast_orient3d(c, b2, a1, a2);
  }
  const int ref1 = fast_orient3d(c, b1, o, b2), ref2 = fast_orient3d(c, b2, o, b1);
  if (ref1 == 0 || ref2 == 0) return true;  // B has zero area: conservative
  return side1 * ref1 >= 0 && side2 * ref2 >= 0;
}

}  // namespace

bool meet_beyond_shared(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                        const Vec3& b1, const Vec3& b2) {
  const Vec3* a[3] = {&a0, &a1, &a2};
  const Vec3* b[3] = {&b0, &b1, &b2};
  int ia[3], ib[3], ns = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (same_point(*a[i], *b[j])) {
        if (ns == 3) return true;  // a repeated corner: zero area
        ia[ns] = i, ib[ns] = j, ++ns;
      }
    }
  }
  if (ns == 0) {
    // Most pairs a check sees are apart: one plane separates them.
    const OrientPlane pa(a0, a1, a2);
    const int s0 = pa.side(b0);
    if (s0 != 0 && pa.side(b1) == s0 && pa.side(b2) == s0) return false;
    const OrientPlane pb(b0, b1, b2);
    const int t0 = pb.side(a0);
    if (t0 != 0 && pb.side(a1) == t0 && pb.side(a2) == t0) return false;
    const TriRef ra{{a[0], a[1], a[2]}, {0, 1, 2}, 0};
    const TriRef rb{{b[0], b[1], b[2]}, {3, 4, 5}, 0};
    return intersect_triangles(ra, rb).kind != TriTriKind::kDisjoint;
  }
  if (ns == 1) {
    const int i = ia[0], j = ib[0];
    return beyond_one(*a[i], *a[(i + 1) % 3], *a[(i + 2) % 3], *b[(j + 1) % 3], *b[(j + 2) % 3]);
  }
  if (ns == 2) {
    if (ia[0] == ia[1] || ib[0] == ib[1]) return true;  // a repeated corner: zero area
    const int ao = 3 - ia[0] - ia[1], bo = 3 - ib[0] - ib[1];
    return fast_orient3d(*a[ia[0]], *a[ia[1]], *a[ao], *b[bo]) == 0;
  }
  return false;  // |S| = 3: the same triangle on both sides (a coincident patch, not a crossing)
}

}  // namespace rve
