// Progress within a parallel stage (parallel/progress.h): the callback runs
// on the stage's own thread only, starts at 0 and ends at the total, never
// goes back, and reports while a long stage is still running.
#include "parallel/progress.h"

#include "parallel/detect.h"
#include "parallel/generate.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <map>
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

// detect() reports its broad phase per tow and per tow pair and its depths
// per pair (not only at their ends), each stage from 0 to its total, on the
// calling thread, in the pipeline's order.
TEST(StageProgress, DetectReportsEveryStageFromStartToEnd) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  WeaveParams p;
  p.warp_count = p.weft_count = 4;
  p.sections_per_spacing = 4;
  p.points_per_section = 8;
  const std::vector<Tow> tows = generate_rve(p).tows;
  std::vector<Call> calls;
  const ProgressFn fn = [&](const std::string& stage, int64_t done, int64_t total) {
    calls.push_back({stage, done, total, std::this_thread::get_id()});
  };
  const DetectResult r = detect(tows, {}, fn);
  ASSERT_GT(r.intersecting_pairs(), 0);
  std::vector<std::string> order;
  std::map<std::string, std::vector<Call>> by;
  for (const Call& c : calls) {
    EXPECT_EQ(c.thread, std::this_thread::get_id()) << c.stage;
    if (order.empty() || order.back() != c.stage) order.push_back(c.stage);
    by[c.stage].push_back(c);
  }
  EXPECT_EQ(order, (std::vector<std::string>{"broad phase", "broad phase: tow pairs", "narrow phase", "curves", "depth"}));
  for (const auto& [stage, cs] : by) {
    EXPECT_EQ(cs.front().done, 0) << stage;
    EXPECT_EQ(cs.back().done, cs.back().total) << stage;
    for (size_t k = 1; k < cs.size(); ++k) {
      EXPECT_GE(cs[k].done, cs[k - 1].done) << stage;
      EXPECT_EQ(cs[k].total, cs[0].total) << stage;
    }
  }
  // The totals: every tow (its tree and self-check), every candidate tow
  // pair, the pairs whose depth is computed (the crossing ones: closed tows).
  EXPECT_EQ(by["broad phase"].back().total, static_cast<int64_t>(tows.size()));
  EXPECT_EQ(by["broad phase: tow pairs"].back().total, r.candidate_tow_pairs);
  EXPECT_EQ(by["depth"].back().total, r.intersecting_pairs());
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
