// Broad phase on a synthetic 4.5 M-triangle RVE: 100 tubes along x and 100
// along y in a grid, the y layer lowered so that every x tube dips 0.05 into
// every y tube at their crossing (10 000 crossing tow pairs, a few % of the
// triangles near a crossing). Measures the BVH build, rtcCollide and the total
// at build quality LOW / MEDIUM / HIGH and at 1 and 2 threads, plus one run
// with self pairs.
//
//   bench_broad_phase [--benchmark_format=json] [--benchmark_filter=...]
//
// Counters: bvh_s and collide_s (seconds per run, the total is the reported
// time), tow_pairs (tow pairs whose boxes overlap), candidates (triangle
// pairs), embree (pairs Embree reported before the double-box check),
// near_pct (percentage of triangles in at least one candidate).
#include "parallel/broad_phase.h"

#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace {

using rve::Tow;
using rve::Vec3;
using rve::parallel::BroadPhaseOptions;
using rve::parallel::BroadPhaseResult;
using rve::parallel::BvhQuality;

constexpr int kTubesPerLayer = 100;
constexpr double kPitch = 1.0;
constexpr double kRadius = 0.2;
constexpr double kLayerGap = 2 * kRadius - 0.05;  // interpenetration depth 0.05
constexpr int kSegments = 16;                     // around the tube
constexpr int kRings = 700;                       // along the tube

// Closed tube of radius kRadius along `axis` (0: x, 1: y) through `center`,
// from 0 to kTubesPerLayer * kPitch, capped by triangle fans.
Tow make_tube(int axis, const Vec3& center, const std::string& name) {
  Tow t;
  t.name = name;
  const double length = kTubesPerLayer * kPitch;
  const int u = axis;      // along
  const int v = 1 - axis;  // across, in the layer
  const int w = 2;         // up
  t.vertices.reserve(size_t{kRings + 1} * kSegments + 2);
  t.triangles.reserve(size_t{2} * kSegments * kRings + 2 * kSegments);
  for (int k = 0; k <= kRings; ++k) {
    for (int s = 0; s < kSegments; ++s) {
      const double phi = 2 * std::numbers::pi * s / kSegments;
      Vec3 p = center;
      p[u] = length * k / kRings;
      p[v] += kRadius * std::cos(phi);
      p[w] += kRadius * std::sin(phi);
      t.vertices.push_back(p);
    }
  }
  auto id = [](int k, int s) { return k * kSegments + (s % kSegments); };
  for (int k = 0; k < kRings; ++k) {
    for (int s = 0; s < kSegments; ++s) {
      t.triangles.push_back({id(k, s), id(k + 1, s), id(k + 1, s + 1)});
      t.triangles.push_back({id(k, s), id(k + 1, s + 1), id(k, s + 1)});
    }
  }
  for (int end = 0; end < 2; ++end) {
    Vec3 c = center;
    c[u] = end * length;
    t.vertices.push_back(c);
    const auto ci = static_cast<int32_t>(t.vertices.size() - 1);
    const int k = end * kRings;
    for (int s = 0; s < kSegments; ++s) {
      if (end == 0)
        t.triangles.push_back({ci, id(k, s + 1), id(k, s)});
      else
        t.triangles.push_back({ci, id(k, s), id(k, s + 1)});
    }
  }
  return t;
}

const std::vector<Tow>& rve_tows() {
  static const std::vector<Tow> tows = [] {
    std::vector<Tow> out;
    for (int i = 0; i < kTubesPerLayer; ++i) {
      out.push_back(make_tube(0, Vec3(0, (i + 0.5) * kPitch, 0), "x" + std::to_string(i)));
    }
    for (int j = 0; j < kTubesPerLayer; ++j) {
      out.push_back(make_tube(1, Vec3((j + 0.5) * kPitch, 0, kLayerGap), "y" + std::to_string(j)));
    }
    return out;
  }();
  return tows;
}

double near_percent(const std::vector<Tow>& tows, const BroadPhaseResult& r) {
  std::vector<std::vector<char>> hit(tows.size());
  int64_t total = 0;
  for (size_t i = 0; i < tows.size(); ++i) {
    hit[i].assign(tows[i].triangles.size(), 0);
    total += static_cast<int64_t>(tows[i].triangles.size());
  }
  for (const auto& c : r.pairs) {
    for (const auto& p : c.pairs) hit[c.tow_a][p.tri_a] = hit[c.tow_b][p.tri_b] = 1;
  }
  int64_t near = 0;
  for (const auto& h : hit) {
    for (char x : h) near += x;
  }
  return 100.0 * static_cast<double>(near) / static_cast<double>(total);
}

void BM_BroadPhase(benchmark::State& state) {
  const auto quality = static_cast<BvhQuality>(state.range(0));
  const auto threads = static_cast<size_t>(state.range(1));
  const bool self = state.range(2) != 0;
  tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
  const std::vector<Tow>& tows = rve_tows();
  const BroadPhaseOptions opt{.quality = quality, .self_pairs = self};
  double bvh = 0, collide = 0;
  BroadPhaseResult r;
  for (auto _ : state) {
    r = rve::parallel::broad_phase(tows, opt);
    state.SetIterationTime(r.bvh_seconds + r.collide_seconds);
    bvh += r.bvh_seconds;
    collide += r.collide_seconds;
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["bvh_s"] = bvh / n;
  state.counters["collide_s"] = collide / n;
  state.counters["tow_pairs"] = static_cast<double>(r.candidate_tow_pairs);
  state.counters["candidates"] = static_cast<double>(r.triangle_pairs);
  state.counters["embree"] = static_cast<double>(r.embree_pairs);
  state.counters["near_pct"] = near_percent(tows, r);
  int64_t triangles = 0;
  for (const Tow& t : tows) triangles += static_cast<int64_t>(t.triangles.size());
  state.counters["triangles"] = static_cast<double>(triangles);
  state.SetLabel(std::string(quality == BvhQuality::kLow      ? "LOW"
                             : quality == BvhQuality::kMedium ? "MEDIUM"
                                                              : "HIGH") +
                 (self ? " self" : "") + " threads=" + std::to_string(threads));
}

// Args: quality (0 LOW, 1 MEDIUM, 2 HIGH), threads, self pairs.
BENCHMARK(BM_BroadPhase)
    ->ArgsProduct({{0, 1, 2}, {1, 2}, {0}})
    ->Args({0, 2, 1})
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
