// Helpers shared by all tests: data paths and small constructed meshes.
// CGAL-based oracles live in tests/common/cgal_*.cpp behind CGAL-free headers.
#pragma once

#include "core/rve.h"

#include <string>

namespace rve::test {

// Absolute path of a file under tests/data.
std::string data_path(const std::string& relative);

// Axis-aligned cube [lo, lo+size]^3 as 12 outward triangles, 8 vertices.
Tow make_cube(const Vec3& lo, double size, const std::string& name = "cube");

// Box [lo, hi] as 12 outward triangles.
Tow make_box(const Vec3& lo, const Vec3& hi, const std::string& name = "box");

// UV sphere with `rings` latitude bands and `segments` longitudes, outward.
Tow make_sphere(const Vec3& center, double radius, int rings, int segments,
                const std::string& name = "sphere");

}  // namespace rve::test
