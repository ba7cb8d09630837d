// VTK XML (.vtp, .vtu): every encoding VTK and ParaView write gives the same
// mesh (tests/data/vtk_xml, written by make_fixtures.py there from the
// format's description, not by this reader's code), pieces become groups,
// and no truncation or corruption of those files crashes the reader or gets
// past it unnoticed. The writer's bit-exact round trip is in
// mesh_formats_test.cpp, the refused files in malformed_test.cpp.
#include "io/mesh_formats.h"

#include "core/error.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace rve::io {
namespace {

// The fixtures' cube: its points, and its six quads (outward).
const std::vector<Vec3> kPoints = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
const std::array<std::array<int32_t, 4>, 6> kQuads = {{{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                       {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};

// Each quad (a b c d) as the fan (a b c), (a c d): polygons, quads, pixels.
std::vector<Tri> fans(int32_t base = 0) {
  std::vector<Tri> t;
  for (const auto& q : kQuads) {
    t.push_back({base + q[0], base + q[1], base + q[2]});
    t.push_back({base + q[0], base + q[2], base + q[3]});
  }
  return t;
}

std::vector<Tow> read(const std::string& name, ReadOptions opt = {}) {
  return read_mesh_file(test::data_path("vtk_xml/" + name), opt);
}

std::string file_of(const std::string& name) { return test::read_bytes(test::data_path("vtk_xml/" + name)); }

class Encodings : public ::testing::TestWithParam<const char*> {};

TEST_P(Encodings, GiveTheCubeExactly) {
  const std::vector<Tow> t = read(GetParam());
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].vertices, kPoints);
  EXPECT_EQ(t[0].triangles, fans());
  EXPECT_TRUE(test::is_closed_oriented(t[0]));
}

INSTANTIATE_TEST_SUITE_P(Files, Encodings,
                         ::testing::Values("ascii.vtp", "binary_u32.vtp", "binary_u64_joined.vtp", "zlib_inline.vtp",
                                           "zlib_appended_raw.vtp", "lz4_appended_raw.vtp", "lzma_inline.vtu",
                                           "appended_base64.vtp", "big_endian.vtp", "grid_ascii.vtu",
                                           "grid_mixed.vtu", "pcube.pvtp", "pcube.pvtu"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n) c = (c == '.') ? '_' : c;
                           return n;
                         });

// A strip a b d c (each quad's) is the triangles (a b d), (d b c): every
// other one turned, so the surface stays oriented; the Verts and Lines
// cells are skipped.
TEST(VtkXml, StripsKeepTheOrientation) {
  const std::vector<Tow> t = read("strips.vtp");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].vertices, kPoints);
  std::vector<Tri> want;
  for (const auto& q : kQuads) {
    want.push_back({q[0], q[1], q[3]});
    want.push_back({q[3], q[1], q[2]});
  }
  EXPECT_EQ(t[0].triangles, want);
  EXPECT_TRUE(test::is_closed_oriented(t[0]));
}

// Pieces: their points one after the other; with split groups one tow each.
TEST(VtkXml, PiecesAreGroups) {
  const std::vector<Tow> one = read("two_pieces.vtp");
  ASSERT_EQ(one.size(), 1u);
  ASSERT_EQ(one[0].vertices.size(), 16u);
  std::vector<Tri> want = fans();
  for (const Tri& f : fans(8)) want.push_back(f);
  EXPECT_EQ(one[0].triangles, want);
  EXPECT_EQ(one[0].vertices[8 + 6], Vec3(4, 1, 1));  // the second cube, moved by (3, 0, 0)

  const std::vector<Tow> two = read("two_pieces.vtp", {.split_groups = true});
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].name, "two_pieces.piece0");
  EXPECT_EQ(two[1].name, "two_pieces.piece1");
  EXPECT_EQ(two[0].vertices, kPoints);
  EXPECT_EQ(two[0].triangles, fans());
  EXPECT_EQ(two[1].triangles, fans());
  for (size_t i = 0; i < kPoints.size(); ++i) EXPECT_EQ(two[1].vertices[i], kPoints[i] + Vec3(3, 0, 0));
}

