// Every file in tests/data/malformed must be refused with its specific
// message and position (see the README there for what each one holds).
#include "io/mesh_formats.h"

#include "core/error.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace rve::io {
namespace {

struct Case {
  const char* file;
  std::vector<const char*> says;   // substrings of the message
  std::optional<int64_t> line;     // expected text line
  std::optional<int64_t> offset;   // expected byte offset
  const char* element_kind = "";   // expected element, when set
  int64_t element = -1;
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      // STL, binary
      {"stl_truncated.stl", {"claims 12 triangles", "truncated in triangle 11"}, {}, 634,
       "triangle", 11},
      {"stl_huge_count.stl", {"claims 4000000000 triangles", "file has 84 bytes"}, {}, 84,
       "triangle", 0},
      {"stl_nan.stl", {"non-finite coordinate (NaN)"}, {}, 174, "triangle", 1},
      {"stl_trailing.stl", {"4 bytes of unexpected data after the last triangle"}, {}, 134},
      {"stl_short_header.stl", {"truncated binary STL: 4 bytes"}, {}, 4},
      // STL, ASCII
      {"stl_ascii_bad_number.stl", {"bad coordinate 'zz'"}, 12, {}},
      {"stl_ascii_four_vertices.stl", {"facet with more than 3 vertices"}, 7, {}},
      {"stl_ascii_truncated.stl", {"unexpected end of file, expected 'endloop'"}, 13, {}},
      {"stl_ascii_empty.stl", {"ASCII STL has no triangles"}, 2, {}},
      {"stl_ascii_inf.stl", {"non-finite coordinate 'inf'"}, 6, {}},
      {"stl_ascii_float_overflow.stl", {"bad coordinate '1e39'", "float32 range"}, 6, {}},
      // OBJ
      {"obj_index_out_of_range.obj", {"vertex index 9 out of range (4 vertices defined so far)"},
       7, {}},
      {"obj_zero_index.obj", {"vertex index 0 out of range"}, 4, {}},
      {"obj_negative_out_of_range.obj",
       {"vertex index -4 out of range (3 vertices defined so far)"}, 4, {}},
      {"obj_nan.obj", {"non-finite vertex coordinate 'nan'"}, 3, {}},
      {"obj_short_face.obj", {"face with 2 vertices (at least 3 needed)"}, 4, {}},
      {"obj_two_coordinates.obj", {"vertex with 2 coordinates (expected 3)"}, 2, {}},
      {"obj_bad_number.obj", {"bad vertex coordinate '1.0.0'"}, 3, {}},
      {"obj_no_faces.obj", {"OBJ file has no faces (3 vertices)"}, {}, {}},
      {"obj_freeform.obj", {"unsupported OBJ statement 'cstype'", "free-form"}, 4, {}},
      {"obj_bad_normal_index.obj", {"normal index 2 out of range (1 normals defined so far)"}, 5,
       {}},
      // PLY
      {"ply_bad_format.ply", {"unsupported PLY format 'binary_middle_endian'"}, 2, {}},
      {"ply_unknown_type.ply", {"unknown PLY property type 'float128'"}, 6, {}},
      {"ply_float_list_count.ply", {"list count type 'float' is not an integer type"}, 8, {}},
      {"ply_missing_z.ply", {"PLY vertex element has no 'z' property"}, 3, {}},
      {"ply_no_end_header.ply", {"no 'end_header' line"}, 4, {}},
      {"ply_index_out_of_range.ply", {"vertex index 3 out of range (3 vertices)"}, 14, {}, "face",
       1},
      {"ply_too_few_vertices.ply",
       {"claims 5 'vertex' elements", "26 bytes after the header cannot hold them"}, 3, {}},
      {"ply_wrong_vertex_count.ply", {"unexpected end of file (the header claims 1 'face' elements)"}, 13, {},
       "face", 0},
      {"ply_short_face.ply", {"face with 2 vertices (at least 3 needed)"}, 13, {}, "face", 0},
      {"ply_ascii_nan.ply", {"non-finite coordinate 'nan'"}, 11, {}, "vertex", 1},
      {"ply_trailing_ascii.ply", {"unexpected data after the last PLY element: '4'"}, 14, {}},
      {"ply_huge_count.ply", {"claims 3000000000 'face' elements"}, 7, {}},
      {"ply_truncated_binary.ply", {"truncated PLY data (the header claims 2 'face' elements)"}, {},
       218, "face", 1},
      {"ply_negative_index.ply", {"vertex index -1 out of range (3 vertices)"}, {}, 207, "face",
       0},
      {"ply_binary_inf.ply", {"non-finite coordinate"}, {}, 236, "vertex", 2},
      {"ply_trailing_binary.ply", {"2 bytes of unexpected data after the last PLY element"}, {},
       218},
      {"ply_no_faces.ply", {"PLY file has no 'face' element"}, {}, {}},
      {"ply_not_ply.ply", {"not a PLY file"}, 1, {}},
      // OFF
      {"off_wrong_counts.off", {"unexpected end of file (the header claims 2 faces)"}, 7, {}, "face", 1},
      {"off_bad_header.off", {"not an OFF file: expected 'OFF', found 'OFX'"}, 1, {}},
      {"off_index_out_of_range.off", {"vertex index 3 out of range (3 vertices)"}, 6, {}, "face",
       0},
      {"off_huge_count.off", {"claims 2000000000 vertices and 1 faces", "cannot hold them"}, 2,
       {}},
      {"off_binary.off", {"binary OFF is not supported"}, 1, {}},
      {"off_nan.off", {"non-finite vertex coordinate 'NaN'"}, 4, {}, "vertex", 1},
      {"off_short_face_line.off", {"face lists 3 of its 4 vertices"}, 6, {}, "face", 0},
      {"off_trailing.off", {"unexpected data after the last face"}, 7, {}},
      // VTK (legacy)
      {"vtk_tetra.vtk", {"a tetrahedron cell (VTK type 10)", "reads surface meshes"}, 10, {}, "cell", 1},
      {"vtk_index_out_of_range.vtk", {"point index 7 out of range (3 points)"}, 9, {}, "cell", 0},
      {"vtk_nan.vtk", {"non-finite coordinate"}, 7, {}, "vertex", 1},
      {"vtk_structured_points.vtk", {"'STRUCTURED_POINTS' is not a surface mesh"}, 4, {}},
      {"vtk_huge_count.vtk", {"POINTS count 4000000000 is more than the 6 bytes left"}, 5, {}},
      {"vtk_lines_only.vtk", {"no triangles (1 vertex or line cells only)"}, 8, {}},
      {"vtk_not_vtk.vtk", {"not a legacy VTK file"}, 1, {}},
      {"vtk_binary_truncated.vtk", {"the file ends inside binary data (4 values of 4 bytes expected)"}, {}, 118},
      // VTK XML (tests/data/vtk_xml/make_fixtures.py writes these)
      {"xml_tetra.vtu", {"a tetrahedron cell (VTK type 10)", "reads surface meshes"}, 12, {}, "cell", 1},
      {"xml_index_out_of_range.vtp", {"Polys 'connectivity': point index 9 out of range (8 points in piece 0)"}, 7, {},
       "cell", 2},
      {"xml_nan.vtp", {"non-finite coordinate"}, 4, {}, "vertex", 5},
      {"xml_not_wellformed.vtp", {"not well-formed XML: mismatched tag"}, 4, {}},
      {"xml_image.vtp", {"the dataset is 'ImageData', not a surface mesh"}, 2, {}},
      {"xml_parallel.vtp", {"a parallel VTK file (PPolyData) without the .pvtp extension"}, {}, {}},
      {"xml_unknown_compressor.vtp", {"compressor 'vtkZstdDataCompressor' is not supported"}, 2, {}},
      {"xml_lz4_corrupt.vtp", {"Points 'Points': compressed block 0 does not inflate to 96 bytes (LZ4: corrupt data)"}, 4, {}},
      {"xml_lzma_corrupt.vtp", {"Points 'Points': compressed block 0 does not inflate to 96 bytes (LZMA: not an xz stream)"}, 4, {}},
      {"xml_zlib_trailing.vtp", {"compressed block 0 does not inflate to 96 bytes (zlib: 3 bytes after the zlib stream)"}, 4, {}},
      {"xml_lzma_trailing.vtp", {"compressed block 0 does not inflate to 96 bytes (LZMA: 3 bytes after the xz stream)"}, 4, {}},
      {"xml_lzma_ratio.vtp", {"Points: compressed block 0 of 2572 bytes cannot inflate to 21069912"}, 4, {}},
      {"xml_lzma_huge_count.vtp", {"30000000 values expected, more than its data can hold (372 bytes from its offset)"}, 4, {}},
      {"xml_bad_base64.vtp", {"Polys 'connectivity': invalid character '!' in base64 data"}, 8, {}},
      {"xml_truncated_appended.vtp", {"Polys 'offsets': 6 values expected, more than its data can hold (16 bytes from its offset)"}, 6, {}},
      {"xml_zlib_corrupt.vtp", {"compressed block 0 does not inflate to 96 bytes (zlib: data error)"}, 4, {}},
      {"xml_size_mismatch.vtp", {"its header gives 92 bytes, 96 expected"}, 4, {}},
      {"xml_offsets_decrease.vtp", {"Polys 'offsets': offsets decrease"}, 9, {}, "cell", 3},
      {"xml_huge_count.vtp", {"3000000000 values expected, more than its data can hold"}, 4, {}},
      {"xml_lines_only.vtp", {"no triangles (1 vertex or line cells only)"}, {}, {}},
      {"xml_not_vtk.vtu", {"not a VTK XML file (its root element is <svg>"}, 2, {}},
      // Empty files
      {"empty.stl", {"empty file"}, {}, {}},
      {"empty.obj", {"empty file"}, {}, {}},
      {"empty.ply", {"empty file"}, {}, {}},
      {"empty.off", {"empty file"}, {}, {}},
  };
  return c;
}

