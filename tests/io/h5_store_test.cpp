#include "io/h5_store.h"

#include "core/error.h"
#include "io/h5_handle.h"
#include "io/xdmf.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace rve::io {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("rve_h5_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" +
            info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string operator/(const std::string& name) const { return (dir_ / name).string(); }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  fs::path dir_;
};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every field of two Rves, doubles compared bit for bit.
void expect_identical(const Rve& a, const Rve& b) {
  ASSERT_EQ(a.tows.size(), b.tows.size());
  for (size_t i = 0; i < a.tows.size(); ++i) {
    const Tow& s = a.tows[i];
    const Tow& t = b.tows[i];
    EXPECT_EQ(s.name, t.name) << "tow " << i;
    ASSERT_EQ(s.vertices.size(), t.vertices.size()) << "tow " << i;
    ASSERT_EQ(s.triangles.size(), t.triangles.size()) << "tow " << i;
    EXPECT_EQ(0, std::memcmp(s.vertices.data(), t.vertices.data(),
                             s.vertices.size() * sizeof(Vec3)))
        << "tow " << i;
    EXPECT_EQ(s.triangles, t.triangles) << "tow " << i;
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(same_bits(a.domain.min[k], b.domain.min[k])) << k;
    EXPECT_TRUE(same_bits(a.domain.max[k], b.domain.max[k])) << k;
  }
  EXPECT_EQ(a.periodic, b.periodic);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.provenance.tool_version, b.provenance.tool_version);
  EXPECT_EQ(a.provenance.parameters, b.provenance.parameters);
  ASSERT_EQ(a.provenance.inputs.size(), b.provenance.inputs.size());
  for (size_t i = 0; i < a.provenance.inputs.size(); ++i) {
    EXPECT_EQ(a.provenance.inputs[i].path, b.provenance.inputs[i].path);
    EXPECT_EQ(a.provenance.inputs[i].sha256, b.provenance.inputs[i].sha256);
    EXPECT_EQ(a.provenance.inputs[i].bytes, b.provenance.inputs[i].bytes);
  }
}

// Tows with awkward names and values whose bits a lossy path would change.
Rve sample_rve() {
  Rve r;
  r.tows.push_back(test::make_sphere(Vec3(0.1, 0.2, 0.3), 0.7, 9, 13, "warp yarn 0"));
  Tow cube = test::make_cube(Vec3(-0.0, 1e-310, 1.0 / 3.0), 1e308, "weft  <1> & \"2\"");
  cube.vertices[5].x() = std::nextafter(1.0, 2.0);
  r.tows.push_back(cube);
  r.tows.push_back(Tow{.name = "empty tow", .vertices = {}, .triangles = {}});
  r.tows.push_back(test::make_box(Vec3(2, 2, 2), Vec3(3, 2.5, 4), ""));
  r.domain.min = Vec3(-0.0, 0, -1.5);
  r.domain.max = Vec3(4, 4.000000000000001, 0.1);
  r.periodic = {true, false, true};
  r.units = "um";
  r.provenance.inputs = {{"data/yarn 0.stl", std::string(64, 'a'), 684},
                         {"/abs/yarn_1.stl", "0123456789abcdef", 0}};
  r.provenance.tool_version = "0.1.0-test";
  r.provenance.parameters = {{"zeta", "1"}, {"alpha", "two words"}, {"empty", ""}};
  return r;
}

H5WriteOptions no_xdmf() { return {.gzip_level = 0, .chunk_rows = 65536, .write_xdmf = false}; }

TEST(H5Store, TowGroupNamesSortInTowOrder) {
  EXPECT_EQ(tow_group_name(0, 0), "000000");
  EXPECT_EQ(tow_group_name(12, 200), "000012");
  EXPECT_EQ(tow_group_name(999999, 1000000), "999999");
  EXPECT_EQ(tow_group_name(5, 1000001), "0000005");
  EXPECT_EQ(tow_group_name(1000000, 1000001), "1000000");
  EXPECT_EQ(tow_group_path(3, 4), "/tows/000003");
  EXPECT_EQ(xdmf_path_for("out/a.h5"), "out/a.xmf");
  EXPECT_EQ(xdmf_path_for("b"), "b.xmf");
}

