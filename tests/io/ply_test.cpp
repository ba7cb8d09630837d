// Every PLY variant: ascii / binary little / big endian, float or double
// coordinates, list count and index types, extra properties and elements
// (scalars and lists) before and after the ones the reader keeps. The files
// are built here byte by byte, independently of the writer.
#include "io/mesh_formats.h"

#include "core/error.h"
#include "io_test_util.h"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace rve::io {
namespace {

struct Variant {
  const char* encoding;     // ascii, binary_little_endian, binary_big_endian
  const char* coord_type;   // float, double, ...
  const char* count_type;   // list count type of vertex_indices
  const char* index_type;   // list item type of vertex_indices
  bool extras;              // extra properties and elements
};

class PlyBuilder {
 public:
  explicit PlyBuilder(const Variant& v)
      : ascii_(std::string(v.encoding) == "ascii"),
        big_(std::string(v.encoding) == "binary_big_endian") {}

  // Appends `value` as PLY type `type`.
  void put(const std::string& type, double value) {
    if (ascii_) {
      char buf[40];
      auto r = (type == "float" || type == "float32")
                   ? std::to_chars(buf, buf + sizeof(buf), static_cast<float>(value))
                   : std::to_chars(buf, buf + sizeof(buf), value);
      body_.append(buf, r.ptr);
      body_ += ' ';
      return;
    }
    if (type == "char" || type == "int8") raw(static_cast<int8_t>(value));
    else if (type == "uchar" || type == "uint8") raw(static_cast<uint8_t>(value));
    else if (type == "short" || type == "int16") raw(static_cast<int16_t>(value));
    else if (type == "ushort" || type == "uint16") raw(static_cast<uint16_t>(value));
    else if (type == "int" || type == "int32") raw(static_cast<int32_t>(value));
    else if (type == "uint" || type == "uint32") raw(static_cast<uint32_t>(value));
    else if (type == "float" || type == "float32") raw(static_cast<float>(value));
    else raw(value);
  }
  void end_record() {
    if (ascii_) body_ += '\n';
  }
  std::string& body() { return body_; }

 private:
  template <class T>
  void raw(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (big_ == (std::endian::native == std::endian::little)) {
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    }
    body_.append(b, sizeof(T));
  }

  bool ascii_, big_;
  std::string body_;
};

// A box of quads and two pentagons (vertex 8 splits the edge 6-7 between the
// top and a side), so fans of 3, 4 and 5 corners are all exercised.
struct Polys {
  std::vector<Vec3> vertices;
  std::vector<std::vector<int>> faces;
  std::vector<Tri> fans;
};

Polys box_polys(bool exact_in_float) {
  Polys p;
  const double a = exact_in_float ? 0.25 : 0.1;  // 0.1 is not a float
  for (int i = 0; i < 8; ++i) {
    p.vertices.emplace_back((i & 1) ? 1.5 : -a, (i & 2) ? 2.0 : a, (i & 4) ? 1e3 : -0.0);
  }
  p.vertices.emplace_back(0.5, 2.0, 1e3);  // on the edge 6-7
  p.faces = {{0, 2, 3, 1}, {0, 1, 5, 4}, {2, 6, 8, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5},
             {4, 5, 7, 8, 6}};
  for (const auto& f : p.faces) {
    for (size_t i = 1; i + 1 < f.size(); ++i) p.fans.push_back({f[0], f[i], f[i + 1]});
  }
  return p;
}

std::string build(const Variant& v, const Polys& p, const char* list_name) {
  PlyBuilder b(v);
  std::string h = std::string("ply\nformat ") + v.encoding + " 1.0\ncomment built by ply_test\n";
  const std::string ct = v.count_type, it = v.index_type, xt = v.coord_type;
  if (v.extras) {
    h += "element material 2\nproperty uchar r\nproperty list uchar uchar label\n";
    for (int m = 0; m < 2; ++m) {
      b.put("uchar", 200 + m);
      b.put("uchar", m + 1);  // label length 1 or 2
      for (int k = 0; k <= m; ++k) b.put("uchar", 'a' + k);
      b.end_record();
    }
  }
  h += "element vertex " + std::to_string(p.vertices.size()) + "\n";
  if (v.extras) h += "property float nx\n";
  h += "property " + xt + " x\nproperty " + xt + " y\nproperty " + xt + " z\n";
  if (v.extras) h += "property uchar red\nproperty list uchar float uv\nproperty double quality\n";
  for (size_t i = 0; i < p.vertices.size(); ++i) {
    if (v.extras) b.put("float", 0.5);
    for (int k = 0; k < 3; ++k) b.put(xt, p.vertices[i][k]);
    if (v.extras) {
      b.put("uchar", 255);
      b.put("uchar", 2);
      b.put("float", 0.25);
      b.put("float", 0.75);
      b.put("double", 1.0 / 3.0);
    }
    b.end_record();
  }
  h += "element face " + std::to_string(p.faces.size()) + "\n";
  if (v.extras) h += "property uchar flags\n";
  h += "property list " + ct + " " + it + " " + list_name + "\n";
  if (v.extras) h += "property list int short extra\nproperty float area\n";
  for (size_t f = 0; f < p.faces.size(); ++f) {
    if (v.extras) b.put("uchar", 7);
    b.put(ct, static_cast<double>(p.faces[f].size()));
    for (int i : p.faces[f]) b.put(it, i);
    if (v.extras) {
      b.put("int", static_cast<double>(f % 3));  // 0, 1 or 2 items
      for (size_t k = 0; k < f % 3; ++k) b.put("short", -1);
      b.put("float", 1.0);
    }
    b.end_record();
  }
  if (v.extras) {
    h += "element edge 2\nproperty int vertex1\nproperty int vertex2\n";
    for (int e = 0; e < 2; ++e) {
      b.put("int", e);
      b.put("int", e + 1);
      b.end_record();
    }
  }
  h += "end_header\n";
  return h + b.body();
}

class PlyVariants : public ::testing::TestWithParam<Variant> {};

TEST_P(PlyVariants, ReadsTheMesh) {
  const Variant v = GetParam();
  const std::string xt = v.coord_type;
  const Polys p = box_polys(xt == "float" || xt == "float32");
  for (const char* list_name : {"vertex_indices", "vertex_index"}) {
    const std::string bytes = build(v, p, list_name);
    const std::vector<Tow> t = read_mesh_bytes(bytes, MeshFormat::kPly, "box");
    ASSERT_EQ(t.size(), 1u);
    ASSERT_EQ(t[0].vertices.size(), p.vertices.size());
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      // Double properties are exact; float ones hold values exact in float.
      EXPECT_EQ(std::memcmp(t[0].vertices[i].data(), p.vertices[i].data(), 24), 0)
          << "vertex " << i << ": " << t[0].vertices[i].transpose();
    }
    EXPECT_EQ(t[0].triangles, p.fans);
    EXPECT_TRUE(test::is_closed_oriented(t[0]));
  }
}

