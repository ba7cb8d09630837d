// The CLI's malloc settings (drivers/allocator.h): when it re-executes itself
// with glibc's huge-page tunable (measured, or asked for), that the user's own setting is
// honoured, and that the output does not depend on the allocator.
#include "cli_run.h"
#include "drivers/allocator.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

namespace rve {
namespace {

using cli::huge_page_tunables;

constexpr const char* kMadvise = "always [madvise] never\n";

TEST(HugePageTunables, AddedWhereTheKernelWaitsForAdvice) {
  EXPECT_EQ(huge_page_tunables(nullptr, kMadvise, "2.36").value_or("-"), "glibc.malloc.hugetlb=1");
  EXPECT_EQ(huge_page_tunables("", kMadvise, "2.35").value_or("-"), "glibc.malloc.hugetlb=1");
  // Other tunables are kept, ours appended with glibc's separator.
  EXPECT_EQ(huge_page_tunables("glibc.malloc.arena_max=2", kMadvise, "2.40").value_or("-"),
            "glibc.malloc.arena_max=2:glibc.malloc.hugetlb=1");
  EXPECT_TRUE(huge_page_tunables(nullptr, kMadvise, "3.0").has_value());
}

TEST(HugePageTunables, NotAddedOtherwiseAndSaysWhy) {
  std::string why;
  // The user's own choice, 0 included, wins.
  EXPECT_FALSE(huge_page_tunables("glibc.malloc.hugetlb=0", kMadvise, "2.36", &why));
  EXPECT_EQ(why, "glibc.malloc.hugetlb already set");
  EXPECT_FALSE(huge_page_tunables("glibc.malloc.arena_max=2:glibc.malloc.hugetlb=2", kMadvise, "2.36"));
  EXPECT_FALSE(huge_page_tunables(nullptr, "[always] madvise never\n", "2.36", &why));
  EXPECT_EQ(why, "the kernel gives huge pages to all memory");
  EXPECT_FALSE(huge_page_tunables(nullptr, "always madvise [never]\n", "2.36", &why));
  EXPECT_EQ(why, "the kernel gives no huge pages");
  EXPECT_FALSE(huge_page_tunables(nullptr, "", "2.36", &why));  // no such file
  EXPECT_EQ(why, "no transparent huge pages in this kernel");
  EXPECT_FALSE(huge_page_tunables(nullptr, kMadvise, "2.34", &why));
  EXPECT_EQ(why, "glibc older than 2.35");
  EXPECT_FALSE(huge_page_tunables(nullptr, kMadvise, "unknown"));
  EXPECT_FALSE(huge_page_tunables(nullptr, kMadvise, "1.99"));
}

// rverepair --verbose generate under `env` with the given settings.
// Whatever the test's own environment holds of these is cleared first.
test::CliResult generate(const test::TempDir& dir, const std::vector<std::string>& env, const std::string& out) {
  std::vector<std::string> args = {"-u", "RVEREPAIR_HUGE_PAGES", "-u", "RVEREPAIR_SAVED_GLIBC_TUNABLES", "-u",
                                   "LD_PRELOAD", "-u", "GLIBC_TUNABLES"};
  args.insert(args.end(), env.begin(), env.end());
  args.insert(args.end(), {RVE_CLI, "--verbose", "generate", "--weave", "plain", "--warp", "2", "--weft", "2",
                           "--points-per-section", "8", "--sections-per-spacing", "4", "-o", dir.file(out)});
  return test::run_program("env", dir, args);
}

std::string active_thp_mode() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  const std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t a = s.find('['), b = s.find(']');
  return a == std::string::npos || b == std::string::npos ? "" : s.substr(a + 1, b - a - 1);
}

TEST(HugePages, PayWhereSmallFaultsCostFarMoreThanAHugeOne) {
  // The 2-core VM: 7.5 us per 4 KiB fault, 60 us for a huge page.
  EXPECT_TRUE(cli::huge_pages_pay({7.5, 60, true}));
  // Cheap faults (zeroing only): 512 x 0.5 us against 150 us.
  EXPECT_FALSE(cli::huge_pages_pay({0.5, 150, true}));
  // At the bound, and just below it.
  EXPECT_TRUE(cli::huge_pages_pay({cli::kHugePagesPay * 100.0 / 512, 100, true}));
  EXPECT_FALSE(cli::huge_pages_pay({cli::kHugePagesPay * 99.0 / 512, 100, true}));
  // Not granted (the kernel fell back to small pages), or nothing measured.
  EXPECT_FALSE(cli::huge_pages_pay({7.5, 60, false}));
  EXPECT_FALSE(cli::huge_pages_pay({0, 60, true}));
  EXPECT_FALSE(cli::huge_pages_pay({7.5, 0, true}));
}

TEST(HugePages, TheProbeMeasuresBothKindsOfFault) {
  if (sysconf(_SC_PAGESIZE) != 4096) GTEST_SKIP() << "pages of " << sysconf(_SC_PAGESIZE) << " bytes: not measured";
  const std::optional<cli::FaultCosts> c = cli::measure_fault_costs();
  ASSERT_TRUE(c.has_value());  // (Linux, 4 KiB pages)
  EXPECT_GT(c->small_us, 0);
  EXPECT_GT(c->huge_us, 0);
  EXPECT_LT(c->huge_us, 1e6);  // (a measured time, not the start value)
}

TEST(HugePages, TheRunSizeHintAddsTheNamedFilesAndGeneratesTriangles) {
  test::TempDir dir("huge_pages_hint");
  std::filesystem::create_directories(dir.file("set"));
  std::filesystem::create_directories(dir.file("set/sub"));
  for (const auto& [name, size] : std::vector<std::pair<std::string, size_t>>{
           {"a.h5", 1000}, {"set/y0.stl", 300}, {"set/y1.stl", 200}, {"set/sub/deep.stl", 5000}}) {
    std::ofstream(dir.file(name), std::ios::binary) << std::string(size, 'x');
  }
  auto hint = [](std::vector<std::string> args) {
    args.insert(args.begin(), "rverepair");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return cli::run_size_hint(argv.data());
  };
  // A file, a folder's own files (not its sub-folder's), no options, no missing paths.
  EXPECT_EQ(hint({"-t", "2", "repair", dir.file("a.h5"), dir.file("set"), "-o", dir.file("none.h5")}), 1500u);
  EXPECT_EQ(hint({"check", dir.file("missing.stl")}), 0u);
  // generate: 24 bytes per triangle asked for, in both spellings and float syntax.
  EXPECT_EQ(hint({"generate", "--triangles", "5e6", "-o", dir.file("g.h5")}), 120000000u);
  EXPECT_EQ(hint({"generate", "--triangles=1000"}), 24000u);
  EXPECT_EQ(hint({"generate", "--triangles"}), 0u);  // (CLI11 refuses it after)
  EXPECT_EQ(hint({"generate", "-o", dir.file("g.h5")}), 24u * 1156560);  // the default RVE
  EXPECT_EQ(hint({"generate", "--weave", "plain", "--warp", "2"}), 0u);   // one's own, unsized: small
  EXPECT_EQ(hint({"detect", "--triangles", "5e6"}), 0u);  // (only generate's)
}

// Measured by default (since 0.4.16; off by default from 0.4.11), on with
// RVEREPAIR_HUGE_PAGES=1, off with 0: the program re-executes itself where
// the kernel waits for advice, and the user's own tunable still wins.
TEST(CliHugePages, OptInAndUserSettingAreHonouredAndBytesDoNotChange) {
  test::TempDir dir("huge_pages");
  const test::CliResult plain = generate(dir, {}, "plain.h5");
  ASSERT_EQ(plain.rc, 0) << plain.err;
  if (active_thp_mode() == "madvise") {  // a small run: not even measured
    EXPECT_NE(plain.err.find("malloc huge pages: off (the default: a small run, 0 MB of input;"), std::string::npos)
        << plain.err;
    // A big one is measured, and the log says what was found. (An input of
    // 17 MB that is no mesh: the run ends with an input error after.)
    std::ofstream(dir.file("big.stl")).close();
    std::filesystem::resize_file(dir.file("big.stl"), 17u << 20);
    const test::CliResult big = test::run_program(
        "env", dir, {"-u", "RVEREPAIR_HUGE_PAGES", "-u", "GLIBC_TUNABLES", "-u", "LD_PRELOAD", RVE_CLI, "--verbose",
                     "check", dir.file("big.stl")});
    EXPECT_EQ(big.rc, 2) << big.err;
    const bool on = big.err.find("malloc huge pages: on (re-executed with glibc.malloc.hugetlb=1: the default, "
                                 "measured: a 4 KiB page's first touch takes ") != std::string::npos;
    const bool off = big.err.find("malloc huge pages: off (the default, measured: a 4 KiB page's first touch takes ") !=
                     std::string::npos;
    EXPECT_TRUE(on || off) << big.err;
  }

  const test::CliResult off = generate(dir, {"RVEREPAIR_HUGE_PAGES=0"}, "off.h5");
  ASSERT_EQ(off.rc, 0) << off.err;
  EXPECT_NE(off.err.find("malloc huge pages: off (RVEREPAIR_HUGE_PAGES=0; 1 turns them on, auto measures)"),
            std::string::npos)
      << off.err;

  const test::CliResult user =
      generate(dir, {"RVEREPAIR_HUGE_PAGES=1", "GLIBC_TUNABLES=glibc.malloc.hugetlb=0"}, "user.h5");
  ASSERT_EQ(user.rc, 0) << user.err;
  EXPECT_NE(user.err.find("glibc.malloc.hugetlb already set"), std::string::npos) << user.err;

  const test::CliResult on = generate(dir, {"RVEREPAIR_HUGE_PAGES=1"}, "on.h5");
  ASSERT_EQ(on.rc, 0) << on.err;
  if (active_thp_mode() == "madvise") {  // Debian's default: the program re-executes itself once
    EXPECT_NE(on.err.find("malloc huge pages: on (re-executed"), std::string::npos) << on.err;
  } else {
    EXPECT_NE(on.err.find("malloc huge pages: not re-executed"), std::string::npos) << on.err;
  }
  // Same arguments after the re-execution (the file is the one asked for),
  // and the same bytes whatever the allocator does.
  const std::string bytes = test::read_bytes(dir.file("plain.h5"));
  EXPECT_FALSE(bytes.empty());
  EXPECT_EQ(bytes, test::read_bytes(dir.file("on.h5")));
  EXPECT_EQ(bytes, test::read_bytes(dir.file("off.h5")));
  EXPECT_EQ(bytes, test::read_bytes(dir.file("user.h5")));
}

}  // namespace
}  // namespace rve
