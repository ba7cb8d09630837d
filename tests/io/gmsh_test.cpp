// The Gmsh output (io/gmsh.h): what the files hold, read back by a small MSH
// 4.1 reader here, and, where Gmsh is installed (scripts/setup.sh installs
// it), that Gmsh meshes every tow's volume from them with tetrahedra and
// keeps the surface nodes.
#include "io/gmsh.h"

#include "core/error.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace rve::io {
namespace {

// The parts of an MSH 4.1 ASCII file the tests look at.
struct Msh {
  std::map<std::pair<int, int>, std::string> physical_names;  // (dim, tag) -> name
  std::map<int, int> surface_physical;                        // surface entity -> its number of physical tags
  std::map<int64_t, Vec3> nodes;                              // tag -> coordinates
  std::map<int64_t, int> node_entity;                         // tag -> (dim 2) entity
  // per (dim, entity): elements of each type, as node tag lists
  std::map<std::pair<int, int>, std::map<int, std::vector<std::vector<int64_t>>>> elements;
  std::map<int64_t, std::vector<int64_t>> element_nodes;  // (dim 2) element tag -> its node tags
  int64_t min_element = 0, max_element = 0;               // the $Elements header's
};

Msh read_msh(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  Msh m;
  std::string line;
  while (std::getline(in, line)) {
    if (line == "$MeshFormat") {
      std::getline(in, line);
      EXPECT_EQ(line.substr(0, 8), "4.1 0 8") << line;
    } else if (line == "$PhysicalNames") {
      int n = 0;
      in >> n;
      for (int i = 0; i < n; ++i) {
        int dim = 0, tag = 0;
        std::string name;
        in >> dim >> tag >> std::ws;
        std::getline(in, name);
        m.physical_names[{dim, tag}] = name.substr(1, name.size() - 2);  // unquoted
      }
    } else if (line == "$Entities") {
      int np = 0, nc = 0, ns = 0, nv = 0;
      in >> np >> nc >> ns >> nv;
      EXPECT_EQ(np + nc, 0);
      for (int i = 0; i < ns; ++i) {
        int tag = 0, nphys = 0, phys = 0, nbound = 0;
        double box[6];
        in >> tag;
        for (double& b : box) in >> b;
        in >> nphys;
        for (int k = 0; k < nphys; ++k) in >> phys;
        in >> nbound;
        EXPECT_EQ(nbound, 0);
        m.surface_physical[tag] = nphys;
      }
      std::string rest;
      for (int i = 0; i < nv; ++i) std::getline(in >> std::ws, rest);  // (volumes: not checked here)
    } else if (line == "$Nodes") {
      int64_t blocks = 0, total = 0, lo = 0, hi = 0;
      in >> blocks >> total >> lo >> hi;
      for (int64_t b = 0; b < blocks; ++b) {
        int dim = 0, ent = 0, param = 0;
        int64_t n = 0;
        in >> dim >> ent >> param >> n;
        std::vector<int64_t> tags(static_cast<size_t>(n));
        for (int64_t& t : tags) in >> t;
        for (int64_t t : tags) {
          Vec3 p;
          std::string x, y, z;
          in >> x >> y >> z;  // read as text: the exact doubles
          p = Vec3(std::strtod(x.c_str(), nullptr), std::strtod(y.c_str(), nullptr), std::strtod(z.c_str(), nullptr));
          EXPECT_EQ(m.nodes.count(t), 0u) << "node " << t << " twice";
          m.nodes[t] = p;
          if (dim == 2) m.node_entity[t] = ent;
        }
      }
    } else if (line == "$Elements") {
      int64_t blocks = 0, total = 0, lo = 0, hi = 0;
      in >> blocks >> total >> lo >> hi;
      m.min_element = lo, m.max_element = hi;
      for (int64_t b = 0; b < blocks; ++b) {
        int dim = 0, ent = 0, type = 0;
        int64_t n = 0;
        in >> dim >> ent >> type >> n;
        const int nn = type == 2 ? 3 : type == 4 ? 4 : type == 15 ? 1 : type == 1 ? 2 : -1;
        EXPECT_GT(nn, 0) << "element type " << type;
        auto& list = m.elements[{dim, ent}][type];
        for (int64_t e = 0; e < n; ++e) {
          int64_t id = 0;
          in >> id;
          std::vector<int64_t> v(static_cast<size_t>(nn));
          for (int64_t& x : v) in >> x;
          if (dim == 2) {
            EXPECT_EQ(m.element_nodes.count(id), 0u) << "element " << id << " twice";
            m.element_nodes[id] = v;
          }
          list.push_back(std::move(v));
        }
      }
    }
  }
  return m;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool gmsh_installed() { return std::system("command -v gmsh > /dev/null 2>&1") == 0; }

// Runs `gmsh -3 geo -o out`; true when it exits with 0 and reports no error.
bool gmsh_meshes(const std::string& geo, const std::string& out, const std::string& log) {
  const std::string cmd = "gmsh -3 '" + geo + "' -o '" + out + "' > '" + log + "' 2>&1";
  if (std::system(cmd.c_str()) != 0) return false;
  return read_text(log).find("Error") == std::string::npos;
}

// Tow 0: two cubes (two shells), one with an inward cube inside it (a
// cavity: a hole of its volume); tow 1: a box whose name needs quoting, with
// an unused vertex first.
std::vector<Tow> sample() {
  Tow a = test::make_cube(Vec3(0, 0, 0), 3.0, "warp 0");
  const Tow b = test::make_cube(Vec3(5, 0, 0), 1.0);
  Tow cavity = test::make_cube(Vec3(1, 1, 1), 1.0);
  for (Tri& t : cavity.triangles) std::swap(t[1], t[2]);
  for (const Tow* s : std::initializer_list<const Tow*>{&b, &cavity}) {
    const auto base = static_cast<int32_t>(a.vertices.size());
    for (const Vec3& p : s->vertices) a.vertices.push_back(p);
    for (const Tri& t : s->triangles) a.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  Tow c = test::make_box(Vec3(0, 4, 0.1), Vec3(2, 5, 0.3 + 1e-16), "weft \"1\"/x");
  c.vertices.insert(c.vertices.begin(), Vec3(99, 99, 99));
  for (Tri& t : c.triangles) t = {t[0] + 1, t[1] + 1, t[2] + 1};
  return {a, Tow{.name = "empty", .vertices = {}, .triangles = {}}, c};
}

TEST(Gmsh, WritesEveryShellAsASurfaceWithTheToWsNodeNumbering) {
  test::TempDir dir("gmsh_write");
  const std::vector<Tow> tows = sample();
  const std::string msh = dir.file("rve.msh");
  write_gmsh(msh, tows);
  ASSERT_EQ(gmsh_geo_path_for(msh), dir.file("rve.geo"));
  const Msh m = read_msh(msh);
  // Surfaces: tow 0's three shells, then tow 2's one, with no physical group
  // (the .geo's volumes have them).
  EXPECT_TRUE(m.physical_names.empty());
  ASSERT_EQ(m.surface_physical.size(), 4u);
  for (const auto& [ent, groups] : m.surface_physical) EXPECT_EQ(groups, 0) << ent;
  // Nodes: the used vertices, tagged 1, 2, ... in tow and vertex order,
  // coordinates bit for bit; tow 2's unused vertex 0 is left out.
  const auto n0 = static_cast<int64_t>(tows[0].vertices.size());
  ASSERT_EQ(m.nodes.size(), tows[0].vertices.size() + tows[2].vertices.size() - 1);
  EXPECT_EQ(m.nodes.begin()->first, 1);
  EXPECT_EQ(m.nodes.rbegin()->first, static_cast<int64_t>(m.nodes.size()));
  for (int64_t v = 0; v < n0; ++v) {
    ASSERT_EQ(m.nodes.count(v + 1), 1u);
    EXPECT_EQ(std::memcmp(m.nodes.at(v + 1).data(), tows[0].vertices[v].data(), sizeof(Vec3)), 0);
  }
  for (size_t v = 1; v < tows[2].vertices.size(); ++v) {
    const int64_t tag = n0 + static_cast<int64_t>(v);
    ASSERT_EQ(m.nodes.count(tag), 1u);
    EXPECT_EQ(std::memcmp(m.nodes.at(tag).data(), tows[2].vertices[v].data(), sizeof(Vec3)), 0);
    EXPECT_EQ(m.node_entity.at(tag), 4);
  }
  // Elements: every triangle once, in its shell, with the tow's corners.
  size_t triangles = 0;
  for (const auto& [key, types] : m.elements) {
    EXPECT_EQ(key.first, 2);
    for (const auto& [type, list] : types) {
      EXPECT_EQ(type, 2);
      triangles += list.size();
      for (const auto& e : list) {
        for (int64_t n : e) EXPECT_EQ(m.node_entity.at(n), key.second);
      }
    }
  }
  EXPECT_EQ(triangles, tows[0].triangles.size() + tows[2].triangles.size());
  const auto& first = m.elements.at({2, 1}).at(2)[0];
  EXPECT_EQ(first, (std::vector<int64_t>{tows[0].triangles[0][0] + 1, tows[0].triangles[0][1] + 1,
                                         tows[0].triangles[0][2] + 1}));
  // The .geo: a volume per outward shell, the cavity (surface 3) a hole of the big cube's.
  const std::string geo = read_text(dir.file("rve.geo"));
  EXPECT_NE(geo.find("Merge \"rve.msh\";"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Volume(1) = {1, 3};"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Volume(2) = {2};"), std::string::npos) << geo;
  EXPECT_EQ(geo.find("Volume(3)"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Physical Volume(\"tow0_warp_0\", 1) = {1, 2};"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Physical Volume(\"tow2_weft__1__x\", 3) = {4};"), std::string::npos) << geo;
}

// Element tags are the triangles' ranks in tow, then triangle order, also
// where a tow's shells interleave in its triangle list (each shell's block
// then holds tags that are not consecutive; until 0.4.14 they were numbered
// block by block, against the rule).
TEST(Gmsh, ElementTagsAreTheTrianglesRanksWhereShellsInterleave) {
  test::TempDir dir("gmsh_tags");
  std::vector<Tow> tows = sample();
  // Tow 0's triangles dealt out: every third from each end in turn, so its
  // three shells alternate.
  std::vector<Tri> dealt;
  const std::vector<Tri>& t0 = tows[0].triangles;
  for (size_t i = 0, j = t0.size(); i < j;) {
    dealt.push_back(t0[i++]);
    if (i < j) dealt.push_back(t0[--j]);
  }
  tows[0].triangles = dealt;
  write_gmsh(dir.file("t.msh"), tows);
  const Msh m = read_msh(dir.file("t.msh"));
  const auto n0 = static_cast<int64_t>(tows[0].vertices.size());
  const int64_t total = static_cast<int64_t>(tows[0].triangles.size() + tows[2].triangles.size());
  EXPECT_EQ(m.min_element, 1);
  EXPECT_EQ(m.max_element, total);
  ASSERT_EQ(static_cast<int64_t>(m.element_nodes.size()), total);
  int64_t rank = 0;
  for (size_t t : {size_t{0}, size_t{2}}) {
    for (const Tri& tr : tows[t].triangles) {
      ++rank;
      std::vector<int64_t> want;
      for (int32_t v : tr) want.push_back(t == 0 ? v + 1 : n0 + v);  // (tow 2: its vertex 0 is unused)
      EXPECT_EQ(m.element_nodes.at(rank), want) << "element " << rank;
    }
  }
  // The blocks are still one per shell: tow 0's first block is not consecutive.
  EXPECT_EQ(m.elements.at({2, 1}).at(2).size(), 12u);
}

// A cavity goes to the outward shell that holds it, found by an exact inside
// test: here a slanted rod of the same tow, outside the big cube, has a box
// that holds the cavity's and is smaller than the cube's (the box rule of
// 0.4.13 gave the cavity to the rod; Gmsh then failed the rod's volume).
TEST(Gmsh, ACavityGoesToTheShellThatHoldsItNotToASmallerBox) {
  test::TempDir dir("gmsh_belt");
  Tow t = test::make_cube(Vec3(0, 0, 0), 10.0, "belted");
  Tow cavity = test::make_cube(Vec3(1, 1, 1), 1.0);
  for (Tri& f : cavity.triangles) std::swap(f[1], f[2]);
  // A box in (p, q, z), p in [-6.5, 6.5], q in [-1, -0.5], z in [0.5, 2.5],
  // placed at x = (p + q) / 2, y = (q - p) / 2 (orientation kept: the map's
  // determinant is 1/2): x + y = q < 0, outside the cube, and its box
  // [-3.75, 3] x [-3.75, 3] x [0.5, 2.5] holds [1, 2]^3.
  Tow rod = test::make_box(Vec3(-6.5, -1, 0.5), Vec3(6.5, -0.5, 2.5));
  for (Vec3& p : rod.vertices) p = Vec3((p.x() + p.y()) / 2, (p.y() - p.x()) / 2, p.z());
  for (const Tow* s : std::initializer_list<const Tow*>{&cavity, &rod}) {
    const auto base = static_cast<int32_t>(t.vertices.size());
    for (const Vec3& p : s->vertices) t.vertices.push_back(p);
    for (const Tri& f : s->triangles) t.triangles.push_back({f[0] + base, f[1] + base, f[2] + base});
  }
  write_gmsh(dir.file("belt.msh"), {t});
  const std::string geo = read_text(dir.file("belt.geo"));
  EXPECT_NE(geo.find("Volume(1) = {1, 2};"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Volume(3) = {3};"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Physical Volume(\"tow0_belted\", 1) = {1, 3};"), std::string::npos) << geo;
  if (gmsh_installed()) {
    EXPECT_TRUE(gmsh_meshes(dir.file("belt.geo"), dir.file("vol.msh"), dir.file("log.txt")))
        << read_text(dir.file("log.txt"));
  }
}

// A tow given a reason in no_volume (an unusable input tow) keeps its
// surface in the .msh but gets no volume and no group; the .geo says why.
TEST(Gmsh, ATowWithoutVolumeKeepsItsSurfaceAndTheGeoSaysWhy) {
  test::TempDir dir("gmsh_novol");
  const std::vector<Tow> tows = sample();
  // Ties: tow 0's vertices 6 and 4 (nodes 7 and 5) are tied through tow 2's
  // vertex 3, which is in no volume: 7 stays tied to 5, and the node of tow 2
  // is left out; vertices 9 and 10 of tow 0 (nodes 10 and 11) as usual.
  write_gmsh(dir.file("n.msh"), tows, {{0, 6, 2, 3}, {2, 3, 0, 4}, {0, 9, 0, 10}}, {},
             {"", "", "not usable (2 boundary\nedges)"});
  const std::string ties = read_text(dir.file("n_ties.inp"));
  EXPECT_NE(ties.find("** 1 tied nodes left out: their tow has no volume"), std::string::npos) << ties;
  EXPECT_NE(ties.find("11, 1, 1., 10, 1, -1."), std::string::npos) << ties;
  EXPECT_NE(ties.find("7, 1, 1., 5, 1, -1."), std::string::npos) << ties;
  const auto n0 = static_cast<int64_t>(tows[0].vertices.size());
  EXPECT_EQ(ties.find("\n" + std::to_string(n0 + 3) + ", "), std::string::npos) << ties;  // tow 2's node
  EXPECT_EQ(ties.find(", " + std::to_string(n0 + 3) + ", "), std::string::npos) << ties;
  const std::string geo = read_text(dir.file("n.geo"));
  EXPECT_NE(geo.find("// tow 2 (tow2_weft__1__x): no volume, not usable (2 boundary edges)\n"), std::string::npos)
      << geo;
  EXPECT_EQ(geo.find("Volume(4)"), std::string::npos) << geo;
  EXPECT_EQ(geo.find("tow2_weft__1__x\", 3)"), std::string::npos) << geo;
  EXPECT_NE(geo.find("Physical Volume(\"tow0_warp_0\", 1) = {1, 2};"), std::string::npos) << geo;
  EXPECT_EQ(read_msh(dir.file("n.msh")).surface_physical.size(), 4u);
}

TEST(Gmsh, RefusesWhatItCannotWrite) {
  test::TempDir dir("gmsh_bad");
  const std::vector<Tow> tows = sample();
  EXPECT_THROW(write_gmsh(dir.file("rve.vtk"), tows), Error);
  EXPECT_THROW(write_gmsh(dir.file("a\"b.msh"), tows), Error);  // the .geo could not merge it
  EXPECT_EQ(gmsh_path_problem(dir.file("r.MSH")), "");
  EXPECT_NE(gmsh_path_problem("r.msh.gz"), "");
  EXPECT_THROW(write_gmsh(dir.file("none.msh"), {Tow{.name = "e", .vertices = {}, .triangles = {}}}), Error);
  std::vector<Tow> bad = tows;
  bad[2].triangles[3][1] = 1000;
  try {
    write_gmsh(dir.file("bad.msh"), bad);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().tow, bad[2].name);
    EXPECT_EQ(e.where().element, 3);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.msh")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.geo")));
  // An input is never overwritten.
  const std::string input = dir.write("in.msh", "x");
  EXPECT_THROW(write_gmsh(input, tows, {}, {input}), Error);
  EXPECT_THROW(write_gmsh(dir.file("t.msh"), tows, {{0, 1, 2, 99}}), Error);  // a tie out of range
  EXPECT_THROW(write_gmsh(dir.file("t.msh"), tows, {{5, 1, 2, 1}}), Error);
  EXPECT_EQ(read_text(input), "x");
}

// The ties file: coincident nodes grouped through the pairs, each group tied
// to its smallest node, three equations per other node; a pair naming an
// unused vertex is left out and counted.
TEST(Gmsh, TiesTieEachGroupOfNodesToItsSmallest) {
  test::TempDir dir("gmsh_ties");
  const std::vector<Tow> tows = sample();
  const int64_t n0 = static_cast<int64_t>(tows[0].vertices.size());
  // Tags: vertex v of tow 0 is v + 1; vertex v >= 1 of tow 2 is n0 + v.
  write_gmsh(dir.file("r.msh"), tows, {{0, 6, 2, 3}, {2, 3, 0, 4}, {2, 0, 0, 1}, {0, 9, 0, 10}});
  ASSERT_EQ(gmsh_ties_path_for(dir.file("r.msh")), dir.file("r_ties.inp"));
  const std::string t = read_text(dir.file("r_ties.inp"));
  EXPECT_NE(t.find("** 1 vertex pairs left out: a vertex no triangle uses."), std::string::npos) << t;
  // Group {5, 7, n0 + 3} -> 5; group {10, 11} -> 10.
  std::string want = "*EQUATION\n";
  for (const int64_t n : {int64_t{7}, int64_t{11}, n0 + 3}) {
    const int64_t r = n == 11 ? 10 : 5;
    for (int d = 1; d <= 3; ++d) {
      want += "2\n" + std::to_string(n) + ", " + std::to_string(d) + ", 1., " + std::to_string(r) + ", " +
              std::to_string(d) + ", -1.\n";
    }
  }
  EXPECT_NE(t.find(want), std::string::npos) << t;
  EXPECT_EQ(t.size(), t.find(want) + want.size()) << t;  // nothing else after the header
  // No ties: no *EQUATION keyword (an empty one is an error in a deck).
  write_gmsh(dir.file("n.msh"), tows);
  EXPECT_EQ(read_text(dir.file("n_ties.inp")).find("*EQUATION"), std::string::npos);
}

// Gmsh itself: `gmsh -3` on the .geo gives every volume tetrahedra (the
// cavity stays empty) and keeps the surface nodes with their tags, and their
// coordinates up to an ulp (Gmsh 4.8 writes 16 digits).
TEST(Gmsh, GmshMeshesEveryVolumeAndKeepsTheSurfaceNodes) {
  if (!gmsh_installed()) GTEST_SKIP() << "gmsh is not installed (scripts/setup.sh installs it)";
  test::TempDir dir("gmsh_run");
  const std::vector<Tow> tows = sample();
  write_gmsh(dir.file("rve.msh"), tows);
  ASSERT_TRUE(gmsh_meshes(dir.file("rve.geo"), dir.file("vol.msh"), dir.file("log.txt"))) << read_text(dir.file("log.txt"));
  const Msh in = read_msh(dir.file("rve.msh")), out = read_msh(dir.file("vol.msh"));
  for (int v : {1, 2, 4}) {
    ASSERT_TRUE(out.elements.count({3, v})) << "volume " << v;
    EXPECT_GT(out.elements.at({3, v}).at(4).size(), 0u) << "volume " << v;
  }
  EXPECT_FALSE(out.elements.count({3, 3}));
  for (const auto& [tag, p] : in.nodes) {
    ASSERT_TRUE(out.nodes.count(tag)) << tag;
    EXPECT_LE((out.nodes.at(tag) - p).cwiseAbs().maxCoeff(), 4e-16 * std::max(1.0, p.cwiseAbs().maxCoeff())) << tag;
  }
  // No tetrahedron reaches into the cavity (the cube [1, 2]^3).
  for (const auto& e : out.elements.at({3, 1}).at(4)) {
    Vec3 c = Vec3::Zero();
    for (int64_t n : e) c += out.nodes.at(n) / 4.0;
    EXPECT_FALSE(c.x() > 1 && c.x() < 2 && c.y() > 1 && c.y() < 2 && c.z() > 1 && c.z() < 2) << c.transpose();
  }
}

}  // namespace
}  // namespace rve::io
