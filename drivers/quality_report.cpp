#include "drivers/quality_report.h"

#include "core/error.h"
#include "core/quality.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <span>

namespace rve::cli {

namespace {

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// The angle thresholds as cotangents, so that no triangle needs trigonometry
// (an angle is below a threshold when its cotangent is above the threshold's).
struct CotEdges {
  std::array<double, 2> below{};  // cot of kMinAngleThresholds
  CotEdges() {
    for (int k = 0; k < 2; ++k) below[k] = cot_of_deg(kMinAngleThresholds[k]);
  }
};
const CotEdges& cot_edges() {
  static const CotEdges e;
  return e;
}

// What one tow adds to an RveQuality (merged in tow order, so the figures do
// not depend on the threads; the percentiles are values of the multiset).
struct Part {
  RveQuality q;
  std::vector<double> aspects;
  double cot_of_min = -kInf, cot_of_max = kInf, max_aspect = 0;  // of the smallest and largest angle
};

void add(Part& p, const QualityMetrics& m, int32_t f) {
  const CotEdges& e = cot_edges();
  const double a = m.aspect(f), lo = m.cot_min(f), hi = m.cot_max(f);
  ++p.q.triangles;
  if (std::isinf(a)) ++p.q.degenerate;
  p.aspects.push_back(a);
  p.cot_of_min = std::max(p.cot_of_min, lo);
  p.cot_of_max = std::min(p.cot_of_max, hi);
  p.max_aspect = std::max(p.max_aspect, a);
  for (int k = 0; k < 3; ++k) p.q.aspect_above[k] += a > kAspectThresholds[k];
  for (int k = 0; k < 2; ++k) p.q.min_angle_below[k] += lo > e.below[k];
  ++p.q.aspect_histogram[aspect_bin(a)];
  ++p.q.min_angle_histogram[min_angle_bin(lo)];
}

Part new_part() {
  Part p;
  p.q.aspect_histogram.assign(kNumBins, 0);
  p.q.min_angle_histogram.assign(kNumBins, 0);
  return p;
}

RveQuality merge(std::vector<Part>& parts) {
  Part all = new_part();
  std::vector<std::span<const double>> aspects;
  for (Part& p : parts) {
    all.q.triangles += p.q.triangles;
    all.q.degenerate += p.q.degenerate;
    for (int k = 0; k < 3; ++k) all.q.aspect_above[k] += p.q.aspect_above[k];
    for (int k = 0; k < 2; ++k) all.q.min_angle_below[k] += p.q.min_angle_below[k];
    for (int b = 0; b < kNumBins; ++b) {
      all.q.aspect_histogram[b] += p.q.aspect_histogram[b];
      all.q.min_angle_histogram[b] += p.q.min_angle_histogram[b];
    }
    all.cot_of_min = std::max(all.cot_of_min, p.cot_of_min);
    all.cot_of_max = std::min(all.cot_of_max, p.cot_of_max);
    all.max_aspect = std::max(all.max_aspect, p.max_aspect);
    aspects.emplace_back(p.aspects);
  }
  RveQuality q = std::move(all.q);
  if (q.triangles == 0) return q;
  q.min_angle_deg = angle_from_cot_deg(all.cot_of_min);
  q.max_angle_deg = angle_from_cot_deg(all.cot_of_max);
  q.max_aspect_ratio = all.max_aspect;
  const int64_t n = q.triangles;
  const int64_t ranks[3] = {nearest_rank(n, 1, 2) - 1, nearest_rank(n, 99, 100) - 1, nearest_rank(n, 999, 1000) - 1};
  const std::vector<double> v = select_union_ranks(aspects, ranks);
  q.p50_aspect_ratio = v[0];
  q.p99_aspect_ratio = v[1];
  q.p999_aspect_ratio = v[2];
  for (Part& p : parts) std::vector<double>().swap(p.aspects);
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
                             const std::vector<const std::vector<int32_t>*>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect,
                             const std::vector<const std::vector<int32_t>*>& source) {
  const size_t nt = tows_out.size();
  if (tows_in.size() != nt || parent.size() != nt || ring.size() != nt) {
    throw Error("repair quality: the input and output tows do not match");
  }
  std::vector<Part> in(nt), out(nt), near(nt);
  std::vector<int64_t> fresh(nt, 0), above(nt, 0);
  const double cot5 = cot_edges().below[0];  // under 5 degrees: a cotangent above cot5
  // The input first: its figures, and per input triangle whether it is under
  // 5 degrees (an output triangle's parent may belong to another tow).
  std::vector<std::vector<char>> below5(nt);
  tbb::enumerable_thread_specific<QualityMetrics> metrics;
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    in[t] = new_part();
    if (tows_in[t].triangles.empty()) return;
    QualityMetrics& mi = metrics.local();
    mi.compute(tows_in[t]);
    below5[t].resize(mi.size());
    in[t].aspects.reserve(mi.size());
    for (int32_t f = 0; f < mi.size(); ++f) {
      add(in[t], mi, f);
      below5[t][f] = !(mi.cot_min(f) <= cot5);  // a degenerate parent (NaN) counts as under
    }
  });
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    out[t] = new_part(), near[t] = new_part();
    if (tows_out[t]->triangles.empty()) return;
    QualityMetrics& mo = metrics.local();
    mo.compute(*tows_out[t]);
    out[t].aspects.reserve(mo.size());
    const std::vector<int32_t>* src = t < source.size() && source[t] && !source[t]->empty() ? source[t] : nullptr;
    for (int32_t f = 0; f < mo.size(); ++f) {
      add(out[t], mo, f);
      if (ring[t][f]) add(near[t], mo, f);
      const size_t from = src ? static_cast<size_t>((*src)[f]) : t;
      fresh[t] += mo.cot_min(f) > cot5 && !below5[from][(*parent[t])[f]];
      above[t] += mo.aspect(f) > max_aspect;
    }
  });
  RepairQuality r;
  tbb::parallel_invoke([&] { r.input = merge(in); }, [&] { r.output = merge(out); },
                       [&] { r.output_ring = merge(near); });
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
