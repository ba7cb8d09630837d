// Legacy VTK: the layouts VTK and ParaView write (classic cells, version 5.1
// OFFSETS/CONNECTIVITY, ASCII and big-endian binary, POLYDATA and
// UNSTRUCTURED_GRID), the cells a surface can hold and the exact triangles
// they become, what is skipped, and the writer's bit-exact round trip.
#include "io/mesh_formats.h"

#include "core/error.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace rve::io {
namespace {

const char* kHead = "# vtk DataFile Version 3.0\nsome title\n";

std::vector<Tow> read(const std::string& text) { return read_mesh_bytes(text, MeshFormat::kVtk, "v"); }

// What reading `text` is refused with ("accepted" when it is read).
std::string message(const std::string& text) {
  try {
    read(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "accepted";
}

// Big-endian bytes of v.
template <class T>
std::string be(T v) {
  if constexpr (std::endian::native == std::endian::little) {
    if constexpr (sizeof(T) == 4) v = std::bit_cast<T>(__builtin_bswap32(std::bit_cast<uint32_t>(v)));
    if constexpr (sizeof(T) == 8) v = std::bit_cast<T>(__builtin_bswap64(std::bit_cast<uint64_t>(v)));
  }
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}

// A number below the type's smallest subnormal is the signed zero it rounds
// to, as VTK reads it (it was refused as out of range until 0.4.19); a
// subnormal keeps its value; one beyond the type's largest stays refused.
// (Every ASCII reader parses through io/text_scan.h: tests/io/text_scan_test.cpp.)
TEST(Vtk, AsciiNumbersTooSmallForTheTypeAreZero) {
  const std::string cells = "POLYGONS 1 4\n3 0 1 2\n";
  const std::vector<Tow> d = read(std::string(kHead) + "ASCII\nDATASET POLYDATA\nPOINTS 3 double\n" +
                                  "1e-400 0 0  1 -1e-400 0  0 1 4e-320\n" + cells);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(std::bit_cast<uint64_t>(d[0].vertices[0].x()), 0u);
  EXPECT_TRUE(d[0].vertices[1].y() == 0 && std::signbit(d[0].vertices[1].y()));
  EXPECT_EQ(d[0].vertices[2].z(), 4e-320);
  EXPECT_NE(message(std::string(kHead) + "ASCII\nDATASET POLYDATA\nPOINTS 3 double\n1e400 0 0 1 0 0 0 1 0\n" + cells)
                .find("bad number '1e400'"),
            std::string::npos);
}

TEST(Vtk, AsciiPolydataCellsBecomeTheirTriangles) {
  const std::string text = std::string(kHead) +
                           "ASCII\n"
                           "\n"
                           "DATASET POLYDATA\n"
                           "FIELD FieldData 1\n"
                           "TIME 1 1 double\n"
                           "0.5\n"
                           "POINTS 6 float\n"
                           "0 0 0  1 0 0  1 1 0\n"
                           "0 1 0  2 0 0  2 1 0\n"
                           "METADATA\n"
                           "INFORMATION 0\n"
                           "\n"
                           "VERTICES 1 2\n1 5\n"
                           "LINES 1 3\n2 0 5\n"
                           "POLYGONS 3 14\n"
                           "3 0 1 2\n"
                           "4 0 1 2 3\n"          // quad: fan
                           "4 1 4 5 2\n"
                           "TRIANGLE_STRIPS 1 5\n"
                           "4 0 1 3 2\n"          // strip: (0 1 3), (3 1 2): every other one turned
                           "POINT_DATA 6\n"
                           "SCALARS s float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5\n";
  const std::vector<Tow> t = read(text);
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].vertices.size(), 6u);
  EXPECT_EQ(t[0].vertices[5], Vec3(2, 1, 0));
  const std::vector<Tri> expected = {{0, 1, 2}, {0, 1, 2}, {0, 2, 3}, {1, 4, 5}, {1, 5, 2}, {0, 1, 3}, {3, 1, 2}};
  EXPECT_EQ(t[0].triangles, expected);
}

TEST(Vtk, Version51OffsetsAndConnectivity) {
  const std::string text =
      "# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\n"
      "POINTS 4 double\n0 0 0 1 0 0 1 1 0 0 1 0\n"
      "POLYGONS 3 7\n"
      "OFFSETS vtktypeint64\n0 3 7\n"
      "CONNECTIVITY vtktypeint64\n0 1 2\n0 1 2 3\n";
  const std::vector<Tow> t = read(text);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}, {0, 1, 2}, {0, 2, 3}}));
}

