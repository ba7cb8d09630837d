#include "core/predicates.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace rve {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

K::Point_3 p3(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

K::Point_2 p2(const Vec3& v, int axis) {
  switch (axis) {
    case 0: return {v.y(), v.z()};
    case 1: return {v.z(), v.x()};
    default: return {v.x(), v.y()};
  }
}

}  // namespace

int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  // CGAL::orientation(p, q, r, s) is the sign of det[q - p, r - p, s - p].
  return static_cast<int>(CGAL::orientation(p3(a), p3(b), p3(c), p3(d)));
}

int orient2d_drop(const Vec3& a, const Vec3& b, const Vec3& c, int axis) {
  return static_cast<int>(CGAL::orientation(p2(a, axis), p2(b, axis), p2(c, axis)));
}

bool collinear3d(const Vec3& a, const Vec3& b, const Vec3& c) {
  return CGAL::collinear(p3(a), p3(b), p3(c));
}

}  // namespace rve
