#include "io/atomic_file.h"

#include "core/error.h"

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <system_error>

#include <unistd.h>

namespace rve::io {

namespace fs = std::filesystem;

namespace {
constexpr int kTempSlots = 256;
constexpr size_t kTempPathBytes = 4096;
char g_temp_path[kTempSlots][kTempPathBytes];
std::atomic<bool> g_temp_claimed[kTempSlots];  // a slot taken
std::atomic<bool> g_temp_live[kTempSlots];     // its path complete, to remove on a signal
}  // namespace

int register_temp_file(const std::string& path) noexcept {
  if (path.empty() || path.size() >= kTempPathBytes) return -1;
  for (int i = 0; i < kTempSlots; ++i) {
    if (g_temp_claimed[i].exchange(true, std::memory_order_acq_rel)) continue;
    std::memcpy(g_temp_path[i], path.c_str(), path.size() + 1);
    g_temp_live[i].store(true, std::memory_order_release);
    return i;
  }
  return -1;
}

void release_temp_file(int slot) noexcept {
  if (slot < 0 || slot >= kTempSlots) return;
  g_temp_live[slot].store(false, std::memory_order_release);
  g_temp_claimed[slot].store(false, std::memory_order_release);
}

void remove_registered_temp_files() noexcept {
  for (int i = 0; i < kTempSlots; ++i) {
    if (g_temp_live[i].load(std::memory_order_acquire)) ::unlink(g_temp_path[i]);
  }
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

std::optional<std::string> output_place_problem(const std::string& path, std::string* target) {
  std::error_code ec;
  // The path with its folder's links resolved (the last part kept as it is):
  // "fd/1" from /dev, or a link to /proc/self/fd, is /proc/<pid>/fd/1.
  auto placed = [&](const fs::path& x) {
    const fs::path abs = fs::absolute(x, ec);
    const fs::path dir = fs::weakly_canonical(abs.parent_path(), ec);
    return (ec ? abs.parent_path() : dir) / abs.filename();
  };
  auto descriptor = [](const fs::path& x) {
    const std::string n = x.lexically_normal().string();
    return n.rfind("/proc/", 0) == 0 || n.rfind("/dev/fd/", 0) == 0;
  };
  fs::path p = placed(fs::path(path));
  // A symbolic link: the file it names is the output (the link stays), as
  // `cp` would write; a chain of links is followed to its end.
  for (int hops = 0; fs::is_symlink(fs::symlink_status(p, ec)); ++hops) {
    if (hops == 40) return "a chain of more than 40 symbolic links";
    // (/dev/stdout -> /proc/self/fd/1 -> whatever stdout is: renaming over
    // that replaced the file a shell redirected stdout to.)
    if (descriptor(p)) break;
    const fs::path to = fs::read_symlink(p, ec);
    if (ec) return "an unreadable symbolic link: " + ec.message();
    p = placed(to.is_absolute() ? to : p.parent_path() / to);
  }
  if (descriptor(p)) {
    return "a file descriptor (" + p.string() + "), not a file to write (outputs go to a temporary file that is "
           "renamed into place)";
  }
  const fs::file_status st = fs::status(p, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    // (rename() would replace it: as root, `-o /dev/null` replaced the device
    // with a file until 0.4.15, `--json /dev/stdout` the link.)
    return std::string(fs::is_directory(st)       ? "a folder"
                       : fs::is_character_file(st) || fs::is_block_file(st) ? "a device"
                       : fs::is_fifo(st)           ? "a FIFO"
                       : fs::is_socket(st)         ? "a socket"
                                                   : "not a regular file") +
           (p != placed(fs::path(path)) ? " (" + p.string() + ")" : std::string()) +
           ", not a file to write (outputs go to a temporary file that is renamed into place)";
  }
  if (target) *target = p.string();
  return std::nullopt;
}

AtomicFile::AtomicFile(std::string path, const std::vector<std::string>& protected_inputs)
    : path_(std::move(path)) {
  for (const std::string& in : protected_inputs) {
    if (same_file(path_, in)) {
      throw Error("refusing to overwrite an input file", {.file = path_});
    }
  }
  if (const std::optional<std::string> why = output_place_problem(path_, &target_)) throw Error(*why, {.file = path_});
  fs::path p(target_);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw Error("output directory does not exist: " + dir.string(), {.file = path_});
  }
  temp_ = (dir / ("." + p.filename().string() + ".tmp" + std::to_string(::getpid()))).string();
  slot_ = register_temp_file(temp_);
}

AtomicFile::~AtomicFile() {
  if (!committed_) std::remove(temp_.c_str());
  release_temp_file(slot_);
}

void AtomicFile::commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw Error("cannot move output into place: " + ec.message(), {.file = path_});
  committed_ = true;
  release_temp_file(slot_);
  slot_ = -1;
}

void write_file_atomic(const std::string& path, const std::string& bytes,
                       const std::vector<std::string>& protected_inputs) {
  AtomicFile f(path, protected_inputs);
  {
    errno = 0;
    std::ofstream out(f.temp_path(), std::ios::binary | std::ios::trunc);
    if (!out) {
      const int e = errno;
      throw Error(std::string("cannot write in its folder") + (e != 0 ? std::string(": ") + std::strerror(e) : ""),
                  {.file = path});
    }
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw Error("write failed (disk full?)", {.file = path});
  }
  f.commit();
}

}  // namespace rve::io
