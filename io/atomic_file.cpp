#include "io/atomic_file.h"

#include "core/error.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>

#include <unistd.h>

namespace rve::io {

namespace fs = std::filesystem;

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

AtomicFile::AtomicFile(std::string path, const std::vector<std::string>& protected_inputs)
    : path_(std::move(path)) {
  for (const std::string& in : protected_inputs) {
    if (same_file(path_, in)) {
      throw Error("refusing to overwrite an input file", {.file = path_});
    }
  }
  fs::path p(path_);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw Error("output directory does not exist: " + dir.string(), {.file = path_});
  }
  temp_ = (dir / ("." + p.filename().string() + ".tmp" + std::to_string(::getpid()))).string();
}

AtomicFile::~AtomicFile() {
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::commit() {
  std::error_code ec;
  fs::rename(temp_, path_, ec);
  if (ec) throw Error("cannot move output into place: " + ec.message(), {.file = path_});
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::string& bytes,
                       const std::vector<std::string>& protected_inputs) {
  AtomicFile f(path, protected_inputs);
  {
    std::ofstream out(f.temp_path(), std::ios::binary | std::ios::trunc);
    if (!out) throw Error("cannot open for writing", {.file = f.temp_path()});
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw Error("write failed (disk full?)", {.file = path});
  }
  f.commit();
}

}  // namespace rve::io