TEST(H5Store, RoundTripIsBitwise) {
  TempDir dir;
  const Rve r = sample_rve();
  write_rve_hdf5(dir / "r.h5", r, no_xdmf());
  expect_identical(r, read_rve_hdf5(dir / "r.h5"));
}

TEST(H5Store, RoundTripEmptyProvenanceNoTowsAndUnknownDomain) {
  TempDir dir;
  Rve r;  // empty domain box (+inf/-inf), no inputs, no parameters, no tows
  r.provenance.tool_version = "";
  write_rve_hdf5(dir / "r.h5", r, no_xdmf());
  const Rve back = read_rve_hdf5(dir / "r.h5");
  expect_identical(r, back);
  EXPECT_TRUE(back.domain.empty());
}

TEST(H5Store, RoundTripManyTowsGzipAndSmallChunks) {
  TempDir dir;
  Rve r;
  for (int i = 0; i < 1003; ++i) {
    r.tows.push_back(test::make_cube(Vec3(i, 0.5 * i, -i), 0.25 + i, "tow " + std::to_string(i)));
  }
  r.tows.push_back(test::make_sphere(Vec3::Zero(), 1.0, 40, 40, "big sphere"));
  const H5WriteOptions gz{.gzip_level = 1, .chunk_rows = 7, .write_xdmf = false};
  write_rve_hdf5(dir / "gz.h5", r, gz);
  write_rve_hdf5(dir / "raw.h5", r, no_xdmf());
  expect_identical(r, read_rve_hdf5(dir / "gz.h5"));
  expect_identical(r, read_rve_hdf5(dir / "raw.h5"));
  // Deflate shrinks a tow large enough to outweigh its chunk index (the
  // uncompressed datasets are contiguous or compact, with no index).
  Rve big;
  big.tows.push_back(test::make_sphere(Vec3::Zero(), 1.0, 200, 200, "sphere"));
  write_rve_hdf5(dir / "big_gz.h5", big, {.gzip_level = 1, .write_xdmf = false});
  write_rve_hdf5(dir / "big_raw.h5", big, no_xdmf());
  expect_identical(big, read_rve_hdf5(dir / "big_gz.h5"));
  EXPECT_LT(fs::file_size(dir / "big_gz.h5"), fs::file_size(dir / "big_raw.h5"));

  // Listing order (what h5ls shows) is tow order.
  const H5File f = H5File::open(dir / "raw.h5");
  const std::vector<std::string> names = f.list_group("/tows");
  ASSERT_EQ(names.size(), r.tows.size());
  for (size_t i = 0; i < names.size(); ++i) EXPECT_EQ(names[i], tow_group_name(i, names.size()));
  EXPECT_EQ(f.read_attribute<int64_t>("/tows", "num_tows"), std::vector<int64_t>{1004});
}