std::string poly_file(const std::string& inside, const std::string& before = "", const std::string& after = "");
std::string refusal(const std::string& text, MeshFormat format = MeshFormat::kVtp);

// A surface a parallel writer split into pieces: each piece has its own
// copy of the seam points and the second a ghost copy of a face of the
// first. Read as one tow the seams join and the ghost is dropped: the closed
// cube, its points in the first piece's order. Split by pieces, two open
// halves.
TEST(VtkXml, PiecesJoinAtTheirSeamsAndGhostsAreDropped) {
  const std::vector<Tow> one = read("seam_pieces.vtp");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].vertices, kPoints);
  EXPECT_EQ(one[0].triangles, fans());
  EXPECT_TRUE(test::is_closed_oriented(one[0]));
  const std::vector<Tow> two = read("seam_pieces.vtp", {.split_groups = true});
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].triangles.size(), 6u);
  EXPECT_EQ(two[1].triangles.size(), 6u);  // (not 8: the ghost face is gone)
  EXPECT_FALSE(test::is_closed_oriented(two[0]));
  // Points repeated within one piece stay apart (as the file gives them),
  // with one piece or several; pieces with no point in common stay apart.
  const std::string dup =
      "<Piece NumberOfPoints=\"4\" NumberOfPolys=\"2\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" "
      "format=\"ascii\">0 0 0 1 0 0 0 1 0 0 0 0</DataArray></Points><Polys><DataArray type=\"Int32\" "
      "Name=\"connectivity\" format=\"ascii\">0 1 2 3 2 1</DataArray><DataArray type=\"Int32\" Name=\"offsets\" "
      "format=\"ascii\">3 6</DataArray></Polys></Piece>";
  EXPECT_EQ(read_mesh_bytes(poly_file(dup), MeshFormat::kVtp, "d")[0].vertices.size(), 4u);
  // (Two such pieces: the second's first (0,0,0) joins the first piece's,
  // its repeat stays apart, as in the piece.)
  EXPECT_EQ(read_mesh_bytes(poly_file(dup + dup), MeshFormat::kVtp, "d")[0].vertices.size(), 5u);
  // Messages about a later piece name it and its own indices.
  std::string nan = dup;
  nan.replace(nan.find("0 1 0 0 0 0<"), 5, "0 nan 0");
  const std::string why = refusal(poly_file(dup + nan));
  EXPECT_NE(why.find("vertex 2: piece 1: non-finite coordinate"), std::string::npos) << why;
  EXPECT_EQ(read("two_pieces.vtp")[0].vertices.size(), 16u);
}

// LZMA packs zeros ~6,700 times (xz's ceiling, under the reader's bound of
// 8192 a block): 16 MiB of them in a 2.5 kB block read back, the buffer
// grown as they decode (malformed/xml_lzma_ratio.vtp: the same block
// claiming more than 8192 times its bytes is refused).
TEST(VtkXml, LzmaBlocksNearTheirCeilingRead) {
  const std::vector<Tow> t = read("lzma_zeros.vtp");
  ASSERT_EQ(t.size(), 1u);
  ASSERT_EQ(t[0].vertices.size(), 699040u);
  EXPECT_TRUE(std::all_of(t[0].vertices.begin(), t[0].vertices.end(), [](const Vec3& p) { return p == Vec3(0, 0, 0); }));
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
}

