// Basic value types shared by every module.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

#include <array>
#include <bit>
#include <cstdint>
#include <limits>
#include <vector>

namespace rve {

using Vec3 = Eigen::Vector3d;     // a point or vector, double precision
using Tri = std::array<int32_t, 3>;  // a triangle: three vertex indices, CCW seen from outside

// MurmurHash3's 64-bit finaliser: every bit of k reaches every bit of the
// result (the hash of the project's open-addressing tables).
inline uint64_t fmix64(uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdull;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53ull;
  k ^= k >> 33;
  return k;
}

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
  // b lies within this box (inclusive).
  bool contains(const Box3& b) const {
    return (min.array() <= b.min.array()).all() && (b.max.array() <= max.array()).all();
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

// The largest float <= x and the smallest float >= x (x not NaN; beyond the
// float range: FLT_MAX or -inf, and -FLT_MAX or +inf): float boxes rounded
// outward from doubles, so that no box overlap is lost. The same opaque
// float as round_to_float (GCC would fold the comparison's round trip), and
// the step to the next float by its bits (no libm call: these run per
// vertex coordinate).
inline float round_down_to_float(double x) noexcept {
  constexpr float kMax = std::numeric_limits<float>::max();
  if (x > kMax) return kMax;
  if (x < -kMax) return -std::numeric_limits<float>::infinity();
  float f = static_cast<float>(x);
#if defined(__GNUC__)
  asm("" : "+m"(f));
#endif
  if (static_cast<double>(f) <= x) return f;
  if (f == 0.0f) return -std::numeric_limits<float>::denorm_min();
  const auto u = std::bit_cast<uint32_t>(f);
  return std::bit_cast<float>(f > 0.0f ? u - 1 : u + 1);
}
inline float round_up_to_float(double x) noexcept { return -round_down_to_float(-x); }

// p with each coordinate rounded to float32.
inline Vec3 round_to_float(const Vec3& p) {
  return Vec3(round_to_float(p.x()), round_to_float(p.y()), round_to_float(p.z()));
}

// "Within rounding" at a coordinate magnitude: kCoordinateSteps double steps
// there. Tolerances relative to a mesh's own sizes miss this far from the
// origin (1e6 away a step is 1.2e-10, above 1e-9 of a 0.01 segment); the
// junction, snap and sub-triangle sign tests add it.
inline constexpr double kCoordinateSteps = 16;
inline double coordinate_rounding(double magnitude) {
  return kCoordinateSteps * std::numeric_limits<double>::epsilon() * magnitude;
}
// The largest |coordinate| of p.
inline double max_abs_coordinate(const Vec3& p) { return p.cwiseAbs().maxCoeff(); }

}  // namespace rve
