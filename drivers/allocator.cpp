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
#include <sys/mman.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <vector>

namespace rve::cli {

namespace {

// Set by the first start for the second: the GLIBC_TUNABLES to put back,
// "=" followed by the value, or "-" when it was unset.
constexpr const char* kSaved = "RVEREPAIR_SAVED_GLIBC_TUNABLES";
// Set by the first start for the second: why it re-executed (the log line).
constexpr const char* kWhy = "RVEREPAIR_HUGE_PAGES_WHY";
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

uint64_t run_size_hint(char** argv) {
  namespace fs = std::filesystem;
  uint64_t bytes = 0;
  bool generate = false, sized = false, weave = false;
  std::error_code ec;
  for (int i = 1; argv[i]; ++i) {
    const std::string a = argv[i];
    if (a == "generate") generate = true;
    if (generate && (a == "--weave" || a.rfind("--weave=", 0) == 0)) weave = true;
    if (generate && (a == "--triangles" || a.rfind("--triangles=", 0) == 0)) {
      const std::string v = a == "--triangles" ? (argv[i + 1] ? argv[i + 1] : "") : a.substr(12);
      char* end = nullptr;
      const double n = std::strtod(v.c_str(), &end);
      if (end != v.c_str() && n > 0 && n < 1e15) bytes += static_cast<uint64_t>(24 * n);
      sized = true;
      continue;
    }
    if (a.empty() || a[0] == '-') continue;
    const fs::file_status st = fs::status(a, ec);
    if (ec) continue;
    // (A size that cannot be read counts 0: file_size's error value is -1.)
    auto add = [&](uintmax_t size) {
      if (!ec) bytes += size;
      ec.clear();
    };
    if (fs::is_regular_file(st)) {
      add(fs::file_size(a, ec));
    } else if (fs::is_directory(st)) {
      for (fs::directory_iterator it(a, ec), end; !ec && it != end; it.increment(ec)) {
        if (it->is_regular_file(ec)) add(it->file_size(ec));
        ec.clear();
      }
    }
    ec.clear();
  }
  // generate without --triangles or --weave: the default RVE, 1.16 M
  // triangles (a weave of one's own, unsized, is taken as small).
  if (generate && !sized && !weave) bytes += uint64_t{24} * 1156560;
  return bytes;
}

bool huge_pages_pay(const FaultCosts& c) {
  return c.huge_granted && c.small_us > 0 && c.huge_us > 0 && 512 * c.small_us >= kHugePagesPay * c.huge_us;
}

std::optional<FaultCosts> measure_fault_costs() {
#if defined(__linux__) && defined(MADV_HUGEPAGE) && defined(MADV_NOHUGEPAGE)
  using Clock = std::chrono::steady_clock;
  auto us = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::micro>(b - a).count(); };
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  constexpr size_t kHuge = size_t{2} << 20;
  if (page != 4096) return std::nullopt;
  FaultCosts c;
  // First touches of kSmall fresh 4 KiB pages (no huge page asked for).
  constexpr size_t kSmall = 64;
  void* a = mmap(nullptr, kSmall * page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (a == MAP_FAILED) return std::nullopt;
  madvise(a, kSmall * page, MADV_NOHUGEPAGE);
  volatile char* p = static_cast<char*>(a);
  const auto t0 = Clock::now();
  for (size_t i = 0; i < kSmall; ++i) p[i * page] = 1;
  c.small_us = us(t0, Clock::now()) / kSmall;
  munmap(a, kSmall * page);
  // The first touch of a 2 MiB aligned block that asks for a huge page, the
  // best of kTries (one can stall in the kernel's compaction: 3.4 ms against
  // the usual 0.1 once in ~64 runs with the best of two); granted when one
  // touch made the whole block resident.
  constexpr int kTries = 4;
  void* b = mmap(nullptr, (kTries + 1) * kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (b == MAP_FAILED) return std::nullopt;
  char* h = reinterpret_cast<char*>((reinterpret_cast<uintptr_t>(b) + kHuge - 1) & ~(uintptr_t{kHuge} - 1));
  madvise(h, kTries * kHuge, MADV_HUGEPAGE);
  c.huge_us = 1e300;
  c.huge_granted = true;
  std::vector<unsigned char> resident(kHuge / page);
  for (int k = 0; k < kTries; ++k) {
    volatile char* q = h + k * kHuge;
    const auto t1 = Clock::now();
    q[0] = 1;
    c.huge_us = std::min(c.huge_us, us(t1, Clock::now()));
    if (mincore(h + k * kHuge, kHuge, resident.data()) != 0 ||
        !std::all_of(resident.begin(), resident.end(), [](unsigned char r) { return (r & 1) != 0; })) {
      c.huge_granted = false;
    }
  }
  munmap(b, (kTries + 1) * kHuge);
  return c;
#else
  return std::nullopt;
#endif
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
    const char* why = std::getenv(kWhy);
    state() = std::string("on (re-executed with glibc.malloc.hugetlb=1") + (why && *why ? std::string(": ") + why : "") + ")";
    unsetenv(kWhy);
    return;
  }
  // RVEREPAIR_HUGE_PAGES=1: on; 0 (or anything else but "auto"): off;
  // unset or auto (the default since 0.4.16): on where a 4 KiB page's first
  // touch costs so much more than a huge page's that huge pages pay
  // (measure_fault_costs, about 0.1 ms on a host with cheap faults, ~1 ms
  // on the 2-core VM). Opt-in from 0.4.11 to 0.4.15, after days on which
  // they lost (README, "Memory allocator").
  const char* opt = std::getenv("RVEREPAIR_HUGE_PAGES");
  const bool automatic = !opt || std::strcmp(opt, "auto") == 0;
  if (!automatic && std::strcmp(opt, "1") != 0) {
    state() = std::string("off (RVEREPAIR_HUGE_PAGES=") + opt + "; 1 turns them on, auto measures)";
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
  std::string reason;
  if (automatic) {
    // (A small run would pay the re-execution, ~20 ms of loading the
    // libraries again, and gain nothing.)
    if (const uint64_t hint = run_size_hint(argv); hint < kHugePagesMinRun) {
      state() = "off (the default: a small run, " + std::to_string(hint / 1000000) +
                " MB of input; RVEREPAIR_HUGE_PAGES=1 turns them on)";
      return;
    }
    const std::optional<FaultCosts> c = measure_fault_costs();
    if (!c) {
      state() = "off (the default measures the page faults, and could not here; RVEREPAIR_HUGE_PAGES=1 turns them on)";
      return;
    }
    char text[200];
    std::snprintf(text, sizeof text,
                  "a 4 KiB page's first touch takes %.2f us here, 512 of them %.3f ms against %.3f ms for one %shuge page",
                  c->small_us, 512 * c->small_us / 1e3, c->huge_us / 1e3, c->huge_granted ? "" : "(not granted) ");
    const std::string figures = text;
    if (!huge_pages_pay(*c)) {
      state() = "off (the default, measured: " + figures + "; RVEREPAIR_HUGE_PAGES=1 turns them on)";
      return;
    }
    reason = "the default, measured: " + figures;
  }
  const std::string saved = tunables ? std::string("=") + tunables : std::string("-");
  setenv(kSaved, saved.c_str(), 1);
  setenv(kWhy, reason.c_str(), 1);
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
  unsetenv(kWhy);
  state() = std::string("not re-executed: exec failed (") + std::strerror(exec_errno) + ")";
#else
  (void)argv;
  state() = "not re-executed: not glibc on Linux";
#endif
}

}  // namespace rve::cli
