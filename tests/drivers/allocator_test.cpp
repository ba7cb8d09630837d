// The CLI's malloc settings (drivers/allocator.h): when it re-executes itself
// with glibc's huge-page tunable (opt-in), that the user's own setting is
// honoured, and that the output does not depend on the allocator.
#include "cli_run.h"
#include "drivers/allocator.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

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

// Off by default (since 0.4.11), on with RVEREPAIR_HUGE_PAGES=1: the opt-in
// re-executes the program where the kernel waits for advice, and the user's
// own tunable still wins over it.
TEST(CliHugePages, OptInAndUserSettingAreHonouredAndBytesDoNotChange) {
  test::TempDir dir("huge_pages");
  const test::CliResult plain = generate(dir, {}, "plain.h5");
  ASSERT_EQ(plain.rc, 0) << plain.err;
  EXPECT_NE(plain.err.find("malloc huge pages: off (the default; RVEREPAIR_HUGE_PAGES=1 turns them on)"),
            std::string::npos)
      << plain.err;

  const test::CliResult off = generate(dir, {"RVEREPAIR_HUGE_PAGES=0"}, "off.h5");
  ASSERT_EQ(off.rc, 0) << off.err;
  EXPECT_NE(off.err.find("malloc huge pages: off (RVEREPAIR_HUGE_PAGES=0; 1 turns them on)"), std::string::npos)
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
