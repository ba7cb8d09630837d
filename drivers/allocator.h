// Memory allocator settings of the CLI (glibc malloc): what it keeps when
// freed, and transparent huge pages for what it maps.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rve::cli {

// Blocks below 32 MiB come from the heap, and up to 256 MiB freed at a heap's
// top stays for reuse (see allocator.cpp for the figures). A no-op off glibc.
void keep_freed_memory();

// Where the kernel offers transparent huge pages only to memory that asks
// for them ("madvise", Debian's default), glibc's malloc asks only when the
// tunable glibc.malloc.hugetlb=1 was set at program start. This re-executes
// the program once (same argv, same PID) with the tunable added, then puts
// GLIBC_TUNABLES back as it was, so child processes do not inherit it:
// with RVEREPAIR_HUGE_PAGES=1, and by default (unset or "auto") where
// huge_pages_pay(measure_fault_costs()). Returns without re-executing when:
// RVEREPAIR_HUGE_PAGES is anything else (0: off); the default measured that
// they do not pay; the tunable is already set (the user's choice); the
// kernel mode is not "madvise"; glibc is older than 2.35 (no such tunable);
// LD_PRELOAD is set (a preloaded tool, such as valgrind or heaptrack, keeps
// watching its process); or exec fails. Call first in main, before MPI or
// threads start.
void use_huge_pages(char** argv);

// What a first touch of fresh anonymous memory costs here: per 4 KiB page
// (64 of them, no huge page asked for), and for one 2 MiB block that asks
// for a huge page (the best of four), and whether the kernel gave it one
// (the whole block resident after one touch).
struct FaultCosts {
  double small_us = 0, huge_us = 0;
  bool huge_granted = false;
};
// nullopt where it cannot be measured (not Linux, pages not 4 KiB, no memory).
std::optional<FaultCosts> measure_fault_costs();

// Huge pages pay where 512 first touches of 4 KiB pages (the same 2 MiB)
// take kHugePagesPay times as long as one of a huge page, and the kernel
// grants them. Measured, 2 MiB: the 2-core VM (shadow page tables: ~7.5 us a
// 4 KiB fault) 3.8-4.0 ms against 0.05-0.14 ms, a 25-80x ratio, and huge
// pages took the 5 M RVE's `--quality none --resolve none` from 2.75-2.84
// to 2.10-2.26 s and `--quality all` from 6.1-6.8 to 5.2-5.3 s; a host
// whose 4 KiB faults cost what zeroing the page does (~0.5 us) gives ~2x.
inline constexpr double kHugePagesPay = 8;
bool huge_pages_pay(const FaultCosts& c);

// How big the run given by `argv` (null-terminated, argv[0] the program)
// is likely to be, in bytes: the sizes of the existing files it names (a
// folder: the files directly in it; an output named that exists from before
// counts too), and for `generate` 24 per --triangles (without it or
// --weave, the default RVE's 1.16 M). The default measures
// the faults only for a run of at least kHugePagesMinRun (the default RVE's
// HDF5 is 28 MB; the TexGen sets are 1-3 MB).
inline constexpr uint64_t kHugePagesMinRun = uint64_t{16} << 20;
uint64_t run_size_hint(char** argv);

// What use_huge_pages found, for the debug log: "on (re-executed)", or why not.
const std::string& huge_pages_state();

// The decision, as a pure function: the GLIBC_TUNABLES value to re-execute
// with, or nullopt to stay. `tunables`: the current value (null: unset);
// `thp_mode`: the contents of /sys/kernel/mm/transparent_hugepage/enabled
// (the mode in brackets is the active one); `glibc_version`: "2.36" etc.
// `why`, if given, receives the reason when nullopt is returned.
std::optional<std::string> huge_page_tunables(const char* tunables, std::string_view thp_mode,
                                              std::string_view glibc_version, std::string* why = nullptr);

}  // namespace rve::cli