// A parallel file (.pvtp, .pvtu) as ParaView writes one: its piece files
// (in a folder beside it) are read in its order, as the pieces of one file
// are: their seams join, the ghost copy of a face is dropped, an empty Piece
// with no Source is skipped. One tow, named by the parallel file, or one per
// piece with split groups; the piece files' compressors are their own.
TEST(VtkXml, ParallelFilesReadTheirPieceFilesAsOneSurface) {
  for (const char* name : {"pcube.pvtp", "pcube.pvtu"}) {
    const std::vector<Tow> one = read(name);
    ASSERT_EQ(one.size(), 1u) << name;
    EXPECT_EQ(one[0].name, "pcube");
    EXPECT_EQ(one[0].vertices, kPoints) << name;
    EXPECT_EQ(one[0].triangles, fans()) << name;
    const std::vector<Tow> two = read(name, {.split_groups = true});
    ASSERT_EQ(two.size(), 2u) << name;
    EXPECT_EQ(two[0].name, "pcube.piece0");
    EXPECT_EQ(two[1].name, "pcube.piece1");
    EXPECT_EQ(two[0].triangles.size(), 6u);
    EXPECT_EQ(two[1].triangles.size(), 6u);  // (not 8: the ghost face is gone)
  }
  const std::string dir = test::data_path("vtk_xml");
  EXPECT_EQ(parallel_piece_files(dir + "/pcube.pvtp"),
            (std::vector<std::string>{dir + "/pcube/pcube_0.vtp", dir + "/pcube/pcube_1.vtp"}));
  EXPECT_TRUE(parallel_piece_files(dir + "/ascii.vtp").empty());  // (no parallel data set)
  EXPECT_TRUE(parallel_piece_files(dir + "/not_there.pvtp", false).empty());  // (still to be made)
  EXPECT_TRUE(is_parallel_vtk("a/b.PVTU") && is_parallel_vtk("x.pvtp") && !is_parallel_vtk("x.vtp"));
}

// What a parallel file may not do, each refused naming the file, the line
// and the piece file.
TEST(VtkXml, ParallelFilesNamingBadPiecesAreRefused) {
  const std::string dir = test::data_path("vtk_xml");
  auto why = [](const std::string& path) -> std::string {
    try {
      read_mesh_file(path);
    } catch (const Error& e) {
      return e.what();
    }
    return "(accepted)";
  };
  for (const auto& [name, at, needle] :
       {std::tuple{"bad_piece_missing.pvtp", "bad_piece_missing.pvtp:6: ", "piece file 'pcube/none.vtp': no such file"},
        std::tuple{"bad_piece_twice.pvtp", "bad_piece_twice.pvtp:7: ",
                   "piece file 'pcube/../pcube/pcube_0.vtp' is named twice (lines 5 and 7,"},
        std::tuple{"bad_piece_type.pvtp", "pcube/pcube_0.vtu: tow 'bad_piece_type': ", "a piece of the parallel file"}}) {
    const std::string w = why(dir + "/" + name);
    EXPECT_NE(w.find(at), std::string::npos) << w;
    EXPECT_NE(w.find(needle), std::string::npos) << w;
  }
  EXPECT_NE(why(dir + "/bad_piece_type.pvtp").find("holds 'UnstructuredGrid', not PolyData"), std::string::npos);
  // Not from a file (its pieces lie beside it), or not named as a parallel file.
  const std::string bytes = file_of("pcube.pvtp");
  EXPECT_NE(refusal(bytes).find("a parallel VTK file (PPolyData) not read from a file"), std::string::npos);
  test::TempDir tmp("pvtp");
  std::string moved = bytes;
  for (size_t at = 0; (at = moved.find("Source=\"pcube/", at)) != std::string::npos; at += 8) {
    moved.insert(at + 8, dir + "/");
  }
  const std::string as_vtp = tmp.write("p.vtp", moved);
  EXPECT_NE(why(as_vtp).find("without the .pvtp extension"), std::string::npos) << why(as_vtp);
  EXPECT_EQ(read_mesh_file(tmp.write("p.pvtp", moved))[0].triangles, fans());  // (absolute piece paths)
  // A piece that is an index itself, a parallel file naming none, a serial
  // file naming a piece file.
  const std::string nested = tmp.write(
      "n.pvtp", "<VTKFile type=\"PPolyData\"><PPolyData><Piece Source=\"" + dir + "/pcube.pvtp\"/></PPolyData></VTKFile>");
  EXPECT_NE(why(nested).find("is itself an index of files"), std::string::npos) << why(nested);
  const std::string none = tmp.write("z.pvtp", "<VTKFile type=\"PPolyData\"><PPolyData><Piece/></PPolyData></VTKFile>");
  EXPECT_NE(why(none).find("names no piece file"), std::string::npos) << why(none);
  EXPECT_NE(refusal(poly_file("<Piece Source=\"a.vtp\" NumberOfPoints=\"0\"/>")).find("only a parallel file"),
            std::string::npos);
  // The same piece by a hard link; a piece file that is not .vtp or .vtu;
  // a .pvtp holding one file's dataset (it names no piece file).
  // (Both in the scratch folder: a hard link cannot cross file systems, and
  // tests/data may lie on another than the temp folder.)
  std::filesystem::copy_file(dir + "/pcube/pcube_0.vtp", tmp.file("first.vtp"));
  std::filesystem::create_hard_link(tmp.file("first.vtp"), tmp.file("link.vtp"));
  const std::string linked = tmp.write(
      "l.pvtp", "<VTKFile type=\"PPolyData\"><PPolyData><Piece Source=\"first.vtp\"/>\n"
                "<Piece Source=\"link.vtp\"/></PPolyData></VTKFile>");
  EXPECT_NE(why(linked).find("l.pvtp:2: tow 'l': piece file 'link.vtp' is named twice (lines 1 and 2"), std::string::npos)
      << why(linked);
  std::filesystem::copy_file(dir + "/pcube/pcube_0.vtp", tmp.file("piece.stl"));
  const std::string stl = tmp.write("s.pvtp", "<VTKFile type=\"PPolyData\"><PPolyData><Piece Source=\"piece.stl\"/>"
                                              "</PPolyData></VTKFile>");
  EXPECT_NE(why(stl).find("piece file 'piece.stl' is not a .vtp or .vtu file"), std::string::npos) << why(stl);
  const std::string serial = tmp.write("serial.pvtp", file_of("ascii.vtp"));
  EXPECT_NE(why(serial).find("a PolyData file with the .pvtp extension of a parallel file"), std::string::npos)
      << why(serial);
  const std::string grid = tmp.write("grid.pvtp", file_of("grid_ascii.vtu"));
  EXPECT_NE(why(grid).find("an UnstructuredGrid file with the .pvtp extension of a parallel file: it names no piece "
                           "file; rename it .vtu"),
            std::string::npos)
      << why(grid);
  // A folder given as a piece file is refused before anything reads it.
  std::filesystem::create_directories(tmp.file("d.vtp"));
  const std::string dir_piece = tmp.write("f.pvtp", "<VTKFile type=\"PPolyData\"><PPolyData><Piece Source=\"d.vtp\"/>"
                                                  "</PPolyData></VTKFile>");
  EXPECT_NE(why(dir_piece).find("not a regular file"), std::string::npos) << why(dir_piece);
}