// The raw data of uncompressed datasets is read beside HDF5 (H5File::raw_extents,
// io/raw_read.h): every layout reads back bit for bit, and only the layouts
// whose place HDF5 reports take that path.
TEST(H5Store, EveryLayoutReadsBackAndOnlyRawLayoutsHaveExtents) {
  TempDir dir;
  Rve r;
  r.tows.push_back(test::make_sphere(Vec3::Zero(), 1.0, 60, 60, "sphere"));  // ~57 KiB of triangles
  r.tows.push_back(test::make_cube(Vec3(3, 0, 0), 0.5, "cube"));             // compact
  struct Case {
    const char* name;
    H5WriteOptions o;
    uint64_t sphere_extents;  // of the sphere's triangles; 0: read by HDF5
  };
  const uint64_t nf = r.tows[0].triangles.size();
  const Case cases[] = {
      {"contiguous", {.write_xdmf = false}, 1},
      {"chunked", {.chunk_rows = 1000, .chunk_uncompressed = true, .write_xdmf = false}, (nf + 999) / 1000},
      {"chunked_one", {.chunk_rows = 1 << 20, .chunk_uncompressed = true, .write_xdmf = false}, 1},
      {"deflated", {.gzip_level = 1, .chunk_rows = 1000, .write_xdmf = false}, 0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = dir / (std::string(c.name) + ".h5");
    write_rve_hdf5(path, r, c.o);
    expect_identical(r, read_rve_hdf5(path));
    const H5File f = H5File::open(path);
    const auto ex = f.raw_extents<int32_t>("/tows/000000/triangles", 3 * nf);
    EXPECT_EQ(ex.size(), c.sphere_extents);
    uint64_t next = 0;
    for (const auto& e : ex) {
      EXPECT_EQ(e.first, next);
      next += e.count;
    }
    if (!ex.empty()) EXPECT_EQ(next, 3 * nf);
    // A type that needs conversion, and a wrong count, go through HDF5.
    EXPECT_TRUE((f.raw_extents<int64_t>("/tows/000000/triangles", 3 * nf).empty()));
    EXPECT_TRUE((f.raw_extents<int32_t>("/tows/000000/triangles", 3 * nf - 1).empty()));
    if (!c.o.chunk_uncompressed && c.o.gzip_level == 0) {  // the cube's 144 bytes are compact
      EXPECT_TRUE((f.raw_extents<int32_t>("/tows/000001/triangles", 3 * r.tows[1].triangles.size()).empty()));
    }
  }
}

// A file cut short is reported with its name, not read as zeros.
TEST(H5Store, TruncatedRawDataIsAnError) {
  TempDir dir;
  Rve r;
  r.tows.push_back(test::make_sphere(Vec3::Zero(), 1.0, 60, 60, "sphere"));
  const std::string path = dir / "r.h5";
  write_rve_hdf5(path, r, {.write_xdmf = false});
  const H5File f = H5File::open(path);
  const auto ex = f.raw_extents<double>("/tows/000000/vertices", 3 * r.tows[0].vertices.size());
  ASSERT_EQ(ex.size(), 1u);
  const std::string cut = dir / "cut.h5";
  fs::copy_file(path, cut);
  fs::resize_file(cut, ex[0].file_offset + 8);  // inside the vertices
  try {
    read_rve_hdf5(cut);
    ADD_FAILURE() << "a truncated file was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cut.h5"), std::string::npos) << e.what();
  }
}

TEST(H5Store, SameInputGivesIdenticalBytes) {
  TempDir dir;
  const Rve r = sample_rve();
  for (int gzip : {0, 1}) {
    const H5WriteOptions o{.gzip_level = gzip, .chunk_rows = 5, .write_xdmf = true};
    write_rve_hdf5(dir / "a.h5", r, o);
    // Time stamps have one-second resolution: cross a second boundary.
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    write_rve_hdf5(dir / "b.h5", r, o);
    const std::string a = read_bytes(dir / "a.h5");
    ASSERT_GT(a.size(), 1000u);
    EXPECT_TRUE(a == read_bytes(dir / "b.h5")) << "gzip " << gzip;
    // Over an existing file, too.
    write_rve_hdf5(dir / "a.h5", r, o);
    EXPECT_TRUE(a == read_bytes(dir / "a.h5")) << "gzip " << gzip;
    // The XDMF differs only in the referenced file name.
    std::string xa = read_bytes(dir / "a.xmf");
    std::string xb = read_bytes(dir / "b.xmf");
    for (size_t p; (p = xa.find("a.h5:")) != std::string::npos;) xa.replace(p, 5, "b.h5:");
    EXPECT_EQ(xa, xb);
  }
}

TEST(H5Store, FailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  TempDir dir;
  const std::string path = dir / "r.h5";
  const Rve r = sample_rve();
  write_rve_hdf5(path, r);
  const std::string old_h5 = read_bytes(path);
  const std::string old_xmf = read_bytes(dir / "r.xmf");

  Rve other = r;
  other.tows.pop_back();
  const H5Extension failing = [](H5File& f) -> std::vector<XdmfGrid> {
    f.create_group("/curves");
    throw Error("extension failed", {.file = f.path()});
  };
  EXPECT_THROW(write_rve_hdf5(path, other, {}, {}, failing), Error);
  EXPECT_EQ(read_bytes(path), old_h5);
  EXPECT_EQ(read_bytes(dir / "r.xmf"), old_xmf);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"r.h5", "r.xmf"}));

  // No old file: nothing at all remains.
  EXPECT_THROW(write_rve_hdf5(dir / "new.h5", other, {}, {}, failing), Error);
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"r.h5", "r.xmf"}));
}

