// OBJ and OFF syntax the readers accept: face forms, relative indices,
// polygons as fans, groups, comments, colours.
#include "io/mesh_formats.h"

#include "core/error.h"
#include "io_test_util.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace rve::io {
namespace {

TEST(Obj, FaceFormsRelativeIndicesAndFans) {
  const std::string text =
      "# header comment\n"
      "mtllib m.mtl\n"
      "v 0 0 0\n"
      "v 1 0 0 1.0\n"              // w ignored
      "v\t1 1 0 0.5 0.5 0.5\n"     // colour ignored, tab separator
      "v 0 1 0 # trailing comment\n"
      "v +0.5 2 -0e0\r\n"          // '+' sign, CRLF
      "vt 0 0\nvt 1 0\nvt 1 1\n"
      "vn 0 0 1\n"
      "s off\nusemtl red\n"
      "f 1/1/1 2/2/1 3/3/1 4/1/1\n"  // quad: fan (0,1,2) (0,2,3)
      "f -5//1 -4//1 -1//1\n"         // relative: 1 2 5
      "f 2/3 3/2 5/1 4/1 1/1\n"       // pentagon
      "l 1 2\np 3\n";
  const std::vector<Tow> t = read_mesh_bytes(text, MeshFormat::kObj, "obj");
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].vertices.size(), 5u);
  EXPECT_EQ(t[0].vertices[4], Vec3(0.5, 2, 0));
  EXPECT_TRUE(std::signbit(t[0].vertices[4].z()));
  const std::vector<Tri> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4},
                                     {1, 2, 4}, {1, 4, 3}, {1, 3, 0}};
  EXPECT_EQ(t[0].triangles, expected);
}

TEST(Obj, RecurringGroupsMergeAndEmptyGroupsVanish) {
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
      "f 1 2 3\n"          // before any group: the stem
      "g a\nf 1 2 4\n"
      "g unused\n"
      "g b with spaces\nf 2 3 4\n"
      "o a\nf 1 3 4\n";
  const std::vector<Tow> t = read_mesh_bytes(text, MeshFormat::kObj, "stem", {.split_groups = true});
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].name, "stem");
  EXPECT_EQ(t[1].name, "a");
  EXPECT_EQ(t[2].name, "b with spaces");
  EXPECT_EQ(t[1].triangles.size(), 2u);  // both 'a' blocks, in file order
  EXPECT_EQ(t[1].vertices.size(), 4u);
  EXPECT_EQ(t[1].triangles[0], (Tri{0, 1, 3}));
  EXPECT_EQ(t[1].triangles[1], (Tri{0, 2, 3}));
  EXPECT_EQ(t[2].vertices.size(), 3u);
  EXPECT_EQ(t[2].triangles[0], (Tri{0, 1, 2}));
  EXPECT_EQ(t[2].vertices[0], Vec3(1, 0, 0));
}

TEST(Obj, LineContinuationIsRefused) {
  try {
    read_mesh_bytes("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3\n", MeshFormat::kObj, "c");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.where().line, 4);
    EXPECT_NE(std::string(e.what()).find("line continuation"), std::string::npos);
  }
}

TEST(Obj, BadCornerForms) {
  for (const char* corner : {"1/", "1//", "1/1/1/1", "/1", "a/1"}) {
    const std::string text = std::string("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1 2 ") + corner + "\n";
    EXPECT_THROW(read_mesh_bytes(text, MeshFormat::kObj, "c"), Error) << corner;
  }
}

TEST(Off, VariantsCommentsColoursAndPolygons) {
  const std::string text =
      "# leading comment\n"
      "COFF 5 2 0\n"       // counts on the keyword line
      "\n"
      "0 0 0 255 0 0 255\n"  // vertex colours
      "1 0 0 0 255 0 255\n"
      "1 1 0 0 0 255 255  # comment\n"
      "0 1 0 1 1 1 1\n"
      "0.5 0.5 1e0 0 0 0 0\n"
      "4 0 1 2 3 0.5 0.5 0.5\n"  // quad with a face colour
      "3 0 1 4\n\n";
  const std::vector<Tow> t = read_mesh_bytes(text, MeshFormat::kOff, "off");
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].vertices.size(), 5u);
  EXPECT_EQ(t[0].vertices[4], Vec3(0.5, 0.5, 1));
  const std::vector<Tri> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}};
  EXPECT_EQ(t[0].triangles, expected);
  for (const char* key : {"OFF", "NOFF", "CNOFF", "STOFF", "STCNOFF"}) {
    const std::string s = std::string(key) + "\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    EXPECT_EQ(read_mesh_bytes(s, MeshFormat::kOff, "o")[0].triangles.size(), 1u) << key;
  }
  for (const char* key : {"4OFF", "nOFF", "OFFX", "XOFF"}) {
    const std::string s = std::string(key) + "\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    EXPECT_THROW(read_mesh_bytes(s, MeshFormat::kOff, "o"), Error) << key;
  }
}

}  // namespace
}  // namespace rve::io
