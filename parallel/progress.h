// Progress within one parallel stage (a ProgressFn, parallel/detect.h, is
// called from the thread that runs the stage only): TBB tasks add what they
// finished from any thread; the stage's own thread, which takes part in the
// work, reports the count when it finishes a piece of its own, at most every
// 50 ms. So a long stage moves the CLI's bar (or its periodic log line) as it
// goes, not only at its end, and no callback runs on a worker thread.
#pragma once

#include "parallel/detect.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>

namespace rve::parallel {

class StageProgress {
 public:
  // Reports (stage, 0, total) at once.
  StageProgress(const ProgressFn& fn, std::string stage, int64_t total)
      : fn_(fn), stage_(std::move(stage)), total_(total), owner_(std::this_thread::get_id()) {
    if (fn_) fn_(stage_, 0, total_);
    next_ = std::chrono::steady_clock::now() + kEvery;
  }
  StageProgress(const StageProgress&) = delete;
  StageProgress& operator=(const StageProgress&) = delete;

  // n more pieces done (any thread).
  void add(int64_t n = 1) {
    const int64_t now_done = done_.fetch_add(n, std::memory_order_relaxed) + n;
    if (!fn_ || std::this_thread::get_id() != owner_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_) return;
    next_ = now + kEvery;
    fn_(stage_, std::min(now_done, total_), total_);
  }
  // Reports (stage, total, total): the stage is over.
  void finish() {
    if (fn_) fn_(stage_, total_, total_);
  }

 private:
  static constexpr std::chrono::milliseconds kEvery{50};
  const ProgressFn& fn_;
  const std::string stage_;
  const int64_t total_;
  const std::thread::id owner_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point next_;  // (the owner's alone)
};

}  // namespace rve::parallel
