#include "io/read_inputs.h"

#include "core/error.h"
#include "io/h5_store.h"
#include "io/mesh_codecs.h"
#include "io/repair_store.h"
#include "io/sha256.h"

#include <Eigen/Core>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <limits>
#include <filesystem>

namespace rve::io {

namespace fs = std::filesystem;

namespace {

bool is_hdf5(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".h5" || ext == ".hdf5";
}

}  // namespace

std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& entry : fs::directory_iterator(in, ec)) {
        const std::string p = entry.path().string();
        if (entry.is_regular_file() && format_from_extension(p) && !is_parallel_vtk(p)) found.push_back(p);
      }
      // (A .vtm, .pvtp or .pvtu in a folder is not read: its files may lie
      // in the folder too, and would be read twice. Give it itself.)
      if (found.empty()) {
        throw Error("folder holds no mesh file (.stl, .obj, .ply, .off, .vtk, .vtp, .vtu; a .vtm, .pvtp or .pvtu is read "
                    "when given itself)",
                    {.file = in});
      }
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(in, ec) && is_multiblock(in)) {
      // A VTK multiblock file: itself (the provenance records it), then the
      // files it names (a .vtm among them likewise, then its own).
      if (!fs::is_regular_file(in, ec)) throw Error("not a regular file (a device, FIFO or socket)", {.file = in});
      files.push_back(in);
      for (std::string& f : multiblock_files(in)) files.push_back(std::move(f));
    } else if (fs::exists(in, ec)) {
      if (!is_hdf5(in) && !format_from_extension(in)) {
        throw Error("unknown input format (expected .stl, .obj, .ply, .off, .vtk, .vtp, .vtu, .pvtp, .pvtu, .vtm, .h5)",
                    {.file = in});
      }
      // Before anything reads it: a device (/dev/zero) or a FIFO has no end
      // to read to or hash.
      if (!fs::is_regular_file(in, ec)) throw Error("not a regular file (a device, FIFO or socket)", {.file = in});
      files.push_back(in);
      // A parallel VTK file: itself (read as one mesh), then its piece
      // files (recorded: provenance, protection; read with it).
      if (is_parallel_vtk(in)) {
        for (std::string& f : parallel_piece_files(in)) files.push_back(std::move(f));
      }
    } else {
      throw Error("no such file or folder", {.file = in});
    }
  }
  return files;
}

