// Basic value types shared by every module.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace rve {

using Vec3 = Eigen::Vector3d;     // a point or vector, double precision
using Tri = std::array<int32_t, 3>;  // a triangle: three vertex indices, CCW seen from outside

// Axis-aligned box. An empty box has min > max on every axis.
struct Box3 {
  Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());

  bool empty() const { return (min.array() > max.array()).any(); }
  void extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Box3& b) {
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  bool overlaps(const Box3& b) const {
    return (min.array() <= b.max.array()).all() && (b.min.array() <= max.array()).all();
  }
  Vec3 extent() const { return empty() ? Vec3::Zero() : Vec3(max - min); }
  double diagonal() const { return extent().norm(); }
};

// x rounded to the nearest float32 and back (what STL stores). The empty asm
// keeps the float opaque: GCC 12's SLP vectorizer at -O2 folds a pair of
// (double)(float)x conversions into nothing (measured on
// tests/io/mesh_formats_test.cpp), which would silently skip the rounding.
inline double round_to_float(double x) {
  float f = static_cast<float>(x);
#if defined(__GNUC__)
  asm("" : "+m"(f));
#endif
  return static_cast<double>(f);
}

// p with each coordinate rounded to float32.
inline Vec3 round_to_float(const Vec3& p) {
  return Vec3(round_to_float(p.x()), round_to_float(p.y()), round_to_float(p.z()));
}

}  // namespace rve
