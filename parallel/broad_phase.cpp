#include "parallel/broad_phase.h"

#include "parallel/progress.h"
#include "parallel/tow_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <limits>
#include <string>
#include <vector>

namespace rve::parallel {
namespace detail {

std::string tow_label(const std::vector<Tow>& tows, size_t i) {
  return tows[i].name.empty() ? "#" + std::to_string(i) : tows[i].name;
}

ErrorContext tow_context(std::string tow, std::optional<int64_t> element,
                         std::string element_kind) {
  ErrorContext where;
  where.tow = std::move(tow);
  where.element = element;
  where.element_kind = std::move(element_kind);
  return where;
}

// Checks one tow and returns the box of its triangles. Each used vertex is
// checked, so bad unused vertices do not matter. Two passes: the indices,
// marking the vertices they name, then each marked vertex once (a vertex is
// used by ~6 triangles: checking it per use read every vertex 6 times).
// The first bad index in triangle order is reported, else the first bad used
// vertex in vertex order.
Box3 checked_tow_box(const Tow& tow, const std::string& label) {
  if (tow.triangles.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("more than 2^31-1 triangles", tow_context(label));
  }
  const int64_t nv = static_cast<int64_t>(tow.vertices.size());
  thread_local std::vector<uint8_t> used;
  used.assign(tow.vertices.size(), 0);
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    const Tri& t = tow.triangles[f];
    for (int32_t v : t) {
      if (v < 0 || v >= nv) {
        throw Error(
            "vertex index " + std::to_string(v) + " out of range [0, " + std::to_string(nv) + ")",
            tow_context(label, static_cast<int64_t>(f), "triangle"));
      }
    }
    used[t[0]] = used[t[1]] = used[t[2]] = 1;
  }
  Box3 box;
  for (int64_t v = 0; v < nv; ++v) {
    if (!used[v]) continue;
    const Vec3& p = tow.vertices[v];
    // One comparison per coordinate rejects NaN, infinities and values
    // Embree's float boxes cannot hold.
    if (!(std::abs(p.x()) <= kFloatMax && std::abs(p.y()) <= kFloatMax && std::abs(p.z()) <= kFloatMax)) {
      throw Error("coordinate not finite or beyond float range", tow_context(label, v, "vertex"));
    }
    box.extend(p);
  }
  return box;
}

}  // namespace detail

namespace {

using Clock = std::chrono::steady_clock;
using detail::checked_tow_box;
using detail::FirstError;
using detail::kFloatMax;
using detail::tow_context;
using detail::tow_label;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Boxes of the tows with need[i] set (others stay empty); throws the error of
// the first bad tow.
std::vector<Box3> checked_tow_boxes(const std::vector<Tow>& tows, const std::vector<char>& need) {
  std::vector<Box3> boxes(tows.size());
  FirstError error;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, tows.size()), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      if (!need[i]) continue;
      try {
        boxes[i] = checked_tow_box(tows[i], tow_label(tows, i));
      } catch (...) {
        error.record(static_cast<int64_t>(i), std::current_exception());
      }
    }
  });
  error.rethrow_if_any();
  return boxes;
}

