// What the CLI checks before a large run (drivers/cli_common.h): the size
// estimates of an RVE's files against the files `generate` really writes,
// the refusal of outputs the disk has no room for, the memory warning, and a
// `--triangles` target beyond what the generator makes.
#include "cli_run.h"
#include "drivers/cli_common.h"
#include "io_test_util.h"
#include "texgen_data.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace rve::cli {
namespace {

uint64_t bytes_under(const std::filesystem::path& p) {
  uint64_t n = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(p)) {
    if (e.is_regular_file()) n += e.file_size();
  }
  return n;
}

TEST(RunLimits, TheSizeEstimatesAreWithinAFifthOfTheFilesWritten) {
  for (const char* weave : {"plain", "orthogonal"}) {
    for (const char* format : {"ply", "obj", "stl", "off", "vtk", "vtp", "vtu"}) {
      test::TempDir dir("limits_sizes");
      const std::string out = dir.file("r.h5"), json = dir.file("r.json");
      const test::CliResult r = test::run_program(RVE_CLI, dir,
                                                  {"generate", "--weave", weave, "-o", out, "--json", json,
                                                   "--export-dir", dir.file("tows"), "--export-format", format, "-q"});
      ASSERT_EQ(r.rc, 0) << r.err;
      const nlohmann::json j = test::read_json_file(json);
      const auto triangles = j["triangles"].get<int64_t>(), tows = j["tows"].get<int64_t>();
      const auto h5 = static_cast<double>(std::filesystem::file_size(out));
      const auto files = static_cast<double>(bytes_under(dir.file("tows")));
      const auto est_h5 = static_cast<double>(estimated_rve_bytes(triangles, tows));
      const auto est_files = static_cast<double>(estimated_export_bytes(triangles, tows, format));
      EXPECT_NEAR(est_h5 / h5, 1.0, 0.2) << weave << ": " << est_h5 << " for " << h5;
      EXPECT_NEAR(est_files / files, 1.0, 0.2) << weave << " " << format << ": " << est_files << " for " << files;
    }
  }
}

// Sizes in reports: 3 digits, the unit chosen after rounding (999.7 MB was
// "1e+03 MB" in the peak memory lines).
TEST(RunLimits, SizesPrintWithTheirUnit) {
  EXPECT_EQ(size_text(999'700'000), "1 GB");
  EXPECT_EQ(size_text(1'234'000'000), "1.23 GB");
  EXPECT_EQ(size_text(999'400'000), "999 MB");
  EXPECT_EQ(size_text(999'600), "1 MB");
  EXPECT_EQ(size_text(12'345'678), "12.3 MB");
  EXPECT_EQ(size_text(512), "0.512 kB");
  EXPECT_EQ(size_text(1'500'000'000'000), "1.5 TB");
}

TEST(RunLimits, AnOutputTheDiskHasNoRoomForIsRefusedNamingIt) {
  test::TempDir dir("limits_room");
  const std::string out = dir.file("r.h5");
  const uint64_t all = std::numeric_limits<uint64_t>::max() / 4;  // more than any disk
  EXPECT_NO_THROW(refuse_if_no_room({{"-o", out, 1 << 20}, {"--export-dir", dir.file("tows"), 1 << 20, true}}));
  try {
    refuse_if_no_room({{"--json", "", all}, {"-o", out, all}});
    ADD_FAILURE() << "not refused";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.where().file, out);
    EXPECT_NE(e.message().find("not enough room: -o takes at least"), std::string::npos) << e.message();
  }
  // The export folder does not exist yet: the folder above it is asked.
  try {
    refuse_if_no_room({{"-o", out, 0}, {"--export-dir", dir.file("tows/deeper"), all, true}});
    ADD_FAILURE() << "not refused";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.where().file, dir.file("tows/deeper"));
    EXPECT_NE(e.message().find("--export-dir takes"), std::string::npos) << e.message();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("tows")));
}

// Outputs on one file system are counted together (until 0.4.15 each was
// held against the whole free room alone, and `-o` and `--export-dir` on one
// disk that could hold either but not both ran, then failed at the end);
// files an output folder already holds and a rerun replaces one by one are
// counted back, less one (a rerun into the export folder was refused).
TEST(RunLimits, OutputsOnOneDiskAddUpAndReplacedFilesCountBack) {
  test::TempDir dir("limits_sum");
  const auto free = static_cast<uint64_t>(std::filesystem::space(dir.path()).available);
  ASSERT_GT(free, uint64_t{1} << 20);
  const uint64_t most = free / 10 * 6;  // 60 %: one fits, two do not
  EXPECT_NO_THROW(refuse_if_no_room({{"-o", dir.file("a.h5"), most}}));
  EXPECT_NO_THROW(refuse_if_no_room({{"--export-dir", dir.file("tows"), most, true}}));
  try {
    refuse_if_no_room({{"-o", dir.file("a.h5"), most}, {"--export-dir", dir.file("tows"), most, true}});
    ADD_FAILURE() << "not refused";
  } catch (const OutputError& e) {
    EXPECT_NE(e.message().find("-o and --export-dir take at least"), std::string::npos) << e.message();
    EXPECT_NE(e.message().find(" together"), std::string::npos) << e.message();
  }
  // Two sparse files of 4 free rooms each (apparent size: no room taken)
  // to be replaced: 8 back, less the largest new file (1): the folder's 6
  // free rooms' worth of exports fit.
  std::filesystem::create_directories(dir.file("tows"));
  std::vector<std::string> old;
  for (const char* f : {"tow_0.obj", "tow_1.obj"}) {
    std::ofstream(dir.file(std::string("tows/") + f)).put('x');
    std::filesystem::resize_file(dir.file(std::string("tows/") + f), 4 * free);
    old.push_back(dir.file(std::string("tows/") + f));
  }
  RoomNeed rerun{"--export-dir", dir.file("tows"), 6 * free, true, old, free};
  EXPECT_NO_THROW(refuse_if_no_room({rerun}));
  rerun.replaced.pop_back();  // 4 back, less 1: 3 free rooms short
  EXPECT_THROW(refuse_if_no_room({rerun}), OutputError);
}

// An output that is a link into a folder that does not exist is refused
// before the run (it failed after the computation in the first version).
TEST(RunLimits, ALinkIntoAMissingFolderIsRefusedFirst) {
  test::TempDir dir("limits_link");
  const std::string link = dir.file("l.h5");
  std::filesystem::create_symlink("nosuch/out.h5", link);
  try {
    refuse_unwritable_outputs({{"-o", link}}, {});
    ADD_FAILURE() << "not refused";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.where().file, link);
    EXPECT_NE(e.message().find("a symbolic link into a folder that does not exist"), std::string::npos) << e.message();
  }
  std::filesystem::create_directories(dir.file("nosuch"));
  EXPECT_NO_THROW(refuse_unwritable_outputs({{"-o", link}}, {}));
}

