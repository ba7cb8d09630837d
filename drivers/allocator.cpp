#include "drivers/allocator.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#if defined(__GLIBC__)
#include <gnu/libc-version.h>
#include <malloc.h>
#endif
#if defined(__linux__)
#include <unistd.h>
#endif

namespace rve::cli {

namespace {

// Set by the first start for the second: the GLIBC_TUNABLES to put back,
// "=" followed by the value, or "-" when it was unset.
constexpr const char* kSaved = "RVEREPAIR_SAVED_GLIBC_TUNABLES";
constexpr const char* kTunable = "glibc.malloc.hugetlb";

std::string& state() {
  static std::string s = "not tried";
  return s;
}

// The active mode of the THP "enabled" file ("always [madvise] never").
std::string_view active_mode(std::string_view text) {
  const size_t open = text.find('[');
  const size_t close = text.find(']', open);
  if (open == std::string_view::npos || close == std::string_view::npos) return {};
  return text.substr(open + 1, close - open - 1);
}

// major.minor of "2.36" or "2.36.1"; (0, 0) when unreadable.
std::pair<int, int> version_of(std::string_view v) {
  int major = 0, minor = 0;
  std::istringstream in{std::string(v)};
  char dot = 0;
  if (!(in >> major >> dot >> minor) || dot != '.') return {0, 0};
  return {major, minor};
}

}  // namespace

// glibc returns every freed block above its mmap threshold (128 KiB at first,
// rising with use) and the heap's free top to the kernel at once, so the
// stages' large short-lived buffers (per-round candidate lists, exchange
// buffers, per-tow scratch) are faulted in afresh each time. Kept instead:
// blocks below 32 MiB come from the heap and up to 256 MiB freed at a heap's
// top stays for reuse (per glibc arena: a bound on what many threads keep).
// Measured on the 5 M-triangle RVE (2-core VM, wall, with a 1 GiB trim
// threshold, lowered to 256 MiB afterwards to bound what each arena keeps on
// many threads): 2 MPI ranks of 1 thread 13.6-14.0 -> 12.8-13.4 s, 2 threads
// 9.7 -> 9.3 s, --quality none --resolve none 3.06 -> 2.91 s; peak RSS the
// same there, +1 % with the default pipeline (1.174 -> 1.188 GB).
void keep_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

std::optional<std::string> huge_page_tunables(const char* tunables, std::string_view thp_mode,
                                              std::string_view glibc_version, std::string* why) {
  auto no = [&](const char* reason) -> std::optional<std::string> {
    if (why) *why = reason;
    return std::nullopt;
  };
  const std::string current = tunables ? tunables : "";
  if (current.find(kTunable) != std::string::npos) return no("glibc.malloc.hugetlb already set");
  const std::string_view mode = active_mode(thp_mode);
  if (mode.empty()) return no("no transparent huge pages in this kernel");
  if (mode != "madvise") return no(mode == "always" ? "the kernel gives huge pages to all memory"
                                                     : "the kernel gives no huge pages");
  const auto [major, minor] = version_of(glibc_version);
  if (major < 2 || (major == 2 && minor < 35)) return no("glibc older than 2.35");
  return current.empty() ? std::string(kTunable) + "=1" : current + ":" + kTunable + "=1";
}

const std::string& huge_pages_state() { return state(); }

void use_huge_pages(char** argv) {
#if defined(__GLIBC__) && defined(__linux__)
  if (const char* saved = std::getenv(kSaved)) {  // the second start: put the variable back
    if (saved[0] == '=') {
      setenv("GLIBC_TUNABLES", saved + 1, 1);
    } else {
      unsetenv("GLIBC_TUNABLES");
    }
    unsetenv(kSaved);
    state() = "on (re-executed with glibc.malloc.hugetlb=1)";
    return;
  }
  // Opt-in (RVEREPAIR_HUGE_PAGES=1) since 0.4.11: on the 2-core VM the
  // kernel's zeroing of fresh huge pages outweighed the fewer faults on the
  // large runs on two days of three (README, "Memory allocator").
  const char* opt = std::getenv("RVEREPAIR_HUGE_PAGES");
  if (!opt || std::strcmp(opt, "1") != 0) {
    state() = opt ? std::string("off (RVEREPAIR_HUGE_PAGES=") + opt + "; 1 turns them on)"
                  : std::string("off (the default; RVEREPAIR_HUGE_PAGES=1 turns them on)");
    return;
  }
  if (const char* pre = std::getenv("LD_PRELOAD"); pre && *pre) {
    state() = "off (LD_PRELOAD is set)";
    return;
  }
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  const std::string mode((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  std::string why;
  const std::optional<std::string> value = huge_page_tunables(tunables, mode, gnu_get_libc_version(), &why);
  if (!value) {
    state() = "not re-executed: " + why;
    return;
  }
  const std::string saved = tunables ? std::string("=") + tunables : std::string("-");
  setenv(kSaved, saved.c_str(), 1);
  setenv("GLIBC_TUNABLES", value->c_str(), 1);
  execv("/proc/self/exe", argv);  // the running file itself, even if its path now names another
  const int exec_errno = errno;
  // exec failed: go on as we are, with the environment as it was.
  if (tunables) {
    setenv("GLIBC_TUNABLES", saved.c_str() + 1, 1);
  } else {
    unsetenv("GLIBC_TUNABLES");
  }
  unsetenv(kSaved);
  state() = std::string("not re-executed: exec failed (") + std::strerror(exec_errno) + ")";
#else
  (void)argv;
  state() = "not re-executed: not glibc on Linux";
#endif
}

}  // namespace rve::cli
