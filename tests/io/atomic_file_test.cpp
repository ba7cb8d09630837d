// Atomic outputs (io/atomic_file.h): what is not a regular file is refused
// before anything is written (as root, `-o /dev/null` replaced the device
// with a file until 0.4.15, and `--json /dev/stdout` the file a shell had
// redirected stdout to); a symbolic link is followed, the file it names
// written and the link kept.
#include "io/atomic_file.h"

#include "core/error.h"
#include "io_test_util.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <sys/stat.h>

namespace rve::io {
namespace {

namespace fs = std::filesystem;

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(AtomicFile, WhatIsNotARegularFileIsNoOutput) {
  // (Checked without writing: a broken check must not replace a device.)
  ASSERT_TRUE(fs::exists("/dev/null"));
  EXPECT_NE(output_place_problem("/dev/null").value_or("").find("a device"), std::string::npos);
  if (fs::exists("/dev/stdout")) {
    EXPECT_NE(output_place_problem("/dev/stdout").value_or("").find("a file descriptor"), std::string::npos);
  }
  EXPECT_NE(output_place_problem("/proc/self/fd/1").value_or("").find("a file descriptor"), std::string::npos);

  test::TempDir dir("atomic_places");
  const std::string fifo = dir.file("fifo"), folder = dir.file("folder"), link = dir.file("to_fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  fs::create_directories(folder);
  fs::create_symlink(fifo, link);
  for (const auto& [path, kind] : {std::pair{fifo, "a FIFO"}, {folder, "a folder"}, {link, "a FIFO"}}) {
    EXPECT_NE(output_place_problem(path).value_or("").find(kind), std::string::npos) << path;
    try {
      write_file_atomic(path, "x");
      ADD_FAILURE() << "written: " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.where().file, path);
      EXPECT_NE(e.message().find("not a file to write"), std::string::npos) << e.message();
    }
  }
  // A folder linked to /proc/self/fd: the descriptor is found through it
  // (its spelling alone let it through in the first version of the check).
  const std::string fds = dir.file("fds");
  fs::create_directory_symlink("/proc/self/fd", fds);
  EXPECT_NE(output_place_problem(fds + "/1").value_or("").find("a file descriptor"), std::string::npos);
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  EXPECT_TRUE(fs::is_empty(folder));
}

TEST(AtomicFile, ALinkIsFollowedAndKept) {
  test::TempDir dir("atomic_links");
  fs::create_directories(dir.file("real"));
  const std::string target = dir.file("real/out.json"), link = dir.file("out.json"), chain = dir.file("chain.json");
  fs::create_symlink("real/out.json", link);  // relative, and to a file not there yet
  fs::create_symlink(link, chain);
  std::string where;
  EXPECT_FALSE(output_place_problem(chain, &where).has_value());
  EXPECT_TRUE(fs::equivalent(fs::path(where).parent_path(), dir.file("real"))) << where;
  write_file_atomic(chain, "first\n");
  EXPECT_EQ(read_all(target), "first\n");
  write_file_atomic(link, "second\n");
  EXPECT_EQ(read_all(target), "second\n");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(chain)));
  // No temporary file left beside the link or the file.
  size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir.path())) n += e.path().filename().string().find(".tmp") != std::string::npos;
  EXPECT_EQ(n, 0u);
}

}  // namespace
}  // namespace rve::io
