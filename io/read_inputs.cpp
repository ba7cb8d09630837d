#include "io/read_inputs.h"

#include "core/error.h"
#include "io/h5_store.h"
#include "io/repair_store.h"
#include "io/sha256.h"

#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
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
        if (entry.is_regular_file() && format_from_extension(p)) found.push_back(p);
      }
      if (found.empty()) throw Error("folder holds no mesh file (.stl, .obj, .ply, .off)", {.file = in});
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(in, ec)) {
      if (!is_hdf5(in) && !format_from_extension(in)) {
        throw Error("unknown input format (expected .stl, .obj, .ply, .off, .h5)", {.file = in});
      }
      files.push_back(in);
    } else {
      throw Error("no such file or folder", {.file = in});
    }
  }
  return files;
}

namespace {

// Reads `files` in order into `rve` (tows, provenance without the SHA-256)
// and `domain`.
void read_files(const std::vector<std::string>& files, const InputOptions& opt, Rve& rve, Box3& domain) {
  for (const std::string& file : files) {
    InputFile record;
    record.path = file;
    record.bytes = fs::file_size(file);
    if (is_hdf5(file)) {
      Rve part = read_rve_any_hdf5(file);  // format 1, or 2 (repaired)
      domain.extend(part.domain);
      rve.periodic = part.periodic;
      rve.units = part.units;
      for (Tow& t : part.tows) rve.tows.push_back(std::move(t));
    } else {
      for (Tow& t : read_mesh_file(file, opt.mesh)) {
        domain.extend(t.bounds());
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
  if (rve.tows.empty()) throw Error("the inputs hold no tow");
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