// The content decides, not the extension: a .vtu read as such holds a grid,
// and the bytes of a .vtp given the .vtu format read the same.
TEST(VtkXml, TheContentDecidesTheDataset) {
  const std::string bytes = file_of("zlib_appended_raw.vtp");
  const std::vector<Tow> t = read_mesh_bytes(bytes, MeshFormat::kVtu, "x");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].triangles, fans());
}

// Every prefix of every fixture is either refused with rve::Error or read
// (a prefix that only loses the closing tags' text after raw appended data
// still holds everything); nothing else is thrown and nothing crashes. A
// prefix that is read gives the whole cube: a cut inside the data is never
// taken for a smaller mesh.
TEST(VtkXml, EveryTruncationIsRefusedOrComplete) {
  for (const char* name : {"ascii.vtp", "binary_u32.vtp", "zlib_inline.vtp", "zlib_appended_raw.vtp",
                           "lz4_appended_raw.vtp", "lzma_inline.vtu", "appended_base64.vtp", "big_endian.vtp",
                           "strips.vtp", "grid_mixed.vtu"}) {
    const std::string bytes = file_of(name);
    int64_t read_ok = 0;
    for (size_t n = 0; n < bytes.size(); ++n) {
      try {
        const std::vector<Tow> t = read_mesh_bytes(std::string_view(bytes).substr(0, n), MeshFormat::kVtp, "t");
        ++read_ok;
        ASSERT_EQ(t.size(), 1u) << name << " cut at " << n;
        EXPECT_EQ(t[0].vertices, kPoints) << name << " cut at " << n;
        EXPECT_EQ(t[0].triangles.size(), 12u) << name << " cut at " << n;
      } catch (const Error&) {
      }
    }
    // (Only cuts in the last lines can pass: after raw appended data.)
    EXPECT_LT(read_ok, 40) << name;
  }
}

