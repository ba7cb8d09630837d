// Progress within a parallel stage (parallel/progress.h): the callback runs
// on the stage's own thread only, starts at 0 and ends at the total, never
// goes back, and reports while a long stage is still running.
#include "parallel/progress.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <chrono>
#include <thread>
#include <vector>

namespace rve::parallel {
namespace {

struct Call {
  std::string stage;
  int64_t done, total;
  std::thread::id thread;
};

TEST(StageProgress, ReportsFromItsOwnThreadInOrderWhileTheStageRuns) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  std::vector<Call> calls;  // (only ever appended to from this thread: checked below)
  const ProgressFn fn = [&](const std::string& stage, int64_t done, int64_t total) {
    calls.push_back({stage, done, total, std::this_thread::get_id()});
  };
  constexpr int64_t kPieces = 40;
  {
    StageProgress p(fn, "a stage", kPieces);
    tbb::parallel_for(int64_t(0), kPieces, [&](int64_t) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // 40 x 10 ms on 2 threads: ~200 ms
      p.add();
    });
    p.finish();
  }
  ASSERT_GE(calls.size(), 3u);  // the start, at least one on the way (every 50 ms), the end
  EXPECT_EQ(calls.front().done, 0);
  EXPECT_EQ(calls.back().done, kPieces);
  bool between = false;
  for (size_t k = 0; k < calls.size(); ++k) {
    EXPECT_EQ(calls[k].thread, std::this_thread::get_id());
    EXPECT_EQ(calls[k].stage, "a stage");
    EXPECT_EQ(calls[k].total, kPieces);
    if (k > 0) EXPECT_GE(calls[k].done, calls[k - 1].done);
    between = between || (calls[k].done > 0 && calls[k].done < kPieces);
  }
  EXPECT_TRUE(between);
}

TEST(StageProgress, WithoutACallbackItOnlyCounts) {
  const ProgressFn none;
  StageProgress p(none, "quiet", 3);
  tbb::parallel_for(0, 3, [&](int) { p.add(); });
  p.finish();  // (nothing to call: no crash)
  SUCCEED();
}

}  // namespace
}  // namespace rve::parallel
