// Atomic output: write to a temporary file beside the target, then rename it
// over the target in one step, so a reader never sees a half-written file and
// a failed run leaves the old file (or nothing) in place.
#pragma once

#include <string>
#include <vector>

namespace rve::io {

class AtomicFile {
 public:
  // Throws rve::Error when `path` names one of `protected_inputs` (an input is
  // never overwritten) or its directory does not exist.
  explicit AtomicFile(std::string path, const std::vector<std::string>& protected_inputs = {});
  ~AtomicFile();  // removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }  // write here
  void commit();  // fsync-free rename(temp, path); throws rve::Error on failure

 private:
  std::string path_;
  std::string temp_;
  bool committed_ = false;
};

// Writes `bytes` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& bytes,
                       const std::vector<std::string>& protected_inputs = {});

// True when a and b name the same existing file (same inode).
bool same_file(const std::string& a, const std::string& b);

}  // namespace rve::io