TEST(H5Store, InvalidRveIsRefusedBeforeAnythingIsWritten) {
  TempDir dir;
  Rve r = sample_rve();
  r.tows[1].vertices[6].y() = std::numeric_limits<double>::quiet_NaN();
  try {
    write_rve_hdf5(dir / "r.h5", r);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().tow, r.tows[1].name);
    EXPECT_EQ(e.where().element, 6);
    EXPECT_EQ(e.where().element_kind, "vertex");
  }
  r = sample_rve();
  r.tows[3].triangles[11][2] = 8;
  try {
    write_rve_hdf5(dir / "r.h5", r);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().tow, "#3");  // unnamed tow
    EXPECT_EQ(e.where().element, 11);
    EXPECT_EQ(e.where().element_kind, "triangle");
    EXPECT_NE(e.message().find("vertex index 8 out of range [0, 8)"), std::string::npos);
  }
  EXPECT_THROW(write_rve_hdf5(dir / "r.h5", sample_rve(), {.gzip_level = 10}), Error);
  EXPECT_THROW(write_rve_hdf5(dir / "r.h5", sample_rve(), {.chunk_rows = 0}), Error);
  EXPECT_THROW(write_rve_hdf5(dir / "r.xmf", sample_rve()), Error);
  EXPECT_TRUE(dir.entries().empty());
}

TEST(H5Store, RefusesToOverwriteAProtectedInput) {
  TempDir dir;
  write_bytes(dir / "in.h5", "input bytes");
  write_bytes(dir / "in2.xmf", "input bytes");
  EXPECT_THROW(write_rve_hdf5(dir / "in.h5", sample_rve(), {}, {dir / "in.h5"}), Error);
  // The XDMF companion would replace a protected input.
  EXPECT_THROW(write_rve_hdf5(dir / "in2.h5", sample_rve(), {}, {dir / "in2.xmf"}), Error);
  EXPECT_EQ(read_bytes(dir / "in.h5"), "input bytes");
  EXPECT_EQ(read_bytes(dir / "in2.xmf"), "input bytes");
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"in.h5", "in2.xmf"}));
}

// --- bad files ------------------------------------------------------------

// Writes sample_rve() to `path`, then lets `damage` edit the file.
void make_bad_file(const std::string& path, const std::function<void(H5File&)>& damage) {
  write_rve_hdf5(path, sample_rve(), no_xdmf());
  H5File f = H5File::open(path, H5File::Mode::kReadWrite);
  damage(f);
  f.close();
}

// read_rve_hdf5 must throw an Error naming the file, `tow` and `needle`.
void expect_read_error(const std::string& path, const std::string& tow, const std::string& needle) {
  try {
    read_rve_hdf5(path);
    ADD_FAILURE() << "no error for " << needle;
  } catch (const Error& e) {
    EXPECT_EQ(e.where().file, path);
    EXPECT_EQ(e.where().tow, tow) << e.what();
    EXPECT_NE(e.message().find(needle), std::string::npos) << e.what();
  }
}

TEST(H5StoreBadFiles, MissingOrNotHdf5) {
  TempDir dir;
  expect_read_error(dir / "none.h5", "", "no such file");
  write_bytes(dir / "text.h5", "this is not HDF5\n");
  expect_read_error(dir / "text.h5", "", "not an HDF5 file");
  // An HDF5 file without the groups of the format.
  H5File f = H5File::create(dir / "bare.h5");
  f.create_group("/other");
  f.close();
  expect_read_error(dir / "bare.h5", "", "missing group '/rve'");
}

