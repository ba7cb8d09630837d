// SIGINT / SIGTERM / SIGHUP (drivers/cli_common.h install_signal_cleanup):
// the temporary files of the outputs being written are removed and the
// signal still ends the process as itself. Run in a forked child, which
// raises the signal while an output's temporary file exists.
#include "drivers/cli_common.h"
#include "io/atomic_file.h"
#include "io_test_util.h"

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

namespace rve::cli {
namespace {

TEST(Signals, AStopSignalRemovesTheTemporaryFilesAndEndsTheProcessAsItself) {
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) {
    test::TempDir dir("signals");
    const std::string out = dir.file("out.h5"), kept = dir.file("kept.json");
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      install_signal_cleanup();
      io::write_file_atomic(kept, "{}\n");  // committed: stays
      io::AtomicFile f(out);
      std::ofstream(f.temp_path()) << "half";
      ::raise(sig);
      ::_exit(0);  // (not reached)
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFSIGNALED(status)) << sig;
    if (WIFSIGNALED(status)) EXPECT_EQ(WTERMSIG(status), sig);
    std::vector<std::string> left;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) left.push_back(e.path().filename().string());
    EXPECT_EQ(left, std::vector<std::string>{"kept.json"}) << sig;
  }
}

// A signal ignored when the program started (nohup, a background job's
// SIGINT) stays ignored: the handler is not installed for it.
TEST(Signals, ASignalIgnoredAtStartStaysIgnored) {
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGHUP, SIG_IGN);
    install_signal_cleanup();
    ::raise(SIGHUP);
    ::_exit(7);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 7);
}

// The table: a released slot's path is not removed; a path too long for it
// is not registered.
TEST(Signals, TheTemporaryFileTableRemovesOnlyWhatIsRegistered) {
  test::TempDir dir("signal_table");
  const std::string a = dir.write("a.tmp", "a"), b = dir.write("b.tmp", "b");
  const int sa = io::register_temp_file(a), sb = io::register_temp_file(b);
  ASSERT_GE(sa, 0);
  ASSERT_GE(sb, 0);
  io::release_temp_file(sb);
  io::remove_registered_temp_files();
  EXPECT_FALSE(std::filesystem::exists(a));
  EXPECT_TRUE(std::filesystem::exists(b));
  io::release_temp_file(sa);
  EXPECT_EQ(io::register_temp_file(std::string(5000, 'x')), -1);
}

}  // namespace
}  // namespace rve::cli
