// The command line's input path (io/read_inputs.h): what it refuses beyond
// the codecs, with the file, the tow and the element named.
#include "io/read_inputs.h"

#include "core/error.h"
#include "io/h5_store.h"
#include "io/mesh_formats.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>

#include <sys/stat.h>
#include <unistd.h>

namespace rve::io {
namespace {

namespace fs = std::filesystem;

class ReadInputs : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("rve_inputs_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  static void write_text(const std::string& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

  // read_inputs must throw an Error naming `file`, `tow`, `vertex` and `needle`.
  static void expect_refused(const std::vector<std::string>& inputs, const std::string& file, const std::string& tow,
                             int64_t vertex, const std::string& needle) {
    try {
      read_inputs(inputs);
      ADD_FAILURE() << "no error for " << file;
    } catch (const Error& e) {
      EXPECT_EQ(e.where().file, file) << e.what();
      EXPECT_EQ(e.where().tow, tow) << e.what();
      EXPECT_EQ(e.where().element_kind, "vertex") << e.what();
      EXPECT_EQ(e.where().element, vertex) << e.what();
      EXPECT_NE(e.message().find("coordinate beyond float range"), std::string::npos) << e.what();
      EXPECT_NE(e.message().find(needle), std::string::npos) << e.what();
    }
  }

 private:
  fs::path dir_;
};

// Finite doubles beyond float32: the codecs read them (an OBJ, PLY or HDF5
// file may hold any double), the pipeline's input refuses them, naming the
// file, the tow and the first such vertex with its coordinates. Before 0.4.13
// an OBJ or an HDF5 RVE got through to the detection, whose error named no
// file, or (`check`) to the quality figures, whose squares overflowed.
TEST_F(ReadInputs, RefusesCoordinatesBeyondTheFloatRange) {
  const std::string obj = path("big.obj");
  write_text(obj, "v 0 0 0\nv 1 0 0\nv 0 1e39 0\nf 1 2 3\n");
  EXPECT_EQ(read_mesh_file(obj)[0].vertices[2].y(), 1e39);  // the codec takes it
  expect_refused({obj}, obj, "big", 2, "(0, 1e+39, 0)");

  const std::string ply = path("far.ply");
  write_text(ply,
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
             "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n-3.5e38 0 0\n0 1 0\n"
             "3 0 1 2\n");
  // The second input: the tows before it are named as read.
  const std::string fine = path("fine.obj");
  write_text(fine, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  expect_refused({fine, ply}, ply, "far", 1, "(-3.5e+38, 0, 0)");

  // An HDF5 RVE: its tow named as stored.
  Rve rve;
  rve.tows.push_back(test::make_cube(Vec3::Zero(), 1.0, "warp 0"));
  rve.tows.push_back(test::make_cube(Vec3(2, 0, 0), 1.0, "weft 0"));
  rve.tows[1].vertices[5].z() = -1e300;
  const std::string h5 = path("rve.h5");
  write_rve_hdf5(h5, rve, {.write_xdmf = false});
  EXPECT_EQ(read_rve_hdf5(h5).tows[1].vertices[5].z(), -1e300);  // the codec takes it
  expect_refused({h5}, h5, "weft 0", 5, "-1e+300");

  // FLT_MAX itself is within range.
  const std::string edge = path("edge.obj");
  write_text(edge, "v 0 0 0\nv 3.4028234663852886e+38 0 0\nv 0 -3.4028234663852886e+38 0\nf 1 2 3\n");
  const Rve r = read_inputs({edge});
  ASSERT_EQ(r.tows.size(), 1u);
  EXPECT_EQ(r.tows[0].vertices[1].x(), std::numeric_limits<float>::max());
}

// An HDF5 RVE with no tow is refused with its file named (before 0.4.13 the
// message named none).
TEST_F(ReadInputs, AnRveWithNoTowNamesItsFile) {
  const std::string h5 = path("empty.h5");
  write_rve_hdf5(h5, Rve{}, {.write_xdmf = false});
  try {
    read_inputs({h5});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().file, h5) << e.what();
    EXPECT_EQ(e.message(), "the RVE holds no tow");
  }
  try {
    read_inputs({h5, h5});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.message(), "none of the 2 inputs holds a tow");
  }
}

// Devices and FIFOs are refused before anything reads or hashes them (the
// hashing beside the read would read /dev/zero forever; opening a FIFO with
// no writer waits forever).
TEST_F(ReadInputs, RefusesDevicesAndFifos) {
  const std::string zero = path("zero.stl"), fifo = path("pipe.ply");
  ASSERT_EQ(::symlink("/dev/zero", zero.c_str()), 0);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& in : {zero, fifo}) {
    try {
      read_inputs({in});
      ADD_FAILURE() << "no error for " << in;
    } catch (const Error& e) {
      EXPECT_EQ(e.where().file, in);
      EXPECT_EQ(e.message(), "not a regular file (a device, FIFO or socket)");
    }
  }
}