TEST(H5StoreBadFiles, FormatVersionAndRveAttributes) {
  TempDir dir;
  make_bad_file(dir / "v2.h5", [](H5File& f) {
    f.remove_attribute("/rve", "format_version");
    f.write_attribute<int32_t>("/rve", "format_version", 2);
  });
  expect_read_error(dir / "v2.h5", "", "unsupported format_version 2");

  make_bad_file(dir / "nov.h5", [](H5File& f) { f.remove_attribute("/rve", "format_version"); });
  expect_read_error(dir / "nov.h5", "", "missing attribute 'format_version' of '/rve'");

  make_bad_file(dir / "dom.h5", [](H5File& f) {
    f.remove_attribute("/rve", "domain_max");
    const double two[2] = {1, 2};
    f.write_attribute("/rve", "domain_max", two, 2);
  });
  expect_read_error(dir / "dom.h5", "", "attribute 'domain_max' of '/rve' holds 2 values");

  make_bad_file(dir / "per.h5", [](H5File& f) {
    f.remove_attribute("/rve", "periodic");
    const int8_t p[3] = {0, 2, 1};
    f.write_attribute("/rve", "periodic", p, 3);
  });
  expect_read_error(dir / "per.h5", "", "'periodic' of '/rve' must hold 0 or 1");

  make_bad_file(dir / "units.h5", [](H5File& f) {
    f.remove_attribute("/rve", "units");
    f.write_attribute<double>("/rve", "units", 1.0);
  });
  expect_read_error(dir / "units.h5", "", "holds floating-point data, expected string");

  make_bad_file(dir / "sha.h5", [](H5File& f) {
    f.remove_attribute("/rve", "input_sha256");
    f.write_attribute("/rve", "input_sha256", std::vector<std::string>{"x"});
  });
  expect_read_error(dir / "sha.h5", "", "'input_sha256' of '/rve' holds 1 strings");
}

TEST(H5StoreBadFiles, TowGroups) {
  TempDir dir;
  make_bad_file(dir / "notows.h5", [](H5File& f) { f.remove("/tows"); });
  expect_read_error(dir / "notows.h5", "", "missing group '/tows'");

  make_bad_file(dir / "count.h5", [](H5File& f) { f.remove("/tows/000002"); });
  expect_read_error(dir / "count.h5", "", "'/tows' holds 3 members but its num_tows is 4");

  make_bad_file(dir / "gap.h5", [](H5File& f) {
    f.remove("/tows/000002");
    f.create_group("/tows/stray");
  });
  expect_read_error(dir / "gap.h5", "#2", "missing group '/tows/000002'");

  make_bad_file(dir / "noname.h5", [](H5File& f) { f.remove_attribute("/tows/000001", "name"); });
  expect_read_error(dir / "noname.h5", "#1", "missing attribute 'name' of '/tows/000001'");
}

