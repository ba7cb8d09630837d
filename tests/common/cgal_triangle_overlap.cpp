#include "cgal_triangle_overlap.h"

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/intersections.h>

#include <stdexcept>
#include <vector>

namespace rve::test {
namespace {

using K = CGAL::Exact_predicates_exact_constructions_kernel;

K::Point_3 pt(const Vec3& p) { return K::Point_3(p.x(), p.y(), p.z()); }

bool same(const Vec3& p, const Vec3& q) { return p.x() == q.x() && p.y() == q.y() && p.z() == q.z(); }

}  // namespace

bool cgal_meet_beyond_shared(const Vec3& a0, const Vec3& a1, const Vec3& a2, const Vec3& b0,
                             const Vec3& b1, const Vec3& b2) {
  const Vec3* a[3] = {&a0, &a1, &a2};
  const Vec3* b[3] = {&b0, &b1, &b2};
  std::vector<K::Point_3> shared;
  for (const Vec3* p : a) {
    for (const Vec3* q : b) {
      if (same(*p, *q)) shared.push_back(pt(*p));
    }
  }
  const K::Triangle_3 ta(pt(a0), pt(a1), pt(a2)), tb(pt(b0), pt(b1), pt(b2));
  if (ta.is_degenerate() || tb.is_degenerate()) throw std::invalid_argument("cgal_meet_beyond_shared: zero-area triangle");
  const auto r = CGAL::intersection(ta, tb);
  if (!r) return false;
  if (const K::Point_3* p = boost::get<K::Point_3>(&*r)) {
    return !(shared.size() >= 1 && std::find(shared.begin(), shared.end(), *p) != shared.end() &&
             shared.size() == 1);
  }
  if (const K::Segment_3* s = boost::get<K::Segment_3>(&*r)) {
    if (shared.size() != 2) return true;
    return !((s->source() == shared[0] && s->target() == shared[1]) ||
             (s->source() == shared[1] && s->target() == shared[0]));
  }
  if (const K::Triangle_3* t = boost::get<K::Triangle_3>(&*r)) {
    if (shared.size() != 3) return true;
    for (int k = 0; k < 3; ++k) {
      if (std::find(shared.begin(), shared.end(), t->vertex(k)) == shared.end()) return true;
    }
    return false;
  }
  return true;  // a polygon of 4 to 6 points: a coplanar overlap
}

}  // namespace rve::test