TEST(Vtk, UnstructuredGridSurfaceCellsAndSkippedLines) {
  const std::string text = std::string(kHead) +
                           "ASCII\nDATASET UNSTRUCTURED_GRID\n"
                           "POINTS 4 double\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n"
                           "CELLS 4 17\n"
                           "3 0 1 2\n"
                           "4 0 1 2 3\n"   // pixel: 0 1 3 2 around
                           "4 0 1 3 2\n"   // quad
                           "2 0 3\n"       // line: skipped
                           "CELL_TYPES 4\n5\n8\n9\n3\n"
                           "CELL_DATA 4\nSCALARS id int 1\nLOOKUP_TABLE default\n0 1 2 3\n";
  const std::vector<Tow> t = read(text);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}, {0, 1, 3}, {0, 3, 2}, {0, 1, 3}, {0, 3, 2}}));
}

TEST(Vtk, BinaryClassicAndVersion51LayoutsAreBigEndian) {
  // Classic: POINTS as float, cells as int32.
  std::string a = std::string(kHead) + "BINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 3 float\n";
  for (float x : {0.f, 0.f, 0.f, 1.5f, 0.f, 0.f, 0.f, 2.25f, 0.f}) a += be(x);
  a += "\nCELLS 1 4\n" + be(int32_t{3}) + be(int32_t{0}) + be(int32_t{1}) + be(int32_t{2}) + "\nCELL_TYPES 1\n" +
       be(int32_t{5}) + "\n";
  std::vector<Tow> t = read(a);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].vertices[1], Vec3(1.5, 0, 0));
  EXPECT_EQ(t[0].vertices[2], Vec3(0, 2.25, 0));
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  // Version 5.1: typed OFFSETS and CONNECTIVITY, POINTS as double.
  std::string b = "# vtk DataFile Version 5.1\nvtk output\nBINARY\nDATASET POLYDATA\nPOINTS 4 double\n";
  for (double x : {0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1e-300}) b += be(x);
  b += "\nPOLYGONS 2 4\nOFFSETS vtktypeint64\n" + be(int64_t{0}) + be(int64_t{4}) + "\nCONNECTIVITY vtktypeint32\n" +
       be(int32_t{0}) + be(int32_t{1}) + be(int32_t{2}) + be(int32_t{3}) + "\n";
  t = read(b);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].vertices[0].x(), 0.1);
  EXPECT_EQ(t[0].vertices[3].z(), 1e-300);
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}, {0, 2, 3}}));
}

TEST(Vtk, WrittenFilesReadBackBitForBit) {
  Tow tow = test::make_cube(Vec3(0.1, 1.0 / 3.0, -7e-5), 0.7, "cube");
  tow.vertices[3].x() = 123456.789012345678;
  tow.vertices[5].y() = -0.0;
  const std::string bytes = encode_mesh(tow, MeshFormat::kVtk);
  EXPECT_EQ(bytes.rfind("# vtk DataFile Version 3.0\nrverepair tow cube\nBINARY\nDATASET POLYDATA\n", 0), 0u);
  const std::vector<Tow> back = read_mesh_bytes(bytes, MeshFormat::kVtk, "cube");
  ASSERT_EQ(back.size(), 1u);
  ASSERT_EQ(back[0].vertices.size(), tow.vertices.size());
  for (size_t v = 0; v < tow.vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::bit_cast<uint64_t>(back[0].vertices[v][k]), std::bit_cast<uint64_t>(tow.vertices[v][k])) << v;
    }
  }
  EXPECT_EQ(back[0].triangles, tow.triangles);
  EXPECT_EQ(format_from_extension("a/b/T.VTK"), MeshFormat::kVtk);
  EXPECT_EQ(format_name(MeshFormat::kVtk), "VTK");
}