TEST(H5StoreBadFiles, TowDatasets) {
  TempDir dir;
  const Rve r = sample_rve();
  const std::string warp = r.tows[0].name;

  make_bad_file(dir / "nov.h5", [](H5File& f) { f.remove("/tows/000000/vertices"); });
  expect_read_error(dir / "nov.h5", warp, "missing dataset '/tows/000000/vertices'");

  make_bad_file(dir / "shape.h5", [](H5File& f) {
    f.remove("/tows/000000/vertices");
    const std::vector<double> xy(2 * 8, 0.5);
    f.write_dataset("/tows/000000/vertices", xy.data(), 8, 2);
  });
  expect_read_error(dir / "shape.h5", warp,
                    "dataset '/tows/000000/vertices' has shape (8 x 2), expected N x 3");

  make_bad_file(dir / "rank.h5", [](H5File& f) {
    f.remove("/tows/000000/triangles");
    const std::vector<int32_t> flat(9, 0);
    f.write_dataset("/tows/000000/triangles", flat.data(), 9, 0);
  });
  expect_read_error(dir / "rank.h5", warp, "has shape (9), expected N x 3");

  make_bad_file(dir / "type.h5", [](H5File& f) {
    f.remove("/tows/000000/triangles");
    const std::vector<double> tri(6, 0.0);
    f.write_dataset("/tows/000000/triangles", tri.data(), 2, 3);
  });
  expect_read_error(dir / "type.h5", warp, "'/tows/000000/triangles' must hold integer values");

  const Tow& cube = r.tows[1];
  make_bad_file(dir / "index.h5", [&](H5File& f) {
    std::vector<Tri> tris = cube.triangles;
    tris[7][1] = 8;
    f.remove("/tows/000001/triangles");
    f.write_dataset("/tows/000001/triangles", tris.data()->data(), tris.size(), 3);
  });
  expect_read_error(dir / "index.h5", cube.name, "vertex index 8 out of range [0, 8)");
  try {
    read_rve_hdf5(dir / "index.h5");
  } catch (const Error& e) {
    EXPECT_EQ(e.where().element, 7);
    EXPECT_EQ(e.where().element_kind, "triangle");
  }

  make_bad_file(dir / "nan.h5", [&](H5File& f) {
    std::vector<Vec3> v = cube.vertices;
    v[3].z() = std::numeric_limits<double>::quiet_NaN();
    f.remove("/tows/000001/vertices");
    f.write_dataset("/tows/000001/vertices", v.data()->data(), v.size(), 3);
  });
  expect_read_error(dir / "nan.h5", cube.name, "coordinate is not finite");
  try {
    read_rve_hdf5(dir / "nan.h5");
  } catch (const Error& e) {
    EXPECT_EQ(e.where().element, 3);
    EXPECT_EQ(e.where().element_kind, "vertex");
  }
}