// Random byte changes (a fixed seed): refused with rve::Error, or read into a
// mesh whose every index is in range and every coordinate finite.
TEST(VtkXml, CorruptedBytesAreRefusedOrValid) {
  std::mt19937_64 rng(20261225);
  int64_t refused = 0, read_ok = 0;
  for (const char* name : {"ascii.vtp", "binary_u32.vtp", "binary_u64_joined.vtp", "zlib_inline.vtp",
                           "zlib_appended_raw.vtp", "lz4_appended_raw.vtp", "lzma_inline.vtu",
                           "appended_base64.vtp", "big_endian.vtp", "strips.vtp", "two_pieces.vtp", "grid_ascii.vtu",
                           "grid_mixed.vtu", "pcube/pcube_1.vtp", "pcube/pcube_1.vtu"}) {
    const std::string bytes = file_of(name);
    for (int trial = 0; trial < 300; ++trial) {
      std::string b = bytes;
      const int changes = 1 + static_cast<int>(rng() % 4);
      for (int c = 0; c < changes; ++c) {
        const size_t at = rng() % b.size();
        switch (rng() % 3) {
          case 0: b[at] = static_cast<char>(rng()); break;
          case 1: b[at] = "0123456789<>/\"=_ \n-+.eAZaz"[rng() % 26]; break;
          default: b.erase(at, 1 + rng() % 8); break;
        }
        if (b.empty()) b = "x";
      }
      try {
        const std::vector<Tow> t = read_mesh_bytes(b, MeshFormat::kVtu, "c", {.split_groups = true});
        ++read_ok;
        for (const Tow& tow : t) {
          ASSERT_FALSE(tow.triangles.empty());
          for (const Tri& f : tow.triangles) {
            for (int32_t v : f) ASSERT_TRUE(v >= 0 && static_cast<size_t>(v) < tow.vertices.size()) << name;
          }
          for (const Vec3& p : tow.vertices) ASSERT_TRUE(p.allFinite()) << name;
        }
      } catch (const Error&) {
        ++refused;
      }
    }
  }
  // Both outcomes happen (a change in a number or a skipped block is harmless).
  EXPECT_GT(refused, 0);
  EXPECT_GT(read_ok, 0);
}

// Cases a review and a fuzzer found (2026-12-25), each inline.
std::string refusal(const std::string& text, MeshFormat format) {
  try {
    read_mesh_bytes(text, format, "x");
  } catch (const Error& e) {
    return e.what();
  }
  return "(accepted)";
}

const char* kTriangle =
    "<Piece NumberOfPoints=\"3\" NumberOfPolys=\"1\"><Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" "
    "format=\"ascii\">0 0 0 1 0 0 0.1 1 0</DataArray></Points><Polys><DataArray type=\"Int32\" Name=\"connectivity\" "
    "format=\"ascii\">0 1 2</DataArray><DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3</DataArray>"
    "</Polys></Piece>";

std::string poly_file(const std::string& inside, const std::string& before, const std::string& after) {
  return "<?xml version=\"1.0\"?>\n" + before + "<VTKFile type=\"PolyData\" version=\"1.0\">\n<PolyData>" + inside +
         "</PolyData>" + after + "</VTKFile>\n";
}

// The AppendedData tag is found by the XML parser: a comment naming it, or a
// '>' in one of its attributes, is no appended block.
TEST(VtkXml, AppendedDataIsFoundByTheParser) {
  const std::vector<Tow> t =
      read_mesh_bytes(poly_file(kTriangle, "<!-- written without <AppendedData> -->\n"), MeshFormat::kVtp, "c");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].triangles.size(), 1u);
  // The raw data after a tag with '>' in an attribute value: read from after the tag.
  const std::string bytes = file_of("zlib_appended_raw.vtp");
  std::string odd = bytes;
  const size_t at = odd.find("<AppendedData encoding=\"raw\"");
  ASSERT_NE(at, std::string::npos);
  odd.insert(at + 13, " note=\"a>b\"");
  const std::vector<Tow> u = read_mesh_bytes(odd, MeshFormat::kVtp, "o");
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u[0].triangles, fans());
}