// A VTK multiblock file (.vtm): itself first (provenance, protection), then
// the files its DataSets name, nested Blocks in place, an empty DataSet
// skipped; each a tow named by its DataSet's name.
TEST_F(ReadInputs, MultiblockFilesNameTheirDataSets) {
  const std::string vtm = test::data_path("vtk_xml/rve.vtm");
  const std::string dir = fs::path(vtm).parent_path().string();
  const std::vector<std::string> files = expand_inputs({vtm});
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0], vtm);
  EXPECT_TRUE(fs::equivalent(files[1], dir + "/rve/a.vtp"));
  EXPECT_TRUE(fs::equivalent(files[2], dir + "/rve/b.vtu"));
  const Rve rve = read_inputs({vtm});
  ASSERT_EQ(rve.tows.size(), 2u);
  EXPECT_EQ(rve.tows[0].name, "warp_0");
  EXPECT_EQ(rve.tows[1].name, "weft_0");
  // The same files given alone keep their stems.
  const Rve alone = read_inputs({dir + "/rve/a.vtp", dir + "/rve/b.vtu"});
  EXPECT_EQ(alone.tows[0].name, "a");
  EXPECT_EQ(alone.tows[1].name, "b");
  EXPECT_EQ(rve.tows[0].triangles.size(), 12u);
  EXPECT_EQ(rve.tows[1].vertices[6], Vec3(1.5, 1.5, 1.5));
  ASSERT_EQ(rve.provenance.inputs.size(), 3u);
  EXPECT_EQ(rve.provenance.inputs[0].path, vtm);
  EXPECT_EQ(rve.provenance.inputs[0].bytes, fs::file_size(vtm));
  EXPECT_EQ(rve.provenance.inputs[0].sha256.size(), 64u);
}

// A parallel file (.pvtp): itself (read as one tow), then its piece files,
// recorded (provenance, protection) and not read again; within a .vtm the
// same, under its block name; a folder's parallel files are not read.
TEST_F(ReadInputs, ParallelFilesListTheirPieceFilesAsInputs) {
  const std::string pvtp = test::data_path("vtk_xml/pcube.pvtp");
  const std::string dir = fs::path(pvtp).parent_path().string();
  const std::vector<std::string> files = expand_inputs({pvtp});
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0], pvtp);
  EXPECT_EQ(files[1], dir + "/pcube/pcube_0.vtp");
  EXPECT_EQ(files[2], dir + "/pcube/pcube_1.vtp");
  const Rve rve = read_inputs({pvtp});
  ASSERT_EQ(rve.tows.size(), 1u);
  EXPECT_EQ(rve.tows[0].name, "pcube");
  EXPECT_EQ(rve.tows[0].triangles.size(), 12u);
  ASSERT_EQ(rve.provenance.inputs.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(rve.provenance.inputs[i].path, files[i]);
    EXPECT_EQ(rve.provenance.inputs[i].bytes, fs::file_size(files[i]));
    EXPECT_EQ(rve.provenance.inputs[i].sha256.size(), 64u);
  }
  // Beside another input, and within a .vtm.
  const Rve two = read_inputs({pvtp, dir + "/rve/b.vtu"});
  ASSERT_EQ(two.tows.size(), 2u);
  EXPECT_EQ(two.tows[1].name, "b");
  ASSERT_EQ(two.provenance.inputs.size(), 4u);
  write_text(path("p.vtm"), "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet name=\"warp\" file=\"" +
                                pvtp + "\"/><DataSet name=\"weft\" file=\"" + dir +
                                "/rve/b.vtu\"/></vtkMultiBlockDataSet></VTKFile>");
  const std::vector<std::string> listed = expand_inputs({path("p.vtm")});
  ASSERT_EQ(listed.size(), 5u);  // the .vtm, the .pvtp, its 2 pieces, b.vtu
  EXPECT_EQ(listed[1], pvtp);
  EXPECT_EQ(listed[3], dir + "/pcube/pcube_1.vtp");
  const Rve block = read_inputs({path("p.vtm")});
  ASSERT_EQ(block.tows.size(), 2u);
  EXPECT_EQ(block.tows[0].name, "warp");
  EXPECT_EQ(block.tows[0].triangles.size(), 12u);
  EXPECT_EQ(block.tows[1].name, "weft");
  EXPECT_EQ(block.provenance.inputs.size(), 5u);
  // A folder holding a .pvtp and its pieces reads the pieces only.
  fs::copy(pvtp, path("pcube.pvtp"));
  fs::copy_file(dir + "/pcube/pcube_0.vtp", path("pcube_0.vtp"));
  const std::vector<std::string> in_folder = expand_inputs({path("")});
  ASSERT_EQ(in_folder.size(), 1u);
  EXPECT_EQ(fs::path(in_folder[0]).filename(), "pcube_0.vtp");
}

