// The TexGen data read as the README describes it, and the split of one file
// into tows by shells and groups.
#include "io/mesh_formats.h"

#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace rve::io {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> stl_files(const std::string& folder) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(test::data_path(folder))) {
    if (e.path().extension() == ".stl") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

struct TexGenSet {
  const char* folder;
  size_t files;
  size_t triangles;  // tests/data/texgen/README.md
};

class TexGen : public ::testing::TestWithParam<TexGenSet> {};

// Each file welds to closed, oriented shells of sphere topology (Euler
// characteristic 2 per shell: V - F/2 = 2 * shells for a closed triangle mesh),
// and the triangle totals match the README.
TEST_P(TexGen, TriangleCountsAndClosedShells) {
  const TexGenSet s = GetParam();
  const std::vector<std::string> files = stl_files(s.folder);
  ASSERT_EQ(files.size(), s.files);
  size_t total = 0;
  for (const std::string& f : files) {
    const std::vector<Tow> tows = read_mesh_file(f);
    ASSERT_EQ(tows.size(), 1u);
    const Tow& t = tows[0];
    EXPECT_EQ(t.name, fs::path(f).stem().string());
    EXPECT_EQ(84 + 50 * t.triangles.size(), fs::file_size(f));
    EXPECT_TRUE(test::is_closed_oriented(t)) << f;
    const int32_t shells = compute_shells(t).count;
    EXPECT_EQ(static_cast<int64_t>(t.vertices.size()) -
                  static_cast<int64_t>(t.triangles.size()) / 2,
              2 * shells)
        << f;
    total += t.triangles.size();
  }
  EXPECT_EQ(total, s.triangles);
}

INSTANTIATE_TEST_SUITE_P(
    Sets, TexGen,
    ::testing::Values(TexGenSet{"texgen/plain_weave_2x2", 4, 11952},
                      TexGenSet{"texgen/plain_weave_2x2/clipped", 4, 13806},
                      TexGenSet{"texgen/twill_2_2_4x4", 8, 27808},
                      TexGenSet{"texgen/twill_2_2_4x4/clipped", 8, 28576},
                      TexGenSet{"texgen/plain_weave_2x2_texgen_refined", 4, 11936},
                      TexGenSet{"texgen/plain_weave_2x2_texgen_refined/clipped", 4, 12400}),
    [](const auto& info) {
      std::string n = info.param.folder;
      std::replace(n.begin(), n.end(), '/', '_');
      return n;
    });

// Clipped plain-weave tows fall apart into two pieces each.
TEST(SplitShells, ClippedPlainWeave) {
  for (const std::string& f : stl_files("texgen/plain_weave_2x2/clipped")) {
    SCOPED_TRACE(f);
    const Tow whole = read_mesh_file(f)[0];
    const Shells shells = compute_shells(whole);
    ASSERT_EQ(shells.count, 2);
    const std::vector<Tow> parts = read_mesh_file(f, {.split_shells = true});
    ASSERT_EQ(parts.size(), 2u);
    const std::string stem = fs::path(f).stem().string();
    size_t f_total = 0, v_total = 0;
    for (int32_t k = 0; k < 2; ++k) {
      const Tow& p = parts[k];
      EXPECT_EQ(p.name, stem + "." + std::to_string(k));
      EXPECT_EQ(compute_shells(p).count, 1);
      EXPECT_TRUE(test::is_closed_oriented(p));
      EXPECT_EQ(static_cast<int64_t>(p.vertices.size()) - static_cast<int64_t>(p.triangles.size()) / 2, 2);
      // Part k holds the triangles of shell k, in file order, at the same places.
      size_t j = 0;
      for (size_t t = 0; t < whole.triangles.size(); ++t) {
        if (shells.shell[t] != k) continue;
        ASSERT_LT(j, p.triangles.size());
        for (int c = 0; c < 3; ++c) {
          ASSERT_EQ(p.vertices[p.triangles[j][c]], whole.vertices[whole.triangles[t][c]]);
        }
        ++j;
      }
      EXPECT_EQ(j, p.triangles.size());
      f_total += p.triangles.size();
      v_total += p.vertices.size();
    }
    EXPECT_EQ(f_total, whole.triangles.size());
    EXPECT_EQ(v_total, whole.vertices.size());  // shells share no vertex
  }
}

TEST(SplitShells, SingleShellStillGetsASuffix) {
  const std::vector<Tow> t = read_mesh_file(test::data_path("texgen/twill_2_2_4x4/yarn_2.stl"),
                                            {.split_shells = true});
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].name, "yarn_2.0");
  EXPECT_EQ(t[0].triangles.size(), 3476u);
}

// Two groups of two disjoint cubes each: groups first, then shells. Vertices
// a part does not use are dropped, the rest keep the file's order.
TEST(SplitGroupsAndShells, ObjGroupsOfCubes) {
  std::string obj = "v 9 9 9\n";  // used by no face
  int base = 1;
  auto cube = [&](const Vec3& lo) {
    const Tow c = test::make_cube(lo, 1);
    std::string s;
    for (const Vec3& p : c.vertices) {
      s += "v " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "\n";
    }
    for (const Tri& t : c.triangles) {
      s += "f " + std::to_string(t[0] + base + 1) + " " + std::to_string(t[1] + base + 1) + " " +
           std::to_string(t[2] + base + 1) + "\n";
    }
    base += 8;
    return s;
  };
  // One statement per cube: the operands of + are evaluated in no fixed order.
  obj += "o warp\n";
  obj += cube(Vec3(0, 0, 0));
  obj += cube(Vec3(3, 0, 0));
  obj += "g weft\n";
  obj += cube(Vec3(0, 3, 0));
  obj += cube(Vec3(3, 3, 0));
  const std::vector<Tow> all = read_mesh_bytes(obj, MeshFormat::kObj, "rve");
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].vertices.size(), 33u);  // the unused one too
  EXPECT_EQ(all[0].triangles.size(), 48u);

  const std::vector<Tow> groups = read_mesh_bytes(obj, MeshFormat::kObj, "rve", {.split_groups = true});
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[0].name, "warp");
  EXPECT_EQ(groups[1].name, "weft");
  EXPECT_EQ(groups[1].vertices.size(), 16u);
  EXPECT_EQ(groups[1].vertices[0], Vec3(0, 3, 0));

  const std::vector<Tow> parts =
      read_mesh_bytes(obj, MeshFormat::kObj, "rve", {.split_shells = true, .split_groups = true});
  ASSERT_EQ(parts.size(), 4u);
  const char* names[] = {"warp.0", "warp.1", "weft.0", "weft.1"};
  const Vec3 lows[] = {Vec3(0, 0, 0), Vec3(3, 0, 0), Vec3(0, 3, 0), Vec3(3, 3, 0)};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(parts[i].name, names[i]);
    EXPECT_TRUE(test::same_bits(test::make_cube(lows[i], 1), parts[i])) << names[i];
  }
}

TEST(SplitGroups, FileWithoutGroupsIsOneTow) {
  const Tow cube = test::make_cube(Vec3(0, 0, 0), 1);
  for (MeshFormat f : {MeshFormat::kPly, MeshFormat::kOff, MeshFormat::kObj, MeshFormat::kStl, MeshFormat::kVtk,
                       MeshFormat::kVtp, MeshFormat::kVtu}) {
    const std::vector<Tow> t = read_mesh_bytes(encode_mesh(cube, f), f, "c", {.split_groups = true});
    ASSERT_EQ(t.size(), 1u) << format_name(f);
    EXPECT_EQ(t[0].triangles.size(), 12u);
  }
}

}  // namespace
}  // namespace rve::io
