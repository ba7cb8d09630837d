// A hashed uniform grid over triangle boxes, for the exact "no new meeting"
// checks of the quality stage (parallel/improve.cpp) and the split stage
// (parallel/split_check.cpp): refs (the caller's indices) go into every cell
// their box covers (cell size h from the caller), a triangle over more than
// kMaxCells cells is kept aside (large()), and a coarse occupancy bitmap in
// front of the hashed lookups answers most misses from cache.
//
// Internal to the parallel module. A grid is filled and built by one thread
// and then read by many.
#pragma once

#include "core/types.h"
#include "parallel/tow_bvh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace rve::parallel::detail {

// A hashed uniform grid over some triangles (refs): each cell key maps to its
// run of refs; triangles over more than kMaxCells cells are kept aside.
class CellGrid {
 public:
  static constexpr int64_t kMaxCells = 64;
  struct Cells {
    int64_t lo[3], hi[3], n;
  };

  static constexpr int kCoarse = 2;            // coarse cell: 2^2 fine cells per axis
  static constexpr int kOccupancyBits = 21;    // 2^21-bit occupancy map (256 KiB)

  CellGrid(const Vec3& origin, double h)
      : origin_(origin), inv_h_(1.0 / h), occupied_(size_t{1} << (kOccupancyBits - 6), 0) {}

  // n saturates at kMaxCells + 1 (a box that far over the limit is large
  // either way), so it cannot overflow.
  Cells cells(const TriBox& b) const {
    Cells c;
    c.n = 1;
    for (int k = 0; k < 3; ++k) {
      c.lo[k] = cell(b.lo[k], k);
      c.hi[k] = cell(b.hi[k], k);
      c.n = std::min(c.n * (c.hi[k] - c.lo[k] + 1), kMaxCells + 1);
    }
    return c;
  }
  // Clamped to +-2^40 cells (monotone, so overlapping boxes keep overlapping
  // cell ranges): a coordinate far from the origin in cell units (a stray
  // vertex at 1e38 with cells of 0.01) overflowed the conversion and the
  // spans (undefined behaviour).
  int64_t cell(double x, int k) const {
    constexpr double kLimit = 0x1p40;
    return static_cast<int64_t>(std::clamp(std::floor((x - origin_[k]) * inv_h_), -kLimit, kLimit));
  }
  static uint64_t key(int64_t i, int64_t j, int64_t k) {
    return static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(j) * 0xC2B2AE3D27D4EB4Full ^
           static_cast<uint64_t>(k) * 0x165667B19E3779F9ull;
  }

  // Adds ref r with box b (before build()).
  void add(uint32_t r, const TriBox& b) {
    const Cells c = cells(b);
    if (c.n > kMaxCells) {
      large_.push_back(r);
      return;
    }
    all_.push_back(r);
    for (int64_t i = c.lo[0] >> kCoarse; i <= c.hi[0] >> kCoarse; ++i)
      for (int64_t j = c.lo[1] >> kCoarse; j <= c.hi[1] >> kCoarse; ++j)
        for (int64_t k = c.lo[2] >> kCoarse; k <= c.hi[2] >> kCoarse; ++k) {
          const uint64_t bit = key(i, j, k) >> (64 - kOccupancyBits);
          occupied_[bit >> 6] |= uint64_t{1} << (bit & 63);
        }
    for (int64_t i = c.lo[0]; i <= c.hi[0]; ++i)
      for (int64_t j = c.lo[1]; j <= c.hi[1]; ++j)
        for (int64_t k = c.lo[2]; k <= c.hi[2]; ++k) entries_.push_back({key(i, j, k), r});
  }