// Shared by both entry points. `listed`: the caller's pairs (sorted, unique,
// indices checked; need[i] set for every tow they name), or null for all
// pairs from the tow boxes (need[i] set for every tow).
BroadPhaseResult run(const std::vector<Tow>& tows, const std::vector<TowPair>* listed,
                     const std::vector<char>& need, const BroadPhaseOptions& opt,
                     std::vector<detail::SelfHits>* self_hits = nullptr, const ProgressFn& progress = {}) {
  BroadPhaseResult out;
  Clock::time_point t0 = Clock::now();
  const std::vector<Box3> boxes = checked_tow_boxes(tows, need);
  out.bvh_seconds = seconds_since(t0);

  t0 = Clock::now();
  std::vector<TowPair> pairs;
  if (listed) {
    pairs = *listed;
  } else {
    pairs = overlapping_box_pairs(boxes);
    if (opt.self_pairs) {
      for (size_t i = 0; i < tows.size(); ++i) {
        const auto t = static_cast<int32_t>(i);
        if (tows[i].triangles.size() >= 2) pairs.push_back({t, t});
      }
      std::sort(pairs.begin(), pairs.end());
    }
  }
  // Pairs that cannot have candidates need no rtcCollide (and Embree refuses
  // to collide an empty scene).
  std::erase_if(pairs, [&](const TowPair& p) {
    const size_t na = tows[p.tow_a].triangles.size();
    return p.tow_a == p.tow_b ? na < 2 : (na == 0 || tows[p.tow_b].triangles.empty());
  });
  // Excluded tows: listed (distinct pairs), not collided.
  if (!opt.exclude.empty()) {
    if (opt.exclude.size() != tows.size()) throw Error("broad phase: the exclusion flags do not match the tows");
    std::erase_if(pairs, [&](const TowPair& p) {
      if (!opt.exclude[p.tow_a] && !opt.exclude[p.tow_b]) return false;
      if (p.tow_a != p.tow_b) out.excluded_pairs.push_back(p), ++out.candidate_tow_pairs;
      return true;
    });
  }
  std::vector<int32_t> self_ids;  // self pairs for self_check (with self_hits)
  std::vector<char> build(tows.size(), 0);
  for (const TowPair& p : pairs) {
    if (p.tow_a == p.tow_b) {
      ++out.self_tows;
      if (self_hits) {
        self_ids.push_back(p.tow_a);
        continue;
      }
    } else {
      ++out.candidate_tow_pairs;
    }
    build[p.tow_a] = build[p.tow_b] = 1;
  }
  if (self_hits) std::erase_if(pairs, [](const TowPair& p) { return p.tow_a == p.tow_b; });
  out.collide_seconds = seconds_since(t0);

  // Progress (with self_hits): the trees and self-check per tow, then the
  // pairs, each its stage; ticked from the tasks, reported by this thread.
  std::optional<StageProgress> per_tow, per_pair;
  const bool show = self_hits && progress;
  const std::function<void()> tick_tow = show ? std::function<void()>([&] { per_tow->add(); }) : nullptr;
  const std::function<void()> tick_pair = show ? std::function<void()>([&] { per_pair->add(); }) : nullptr;
  if (self_hits && opt.pair_engine == PairEngine::kEmbree) {
    t0 = Clock::now();
    if (show) per_tow.emplace(progress, "broad phase", static_cast<int64_t>(self_ids.size()));
    *self_hits = detail::self_check(tows, self_ids, nullptr, true, tick_tow);
    if (show) per_tow->finish();
    out.self_seconds = seconds_since(t0);
    out.collide_seconds += out.self_seconds;
  } else if (self_hits) {
    // The self-check's trees serve the pairs of distinct tows too (no Embree
    // scene): one tree per tow, built while its self-check runs.
    t0 = Clock::now();
    std::vector<detail::TowTree> trees;
    if (show) per_tow.emplace(progress, "broad phase", static_cast<int64_t>(detail::self_check_items(tows.size(), self_ids, build)));
    *self_hits = detail::self_check(tows, self_ids, build, trees, nullptr, true, tick_tow);
    if (show) per_tow->finish();
    const double self_s = seconds_since(t0);
    t0 = Clock::now();
    if (show) per_pair.emplace(progress, "broad phase: tow pairs", static_cast<int64_t>(pairs.size()));
    detail::collide_tow_trees(tows, trees, pairs, out, tick_pair);
    if (show) per_pair->finish();
    out.collide_seconds += self_s + seconds_since(t0);
    out.self_seconds = self_ids.empty() ? 0.0 : self_s;  // (no self pairs: only the pairs' trees)
    out.depth_trees = std::move(trees);
    return out;
  }
  t0 = Clock::now();
  std::vector<detail::TowGeometry> geometry;
  const std::vector<embree::SceneHandle> scenes =
      detail::build_tow_scenes(tows, build, geometry, opt.quality);
  out.bvh_seconds += seconds_since(t0);

  t0 = Clock::now();
  if (show) per_pair.emplace(progress, "broad phase: tow pairs", static_cast<int64_t>(pairs.size()));
  detail::collide_tow_pairs(tows, scenes, pairs, out, tick_pair);
  if (show) per_pair->finish();
  out.collide_seconds += seconds_since(t0);
  return out;
}

}  // namespace

