#include "core/quality.h"

#include "core/error.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <string>

namespace rve {
namespace {

// Notation: corners p0, p1, p2; sides e0 = p1 - p0, e1 = p2 - p1, e2 = p0 - p2
// with squared lengths l0, l1, l2; side ek is opposite corner (k + 2) % 3.
// n = e0 x (p2 - p0), |n| = 2 A. At corner k, d_k is the dot product of the
// two sides leaving it, so cot(angle_k) = d_k / |n|.
struct Raw {
  double aspect, cot_min, cot_max, area;
  double nn, lsum;  // |n|^2 and l0 + l1 + l2, to detect non-finite input
};

// The sides of a triangle, the first step of its metrics (quality_extremes
// bounds a triangle from them before deciding to finish).
struct Sides {
  Vec3 e0, e1, e2;
  double l0, l1, l2, nn, lsum;
};
// (Always inlined: out of line, returning the 112-byte struct made quality_extremes 35 % slower.)
[[gnu::always_inline]] inline Sides sides_of(const Vec3& p0, const Vec3& p1, const Vec3& p2) {
  Sides s{p1 - p0, p2 - p1, p0 - p2, 0, 0, 0, 0, 0};
  s.l0 = s.e0.squaredNorm(), s.l1 = s.e1.squaredNorm(), s.l2 = s.e2.squaredNorm();
  s.nn = s.e0.cross(-s.e2).squaredNorm();
  s.lsum = s.l0 + s.l1 + s.l2;
  return s;
}
// The dot products at the corners opposite the shortest and the longest
// side (the first of equal sides in the order e0, e1, e2); each computes
// only its own dot product. Corner opposite side k: e0 -> p2 (d2 = -e1.e2),
// e1 -> p0 (d0 = -e0.e2), e2 -> p1 (d1 = -e0.e1).
inline double short_dot(const Sides& s) {
  if (s.l1 < s.l0) return s.l2 < s.l1 ? -s.e0.dot(s.e1) : -s.e0.dot(s.e2);
  return s.l2 < s.l0 ? -s.e0.dot(s.e1) : -s.e1.dot(s.e2);
}
inline double long_dot(const Sides& s) {
  if (s.l1 > s.l0) return s.l2 > s.l1 ? -s.e0.dot(s.e1) : -s.e0.dot(s.e2);
  return s.l2 > s.l0 ? -s.e0.dot(s.e1) : -s.e1.dot(s.e2);
}
inline Raw raw_from(const Sides& s) {
  if (s.nn == 0) return {kInf, kInf, -kInf, 0, s.nn, s.lsum};
  const double d_short = short_dot(s), d_long = long_dot(s);
  const double two_a = std::sqrt(s.nn);
  const double a = std::sqrt(s.l0), b = std::sqrt(s.l1), c = std::sqrt(s.l2);
  const double inv = 1.0 / two_a;
  return {a * b * c * (a + b + c) / (4.0 * s.nn), d_short * inv, d_long * inv, 0.5 * two_a, s.nn, s.lsum};
}
inline Raw raw_quality(const Vec3& p0, const Vec3& p1, const Vec3& p2) { return raw_from(sides_of(p0, p1, p2)); }

// Angle in degrees from its cotangent (+inf -> 0, -inf -> 180).
inline double angle_deg(double cot) { return std::atan2(1.0, cot) * (180.0 / std::numbers::pi); }

// Cotangent of an angle in degrees, exact at 90.
double cot_deg(double deg) {
  if (deg == 90) return 0;
  const double r = deg * (std::numbers::pi / 180.0);
  return std::cos(r) / std::sin(r);
}

inline double relative(double area, double median) {
  return area == 0 ? 0.0 : area / median;  // median 0: +inf for area > 0
}

// --- Exact selection by MSD radix on the order-preserving bits of doubles.
constexpr uint64_t kSign = uint64_t{1} << 63;
inline uint64_t key_of(double x) {
  const uint64_t b = std::bit_cast<uint64_t>(x);
  return (b & kSign) ? ~b : b | kSign;
}
inline double value_of(uint64_t k) { return std::bit_cast<double>((k & kSign) ? k & ~kSign : ~k); }
constexpr int kRadix = 1 << 16;

// Keeps in `work` only the keys with digit `digit` at `shift`.
void keep_digit(std::vector<uint64_t>& work, int shift, uint64_t digit) {
  size_t n = 0;
  for (const uint64_t k : work) {
    if (((k >> shift) & (kRadix - 1)) == digit) work[n++] = k;
  }
  work.resize(n);
}

// Rank r (0-based) among `work`, whose keys share their top 16 bits.
uint64_t refine(std::vector<uint64_t>& work, int64_t r, std::vector<uint32_t>& hist) {
  for (int shift = 32; shift >= 0; shift -= 16) {
    if (work.size() <= 4096) break;
    hist.assign(kRadix, 0);
    for (const uint64_t k : work) ++hist[(k >> shift) & (kRadix - 1)];
    uint64_t d = 0;
    while (r >= hist[d]) r -= hist[d++];
    keep_digit(work, shift, d);
  }
  std::nth_element(work.begin(), work.begin() + r, work.end());
  return work[r];
}

// Values of ranks[m][j] (0-based, ascending order) of metric m over the
// selection, given the per-metric top-digit histograms `top` (M * kRadix).
// Only the keys in the needed top buckets are gathered, once each.
template <int M, class Get>
void select_ranks(const std::array<const double*, M>& v, Get get, int64_t n,
                  const std::array<std::array<int64_t, 3>, M>& ranks,
                  const std::vector<uint32_t>& top, std::vector<uint64_t>& cand,
                  std::vector<uint64_t>& work, std::vector<uint32_t>& hist,
                  std::array<std::array<double, 3>, M>& out) {
  std::array<std::array<uint32_t, 3>, M> bucket{};
  std::array<std::array<int64_t, 3>, M> rest{};
  std::array<std::array<int64_t, 3>, M> slot{};  // first j with the same bucket
  std::array<std::array<int64_t, 3>, M> offset{};
  int64_t total = 0;
  for (int m = 0; m < M; ++m) {
    for (int j = 0; j < 3; ++j) {
      int64_t r = ranks[m][j];
      uint32_t b = 0;
      const uint32_t* h = top.data() + static_cast<size_t>(m) * kRadix;
      while (r >= h[b]) r -= h[b++];
      bucket[m][j] = b;
      rest[m][j] = r;
      slot[m][j] = j;
      for (int i = 0; i < j; ++i) {
        if (bucket[m][i] == b) {
          slot[m][j] = slot[m][i];
          break;
        }
      }
      if (slot[m][j] == j) {
        offset[m][j] = total;
        total += h[b];
      }
    }
  }
  cand.resize(total);
  std::array<std::array<int64_t, 3>, M> fill = offset;
  for (int64_t i = 0; i < n; ++i) {
    const int32_t f = get(i);
    for (int m = 0; m < M; ++m) {
      const uint64_t k = key_of(v[m][f]);
      const uint32_t d = static_cast<uint32_t>(k >> 48);
      for (int j = 0; j < 3; ++j) {
        if (slot[m][j] == j && bucket[m][j] == d) cand[fill[m][j]++] = k;
      }
    }
  }
  for (int m = 0; m < M; ++m) {
    for (int j = 0; j < 3; ++j) {
      if (j > 0 && ranks[m][j] == ranks[m][j - 1]) {
        out[m][j] = out[m][j - 1];
        continue;
      }
      const int64_t s = slot[m][j];
      const uint32_t size = top[static_cast<size_t>(m) * kRadix + bucket[m][j]];
      work.assign(cand.begin() + offset[m][s], cand.begin() + offset[m][s] + size);
      out[m][j] = value_of(refine(work, rest[m][j], hist));
    }
  }
}

std::array<int64_t, 3> ascending_ranks(int64_t n) {
  return {nearest_rank(n, 50, 100) - 1, nearest_rank(n, 99, 100) - 1,
          nearest_rank(n, 999, 1000) - 1};
}

std::array<double, 10> cot_edges(const std::array<double, 10>& deg) {
  std::array<double, 10> c{};
  for (int i = 1; i < kNumBins; ++i) c[i] = cot_deg(deg[i]);
  return c;
}

[[noreturn]] void throw_bad(const std::string& tow, int64_t f, const std::string& what) {
  ErrorContext where;
  where.tow = tow;
  where.element = f;
  where.element_kind = "triangle";
  throw Error(what, where);
}

// Triangle f's corners, its indices checked against nv (the error names the
// tow and triangle).
inline std::array<const Vec3*, 3> corners_of(const Tow& tow, const std::string& name, size_t f) {
  const Tri& t = tow.triangles[f];
  const auto nv = static_cast<uint64_t>(tow.vertices.size());
  if (static_cast<uint64_t>(static_cast<uint32_t>(t[0])) >= nv ||
      static_cast<uint64_t>(static_cast<uint32_t>(t[1])) >= nv ||
      static_cast<uint64_t>(static_cast<uint32_t>(t[2])) >= nv) {
    throw_bad(name, static_cast<int64_t>(f), "vertex index out of range");
  }
  const Vec3* vs = tow.vertices.data();
  return {&vs[t[0]], &vs[t[1]], &vs[t[2]]};
}
// Throws for a triangle whose sides are not finite.
inline void check_finite(const std::string& name, size_t f, double nn, double lsum) {
  if (!std::isfinite(nn) || !std::isfinite(lsum)) {
    throw_bad(name, static_cast<int64_t>(f), "non-finite coordinate (or overflow) in quality");
  }
}

}  // namespace

TriangleQuality triangle_quality(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Raw r = raw_quality(a, b, c);
  return {r.aspect, angle_deg(r.cot_min), angle_deg(r.cot_max), r.area};
}

TriangleCots triangle_cots(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Raw r = raw_quality(a, b, c);
  return {r.aspect, r.cot_min, r.cot_max, std::isfinite(r.nn) && std::isfinite(r.lsum)};
}

int64_t nearest_rank(int64_t n, int64_t num, int64_t den) {
  return std::max<int64_t>(1, (n * num + den - 1) / den);
}

double percentile_nearest_rank(std::span<double> values, int64_t num, int64_t den) {
  if (values.empty()) throw Error("percentile of no values");
  const int64_t k = nearest_rank(static_cast<int64_t>(values.size()), num, den) - 1;
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

double angle_from_cot_deg(double cot) { return angle_deg(cot); }

const std::array<double, 10>& min_angle_bin_cots() {
  static const std::array<double, 10> min_cot = cot_edges(kMinAngleBinEdges);
  return min_cot;
}
double cot_of_deg(double deg) { return cot_deg(deg); }

std::vector<double> select_union_ranks(std::span<const std::span<const double>> parts,
                                       std::span<const int64_t> ranks) {
  int64_t n = 0;
  for (const std::span<const double>& p : parts) n += static_cast<int64_t>(p.size());
  for (const int64_t r : ranks) {
    if (r < 0 || r >= n) throw Error("rank " + std::to_string(r) + " outside the " + std::to_string(n) + " values");
  }
  // Three reading passes and no copy of the values: the histogram of the top
  // 16 bits of every key; for the buckets the ranks fall in, the histogram of
  // the next 16 bits; then the keys that share a rank's top 32 bits (few,
  // unless many values are equal), selected exactly. (Gathering whole top
  // buckets instead wrote tens of MB per call: a p50 bucket holds a large
  // share of the aspects.)
  auto each_key = [&](auto&& f) {
    for (const std::span<const double>& p : parts) {
      for (const double x : p) f(key_of(x));
    }
  };
  std::vector<int64_t> top(kRadix, 0);
  each_key([&](uint64_t k) { ++top[k >> 48]; });
  // Descends one digit: the digit of rank r in histogram h, r made relative to it.
  auto digit_of = [](const std::vector<int64_t>& h, size_t at, int64_t& r) {
    uint64_t d = 0;
    while (r >= h[at + d]) r -= h[at + d++];
    return d;
  };
  std::vector<uint64_t> hi(ranks.size());
  std::vector<int64_t> rest(ranks.size());
  std::vector<uint64_t> buckets;  // distinct top digits, ascending
  for (size_t j = 0; j < ranks.size(); ++j) {
    rest[j] = ranks[j];
    hi[j] = digit_of(top, 0, rest[j]);
    buckets.push_back(hi[j]);
  }
  std::sort(buckets.begin(), buckets.end());
  buckets.erase(std::unique(buckets.begin(), buckets.end()), buckets.end());
  std::vector<int32_t> slot(kRadix, -1);
  for (size_t i = 0; i < buckets.size(); ++i) slot[buckets[i]] = static_cast<int32_t>(i);
  std::vector<int64_t> second(buckets.size() * kRadix, 0);
  each_key([&](uint64_t k) {
    const int32_t s = slot[k >> 48];
    if (s >= 0) ++second[static_cast<size_t>(s) * kRadix + ((k >> 32) & (kRadix - 1))];
  });
  std::vector<uint64_t> prefixes;  // distinct top 32 bits, ascending
  for (size_t j = 0; j < ranks.size(); ++j) {
    const auto at = static_cast<size_t>(slot[hi[j]]) * kRadix;
    hi[j] = (hi[j] << 16) | digit_of(second, at, rest[j]);
    prefixes.push_back(hi[j]);
  }
  std::sort(prefixes.begin(), prefixes.end());
  prefixes.erase(std::unique(prefixes.begin(), prefixes.end()), prefixes.end());
  std::vector<std::vector<uint64_t>> keys(prefixes.size());
  each_key([&](uint64_t k) {
    const uint64_t p = k >> 32;
    for (size_t i = 0; i < prefixes.size(); ++i) {
      if (p == prefixes[i]) keys[i].push_back(k);
    }
  });
  std::vector<double> out(ranks.size());
  for (size_t j = 0; j < ranks.size(); ++j) {
    std::vector<uint64_t>& v =
        keys[static_cast<size_t>(std::lower_bound(prefixes.begin(), prefixes.end(), hi[j]) - prefixes.begin())];
    std::nth_element(v.begin(), v.begin() + rest[j], v.end());
    out[j] = value_of(v[static_cast<size_t>(rest[j])]);
  }
  return out;
}

double QualityMetrics::min_angle(int32_t f) const { return angle_deg(cot_min_[f]); }
double QualityMetrics::max_angle(int32_t f) const { return angle_deg(cot_max_[f]); }
double QualityMetrics::relative_area(int32_t f) const {
  need_area();
  return relative(area_[f], median_area_);
}

void QualityMetrics::compute(const Tow& tow) { fill(tow, true); }
void QualityMetrics::compute_angles(const Tow& tow) { fill(tow, false); }

void QualityMetrics::need_area() const {
  if (!has_area_) throw Error("quality: areas asked of metrics computed without them (compute_angles)");
}
double QualityMetrics::area(int32_t f) const {
  need_area();
  return area_[f];
}
double QualityMetrics::median_area() const {
  need_area();
  return median_area_;
}

void QualityMetrics::fill(const Tow& tow, bool areas) {
  tow_ = tow.name;
  has_area_ = false;
  const size_t nf = tow.triangles.size();
  if (nf > static_cast<size_t>(INT32_MAX)) throw_bad(tow_, -1, "too many triangles");
  aspect_.resize(nf);
  cot_min_.resize(nf);
  cot_max_.resize(nf);
  area_.resize(areas ? nf : 0);
  for (size_t f = 0; f < nf; ++f) {
    const auto [p0, p1, p2] = corners_of(tow, tow_, f);
    const Raw r = raw_quality(*p0, *p1, *p2);
    check_finite(tow_, f, r.nn, r.lsum);
    aspect_[f] = r.aspect;
    cot_min_[f] = r.cot_min;
    cot_max_[f] = r.cot_max;
    if (areas) area_[f] = r.area;
  }
  median_area_ = 0;
  has_area_ = areas;
  if (nf == 0 || !areas) return;
  top_.assign(kRadix, 0);
  for (const double a : area_) ++top_[key_of(a) >> 48];
  const int64_t r = nearest_rank(static_cast<int64_t>(nf), 50, 100) - 1;
  std::array<std::array<double, 3>, 1> out{};
  select_ranks<1>({area_.data()}, [](int64_t i) { return static_cast<int32_t>(i); },
                  static_cast<int64_t>(nf), {{{r, r, r}}}, top_, cand_, work_, hist_, out);
  median_area_ = out[0][0];
}

std::array<double, 2> quality_extremes(const Tow& tow) {
  const size_t nf = tow.triangles.size();
  if (nf > static_cast<size_t>(INT32_MAX)) throw_bad(tow.name, -1, "too many triangles");
  if (nf == 0) return {0.0, 0.0};
  // The bounds are used only where no product below can overflow or
  // underflow (|n|^2 and the squared lengths within 1e-60 .. 1e60), with a
  // margin far above their rounding.
  constexpr double kLow = 1e-60, kHigh = 1e60, kMargin = 1 + 1e-10;
  double cot = -kInf, aspect = -kInf;
  for (size_t f = 0; f < nf; ++f) {
    const auto [p0, p1, p2] = corners_of(tow, tow.name, f);
    const Sides s = sides_of(*p0, *p1, *p2);
    check_finite(tow.name, f, s.nn, s.lsum);
    if (aspect > 0 && cot > 0 && s.nn > kLow && s.lsum < kHigh && std::min({s.l0, s.l1, s.l2}) > kLow) {
      // (|n|^2 times the running maximum, not its square: a maximum above
      // 1e154 squared to inf and skipped a larger one. The product may
      // overflow to inf only where the true right side is far above the
      // left, at most ~3e240 here; it cannot underflow.)
      const bool raises_aspect =
          3.0 * s.l0 * s.l1 * s.l2 * s.lsum * kMargin >= 16.0 * (s.nn * aspect) * (s.nn * aspect);
      const double d_short = short_dot(s);
      const bool raises_cot =
          d_short > 0 && (d_short < kLow || d_short * d_short * kMargin >= cot * (cot * s.nn));
      if (!raises_aspect && !raises_cot) continue;
    }
    const Raw r = raw_from(s);
    cot = std::max(cot, r.cot_min);
    aspect = std::max(aspect, r.aspect);
  }
  return {angle_deg(cot), aspect};
}

std::array<double, 2> QualityMetrics::extremes() const {
  if (aspect_.empty()) return {0.0, 0.0};
  double cot = -kInf, aspect = -kInf;
  for (size_t f = 0; f < aspect_.size(); ++f) {
    cot = std::max(cot, cot_min_[f]);
    aspect = std::max(aspect, aspect_[f]);
  }
  return {angle_deg(cot), aspect};
}

QualitySummary QualityMetrics::summarize() {
  return summarize_selection(static_cast<int64_t>(aspect_.size()), nullptr);
}

QualitySummary QualityMetrics::summarize(std::span<const int32_t> triangles) {
  for (size_t i = 0; i < triangles.size(); ++i) {
    if (triangles[i] < 0 || triangles[i] >= size()) {
      throw_bad(tow_, triangles[i], "triangle index out of range in a quality subset");
    }
  }
  return summarize_selection(static_cast<int64_t>(triangles.size()), triangles.data());
}

QualitySummary QualityMetrics::summarize_selection(int64_t n, const int32_t* subset) {
  need_area();
  QualitySummary s;
  s.triangles = n;
  s.median_area = median_area_;
  if (n == 0) return s;
  auto get = [subset](int64_t i) { return subset ? subset[i] : static_cast<int32_t>(i); };
  const std::array<double, 10>& min_cot = min_angle_bin_cots();
  static const std::array<double, 10> max_cot = cot_edges(kMaxAngleBinEdges);
  const double min5 = cot_deg(kMinAngleThresholds[0]), min10 = cot_deg(kMinAngleThresholds[1]);

  // Pass 1: extremes, histograms, thresholds and the top radix digits.
  constexpr int M = 4;  // aspect, cot_min, cot_max, area
  const std::array<const double*, M> v = {aspect_.data(), cot_min_.data(), cot_max_.data(),
                                          area_.data()};
  std::array<double, M> lo, hi;
  lo.fill(kInf);
  hi.fill(-kInf);
  top_.assign(static_cast<size_t>(M) * kRadix, 0);
  for (int64_t i = 0; i < n; ++i) {
    const int32_t f = get(i);
    const double as = aspect_[f], cmin = cot_min_[f], cmax = cot_max_[f], ar = area_[f];
    const double rel = relative(ar, median_area_);
    ++s.aspect.histogram[bin_ascending(as, kAspectBinEdges)];
    ++s.min_angle.histogram[bin_of_cot(cmin, min_cot)];
    ++s.max_angle.histogram[bin_of_cot(cmax, max_cot)];
    ++s.relative_area.histogram[bin_ascending(rel, kRelativeAreaBinEdges)];
    s.degenerate += as == kInf;
    s.aspect_above[0] += as > kAspectThresholds[0];
    s.aspect_above[1] += as > kAspectThresholds[1];
    s.aspect_above[2] += as > kAspectThresholds[2];
    s.min_angle_below[0] += cmin > min5;
    s.min_angle_below[1] += cmin > min10;
    for (int m = 0; m < M; ++m) {
      const double x = v[m][f];
      lo[m] = std::min(lo[m], x);
      hi[m] = std::max(hi[m], x);
      ++top_[static_cast<size_t>(m) * kRadix + (key_of(x) >> 48)];
    }
  }

  // Percentiles: angles ascend as their cotangents descend.
  const std::array<int64_t, 3> up = ascending_ranks(n);
  const std::array<int64_t, 3> down = {n - 1 - up[0], n - 1 - up[1], n - 1 - up[2]};
  std::array<std::array<double, 3>, M> q{};
  select_ranks<M>(v, get, n, {up, down, down, up}, top_, cand_, work_, hist_, q);

  s.aspect = {lo[0], hi[0], q[0][0], q[0][1], q[0][2], s.aspect.histogram};
  s.min_angle = {angle_deg(hi[1]), angle_deg(lo[1]), angle_deg(q[1][0]), angle_deg(q[1][1]),
                 angle_deg(q[1][2]), s.min_angle.histogram};
  s.max_angle = {angle_deg(hi[2]), angle_deg(lo[2]), angle_deg(q[2][0]), angle_deg(q[2][1]),
                 angle_deg(q[2][2]), s.max_angle.histogram};
  const double m = median_area_;
  s.relative_area = {relative(lo[3], m), relative(hi[3], m), relative(q[3][0], m),
                     relative(q[3][1], m), relative(q[3][2], m), s.relative_area.histogram};
  return s;
}

QualitySummary tow_quality(const Tow& tow) {
  QualityMetrics q;
  q.compute(tow);
  return q.summarize();
}

}  // namespace rve