// Float32 text reads as the float it names (the value the same array stored
// in binary gives); integer text within its declared type.
TEST(VtkXml, AsciiValuesTakeTheirDeclaredType) {
  const std::vector<Tow> t = read_mesh_bytes(poly_file(kTriangle), MeshFormat::kVtp, "f");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].vertices[2][0], static_cast<double>(0.1f));
  std::string big = poly_file(kTriangle);
  big.replace(big.find("0.1"), 3, "1e39");
  EXPECT_NE(refusal(big).find("Points: bad Float32 '1e39'"), std::string::npos) << refusal(big);
  std::string int8 = poly_file(kTriangle);
  int8.replace(int8.find("type=\"Int32\" Name=\"connectivity\""), 12, "type=\"Int8\"");
  int8.replace(int8.find(">0 1 2<"), 7, ">0 1 300<");
  EXPECT_NE(refusal(int8).find("bad Int8 '300'"), std::string::npos) << refusal(int8);
}

// Arrays count only inside the dataset's own Pieces; one dataset per file.
TEST(VtkXml, OnlyTheDatasetsPiecesCount) {
  // Points under another element's Piece do not fill the real piece.
  std::string stray = kTriangle;
  const std::string points = stray.substr(stray.find("<Points>"), stray.find("</Points>") + 9 - stray.find("<Points>"));
  stray.erase(stray.find("<Points>"), points.size());
  const std::string f = poly_file(stray, "", "<Extra><Piece>" + points + "</Piece></Extra>");
  EXPECT_NE(refusal(f).find("piece 0: no Points DataArray"), std::string::npos) << refusal(f);
  const std::string two = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\">\n<PolyData>" + std::string(kTriangle) +
                          "</PolyData>\n<PolyData>" + kTriangle + "</PolyData></VTKFile>";
  EXPECT_NE(refusal(two).find("a second PolyData element"), std::string::npos) << refusal(two);
}

// Counts that only attributes claim are no allocation and no overflow.
TEST(VtkXml, ClaimedCountsAreBounded) {
  const std::string lines = poly_file(
      "<Piece NumberOfPoints=\"0\" NumberOfVerts=\"9223372036854775807\" NumberOfLines=\"9223372036854775807\"/>");
  EXPECT_NE(refusal(lines).find("no triangles (9223372036854775807 vertex or line cells only)"), std::string::npos)
      << refusal(lines);
  // One zlib block of 10 bytes claiming 600 MB: refused before room is made.
  std::string head(32, '\0');
  const uint64_t words[4] = {1, 600000000, 600000000, 10};
  std::memcpy(head.data(), words, sizeof(words));
  std::string bytes = poly_file("<Piece NumberOfPoints=\"200000000\" NumberOfPolys=\"0\"><Points><DataArray "
                                "type=\"Int8\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/>"
                                "</Points></Piece>",
                                "", "<AppendedData encoding=\"raw\">_" + head + std::string(600000, 'x') + "</AppendedData>");
  bytes.replace(bytes.find("version=\"1.0\">"), 14,
                "version=\"1.0\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">");
  EXPECT_NE(refusal(bytes).find("compressed block 0 of 10 bytes cannot inflate to 600000000"), std::string::npos)
      << refusal(bytes);
}

// An empty cell (VTK type 0) is skipped as vertex and line cells are; an
// unknown type is named once.
TEST(VtkXml, EmptyCellsAreSkipped) {
  const std::string grid =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"3\" "
      "NumberOfCells=\"2\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 0 1 "
      "0</DataArray></Points><Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">0 1 2</DataArray>"
      "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">0 3</DataArray><DataArray type=\"UInt8\" "
      "Name=\"types\" format=\"ascii\">0 5</DataArray></Cells></Piece></UnstructuredGrid></VTKFile>";
  const std::vector<Tow> t = read_mesh_bytes(grid, MeshFormat::kVtu, "g");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].triangles, (std::vector<Tri>{{0, 1, 2}}));
  std::string odd = grid;
  odd.replace(odd.find(">0 5<"), 5, ">99 5<");
  const std::string why = refusal(odd, MeshFormat::kVtu);
  EXPECT_NE(why.find("cell 0: a cell of VTK type 99: rverepair reads surface meshes"), std::string::npos) << why;
}

}  // namespace
}  // namespace rve::io
