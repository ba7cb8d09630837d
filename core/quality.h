// Element quality of triangle meshes: per-triangle metrics and summaries per
// tow or for a subset of its triangles (e.g. the ring around the curves), so
// that meshes before and after a repair can be compared.
//
// Per triangle (a, b, c the side lengths, A the area, R and r the circum- and
// inradius):
//   aspect         R / (2 r) = a b c (a + b + c) / (16 A^2): 1 for an
//                  equilateral triangle, growing without bound for needles
//                  and caps, +inf when degenerate
//   min_angle      smallest interior angle, degrees (opposite the shortest side)
//   max_angle      largest interior angle, degrees (opposite the longest side)
//   relative_area  A over the median A of the tow's triangles
// A triangle whose floating-point cross product is zero (repeated or
// collinear corners, or an area below the double range) is degenerate:
// aspect +inf, min angle 0, max angle 180, area 0. (Validation decides
// degeneracy exactly; quality is a floating-point measure.) When the tow's
// median area is 0, relative areas are 0 for zero-area triangles and +inf for
// the others.
//
// Angles are kept as cotangents (dot product over cross-product norm), which
// decrease strictly with the angle; summaries select and bin on those and
// convert only the reported values to degrees, so no per-triangle arctangent
// is needed.
//
// Summaries:
//   percentiles    nearest rank: of n values sorted ascending x_1 <= ... <= x_n,
//                  the p-th percentile is x_k with k = max(1, ceil(p n / 100)),
//                  computed in integers (p = 99.9 as 999 / 1000)
//   histograms     fixed bin edges (the k*BinEdges constants below), so two
//                  histograms of any two meshes are comparable; bin i counts
//                  edges[i] <= x < edges[i + 1], except that the first bin also
//                  takes everything below edges[1] and the last everything at or
//                  above edges[n - 2] (open-ended)
//   thresholds     aspect > 5, 10, 100; min angle < 5, 10 degrees
//
// Cost: compute() is one pass with no transcendental functions; summarize()
// is about three passes over the selected triangles (an exact radix
// selection for the percentiles). QualityMetrics keeps its buffers, so
// re-using one object (one per thread) allocates once.
//
// Thread-safety: QualityMetrics is not shared between threads; distinct
// objects are independent. triangle_quality is pure.
#pragma once

