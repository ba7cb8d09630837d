// Round trips of every writer through its reader, STL welding, dispatch by
// extension, and the write-side refusals.
#include "io/mesh_formats.h"

#include "core/error.h"
#include "io/mesh_codecs.h"
#include "io/xdmf.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace rve::io {
namespace {

namespace fs = std::filesystem;
using test::same_bits;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// A closed sphere whose coordinates are awkward for text: values with no
// short decimal form, signed zero, subnormals, extremes. Plus one vertex no
// triangle uses.
Tow tricky_mesh() {
  Tow t = test::make_sphere(Vec3(0.1, -1.0 / 3.0, std::numbers::pi), 0.7, 6, 8, "tricky");
  const double dmax = std::numeric_limits<double>::max();
  const double denorm = std::numeric_limits<double>::denorm_min();
  t.vertices[1] = Vec3(-0.0, 0.0, std::nextafter(1.0, 2.0));
  t.vertices[2] = Vec3(denorm, -std::numeric_limits<double>::min(), 1e23);
  t.vertices[3] = Vec3(dmax, -dmax, 123456789.123456789);
  t.vertices[4] = Vec3(1e-300, 5e-324 * 3, -2.5e-310);
  t.vertices.emplace_back(0.3, 0.2, 0.1);  // unreferenced
  return t;
}

struct Variant {
  MeshFormat format;
  bool ascii;
  const char* ext;
};

class BitwiseRoundTrip : public ::testing::TestWithParam<Variant> {};

TEST_P(BitwiseRoundTrip, ReadsBackEveryBit) {
  const Variant v = GetParam();
  test::TempDir dir("roundtrip");
  const Tow mesh = tricky_mesh();
  const std::string path = dir.file(std::string("tricky.") + v.ext);
  write_mesh_file(path, mesh, v.format, {}, {.ascii = v.ascii});
  const std::vector<Tow> back = read_mesh_file(path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].name, "tricky");
  EXPECT_TRUE(same_bits(mesh, back[0]));
  // In memory the same.
  const std::vector<Tow> mem =
      read_mesh_bytes(encode_mesh(mesh, v.format, {.ascii = v.ascii}), v.format, "m");
  ASSERT_EQ(mem.size(), 1u);
  EXPECT_TRUE(same_bits(mesh, mem[0]));
  // Writing what was read gives the same bytes.
  EXPECT_EQ(encode_mesh(back[0], v.format, {.ascii = v.ascii}),
            encode_mesh(mesh, v.format, {.ascii = v.ascii}));
}

INSTANTIATE_TEST_SUITE_P(Formats, BitwiseRoundTrip,
                         ::testing::Values(Variant{MeshFormat::kObj, false, "obj"},
                                           Variant{MeshFormat::kPly, false, "ply"},
                                           Variant{MeshFormat::kPly, true, "ply"},
                                           Variant{MeshFormat::kOff, false, "off"},
                                           Variant{MeshFormat::kVtk, false, "vtk"},
                                           Variant{MeshFormat::kVtp, false, "vtp"},
                                           Variant{MeshFormat::kVtu, false, "vtu"}),
                         [](const auto& info) {
                           return std::string(info.param.ext) + (info.param.ascii ? "_ascii" : "");
                         });

// Names as valid UTF-8 (io/mesh_codecs.h valid_utf8): each byte of an
// invalid sequence one U+FFFD, controls '_' when asked; valid text as it is.
TEST(Names, InvalidUtf8BecomesReplacementCharactersAndControlsUnderscores) {
  const std::string fffd = "\xEF\xBF\xBD";
  EXPECT_EQ(detail::valid_utf8("warp_0"), "warp_0");
  const std::string valid = "\xC3\xA9\xE2\x82\xAC\xF0\x9D\x84\x9E";  // U+00E9, U+20AC, U+1D11E
  EXPECT_EQ(detail::valid_utf8(valid), valid);
  EXPECT_TRUE(detail::is_valid_utf8(valid));
  EXPECT_EQ(detail::valid_utf8("lat\xE9x"), "lat" + fffd + "x");  // Latin-1
  EXPECT_FALSE(detail::is_valid_utf8("lat\xE9x"));
  EXPECT_EQ(detail::valid_utf8("\xC0\xAF"), fffd + fffd);             // overlong
  EXPECT_EQ(detail::valid_utf8("\xED\xA0\x80"), fffd + fffd + fffd);  // a surrogate
  EXPECT_EQ(detail::valid_utf8("\xF4\x90\x80\x80"), fffd + fffd + fffd + fffd);  // past U+10FFFF
  EXPECT_EQ(detail::valid_utf8("ab\xE2\x82"), "ab" + fffd + fffd);      // cut short
  EXPECT_EQ(detail::valid_utf8(std::string("a\x01" "b\tc\x7F", 6), '_'), "a_b_c_");
  EXPECT_EQ(detail::valid_utf8("a\tb"), "a\tb");  // (controls kept unless asked)
}

