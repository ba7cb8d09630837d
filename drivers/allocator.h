// Memory allocator settings of the CLI (glibc malloc): what it keeps when
// freed, and transparent huge pages for what it maps.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace rve::cli {

// Blocks below 32 MiB come from the heap, and up to 256 MiB freed at a heap's
// top stays for reuse (see allocator.cpp for the figures). A no-op off glibc.
void keep_freed_memory();

// Where the kernel offers transparent huge pages only to memory that asks
// for them ("madvise", Debian's default), glibc's malloc asks only when the
// tunable glibc.malloc.hugetlb=1 was set at program start. With
// RVEREPAIR_HUGE_PAGES=1 this re-executes the program once (same argv, same
// PID) with the tunable added, then puts GLIBC_TUNABLES back as it was, so
// child processes do not inherit it. Returns without re-executing when:
// RVEREPAIR_HUGE_PAGES is unset or not 1 (the default: off); the tunable is
// already set (the user's choice); the kernel mode is not "madvise"; glibc is
// older than 2.35 (no such tunable); LD_PRELOAD is set (a preloaded tool,
// such as valgrind or heaptrack, keeps watching its process); or exec fails.
// Call first in main, before MPI or threads start.
void use_huge_pages(char** argv);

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
