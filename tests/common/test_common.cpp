#include "test_common.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>

namespace rve::test {

std::string data_path(const std::string& relative) {
  return std::string(RVE_TEST_DATA_DIR) + "/" + relative;
}

Tow make_box(const Vec3& lo, const Vec3& hi, const std::string& name) {
  Tow t;
  t.name = name;
  for (int i = 0; i < 8; ++i) {
    t.vertices.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                            (i & 4) ? hi.z() : lo.z());
  }
  // Outward CCW quads split into two triangles each.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    t.triangles.push_back({q[0], q[1], q[2]});
    t.triangles.push_back({q[0], q[2], q[3]});
  }
  return t;
}

Tow make_cube(const Vec3& lo, double size, const std::string& name) {
  return make_box(lo, lo + Vec3::Constant(size), name);
}

Tow make_sphere(const Vec3& c, double r, int rings, int segments, const std::string& name) {
  Tow t;
  t.name = name;
  const double pi = std::numbers::pi;
  t.vertices.push_back(c + Vec3(0, 0, r));
  for (int i = 1; i < rings; ++i) {
    double th = pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      double ph = 2 * pi * j / segments;
      t.vertices.push_back(c + r * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                                        std::cos(th)));
    }
  }
  t.vertices.push_back(c - Vec3(0, 0, r));
  const int south = static_cast<int>(t.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) t.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      t.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      t.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  for (int j = 0; j < segments; ++j)
    t.triangles.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
  return t;
}

Tow read_binary_stl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Tow t;
  t.name = std::filesystem::path(path).stem().string();
  uint32_t n = 0;
  if (bytes.size() >= 84) std::memcpy(&n, bytes.data() + 80, 4);
  EXPECT_EQ(bytes.size(), 84 + 50 * size_t{n}) << path;
  if (bytes.size() != 84 + 50 * size_t{n}) return t;
  std::map<std::array<float, 3>, int32_t> index;  // -0.0f == 0.0f: welded, as io does
  for (uint32_t f = 0; f < n; ++f) {
    Tri tri;
    for (int k = 0; k < 3; ++k) {
      std::array<float, 3> p;
      std::memcpy(p.data(), bytes.data() + 84 + 50 * size_t{f} + 12 + 12 * k, 12);
      auto [it, fresh] = index.emplace(p, static_cast<int32_t>(t.vertices.size()));
      if (fresh) t.vertices.emplace_back(p[0], p[1], p[2]);
      tri[k] = it->second;
    }
    t.triangles.push_back(tri);
  }
  return t;
}

std::vector<Tow> read_texgen_stl(const std::string& folder) {
  std::vector<Tow> tows;
  for (int i = 0;; ++i) {
    const std::string path = data_path("texgen/" + folder + "/yarn_" + std::to_string(i) + ".stl");
    if (!std::filesystem::exists(path)) break;
    tows.push_back(read_binary_stl(path));
  }
  return tows;
}

void rotate(Tow& tow, const std::array<double, 4>& q) {
  const double a = q[0], b = q[1], c = q[2], e = q[3];
  const double m[3][3] = {{a * a + b * b - c * c - e * e, 2 * (b * c - a * e), 2 * (b * e + a * c)},
                          {2 * (b * c + a * e), a * a - b * b + c * c - e * e, 2 * (c * e - a * b)},
                          {2 * (b * e - a * c), 2 * (c * e + a * b), a * a - b * b - c * c + e * e}};
  for (Vec3& v : tow.vertices) {
    const Vec3 p = v;
    for (int k = 0; k < 3; ++k) v[k] = p.x() * m[k][0] + p.y() * m[k][1] + p.z() * m[k][2];
  }
}

}  // namespace rve::test
