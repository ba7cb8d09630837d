// Helpers shared by all tests: data paths and small constructed meshes.
// CGAL-based oracles live in tests/common/cgal_*.cpp behind CGAL-free headers.
#pragma once

#include "core/rve.h"

#include <array>
#include <string>
#include <vector>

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

// A binary STL file read with the io reader's welding rule (corners with
// equal float coordinates are one vertex, numbered by first appearance), for
// tests that do not link rve_io. The tow is named after the file's stem. A
// file whose size disagrees with its triangle count fails the test and gives
// an empty tow.
Tow read_binary_stl(const std::string& path);

// tests/data/texgen/<folder>/yarn_0.stl, yarn_1.stl, ... (as long as they
// exist) read with read_binary_stl; `folder` may end in "/clipped".
std::vector<Tow> read_texgen_stl(const std::string& folder);

// Every vertex of `tow` turned by the unit quaternion q = (w, x, y, z), the
// matrix and each product in the order of numpy's R @ v, so the bits are
// those of the geometry fuzz's rotated inputs (2026-12-24).
void rotate(Tow& tow, const std::array<double, 4>& q);

}  // namespace rve::test
