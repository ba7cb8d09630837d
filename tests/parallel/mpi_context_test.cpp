// MpiContext's collectives (parallel/mpi_context.h) under a real mpirun:
// this executable runs itself with `mpirun -np K` (K = 2, 3, --oversubscribe)
// and the probe test below then runs on every rank, checking every byte each
// rank receives from allgather and allgather_others against what the sender
// made. The messages cross the collectives' 4 MiB piece size: a part larger
// than two pieces (sent from where it lies), pieces that span several parts
// (sent through the staging buffer), empty parts, and empty messages.
//
// Outside mpirun the probe is skipped; needs `mpirun` on PATH for the rest.
#include "cli_run.h"
#include "test_common.h"

#include "parallel/mpi_context.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace rve::parallel {
namespace {

bool under_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr; }

// The byte at `offset` of rank r's message number m: a hash of all three, so
// a piece sent twice, dropped or out of place does not repeat the bytes it
// replaces (an affine pattern repeats every 256 bytes, as every piece does).
char pattern(int r, int m, size_t offset) {
  uint64_t z = (offset / 8) ^ (static_cast<uint64_t>(r) << 40) ^ (static_cast<uint64_t>(m) << 48);
  z += 0x9E3779B97F4A7C15ull;  // splitmix64
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<char>(z >> (8 * (offset % 8)));
}

// Rank r's parts for message m: sizes chosen so that, with 4 MiB pieces, one
// part spans more than two pieces and other pieces span several parts.
std::vector<size_t> part_sizes(int r, int m) {
  constexpr size_t MiB = size_t(1) << 20;
  switch (m) {
    case 0: return {};                                                          // nothing
    case 1: return {0, 0};                                                      // empty parts only
    case 2: return {64, 0, 96 * 3, 64, 96 * 1000};                              // one small piece
    case 3: return {64, 9 * MiB + 96 * static_cast<size_t>(r), 64, 3 * MiB, 0, 64, 5};  // large parts
    default: return {MiB - 1, 2, 3 * MiB + 1, 7, 4 * MiB, 1};                   // pieces across parts
  }
}

// Whether `got` is rank r's message m, byte for byte.
void expect_message(const std::vector<char>& got, int r, int m, const char* what) {
  size_t total = 0;
  for (size_t s : part_sizes(r, m)) total += s;
  EXPECT_EQ(got.size(), total) << what << " message " << m << " from rank " << r;
  size_t bad = 0;
  for (size_t i = 0; i < std::min(total, got.size()); ++i) bad += got[i] != pattern(r, m, i);
  EXPECT_EQ(bad, 0u) << "wrong bytes in " << what << " message " << m << " from rank " << r;
}

TEST(MpiCollectives, ProbeUnderMpirun) {
  if (!under_mpirun()) GTEST_SKIP() << "runs on the ranks of Ranks/MpiCollectivesRanks.EveryByteArrives";
  int argc = 1;
  char name[] = "mpi_collectives_test";
  char* args[] = {name, nullptr};
  char** argv = args;
  MpiContext mpi(&argc, &argv);
  EXPECT_TRUE(mpi.distributed());
  const int me = mpi.rank(), n = mpi.size();
  for (int m = 0; m < 5; ++m) {
    // allgather_others: the parts' concatenation from every other rank.
    std::vector<std::vector<char>> storage;
    std::vector<std::span<const char>> parts;
    size_t offset = 0;
    for (size_t s : part_sizes(me, m)) {
      std::vector<char> p(s);
      for (size_t i = 0; i < s; ++i) p[i] = pattern(me, m, offset + i);
      offset += s;
      storage.push_back(std::move(p));
    }
    for (const std::vector<char>& p : storage) parts.emplace_back(p.data(), p.size());
    const std::vector<std::vector<char>> got = mpi.allgather_others(parts);
    // (EXPECT only: a rank that left the loop early would leave the others
    // waiting in the next collective.)
    EXPECT_EQ(static_cast<int>(got.size()), n);
    for (int r = 0; r < n && r < static_cast<int>(got.size()); ++r) {
      if (r == me) {
        EXPECT_TRUE(got[r].empty()) << "own slot of message " << m;
      } else {
        expect_message(got[r], r, m, "allgather_others");
      }
    }
    // allgather: the same bytes as one buffer, every rank's slot filled.
    std::vector<char> mine(offset);
    for (size_t i = 0; i < offset; ++i) mine[i] = pattern(me, m, i);
    const std::vector<std::vector<char>> all = mpi.allgather(std::move(mine));
    EXPECT_EQ(static_cast<int>(all.size()), n);
    for (int r = 0; r < n && r < static_cast<int>(all.size()); ++r) expect_message(all[r], r, m, "allgather");
  }
  EXPECT_EQ(mpi.max(me), n - 1);
}

class MpiCollectivesRanks : public ::testing::TestWithParam<int> {};

TEST_P(MpiCollectivesRanks, EveryByteArrives) {
  if (under_mpirun()) GTEST_SKIP() << "(the ranks run the probe only)";
  if (std::system("command -v mpirun >/dev/null 2>&1") != 0) GTEST_SKIP() << "mpirun not found on PATH";
  // OpenMPI refuses to start as root without these (ctest sets them too).
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  test::TempDir dir("mpi_collectives");
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();  // (this test program)
  const test::CliResult r =
      test::run_program("timeout", dir,
                        {"120", "mpirun", "--oversubscribe", "-np", std::to_string(GetParam()), self,
                         "--gtest_filter=MpiCollectives.ProbeUnderMpirun", "--gtest_color=no"});
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  int passed = 0;  // one line per rank
  const std::string line = "[  PASSED  ] 1 test";
  for (size_t at = r.out.find(line); at != std::string::npos; at = r.out.find(line, at + 1)) ++passed;
  EXPECT_EQ(passed, GetParam()) << r.out;
}

INSTANTIATE_TEST_SUITE_P(Ranks, MpiCollectivesRanks, ::testing::Values(2, 3));

}  // namespace
}  // namespace rve::parallel