// A .vtm named by a .vtm: listed (recorded, protected), then its files.
TEST_F(ReadInputs, NestedMultiblockFilesAreInputsToo) {
  const std::string dir = fs::path(test::data_path("vtk_xml/rve.vtm")).parent_path().string();
  write_text(path("inner.vtm"), "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet name=\"w\" file=\"" +
                                    dir + "/rve/b.vtu\"/></vtkMultiBlockDataSet></VTKFile>");
  write_text(path("outer.vtm"), "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet name=\"v\" file=\"" +
                                    dir + "/rve/a.vtp\"/><DataSet file=\"inner.vtm\"/></vtkMultiBlockDataSet></VTKFile>");
  const std::vector<std::string> files = expand_inputs({path("outer.vtm")});
  ASSERT_EQ(files.size(), 4u);
  EXPECT_EQ(files[0], path("outer.vtm"));
  EXPECT_EQ(files[2], path("inner.vtm"));
  const Rve rve = read_inputs({path("outer.vtm")});
  ASSERT_EQ(rve.tows.size(), 2u);
  EXPECT_EQ(rve.tows[0].name, "v");
  EXPECT_EQ(rve.tows[1].name, "w");
  ASSERT_EQ(rve.provenance.inputs.size(), 4u);
  EXPECT_EQ(rve.provenance.inputs[2].path, path("inner.vtm"));
  // A data set that is a folder is refused, not read.
  fs::create_directories(path("sub.vtp"));
  write_text(path("folder.vtm"), "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet file=\"sub.vtp\"/>"
                                     "</vtkMultiBlockDataSet></VTKFile>");
  try {
    read_inputs({path("folder.vtm")});
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
}

TEST_F(ReadInputs, MultiblockFilesNamingNoSurfaceAreRefusedWithTheLine) {
  for (const auto& [name, line, needle] :
       {std::tuple{"bad_missing.vtm", 4, "data set 'rve/none.vtp': no such file"},
        std::tuple{"bad_image.vtm", 3, "data set 'rve/image.vti' is not a surface mesh file"}}) {
    const std::string vtm = test::data_path(std::string("vtk_xml/") + name);
    try {
      read_inputs({vtm});
      ADD_FAILURE() << name << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(e.where().file, vtm);
      EXPECT_EQ(e.where().line, line) << e.what();
    }
  }
  // Not a multiblock: refused by its root element's type.
  write_text(path("grid.vtm"), "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\"/>\n");
  EXPECT_THROW(read_inputs({path("grid.vtm")}), Error);
  write_text(path("none.vtm"), "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet/></VTKFile>");
  try {
    read_inputs({path("none.vtm")});
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("names no data set file"), std::string::npos) << e.what();
  }
  // A multiblock naming itself: refused, not expanded forever.
  write_text(path("self.vtm"),
             "<VTKFile type=\"vtkMultiBlockDataSet\"><vtkMultiBlockDataSet><DataSet file=\"self.vtm\"/>"
             "</vtkMultiBlockDataSet></VTKFile>");
  EXPECT_THROW(read_inputs({path("self.vtm")}), Error);
}

}  // namespace
}  // namespace rve::io