// XML text: no control character but tab, newline and return (kept as
// character references), invalid UTF-8 replaced, the five specials escaped.
TEST(Names, XmlEscapeGivesWellFormedText) {
  EXPECT_EQ(xml_escape("a&b<c>\"'"), "a&amp;b&lt;c&gt;&quot;&apos;");
  EXPECT_EQ(xml_escape(std::string("a\x01" "b\tc\n\xFF", 7)), "a\xEF\xBF\xBD"
                                                              "b&#9;c&#10;\xEF\xBF\xBD");
  EXPECT_EQ(xdmf_name_problem("out/ok name.h5"), "");
  EXPECT_NE(xdmf_name_problem("run:1.h5"), "");
  EXPECT_NE(xdmf_name_problem("a|b.h5"), "");
  EXPECT_NE(xdmf_name_problem("lat\xE9x.h5"), "");
  EXPECT_EQ(xdmf_name_problem("dir:with/colon.h5"), "");  // (only the file name is in the .xmf)
}

// An OBJ tow named with a trailing backslash reads back (the reader refuses
// a line ending in '\\', a continuation: 0.4.13 wrote "o a\\").
TEST(Obj, ANameEndingInABackslashReadsBack) {
  Tow t = tricky_mesh();
  t.name = "a\\";
  const std::vector<Tow> back = read_mesh_bytes(encode_mesh(t, MeshFormat::kObj, {}), MeshFormat::kObj, "m");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(same_bits(t, back[0]));
}

Vec3 float_rounded(const Vec3& p) { return round_to_float(p); }

// STL: every corner reads back as the float-rounded input (binary) or as
// the input's own double (ASCII), vertices welded.
class StlRoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(StlRoundTrip, IsExactAndWelded) {
  const bool ascii = GetParam();
  Tow mesh = test::make_sphere(Vec3(0.1, 0.2, 0.3), 1.0 / 3.0, 12, 20, "s");
  test::TempDir dir("stl");
  const std::string path = dir.file("s.stl");
  write_mesh_file(path, mesh, MeshFormat::kStl, {}, {.ascii = ascii});
  const std::vector<Tow> back = read_mesh_file(path);
  ASSERT_EQ(back.size(), 1u);
  const Tow& r = back[0];
  ASSERT_EQ(r.triangles.size(), mesh.triangles.size());
  auto written = [&](const Vec3& p) { return ascii ? p : float_rounded(p); };
  std::set<std::tuple<double, double, double>> distinct;
  for (const Vec3& p : mesh.vertices) {
    const Vec3 w = written(p);
    distinct.emplace(w.x(), w.y(), w.z());
  }
  EXPECT_EQ(r.vertices.size(), distinct.size());
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(r.vertices[r.triangles[f][c]], written(mesh.vertices[mesh.triangles[f][c]]))
          << "triangle " << f << " corner " << c;
    }
  }
  EXPECT_TRUE(test::is_closed_oriented(r));
}

INSTANTIATE_TEST_SUITE_P(Encodings, StlRoundTrip, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "ascii" : "binary"; });

TEST(Stl, AsciiAndBinaryReadFloatDataEqual) {
  const Tow mesh = test::make_sphere(Vec3(1e-3, 7.0, -2.0 / 3.0), 0.123456789, 9, 17, "s");
  Tow as_float = mesh;  // the data binary STL holds
  for (Vec3& p : as_float.vertices) p = float_rounded(p);
  const Tow bin = read_mesh_bytes(encode_mesh(mesh, MeshFormat::kStl), MeshFormat::kStl, "a")[0];
  const Tow txt = read_mesh_bytes(encode_mesh(as_float, MeshFormat::kStl, {.ascii = true}),
                                  MeshFormat::kStl, "a")[0];
  EXPECT_TRUE(same_bits(bin, txt));
  // And on real data: a TexGen binary file rewritten as ASCII.
  const Tow tex = read_mesh_file(test::data_path("texgen/twill_2_2_4x4/clipped/yarn_1.stl"))[0];
  const Tow tex_txt = read_mesh_bytes(encode_mesh(tex, MeshFormat::kStl, {.ascii = true}),
                                      MeshFormat::kStl, "yarn_1")[0];
  EXPECT_TRUE(same_bits(tex, tex_txt));
}