// Export places refused before the run: a folder to be made below a file,
// and a tow_<i> file linked to an input (found only when written until
// 0.4.15, after -o; the input stayed intact). Nothing is written.
TEST(RunLimits, ExportPlacesThatCannotBeWrittenAreRefusedFirst) {
  test::TempDir dir("limits_export");
  const std::string in = dir.file("in");
  std::filesystem::create_directories(in);
  for (const std::string& f : test::texgen_files("plain_weave_2x2", 4)) {
    std::filesystem::copy_file(f, in + "/" + std::filesystem::path(f).filename().string());
  }
  const std::string first = test::texgen_files("plain_weave_2x2", 4)[0];
  const std::string ext = std::filesystem::path(first).extension().string().substr(1);
  std::ofstream(dir.file("afile")) << "x";
  test::CliResult r = test::run_program(RVE_CLI, dir, {"repair", in, "-o", dir.file("o.h5"), "--export-dir",
                                                       dir.file("afile/sub"), "-q"});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("which is not a folder (--export-dir)"), std::string::npos) << r.err;
  std::filesystem::create_directories(dir.file("ex"));
  const std::string input = in + "/" + std::filesystem::path(first).filename().string();
  const std::string before = test::read_bytes(input);
  std::filesystem::create_symlink(input, dir.file("ex/tow_0." + ext));
  r = test::run_program(RVE_CLI, dir, {"repair", in, "-o", dir.file("o.h5"), "--export-dir", dir.file("ex"),
                                       "--export-format", ext, "-q"});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("refusing to overwrite an input file (--export-dir)"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("o.h5")));
  EXPECT_EQ(test::read_bytes(input), before);
}

TEST(RunLimits, MoreMemoryThanAvailableIsWarnedOf) {
  EXPECT_TRUE(warn_if_short_of_memory(std::numeric_limits<uint64_t>::max() / 2, "a test"));
  EXPECT_FALSE(warn_if_short_of_memory(1, "a test"));
}

TEST(RunLimits, ATriangleTargetBeyondTheGeneratorIsAUsageErrorAndWritesNothing) {
  test::TempDir dir("limits_target");
  const test::CliResult r =
      test::run_program(RVE_CLI, dir, {"generate", "--triangles", "1000000000000", "-o", dir.file("r.h5")});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("beyond what the generator makes of this weave: at most about"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("r.h5")));
  // Written as a float ("1e12" was CLI11's "could not convert" until 0.4.15).
  const test::CliResult f = test::run_program(RVE_CLI, dir, {"generate", "--triangles", "1e12", "-o", dir.file("r.h5")});
  EXPECT_EQ(f.rc, 1) << f.err;
  EXPECT_NE(f.err.find("1000000000000 is beyond what the generator makes"), std::string::npos) << f.err;
  // Within reach: the RVE is made, about as large as asked.
  const test::CliResult ok = test::run_program(
      RVE_CLI, dir, {"generate", "--weave", "plain", "--triangles", "2e4", "-o", dir.file("s.h5"), "--json",
                     dir.file("s.json"), "-q"});
  ASSERT_EQ(ok.rc, 0) << ok.err;
  EXPECT_NEAR(static_cast<double>(test::read_json_file(dir.file("s.json"))["triangles"].get<int64_t>()), 20000.0,
              4000.0);
}

}  // namespace
}  // namespace rve::cli
