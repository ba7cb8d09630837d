// Atomic output: write to a temporary file beside the target, then rename it
// over the target in one step, so a reader never sees a half-written file and
// a failed run leaves the old file (or nothing) in place.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace rve::io {

// Why `path` cannot be an output, or nullopt: it exists and is not a regular
// file (a device, FIFO, socket or folder), after following symbolic links,
// whose end is the file written (*target, when given: the link stays a link).
std::optional<std::string> output_place_problem(const std::string& path, std::string* target = nullptr);

class AtomicFile {
 public:
  // Throws rve::Error when `path` names one of `protected_inputs` (an input is
  // never overwritten), is no file to replace (output_place_problem) or its
  // directory does not exist.
  explicit AtomicFile(std::string path, const std::vector<std::string>& protected_inputs = {});
  ~AtomicFile();  // removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }  // write here
  // What is replaced: path(), or the file its symbolic link(s) name.
  const std::string& target() const { return target_; }
  void commit();  // fsync-free rename(temp, path); throws rve::Error on failure

 private:
  std::string path_;
  std::string target_;
  std::string temp_;
  bool committed_ = false;
  int slot_ = -1;  // register_temp_file's
};

// Temporary files to remove when the process is stopped by a signal: every
// AtomicFile's while it lives (so SIGINT or SIGTERM during a write leaves no
// ".<name>.tmp<pid>" behind), and what else a caller registers (the batch
// runner's job logs). A fixed table of 256 paths of up to 4095 bytes; a path
// that does not fit, or one past the table, is not registered (returns -1).
int register_temp_file(const std::string& path) noexcept;
void release_temp_file(int slot) noexcept;  // -1: nothing
// unlink() of every registered path: async-signal-safe, for a signal handler.
void remove_registered_temp_files() noexcept;

// Writes `bytes` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& bytes,
                       const std::vector<std::string>& protected_inputs = {});

// True when a and b name the same existing file (same inode).
bool same_file(const std::string& a, const std::string& b);

}  // namespace rve::io