// ASCII STL keeps the text's doubles: a tow 1e6 from the origin with 0.01
// features, written with 17 digits (what float32 rounding, 0.06 there, used
// to weld into a non-manifold tangle), and one at 1e5 (float32 steps of 0.008:
// distorted, still manifold) read back exactly, as from OBJ.
TEST(Stl, AsciiFarFromTheOriginKeepsItsDoubles) {
  for (const double offset : {1e5, 1e6}) {
    Tow mesh = test::make_sphere(Vec3(offset, -2 * offset, 0.3 * offset), 0.01, 10, 16, "far");
    std::string text = "solid far\n";
    char line[128];
    for (const Tri& t : mesh.triangles) {
      text += "facet normal 0 0 0\nouter loop\n";
      for (int c = 0; c < 3; ++c) {
        const Vec3& p = mesh.vertices[t[c]];
        std::snprintf(line, sizeof line, "vertex %.17g %.17g %.17g\n", p.x(), p.y(), p.z());
        text += line;
      }
      text += "endloop\nendfacet\n";
    }
    text += "endsolid far\n";
    const Tow r = read_mesh_bytes(text, MeshFormat::kStl, "far")[0];
    const Tow obj = read_mesh_bytes(encode_mesh(mesh, MeshFormat::kObj), MeshFormat::kObj, "far")[0];
    EXPECT_EQ(r.vertices.size(), mesh.vertices.size()) << offset;
    EXPECT_TRUE(test::is_closed_oriented(r)) << offset;
    for (size_t f = 0; f < mesh.triangles.size(); ++f) {
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(r.vertices[r.triangles[f][c]], obj.vertices[obj.triangles[f][c]]) << offset << " triangle " << f;
      }
    }
  }
}

TEST(Stl, WeldsSignedZeroAndNothingElse) {
  // Two triangles: corner (0,0,0) in one, (-0,0,0) in the other, and two
  // corners one float ulp apart.
  Tow t;
  t.name = "z";
  const double up = std::nextafter(1.0f, 2.0f);
  t.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-0.0, 0, -0.0),
                Vec3(1, 0, 0), Vec3(0, up, 0)};
  t.triangles = {{0, 1, 2}, {3, 4, 5}};
  const Tow r = read_mesh_bytes(encode_mesh(t, MeshFormat::kStl), MeshFormat::kStl, "z")[0];
  ASSERT_EQ(r.vertices.size(), 4u);  // 6 corners: -0 welds with 0, (1,0,0) with itself
  EXPECT_EQ(r.triangles[0], (Tri{0, 1, 2}));
  EXPECT_EQ(r.triangles[1], (Tri{0, 1, 3}));
  EXPECT_FALSE(std::signbit(r.vertices[0].x()));  // first appearance wins
  EXPECT_EQ(r.vertices[3], Vec3(0, up, 0));
}

TEST(Stl, BinaryHeaderStartingWithSolidIsBinary) {
  Tow mesh = test::make_cube(Vec3(0, 0, 0), 1);
  std::string bytes = encode_mesh(mesh, MeshFormat::kStl);
  bytes.replace(0, 6, "solid ");  // some exporters do this
  const Tow r = read_mesh_bytes(bytes, MeshFormat::kStl, "c")[0];
  EXPECT_EQ(r.triangles.size(), 12u);
  EXPECT_EQ(r.vertices.size(), 8u);
}

TEST(Stl, AsciiSolidsAreGroups) {
  const std::string text =
      "solid first\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
      "   vertex 0 1 0\n  endloop\n endfacet\nendsolid first\n"
      "SOLID second\r\n FACET NORMAL 0 0 0\r\n OUTER LOOP\r\n VERTEX 5 5 5\r\n VERTEX 6 5 5\r\n"
      " VERTEX 5 6 5\r\n ENDLOOP\r\n ENDFACET\r\nENDSOLID\r\n";
  const std::vector<Tow> one = read_mesh_bytes(text, MeshFormat::kStl, "f");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].name, "f");
  EXPECT_EQ(one[0].vertices.size(), 6u);
  const std::vector<Tow> two = read_mesh_bytes(text, MeshFormat::kStl, "f", {.split_groups = true});
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].name, "first");
  EXPECT_EQ(two[1].name, "second");
  EXPECT_EQ(two[1].vertices[0], Vec3(5, 5, 5));
  EXPECT_EQ(two[1].triangles[0], (Tri{0, 1, 2}));
}

