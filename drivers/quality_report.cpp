#include "drivers/quality_report.h"

#include "core/quality.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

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

namespace {

// What one tow adds to an RveQuality (merged in tow order, so the figures do
// not depend on the threads; the percentiles are values of the multiset).
struct Part {
  RveQuality q;
  std::vector<double> aspects;
  double min_angle = 180, max_angle = 0, max_aspect = 0;
};

void add(Part& p, const QualityMetrics& m, int32_t f) {
  const double a = m.aspect(f), lo = m.min_angle(f), hi = m.max_angle(f);
  ++p.q.triangles;
  if (std::isinf(a)) ++p.q.degenerate;
  p.aspects.push_back(a);
  p.min_angle = std::min(p.min_angle, lo);
  p.max_angle = std::max(p.max_angle, hi);
  p.max_aspect = std::max(p.max_aspect, a);
  for (int k = 0; k < 3; ++k) p.q.aspect_above[k] += a > kAspectThresholds[k];
  for (int k = 0; k < 2; ++k) p.q.min_angle_below[k] += lo < kMinAngleThresholds[k];
  ++p.q.aspect_histogram[bin_of(kAspectBinEdges, a)];
  ++p.q.min_angle_histogram[bin_of(kMinAngleBinEdges, lo)];
}

Part new_part() {
  Part p;
  p.q.aspect_histogram.assign(kNumBins, 0);
  p.q.min_angle_histogram.assign(kNumBins, 0);
  return p;
}

RveQuality merge(std::vector<Part>& parts) {
  Part all = new_part();
  size_t n = 0;
  for (const Part& p : parts) n += p.aspects.size();
  all.aspects.reserve(n);
  for (Part& p : parts) {
    all.q.triangles += p.q.triangles;
    all.q.degenerate += p.q.degenerate;
    for (int k = 0; k < 3; ++k) all.q.aspect_above[k] += p.q.aspect_above[k];
    for (int k = 0; k < 2; ++k) all.q.min_angle_below[k] += p.q.min_angle_below[k];
    for (int b = 0; b < kNumBins; ++b) {
      all.q.aspect_histogram[b] += p.q.aspect_histogram[b];
      all.q.min_angle_histogram[b] += p.q.min_angle_histogram[b];
    }
    all.min_angle = std::min(all.min_angle, p.min_angle);
    all.max_angle = std::max(all.max_angle, p.max_angle);
    all.max_aspect = std::max(all.max_aspect, p.max_aspect);
    all.aspects.insert(all.aspects.end(), p.aspects.begin(), p.aspects.end());
    std::vector<double>().swap(p.aspects);
  }
  RveQuality q = std::move(all.q);
  if (q.triangles == 0) return q;
  q.min_angle_deg = all.min_angle;
  q.max_angle_deg = all.max_angle;
  q.max_aspect_ratio = all.max_aspect;
  q.p50_aspect_ratio = percentile_nearest_rank(all.aspects, 1, 2);
  q.p99_aspect_ratio = percentile_nearest_rank(all.aspects, 99, 100);
  q.p999_aspect_ratio = percentile_nearest_rank(all.aspects, 999, 1000);
  return q;
}

}  // namespace

RveQuality rve_quality(const std::vector<const Tow*>& tows, const std::vector<std::vector<char>>& ring) {
  std::vector<Part> parts(tows.size());
  tbb::enumerable_thread_specific<QualityMetrics> metrics;
  tbb::parallel_for(size_t(0), tows.size(), [&](size_t t) {
    parts[t] = new_part();
    if (tows[t]->triangles.empty()) return;
    QualityMetrics& m = metrics.local();
    m.compute(*tows[t]);
    for (int32_t f = 0; f < m.size(); ++f) {
      if (ring.empty() || ring[t][f]) add(parts[t], m, f);
    }
  });
  return merge(parts);
}

RepairQuality repair_quality(const std::vector<Tow>& tows_in, const std::vector<const Tow*>& tows_out,
                             const std::vector<std::vector<int32_t>>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect) {
  const size_t nt = tows_out.size();
  std::vector<Part> in(nt), out(nt), near(nt);
  std::vector<int64_t> fresh(nt, 0), above(nt, 0);
  tbb::enumerable_thread_specific<std::array<QualityMetrics, 2>> metrics;
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    in[t] = new_part(), out[t] = new_part(), near[t] = new_part();
    auto& [mi, mo] = metrics.local();
    if (!tows_in[t].triangles.empty()) {
      mi.compute(tows_in[t]);
      for (int32_t f = 0; f < mi.size(); ++f) add(in[t], mi, f);
    }
    if (tows_out[t]->triangles.empty()) return;
    mo.compute(*tows_out[t]);
    for (int32_t f = 0; f < mo.size(); ++f) {
      add(out[t], mo, f);
      if (ring[t][f]) add(near[t], mo, f);
      fresh[t] += mo.min_angle(f) < 5 && mi.min_angle(parent[t][f]) >= 5;
      above[t] += mo.aspect(f) > max_aspect;
    }
  });
  RepairQuality r;
  r.input = merge(in);
  r.output = merge(out);
  r.output_ring = merge(near);
  for (size_t t = 0; t < nt; ++t) r.new_min_angle_below_5 += fresh[t], r.triangles_above_max_aspect += above[t];
  return r;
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