class Malformed : public ::testing::TestWithParam<Case> {};

TEST_P(Malformed, IsRefusedWithItsMessageAndPosition) {
  const Case& c = GetParam();
  const std::string path = test::data_path(std::string("malformed/") + c.file);
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  try {
    read_mesh_file(path);
    FAIL() << c.file << " was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const char* s : c.says) EXPECT_NE(what.find(s), std::string::npos) << what;
    EXPECT_EQ(e.where().file, path) << what;
    EXPECT_EQ(e.where().tow, std::filesystem::path(path).stem().string()) << what;
    EXPECT_EQ(e.where().line, c.line) << what;
    EXPECT_EQ(e.where().offset, c.offset) << what;
    // The position is in the text a user sees.
    if (c.line) EXPECT_NE(what.find(":" + std::to_string(*c.line) + ":"), std::string::npos);
    if (c.offset) {
      EXPECT_NE(what.find("(byte " + std::to_string(*c.offset) + ")"), std::string::npos);
    }
    if (c.element >= 0) {
      EXPECT_EQ(e.where().element_kind, c.element_kind) << what;
      EXPECT_EQ(e.where().element, c.element) << what;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllFiles, Malformed, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           std::string n = info.param.file;
                           for (char& ch : n) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return n;
                         });

// A bad file added to the folder without a case here fails this test.
TEST(MalformedFolder, EveryFileHasACase) {
  std::set<std::string> listed;
  for (const Case& c : cases()) listed.insert(c.file);
  for (const auto& entry : std::filesystem::directory_iterator(test::data_path("malformed"))) {
    const std::string name = entry.path().filename().string();
    if (name == "README.md") continue;
    EXPECT_TRUE(listed.count(name)) << name << " has no test case";
  }
}

}  // namespace
}  // namespace rve::io