#include "core/rve.h"

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace rve {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline constexpr std::array<double, 10> kAspectBinEdges = {1, 1.2, 1.5, 2, 3, 5, 10, 100, 1000, kInf};
inline constexpr std::array<double, 10> kMinAngleBinEdges = {0, 1, 5, 10, 15, 20, 30, 40, 50, 60};
inline constexpr std::array<double, 10> kMaxAngleBinEdges = {60, 70, 80, 90, 100, 120, 150, 170, 179, 180};
inline constexpr std::array<double, 10> kRelativeAreaBinEdges = {0, 0.01, 0.1, 0.25, 0.5, 1, 2, 4, 10, kInf};
inline constexpr int kNumBins = 9;

// The metrics of one triangle (see above).
struct TriangleQuality {
  double aspect = 1;
  double min_angle = 60;  // degrees
  double max_angle = 60;  // degrees
  double area = 0;
};

// Quality of triangle (a, b, c). Precondition: finite coordinates.
TriangleQuality triangle_quality(const Vec3& a, const Vec3& b, const Vec3& c);

// What QualityMetrics keeps of triangle (a, b, c), with the same bits:
// aspect and the cotangents of the smallest and largest angle. `finite` is
// false where QualityMetrics::compute would throw (a non-finite coordinate,
// or an overflow).
struct TriangleCots {
  double aspect = 1, cot_min = 0, cot_max = 0;
  bool finite = true;
};
TriangleCots triangle_cots(const Vec3& a, const Vec3& b, const Vec3& c);

// Nearest-rank position (1-based) of the num/den quantile among n >= 1 values:
// max(1, ceil(n num / den)). Precondition: 0 <= num <= den, n num < 2^63.
int64_t nearest_rank(int64_t n, int64_t num, int64_t den);

// The nearest-rank num/den percentile of `values` (reordered; not empty).
double percentile_nearest_rank(std::span<double> values, int64_t num, int64_t den);

// The values at 0-based ascending `ranks` of the multiset union of `parts`
// (exact, by radix selection on the doubles' bits; the parts are neither
// copied whole nor reordered). Precondition: every rank < the total size.
std::vector<double> select_union_ranks(std::span<const std::span<const double>> parts,
                                       std::span<const int64_t> ranks);

// Angles from their cotangents, as QualityMetrics keeps them: the angle
// descends as its cotangent ascends (+inf -> 0 degrees, -inf -> 180).
double angle_from_cot_deg(double cot);
// cot(deg), exact at 90; angle_from_cot_deg(c) < deg exactly when c > cot_of_deg(deg) up to rounding
// at the edge itself.
double cot_of_deg(double deg);

// The histogram bins of QualitySummary (0 .. kNumBins - 1, open-ended first
// and last): of an aspect ratio over kAspectBinEdges, and of a smallest angle
// given by its cotangent (QualityMetrics::cot_min) over kMinAngleBinEdges.
// Inline: the reports bin every triangle of the input and of the output.
//
// Bin of x among the interior edges e[1 .. kNumBins - 1].
inline int bin_ascending(double x, const std::array<double, 10>& e) {
  int b = 0;
#pragma GCC unroll 8
  for (int i = 1; i < kNumBins; ++i) b += x >= e[i];
  return b;
}
// The same for an angle given by its cotangent c; cot_edges[i] = cot_of_deg(edge i).
inline int bin_of_cot(double c, const std::array<double, 10>& cot_edges) {
  int b = 0;
#pragma GCC unroll 8
  for (int i = 1; i < kNumBins; ++i) b += c <= cot_edges[i];
  return b;
}
inline int aspect_bin(double aspect) { return bin_ascending(aspect, kAspectBinEdges); }
// cot_of_deg of kMinAngleBinEdges (computed once; index 0 unused).
const std::array<double, 10>& min_angle_bin_cots();
inline int min_angle_bin(double cot_min, const std::array<double, 10>& cots = min_angle_bin_cots()) {
  return bin_of_cot(cot_min, cots);
}

struct MetricSummary {
  double min = 0, max = 0;
  double p50 = 0, p99 = 0, p999 = 0;  // nearest rank, see above
  std::array<int64_t, kNumBins> histogram{};  // over the metric's k*BinEdges
};

struct QualitySummary {
  int64_t triangles = 0;     // in the selection
  int64_t degenerate = 0;    // aspect = +inf
  double median_area = 0;    // of the whole tow: the reference of relative_area
  MetricSummary aspect, min_angle, max_angle, relative_area;
  std::array<int64_t, 3> aspect_above{};     // aspect > 5, 10, 100
  std::array<int64_t, 2> min_angle_below{};  // min angle < 5, 10 degrees
};
inline constexpr std::array<double, 3> kAspectThresholds = {5, 10, 100};
inline constexpr std::array<double, 2> kMinAngleThresholds = {5, 10};

// Per-triangle metrics of one tow (#F each), kept for summaries.
class QualityMetrics {
 public:
  // Computes the metrics of every triangle of `tow`. Throws rve::Error naming
  // the tow and triangle when an index is out of range or a coordinate is not
  // finite. Reuses the buffers of an earlier call.
  void compute(const Tow& tow);
  // compute() without the areas and the median area (a third of its time):
  // aspect(), cot_min(), cot_max(), min_angle(), max_angle() and extremes()
  // only; the area accessors and summarize() throw until compute() runs.
  void compute_angles(const Tow& tow);

  int32_t size() const { return static_cast<int32_t>(aspect_.size()); }
  double median_area() const;
  double aspect(int32_t f) const { return aspect_[f]; }
  double min_angle(int32_t f) const;  // degrees
  double max_angle(int32_t f) const;  // degrees
  // Cotangents of the smallest and largest angle (no trigonometry: compare
  // them with cot_of_deg thresholds; angle_from_cot_deg converts).
  double cot_min(int32_t f) const { return cot_min_[f]; }
  double cot_max(int32_t f) const { return cot_max_[f]; }
  double area(int32_t f) const;
  double relative_area(int32_t f) const;

  // The smallest angle (degrees; 0 for an empty tow) and the largest aspect
  // over every triangle: summarize()'s min_angle.min and aspect.max, without
  // the histograms and percentiles.
  std::array<double, 2> extremes() const;

  // Summary over every triangle. Empty tow: all zero.
  QualitySummary summarize();
  // Summary over `triangles` (indices into the tow; repeats count twice).
  // Throws rve::Error when an index is outside [0, size()).
  QualitySummary summarize(std::span<const int32_t> triangles);

 private:
  std::string tow_;
  std::vector<double> aspect_, cot_min_, cot_max_, area_;
  double median_area_ = 0;
  bool has_area_ = false;  // compute() ran, not compute_angles()
  void fill(const Tow& tow, bool areas);
  void need_area() const;
  QualitySummary summarize_selection(int64_t n, const int32_t* subset);

  // Scratch for the radix selection.
  std::vector<uint32_t> top_, hist_;
  std::vector<uint64_t> cand_, work_;
};

// compute(tow) then summarize() on a temporary QualityMetrics.
QualitySummary tow_quality(const Tow& tow);

// QualityMetrics::extremes() of `tow` without keeping the per-triangle
// metrics: the smallest angle in degrees (0 for an empty tow) and the
// largest aspect, the same values bit for bit, and the same errors as
// compute(). A triangle whose bounds without square roots show that it
// raises neither (its aspect squared is at most 3 l0 l1 l2 (l0 + l1 + l2) /
// (4 |n|^2)^2, l the squared edge lengths, |n| twice its area; its smallest
// angle's cotangent is d / |n|, d the dot product at that corner) is not
// evaluated further: ~2x faster on a repaired tow (repair()'s figures).
std::array<double, 2> quality_extremes(const Tow& tow);

}  // namespace rve