  void build() {
    // Entries grouped by key, each key's refs in the order they were added
    // (ascending: every caller adds its refs in order), as a sort on
    // (key, ref) would leave them; the runs in order of first appearance
    // (lookups go through the table, so their order reaches nothing). One
    // pass through an open-addressing table of the runs, then a stable
    // scatter: the parallel sort of the entries was 2.4 % of the quality
    // stage.
    const size_t n = entries_.size();
    std::vector<uint32_t> run_of(n);
    run_key_.clear();
    run_begin_.assign(1, 0);  // run r's count in run_begin_[r + 1], then the prefix sums
    cap_ = 16;
    table_.assign(cap_, -1);
    for (size_t e = 0; e < n; ++e) {
      const uint64_t kk = entries_[e].key;
      size_t sl = slot(kk);
      for (; table_[sl] >= 0 && run_key_[static_cast<size_t>(table_[sl])] != kk; sl = (sl + 1) & (cap_ - 1)) {
      }
      size_t r;
      if (table_[sl] >= 0) {
        r = static_cast<size_t>(table_[sl]);
      } else {
        r = run_key_.size();
        table_[sl] = static_cast<int64_t>(r);
        run_key_.push_back(kk);
        run_begin_.push_back(0);
        if (2 * run_key_.size() > cap_) rehash(2 * cap_);
      }
      run_of[e] = static_cast<uint32_t>(r);
      ++run_begin_[r + 1];
    }
    for (size_t r = 0; r < run_key_.size(); ++r) run_begin_[r + 1] += run_begin_[r];
    std::vector<size_t> cursor(run_begin_.begin(), run_begin_.end() - 1);
    refs_.resize(n);
    for (size_t e = 0; e < n; ++e) refs_[cursor[run_of[e]]++] = entries_[e].ref;
    std::vector<Entry>().swap(entries_);
  }

  // False when no ref lies in the coarse cells (4 x 4 x 4 fine cells) around
  // c: a test on a bitmap that stays in cache, before the hashed lookups.
  bool maybe(const Cells& c) const {
    for (int64_t i = c.lo[0] >> kCoarse; i <= c.hi[0] >> kCoarse; ++i)
      for (int64_t j = c.lo[1] >> kCoarse; j <= c.hi[1] >> kCoarse; ++j)
        for (int64_t k = c.lo[2] >> kCoarse; k <= c.hi[2] >> kCoarse; ++k) {
          const uint64_t bit = key(i, j, k) >> (64 - kOccupancyBits);
          if (occupied_[bit >> 6] >> (bit & 63) & 1) return true;
        }
    return false;
  }

  // Calls f(ref, cell i, j, k) for every ref in the cells of c.
  template <class F>
  void for_each(const Cells& c, F&& f) const {
    for (int64_t i = c.lo[0]; i <= c.hi[0]; ++i)
      for (int64_t j = c.lo[1]; j <= c.hi[1]; ++j)
        for (int64_t k = c.lo[2]; k <= c.hi[2]; ++k) {
          const uint64_t kk = key(i, j, k);
          for (size_t sl = slot(kk);; sl = (sl + 1) & (cap_ - 1)) {
            const int64_t run = table_[sl];
            if (run < 0) break;
            if (run_key_[run] != kk) continue;
            for (size_t e = run_begin_[run]; e < run_begin_[run + 1]; ++e) f(refs_[e], i, j, k);
            break;
          }
        }
  }
  const std::vector<uint32_t>& large() const { return large_; }
  const std::vector<uint32_t>& all() const { return all_; }
  bool empty() const { return all_.empty() && large_.empty(); }

 private:
  struct Entry {
    uint64_t key;
    uint32_t ref;
  };
  size_t slot(uint64_t k) const { return static_cast<size_t>((k ^ (k >> 29)) * 0xBF58476D1CE4E5B9ull >> 20) & (cap_ - 1); }
  void rehash(size_t cap) {
    cap_ = cap;
    table_.assign(cap_, -1);
    for (size_t r = 0; r < run_key_.size(); ++r) {
      size_t sl = slot(run_key_[r]);
      while (table_[sl] >= 0) sl = (sl + 1) & (cap_ - 1);
      table_[sl] = static_cast<int64_t>(r);
    }
  }
  Vec3 origin_;
  double inv_h_;
  std::vector<Entry> entries_;  // (until build())
  std::vector<uint32_t> refs_;  // the refs by run (after build())
  std::vector<uint32_t> large_, all_;
  std::vector<size_t> run_begin_;
  std::vector<uint64_t> run_key_;
  std::vector<int64_t> table_;
  size_t cap_ = 16;
  std::vector<uint64_t> occupied_;
};

}  // namespace rve::parallel::detail