// Replaces the scalar string attribute `name` of `object` by a
// variable-length one in character set `cset`, as h5py writes a Python str
// (H5T_CSET_UTF8) and other tools plain C strings (H5T_CSET_ASCII).
void write_vlen_string_attribute(H5File& f, const char* object, const char* name, const char* value,
                                 H5T_cset_t cset) {
  ASSERT_GE(H5Adelete_by_name(f.id(), object, name, H5P_DEFAULT), 0);
  const hid_t type = H5Tcopy(H5T_C_S1);
  ASSERT_GE(H5Tset_size(type, H5T_VARIABLE), 0);
  ASSERT_GE(H5Tset_cset(type, cset), 0);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate_by_name(f.id(), object, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(attr, 0);
  EXPECT_GE(H5Awrite(attr, type, &value), 0);
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

// An RVE written by another tool: its strings variable length, UTF-8 (h5py's
// default) or ASCII. Before 0.4.13 the UTF-8 ones failed ("no appropriate
// function for conversion path": the memory type was ASCII).
TEST(H5Store, ReadsVariableLengthStringsInEitherCharacterSet) {
  TempDir dir;
  for (const H5T_cset_t cset : {H5T_CSET_UTF8, H5T_CSET_ASCII}) {
    const std::string path = dir / (cset == H5T_CSET_UTF8 ? "utf8.h5" : "ascii.h5");
    const bool utf8 = cset == H5T_CSET_UTF8;
    const std::string warp = utf8 ? "w\xc3\xa4rp \"0\"" : "warp \"0\"";  // "wärp" in UTF-8
    make_bad_file(path, [&](H5File& f) {
      write_vlen_string_attribute(f, "/tows/000000", "name", warp.c_str(), cset);
      write_vlen_string_attribute(f, "/rve", "units", "mm", cset);
      write_vlen_string_attribute(f, "/rve", "tool_version", "h5py 3.8", cset);
    });
    const Rve r = read_rve_hdf5(path);
    Rve want = sample_rve();
    want.tows[0].name = warp;
    want.units = "mm";
    want.provenance.tool_version = "h5py 3.8";
    expect_identical(r, want);
  }
}

// --- the H5File helpers ----------------------------------------------------

TEST(H5File, AttributesAndQueries) {
  TempDir dir;
  {
    H5File f = H5File::create(dir / "f.h5");
    f.create_group("/g");
    f.write_attribute("/g", "empty", std::string());
    f.write_attribute("/g", "none", std::vector<std::string>{});
    f.write_attribute("/g", "words", std::vector<std::string>{"a b", "", "ccc"});
    const uint64_t big[2] = {0, std::numeric_limits<uint64_t>::max()};
    f.write_attribute("/g", "big", big, 2);
    f.write_dataset<float>("/g/empty", nullptr, 0, 3);
    EXPECT_THROW(f.write_attribute("/g", "nul", std::string("a\0b", 3)), Error);
    EXPECT_THROW(f.create_group("/missing/child"), Error);
    f.close();
  }
  const H5File f = H5File::open(dir / "f.h5");
  EXPECT_TRUE(f.exists("/"));
  EXPECT_TRUE(f.is_group("/g"));
  EXPECT_TRUE(f.is_dataset("/g/empty"));
  EXPECT_FALSE(f.is_group("/g/empty"));
  EXPECT_FALSE(f.exists("/nope/deeper/still"));
  EXPECT_FALSE(f.exists("/g/empty/child"));
  EXPECT_FALSE(f.has_attribute("/nope", "x"));
  EXPECT_EQ(f.read_string_attribute("/g", "empty"), "");
  EXPECT_TRUE(f.read_string_array_attribute("/g", "none").empty());
  EXPECT_EQ(f.read_string_array_attribute("/g", "words"),
            (std::vector<std::string>{"a b", "", "ccc"}));
  EXPECT_EQ(f.read_attribute<uint64_t>("/g", "big")[1], std::numeric_limits<uint64_t>::max());
  const h5::DataInfo info = f.dataset_info("/g/empty");
  EXPECT_EQ(info.shape, (std::vector<uint64_t>{0, 3}));
  EXPECT_EQ(info.type, h5::TypeClass::kFloat);
  EXPECT_EQ(info.type_size, 4u);
  EXPECT_EQ(f.list_group("/g"), std::vector<std::string>{"empty"});
  try {
    double x;
    f.read_dataset("/g/absent", &x, 1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().file, dir / "f.h5");
    EXPECT_NE(e.message().find("HDF5: cannot open dataset '/g/absent': "), std::string::npos)
        << e.what();
  }
}

// --- XDMF ------------------------------------------------------------------

// Attribute `key` of the XML start tag at the front of `tag`.
std::string xml_attribute(const std::string& tag, const std::string& key) {
  const size_t p = tag.find(" " + key + "=\"");
  if (p == std::string::npos) return {};
  const size_t b = p + key.size() + 3;
  return tag.substr(b, tag.find('"', b) - b);
}

std::string xml_unescape(std::string s) {
  const std::pair<const char*, const char*> entities[] = {
      {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&apos;", "'"}, {"&amp;", "&"}};
  for (const auto& [from, to] : entities) {
    for (size_t p; (p = s.find(from)) != std::string::npos;) s.replace(p, std::strlen(from), to);
  }
  return s;
}

struct XmlElement {
  std::string tag;  // start tag text between '<' and '>'
  std::string text;
};

// Checks that `xml` is well formed (balanced tags, escaped text, quoted
// attributes) and returns its elements in document order.
std::vector<XmlElement> parse_xml(const std::string& xml) {
  std::vector<XmlElement> out;
  std::vector<std::pair<std::string, size_t>> open;  // name, index in out
  size_t p = 0;
  while ((p = xml.find('<', p)) != std::string::npos) {
    const size_t e = xml.find('>', p);
    EXPECT_NE(e, std::string::npos);
    if (e == std::string::npos) break;
    const std::string tag = xml.substr(p + 1, e - p - 1);
    EXPECT_EQ(tag.find('<'), std::string::npos) << tag;
    EXPECT_EQ(std::count(tag.begin(), tag.end(), '"') % 2, 0) << tag;
    size_t next = xml.find('<', e);
    const std::string text = xml.substr(e + 1, (next == std::string::npos ? xml.size() : next) - e - 1);
    if (tag.front() == '?') {
      EXPECT_EQ(tag.back(), '?');
    } else if (tag.front() == '/') {
      EXPECT_FALSE(open.empty()) << tag;
      if (open.empty()) break;
      EXPECT_EQ(open.back().first, tag.substr(1));
      open.pop_back();
    } else {
      const std::string name = tag.substr(0, tag.find(' '));
      out.push_back({tag, text});
      if (tag.back() != '/') open.emplace_back(name, out.size() - 1);
    }
    // Text may hold entities but no raw '&' that starts none.
    for (size_t a = text.find('&'); a != std::string::npos; a = text.find('&', a + 1)) {
      EXPECT_NE(text.find(';', a), std::string::npos) << text;
    }
    p = e + 1;
  }
  EXPECT_TRUE(open.empty());
  return out;
}

TEST(Xdmf, ReferencesExistingDatasetsOfMatchingShape) {
  TempDir dir;
  const Rve r = sample_rve();
  write_rve_hdf5(dir / "rve pair.h5", r);
  const std::string xml = read_bytes(dir / "rve pair.xmf");
  EXPECT_EQ(xml, xdmf_for_rve(r, "rve pair.h5"));

  const std::vector<XmlElement> elements = parse_xml(xml);
  const H5File f = H5File::open(dir / "rve pair.h5");
  std::vector<std::string> grid_names;
  int data_items = 0;
  for (const XmlElement& el : elements) {
    if (el.tag.rfind("Grid ", 0) == 0 && xml_attribute(el.tag, "GridType") == "Uniform") {
      grid_names.push_back(xml_unescape(xml_attribute(el.tag, "Name")));
    }
    if (el.tag.rfind("DataItem ", 0) != 0) continue;
    ++data_items;
    EXPECT_EQ(xml_attribute(el.tag, "Format"), "HDF");
    const std::string ref = xml_unescape(el.text);
    const size_t colon = ref.find(':');
    ASSERT_NE(colon, std::string::npos) << ref;
    EXPECT_EQ(ref.substr(0, colon), "rve pair.h5");  // relative: the pair moves together
    const std::string dataset = ref.substr(colon + 1);
    ASSERT_TRUE(f.is_dataset(dataset)) << dataset;
    const h5::DataInfo info = f.dataset_info(dataset);
    ASSERT_EQ(info.shape.size(), 2u);
    EXPECT_EQ(xml_attribute(el.tag, "Dimensions"),
              std::to_string(info.shape[0]) + " " + std::to_string(info.shape[1]));
    EXPECT_EQ(xml_attribute(el.tag, "Precision"), std::to_string(info.type_size));
    EXPECT_EQ(xml_attribute(el.tag, "NumberType"),
              info.type == h5::TypeClass::kFloat ? "Float" : "Int");
  }
  // One grid per non-empty tow (tow 2 is empty), each with topology and geometry.
  EXPECT_EQ(grid_names, (std::vector<std::string>{r.tows[0].name, r.tows[1].name, ""}));
  EXPECT_EQ(data_items, 6);
}

TEST(Xdmf, ExtraPolylineGrids) {
  const Rve r;
  const XdmfGrid curve{.name = "curve 0-1",
                       .topology_type = "Polyline",
                       .nodes_per_element = 2,
                       .num_elements = 5,
                       .topology_dataset = "/curves/0/segments",
                       .num_points = 5,
                       .geometry_dataset = "/curves/0/points"};
  const std::string xml = xdmf_for_rve(r, "x.h5", {curve});
  const std::vector<XmlElement> elements = parse_xml(xml);
  int topologies = 0;
  for (const XmlElement& el : elements) {
    if (el.tag.rfind("Topology ", 0) != 0) continue;
    ++topologies;
    EXPECT_EQ(xml_attribute(el.tag, "TopologyType"), "Polyline");
    EXPECT_EQ(xml_attribute(el.tag, "NodesPerElement"), "2");
    EXPECT_EQ(xml_attribute(el.tag, "NumberOfElements"), "5");
  }
  EXPECT_EQ(topologies, 1);
  EXPECT_NE(xml.find(">x.h5:/curves/0/segments</DataItem>"), std::string::npos);
}

}  // namespace
}  // namespace rve::io