float float_down(double x) noexcept { return detail::round_down(x); }
float float_up(double x) noexcept { return detail::round_up(x); }

std::vector<TowPair> overlapping_box_pairs(const std::vector<Box3>& boxes) {
  if (boxes.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("more than 2^31-1 boxes");
  }
  std::vector<int32_t> order;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Box3& b = boxes[i];
    if (b.min.array().isNaN().any() || b.max.array().isNaN().any()) {
      throw Error("box with a NaN coordinate", detail::tow_context("#" + std::to_string(i)));
    }
    if (!b.empty()) order.push_back(static_cast<int32_t>(i));
  }
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    const double xa = boxes[a].min.x(), xb = boxes[b].min.x();
    return xa < xb || (xa == xb && a < b);
  });
  std::vector<TowPair> out;
  for (size_t u = 0; u < order.size(); ++u) {
    const Box3& bi = boxes[order[u]];
    for (size_t w = u + 1; w < order.size() && boxes[order[w]].min.x() <= bi.max.x(); ++w) {
      const Box3& bj = boxes[order[w]];
      if (bi.min.y() <= bj.max.y() && bj.min.y() <= bi.max.y() && bi.min.z() <= bj.max.z() &&
          bj.min.z() <= bi.max.z()) {
        out.push_back({std::min(order[u], order[w]), std::max(order[u], order[w])});
      }
    }
  }
  // Sorted for determinism (the sweep order depends on coordinates).
  std::sort(out.begin(), out.end());
  return out;
}

BroadPhaseResult broad_phase(const std::vector<Tow>& tows, const BroadPhaseOptions& opt) {
  if (tows.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("more than 2^31-1 tows");
  }
  return run(tows, nullptr, std::vector<char>(tows.size(), 1), opt);
}

namespace {

// The checked, sorted list and the tows it names (broad_phase_for_pairs).
std::vector<TowPair> checked_list(const std::vector<Tow>& tows, const std::vector<TowPair>& tow_pairs,
                                  std::vector<char>& need) {
  if (tows.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("more than 2^31-1 tows");
  }
  const auto n = static_cast<int32_t>(tows.size());
  std::vector<TowPair> pairs = tow_pairs;
  need.assign(tows.size(), 0);
  for (const TowPair& p : pairs) {
    if (p.tow_a < 0 || p.tow_b >= n || p.tow_a > p.tow_b) {
      throw Error("tow pair (" + std::to_string(p.tow_a) + ", " + std::to_string(p.tow_b) +
                  ") not of the form 0 <= a <= b < " + std::to_string(n));
    }
    need[p.tow_a] = need[p.tow_b] = 1;
  }
  std::sort(pairs.begin(), pairs.end());
  if (auto d = std::adjacent_find(pairs.begin(), pairs.end()); d != pairs.end()) {
    throw Error("tow pair (" + std::to_string(d->tow_a) + ", " + std::to_string(d->tow_b) +
                ") listed twice");
  }
  return pairs;
}

}  // namespace

BroadPhaseResult broad_phase_for_pairs(const std::vector<Tow>& tows,
                                       const std::vector<TowPair>& tow_pairs,
                                       const BroadPhaseOptions& opt) {
  std::vector<char> need;
  const std::vector<TowPair> pairs = checked_list(tows, tow_pairs, need);
  return run(tows, &pairs, need, opt);
}

namespace detail {

BroadPhaseResult broad_phase_self_narrow(const std::vector<Tow>& tows, const std::vector<TowPair>* listed,
                                         const BroadPhaseOptions& opt, std::vector<SelfHits>& self_hits,
                                         const ProgressFn& progress) {
  if (!listed) {
    if (tows.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
      throw Error("more than 2^31-1 tows");
    }
    return run(tows, nullptr, std::vector<char>(tows.size(), 1), opt, &self_hits, progress);
  }
  std::vector<char> need;
  const std::vector<TowPair> pairs = checked_list(tows, *listed, need);
  return run(tows, &pairs, need, opt, &self_hits, progress);
}

}  // namespace detail

}  // namespace rve::parallel