namespace {

// Refuses a tow with a coordinate beyond float32's range (|x| > FLT_MAX): the
// detection's float boxes cannot hold it. (The codecs accept any finite
// double: an HDF5 or OBJ file may hold one; an input to the pipeline may not.)
void refuse_beyond_float(const Tow& tow, size_t index, const std::string& file) {
  const auto n = static_cast<Eigen::Index>(3 * tow.vertices.size());
  constexpr double kMax = std::numeric_limits<float>::max();
  if (n == 0 || !(Eigen::Map<const Eigen::ArrayXd>(tow.vertices.data()->data(), n).abs().maxCoeff() > kMax)) return;
  for (size_t i = 0; i < tow.vertices.size(); ++i) {
    const Vec3& p = tow.vertices[i];
    if (!(p.cwiseAbs().maxCoeff() > kMax)) continue;
    std::string xyz = "(";
    for (int k = 0; k < 3; ++k) {
      if (k) xyz += ", ";
      detail::append_shortest(xyz, p[k]);  // the shortest form that reads back
    }
    xyz += ")";
    throw Error("coordinate beyond float range (|x| > 3.4e38, more than the detection's float boxes hold): " + xyz,
                {.file = file,
                 .tow = tow.name.empty() ? "#" + std::to_string(index) : tow.name,
                 .element = static_cast<int64_t>(i),
                 .element_kind = "vertex"});
  }
}

// The box of the vertices the tow's triangles use (an unused stray vertex is
// no part of the cell).
Box3 corner_box(const Tow& tow) {
  Box3 b;
  for (const Tri& t : tow.triangles) {
    for (int32_t v : t) b.extend(tow.vertices[v]);
  }
  return b;
}

// Reads `files` in order into `rve` (tows, provenance without the SHA-256)
// and `domain`.
void read_files(const std::vector<std::string>& files, const InputOptions& opt, Rve& rve, Box3& domain) {
  // The data sets of the last .vtm met that are still to come, with their
  // block names (expand_inputs lists them right after it, in its order).
  std::vector<MultiblockEntry> block;
  size_t next_block = 0;
  // The piece files of the last parallel file read still to come (listed
  // right after it): recorded, not read again.
  std::vector<std::string> pieces;
  size_t next_piece = 0;
  for (const std::string& file : files) {
    InputFile record;
    record.path = file;
    record.bytes = fs::file_size(file);
    std::string name;  // its block name, when a .vtm gave one
    bool inner = false;  // a .vtm named by the .vtm being read
    if (next_block < block.size() && block[next_block].file == file) name = block[next_block].name, inner = true, ++next_block;
    if (next_piece < pieces.size() && pieces[next_piece] == file) {
      ++next_piece;
    } else if (is_multiblock(file)) {
      if (!inner) {
        block = multiblock_entries(file);  // (what it names follows it in `files`, nested ones included)
        next_block = 0;
      }
    } else if (is_hdf5(file)) {
      Rve part = read_rve_any_hdf5(file);  // format 1, or 2 (repaired)
      domain.extend(part.domain);
      rve.periodic = part.periodic;
      rve.units = part.units;
      for (Tow& t : part.tows) {
        refuse_beyond_float(t, rve.tows.size(), file);
        t.name = detail::valid_utf8(t.name, '_');
        rve.tows.push_back(std::move(t));
      }
    } else {
      // (Unchecked: the read checks them, and expand_inputs has.)
      if (is_parallel_vtk(file)) pieces = parallel_piece_files(file, false), next_piece = 0;
      const std::string stem = fs::path(file).stem().string();
      for (Tow& t : read_mesh_file(file, opt.mesh)) {
        // A block name replaces the file's stem ("stem", "stem.piece1", "stem.0").
        if (!name.empty() && t.name.compare(0, stem.size(), stem) == 0) t.name = name + t.name.substr(stem.size());
        refuse_beyond_float(t, rve.tows.size(), file);
        t.name = detail::valid_utf8(t.name, '_');
        domain.extend(corner_box(t));
        rve.tows.push_back(std::move(t));
      }
    }
    rve.provenance.inputs.push_back(std::move(record));
  }
}

// The SHA-256 of every file, in parallel.
std::vector<std::string> sha256_files(const std::vector<std::string>& files) {
  std::vector<std::string> sha(files.size());
  tbb::parallel_for(size_t(0), files.size(), [&](size_t i) { sha[i] = sha256_file(files[i]); });
  return sha;
}

}  // namespace

Rve read_inputs(const std::vector<std::string>& inputs, const InputOptions& opt) {
  Rve rve;
  Box3 domain;  // union of the HDF5 domains and the mesh files' tow bounds
  const std::vector<std::string> files = expand_inputs(inputs);
  // The inputs' SHA-256 (provenance) as tasks beside the reading.
  std::vector<std::string> sha(files.size());
  tbb::task_group hashing;
  if (opt.hash) {
    hashing.run([&] { sha = sha256_files(files); });
  }
  try {
    read_files(files, opt, rve, domain);
  } catch (...) {
    try {
      hashing.wait();  // the tasks write `sha`: they end first
    } catch (...) {
      // the reading error is the one to report
    }
    throw;
  }
  hashing.wait();
  for (size_t i = 0; i < files.size(); ++i) rve.provenance.inputs[i].sha256 = std::move(sha[i]);
  if (rve.tows.empty()) {
    // (Only an HDF5 RVE can hold none: a mesh file gives a tow or an error.)
    if (files.size() == 1) throw Error("the RVE holds no tow", {.file = files[0]});
    throw Error("none of the " + std::to_string(files.size()) + " inputs holds a tow");
  }
  rve.domain = domain;
  return rve;
}

void hash_inputs(Provenance& p) {
  std::vector<std::string> paths;
  for (const InputFile& f : p.inputs) paths.push_back(f.path);
  std::vector<std::string> sha = sha256_files(paths);
  for (size_t i = 0; i < sha.size(); ++i) p.inputs[i].sha256 = std::move(sha[i]);
}

}  // namespace rve::io