std::vector<Variant> all_variants() {
  std::vector<Variant> vs;
  for (const char* enc : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    for (const char* xt : {"float", "double", "float32", "float64"}) {
      for (auto [ct, it] : {std::pair{"uchar", "int"}, std::pair{"uchar", "uint"},
                            std::pair{"int", "int"}, std::pair{"uint8", "uint32"},
                            std::pair{"ushort", "ushort"}, std::pair{"char", "short"}}) {
        for (bool extras : {false, true}) vs.push_back({enc, xt, ct, it, extras});
      }
    }
  }
  return vs;
}

INSTANTIATE_TEST_SUITE_P(All, PlyVariants, ::testing::ValuesIn(all_variants()),
                         [](const auto& info) {
                           const Variant& v = info.param;
                           return std::string(v.encoding) + "_" + v.coord_type + "_" +
                                  v.count_type + "_" + v.index_type +
                                  (v.extras ? "_extras" : "");
                         });

// Elements may come in any order; a face element before the vertices is legal.
TEST(Ply, FacesBeforeVertices) {
  const std::string text =
      "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n";
  const Tow t = read_mesh_bytes(text, MeshFormat::kPly, "p")[0];
  EXPECT_EQ(t.vertices.size(), 3u);
  EXPECT_EQ(t.triangles[0], (Tri{0, 1, 2}));
}

TEST(Ply, IntegerCoordinatesAndCrlfHeader) {
  const std::string text =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty int x\r\nproperty short y\r\n"
      "property uchar z\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\n"
      "end_header\r\n0 0 0\r\n-7 0 0\r\n0 9 255\r\n3 0 1 2\r\n";
  const Tow t = read_mesh_bytes(text, MeshFormat::kPly, "p")[0];
  EXPECT_EQ(t.vertices[1], Vec3(-7, 0, 0));
  EXPECT_EQ(t.vertices[2], Vec3(0, 9, 255));
}

TEST(Ply, DuplicateVertexElementIsRefused) {
  const std::string text =
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
      "property float z\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 0\nproperty list uchar int vertex_indices\nend_header\n";
  try {
    read_mesh_bytes(text, MeshFormat::kPly, "p");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.where().line, 7);
    EXPECT_NE(std::string(e.what()).find("duplicate PLY element 'vertex'"), std::string::npos);
  }
}

}  // namespace
}  // namespace rve::io