TEST(Dispatch, FormatFromExtension) {
  EXPECT_EQ(format_from_extension("a/b/yarn_0.stl"), MeshFormat::kStl);
  EXPECT_EQ(format_from_extension("X.STL"), MeshFormat::kStl);
  EXPECT_EQ(format_from_extension("m.obj"), MeshFormat::kObj);
  EXPECT_EQ(format_from_extension("m.Ply"), MeshFormat::kPly);
  EXPECT_EQ(format_from_extension("m.off"), MeshFormat::kOff);
  EXPECT_EQ(format_from_extension("m.h5"), std::nullopt);
  EXPECT_EQ(format_from_extension("dir.stl/file"), std::nullopt);
  EXPECT_EQ(format_from_extension("stl"), std::nullopt);
}

TEST(Dispatch, UnknownExtensionAndOverride) {
  test::TempDir dir("dispatch");
  const std::string path =
      dir.write("mesh.txt", encode_mesh(test::make_cube(Vec3(0, 0, 0), 1), MeshFormat::kObj));
  EXPECT_TRUE(contains(error_of([&] { read_mesh_file(path); }), "unknown mesh format"));
  const std::vector<Tow> t = read_mesh_file(path, {.format = MeshFormat::kObj});
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].name, "mesh");
  EXPECT_EQ(t[0].triangles.size(), 12u);
}

TEST(Dispatch, MissingFileNamesIt) {
  const std::string msg = error_of([] { read_mesh_file("/nonexistent/dir/yarn.stl"); });
  EXPECT_TRUE(contains(msg, "/nonexistent/dir/yarn.stl")) << msg;
  EXPECT_TRUE(contains(msg, "cannot open")) << msg;
}

TEST(Write, RefusesToOverwriteAProtectedInput) {
  test::TempDir dir("protect");
  const Tow cube = test::make_cube(Vec3(0, 0, 0), 1, "cube");
  const std::string path = dir.file("in.obj");
  write_mesh_file(path, cube, MeshFormat::kObj);
  const std::string before = test::read_bytes(path);
  const Tow other = test::make_cube(Vec3(5, 5, 5), 2, "other");
  // The same file under another spelling is still the input.
  const std::string alias = dir.path() + "/./../" + fs::path(dir.path()).filename().string() + "/in.obj";
  const std::string msg =
      error_of([&] { write_mesh_file(path, other, MeshFormat::kObj, {alias}); });
  EXPECT_TRUE(contains(msg, "refusing to overwrite an input file")) << msg;
  EXPECT_EQ(test::read_bytes(path), before);
  // Not protected: replaced, and no temporary file is left behind.
  write_mesh_file(path, other, MeshFormat::kObj, {dir.file("elsewhere.obj")});
  EXPECT_TRUE(same_bits(other, read_mesh_file(path)[0]));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(Write, RefusesTowsThatWouldNotReadBack) {
  test::TempDir dir("refuse");
  const std::string path = dir.file("bad.ply");
  Tow empty;
  empty.name = "e";
  EXPECT_TRUE(contains(error_of([&] { write_mesh_file(path, empty, MeshFormat::kPly); }),
                       "tow 'e': cannot write PLY: the tow has no triangles"));
  Tow nan = test::make_cube(Vec3(0, 0, 0), 1, "n");
  nan.vertices[5].y() = std::nan("");
  EXPECT_TRUE(contains(error_of([&] { write_mesh_file(path, nan, MeshFormat::kObj); }),
                       "vertex 5: cannot write OBJ: non-finite coordinate"));
  Tow index = test::make_cube(Vec3(0, 0, 0), 1, "i");
  index.triangles[7][2] = 8;
  EXPECT_TRUE(contains(error_of([&] { write_mesh_file(path, index, MeshFormat::kOff); }),
                       "triangle 7: cannot write OFF: vertex index 8 out of range (8 vertices)"));
  Tow huge = test::make_cube(Vec3(0, 0, 0), 1, "h");
  huge.vertices[2].x() = 1e39;
  EXPECT_TRUE(contains(error_of([&] { write_mesh_file(path, huge, MeshFormat::kStl); }),
                       "vertex 2: cannot write STL: coordinate beyond float range"));
  // FLT_MAX itself is fine; doubles are fine in the double formats.
  huge.vertices[2].x() = std::numeric_limits<float>::max();
  EXPECT_NO_THROW(encode_mesh(huge, MeshFormat::kStl));
  huge.vertices[2].x() = 1e39;
  EXPECT_NO_THROW(encode_mesh(huge, MeshFormat::kPly));
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(contains(error_of([&] {
                         write_mesh_file(dir.file("no/such/dir.obj"),
                                         test::make_cube(Vec3(0, 0, 0), 1), MeshFormat::kObj);
                       }),
                       "output directory does not exist"));
}

}  // namespace
}  // namespace rve::io
