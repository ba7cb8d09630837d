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
#include <random>
#include <string>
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
                                           "zlib_appended_raw.vtp", "appended_base64.vtp", "big_endian.vtp",
                                           "grid_ascii.vtu", "grid_mixed.vtu"),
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
                           "appended_base64.vtp", "big_endian.vtp", "strips.vtp", "grid_mixed.vtu"}) {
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
                           "zlib_appended_raw.vtp", "appended_base64.vtp", "big_endian.vtp", "strips.vtp",
                           "two_pieces.vtp", "grid_ascii.vtu", "grid_mixed.vtu"}) {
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

}  // namespace
}  // namespace rve::io
