#include "drivers/quality_report.h"

#include "core/quality.h"

#include <algorithm>
#include <cmath>
#include <span>

namespace rve::cli {

namespace {

int bin_of(const std::array<double, 10>& edges, double x) {
  // Bin i holds edges[i] <= x < edges[i + 1]; the ends are open (core/quality.h).
  int i = static_cast<int>(std::upper_bound(edges.begin() + 1, edges.end() - 1, x) - edges.begin()) - 1;
  return std::clamp(i, 0, kNumBins - 1);
}

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

}  // namespace

RveQuality rve_quality(const std::vector<const Tow*>& tows, const std::vector<std::vector<char>>& ring) {
  RveQuality q;
  q.aspect_histogram.assign(kNumBins, 0);
  q.min_angle_histogram.assign(kNumBins, 0);
  std::vector<double> aspects;
  double min_angle = 180, max_angle = 0, max_aspect = 0;
  QualityMetrics m;
  for (size_t t = 0; t < tows.size(); ++t) {
    if (tows[t]->triangles.empty()) continue;
    m.compute(*tows[t]);
    for (int32_t f = 0; f < m.size(); ++f) {
      if (!ring.empty() && !ring[t][f]) continue;
      const double a = m.aspect(f), lo = m.min_angle(f), hi = m.max_angle(f);
      ++q.triangles;
      if (std::isinf(a)) ++q.degenerate;
      aspects.push_back(a);
      min_angle = std::min(min_angle, lo);
      max_angle = std::max(max_angle, hi);
      max_aspect = std::max(max_aspect, a);
      for (int k = 0; k < 3; ++k) q.aspect_above[k] += a > kAspectThresholds[k];
      for (int k = 0; k < 2; ++k) q.min_angle_below[k] += lo < kMinAngleThresholds[k];
      ++q.aspect_histogram[bin_of(kAspectBinEdges, a)];
      ++q.min_angle_histogram[bin_of(kMinAngleBinEdges, lo)];
    }
  }
  if (q.triangles == 0) return q;
  q.min_angle_deg = min_angle;
  q.max_angle_deg = max_angle;
  q.max_aspect_ratio = max_aspect;
  q.p50_aspect_ratio = percentile_nearest_rank(aspects, 1, 2);
  q.p99_aspect_ratio = percentile_nearest_rank(aspects, 99, 100);
  q.p999_aspect_ratio = percentile_nearest_rank(aspects, 999, 1000);
  return q;
}

int64_t new_small_angle_triangles(const std::vector<Tow>& tows_in, const std::vector<const Tow*>& tows_out,
                                  const std::vector<std::vector<int32_t>>& parent) {
  int64_t n = 0;
  QualityMetrics mi, mo;
  for (size_t t = 0; t < tows_out.size(); ++t) {
    if (tows_out[t]->triangles.empty()) continue;
    mo.compute(*tows_out[t]);
    mi.compute(tows_in[t]);
    for (int32_t f = 0; f < mo.size(); ++f) {
      if (mo.min_angle(f) < 5 && mi.min_angle(parent[t][f]) >= 5) ++n;
    }
  }
  return n;
}

int64_t triangles_above_aspect(const std::vector<const Tow*>& tows, double max_aspect) {
  int64_t n = 0;
  QualityMetrics m;
  for (const Tow* tow : tows) {
    if (tow->triangles.empty()) continue;
    m.compute(*tow);
    for (int32_t f = 0; f < m.size(); ++f) n += m.aspect(f) > max_aspect;
  }
  return n;
}

nlohmann::json quality_json(const RveQuality& q) {
  return {{"triangles", q.triangles},
          {"degenerate", q.degenerate},
          {"min_angle_deg", q.min_angle_deg},
          {"max_angle_deg", q.max_angle_deg},
          {"max_aspect_ratio", finite_or_null(q.max_aspect_ratio)},
          {"p50_aspect_ratio", finite_or_null(q.p50_aspect_ratio)},
          {"p99_aspect_ratio", finite_or_null(q.p99_aspect_ratio)},
          {"p999_aspect_ratio", finite_or_null(q.p999_aspect_ratio)},
          {"aspect_above_5_10_100", {q.aspect_above[0], q.aspect_above[1], q.aspect_above[2]}},
          {"min_angle_below_5_10", {q.min_angle_below[0], q.min_angle_below[1]}},
          {"aspect_histogram", q.aspect_histogram},
          {"aspect_bin_edges", std::vector<double>(kAspectBinEdges.begin(), kAspectBinEdges.end() - 1)},
          {"min_angle_histogram", q.min_angle_histogram},
          {"min_angle_bin_edges", std::vector<double>(kMinAngleBinEdges.begin(), kMinAngleBinEdges.end())}};
}

}  // namespace rve::cli