// What VTK 9 writes around its arrays, and edge cases of counts (found by
// fuzzing the reader): read as the file means them.
TEST(Vtk, MetadataEmptySectionsNarrowTypesAndAFinalFieldAreRead) {
  const std::string pts = "POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\n";
  // METADATA after a FIELD array, and between OFFSETS and CONNECTIVITY.
  std::string a = "# vtk DataFile Version 5.1\nt\nASCII\nDATASET POLYDATA\nFIELD FieldData 2\nTIME 1 1 double\n0.5\n"
                  "METADATA\nINFORMATION 0\n\nCYCLE 1 1 int\n3\n" +
                  pts +
                  "POLYGONS 2 3\nOFFSETS vtktypeint64\n0 3\nMETADATA\nINFORMATION 0\n\n"
                  "CONNECTIVITY vtktypeint64\n0 1 2\n";
  EXPECT_EQ(read(a)[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  // Empty sections, and a FIELD array as the file's last bytes (no newline).
  const std::string b = std::string(kHead) + "ASCII\nDATASET POLYDATA\n" + pts +
                        "VERTICES 0 0\nPOLYGONS 1 4\n3 0 1 2\nLINES 0 0\nFIELD f 1\na 1 1 int\n5";
  EXPECT_EQ(read(b)[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  // Binary 5.1 with 1-byte offsets and connectivity.
  std::string c = "# vtk DataFile Version 5.1\nt\nBINARY\nDATASET POLYDATA\nPOINTS 3 double\n";
  for (double x : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0}) c += be(x);
  c += "\nPOLYGONS 2 3\nOFFSETS vtktypeint8\n" + std::string("\x00\x03", 2) + "\nCONNECTIVITY vtktypeuint8\n" +
       std::string("\x00\x01\x02", 3) + "\n";
  EXPECT_EQ(read(c)[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
}

// String FIELD arrays (what vtkDataWriter writes for a vtkStringArray or
// utf8_string) are skipped: in ASCII a string a line, encoded (an empty
// line is an empty string), then an empty line; in binary each after a
// big-endian length whose first byte's top bits give its width. A length
// past the file's end is refused.
TEST(Vtk, StringFieldArraysAreSkipped) {
  const std::string pts = "POINTS 3 float\n0 0 0 1 0 0 0 1 0\n";
  const std::string a = std::string(kHead) + "ASCII\nDATASET POLYDATA\nFIELD FieldData 2\nnames 1 3 string\n" +
                        "warp%200\n\nPOINTS\n\nlabel 1 1 utf8_string\nx\n\n" + pts + "POLYGONS 1 4\n3 0 1 2\n";
  EXPECT_EQ(read(a)[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  // Binary: lengths of 1, 2, 4 and 8 bytes (3, 64, 16384 and 5 bytes of
  // string); a string's bytes may hold a newline or the next keyword.
  auto be16 = [](uint16_t v) { return std::string{static_cast<char>(v >> 8), static_cast<char>(v & 0xff)}; };
  std::string strings;
  strings += static_cast<char>(0xC0 | 3) + std::string("a\nb");
  strings += be16(static_cast<uint16_t>(0x8000 | 64)) + std::string(64, 'P');
  strings += be<uint32_t>(0x40000000u | 16384u) + std::string(16384, '\n');
  strings += be<uint64_t>(5) + std::string("POINT");
  std::string b = std::string(kHead) + "BINARY\nDATASET POLYDATA\nFIELD FieldData 1\nnames 2 2 string\n" + strings +
                  "\nPOINTS 3 double\n";
  for (double x : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0}) b += be(x);
  b += "\nPOLYGONS 1 4\n" + be<int32_t>(3) + be<int32_t>(0) + be<int32_t>(1) + be<int32_t>(2) + "\n";
  const std::vector<Tow> t = read(b);
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  EXPECT_EQ(t[0].vertices[1], Vec3(1, 0, 0));
  // Every cut of the binary file and seeded byte changes: refused with
  // rve::Error or read into valid indices (nothing else thrown, no crash).
  std::mt19937_64 rng(20261225);
  for (size_t n = 0; n < b.size(); n += 7) {
    std::string c = b.substr(0, n);
    if (!c.empty() && rng() % 2) c[rng() % c.size()] ^= static_cast<char>(1 + rng() % 255);
    try {
      for (const Tow& tow : read(c)) {
        for (const Tri& f : tow.triangles) {
          for (int32_t v : f) ASSERT_TRUE(v >= 0 && static_cast<size_t>(v) < tow.vertices.size());
        }
      }
    } catch (const Error&) {
    }
  }
  // A length past the end, and fewer lines than strings.
  const std::string cut = std::string(kHead) + "BINARY\nDATASET POLYDATA\nFIELD f 1\nn 1 1 string\n" +
                          be<uint32_t>(0x40000000u | 1000u) + "abc\n";
  EXPECT_NE(message(cut).find("a FIELD string of 1000 bytes runs past the file's end"), std::string::npos) << message(cut);
  const std::string few = std::string(kHead) + "ASCII\nDATASET POLYDATA\nFIELD f 1\nn 1 3 string\na\nb";
  EXPECT_NE(message(few).find("unexpected end of file inside a FIELD string array"), std::string::npos) << message(few);
}

// What is refused, with the file's position (the malformed corpus,
// tests/io/malformed_test.cpp, holds more).
TEST(Vtk, BadCellsAndCountsAreRefusedWithTheirPlace) {
  const std::string pts = std::string(kHead) + "ASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n";
  EXPECT_NE(message(pts + "POLYGONS 1 3\n2 0 1\n").find("a polygon of 2 points"), std::string::npos);
  EXPECT_NE(message(pts + "POLYGONS 1 5\n3 0 1 2\n").find("POLYGONS size count 5 is more than the 8 bytes left can hold"), std::string::npos);
  EXPECT_NE(message(pts + "POLYGONS 1 3\n3 0 1\n").find("a cell of 3 points does not fit in the size given"), std::string::npos);
  EXPECT_NE(message(pts + "POLYGONS 1 4\n3 0 1 2 7\n").find("unexpected data after the 4 values the section gives: '7'"), std::string::npos);
  EXPECT_NE(message(pts + "POLYGONS 1 4\n3 0 1 -1\n").find("point index -1 out of range"), std::string::npos);
  EXPECT_NE(message(pts + "CELLS 1 4\n3 0 1 2\n").find("unexpected keyword 'CELLS' in a POLYDATA"), std::string::npos);
  EXPECT_NE(message(pts + "POLYGONS 2 3\nOFFSETS vtktypeint64\n0 4\nCONNECTIVITY vtktypeint64\n0 1 2\n")
                .find("offsets must run from 0 to the connectivity's size 3"),
            std::string::npos);
  const std::string grid = std::string(kHead) + "ASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n";
  EXPECT_NE(message(grid + "CELLS 1 4\n3 0 1 2\nCELL_TYPES 2\n5 5\n").find("CELL_TYPES lists 2 cells, CELLS 1"),
            std::string::npos);
  EXPECT_NE(message(grid + "CELLS 1 4\n3 0 1 2\n").find("CELLS without CELL_TYPES"), std::string::npos);
  EXPECT_NE(message(grid + "CELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n22\n").find("a quadratic triangle cell (VTK type 22)"),
            std::string::npos);
  EXPECT_NE(message(grid + "CELLS 1 5\n4 0 1 2 0\nCELL_TYPES 1\n5\n").find("a triangle of 4 points"), std::string::npos);
  EXPECT_NE(message(std::string(kHead) + "ASCII\nDATASET POLYDATA\nPOINTS 1 string\n0 0 0\n").find("unsupported POINTS data type"),
            std::string::npos);
  EXPECT_NE(message(std::string(kHead) + "UTF8\nDATASET POLYDATA\n").find("expected ASCII or BINARY"), std::string::npos);
  // A cell type past int (4294967301 is 5 in 32 bits) and counts whose
  // product overflows: refused, not read as something else.
  EXPECT_NE(message(grid + "CELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n4294967301\n").find("cell type 4294967301 (VTK's are 0 to 255)"),
            std::string::npos);
  EXPECT_NE(message(pts + "FIELD f 1\na 18446744073709551615 18446744073709551615 int\n5\n")
                .find("count 18446744073709551615 is beyond what any file holds"),
            std::string::npos);
  EXPECT_NE(message(grid + "CELLS 1 4\n3 0 1 2\nCELL_TYPES 1\n5\nCELL_TYPES 1\n5\n").find("a second CELL_TYPES section"),
            std::string::npos);
}

}  // namespace
}  // namespace rve::io
