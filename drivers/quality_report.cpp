#include "drivers/quality_report.h"

#include "core/error.h"
#include "core/quality.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <cstring>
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
  const std::array<double, 10>& bins = min_angle_bin_cots();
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

// One triangle: its aspect and the cotangents of its smallest and largest
// angle (e: cot_edges(), looked up once per tow).
inline void add(Part& p, const CotEdges& e, double a, double lo, double hi) {
  ++p.q.triangles;
  if (std::isinf(a)) ++p.q.degenerate;
  p.aspects.push_back(a);
  p.cot_of_min = std::max(p.cot_of_min, lo);
  p.cot_of_max = std::min(p.cot_of_max, hi);
  p.max_aspect = std::max(p.max_aspect, a);
  for (int k = 0; k < 3; ++k) p.q.aspect_above[k] += a > kAspectThresholds[k];
  for (int k = 0; k < 2; ++k) p.q.min_angle_below[k] += lo > e.below[k];
  ++p.q.aspect_histogram[aspect_bin(a)];
  ++p.q.min_angle_histogram[min_angle_bin(lo, e.bins)];
}

inline void add(Part& p, const CotEdges& e, const QualityMetrics& m, int32_t f) {
  add(p, e, m.aspect(f), m.cot_min(f), m.cot_max(f));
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
    const CotEdges& e = cot_edges();
    m.compute_angles(*tows[t]);
    for (int32_t f = 0; f < m.size(); ++f) {
      if (ring.empty() || ring[t][f]) add(parts[t], e, m, f);
    }
  });
  return merge(parts);
}

// Per input tow: its figures, and per triangle the cotangents of its smallest
// and largest angle (with in[t].aspects, its aspect: an output triangle with
// the same corners in the same order takes them instead of computing them).
struct InputQuality::Parts {
  std::vector<Part> in;
  std::vector<std::vector<double>> cot_min, cot_max;
};

namespace {

// Tow t's input figures into `part` (its aspects in triangle order),
// `cot_min` and `cot_max`.
void input_figures(const Tow& ti, QualityMetrics& mi, Part& part, std::vector<double>& cot_min,
                   std::vector<double>& cot_max) {
  const CotEdges& e = cot_edges();
  part = new_part();
  mi.compute_angles(ti);
  cot_min.resize(mi.size()), cot_max.resize(mi.size());
  part.aspects.reserve(mi.size());
  for (int32_t f = 0; f < mi.size(); ++f) {
    add(part, e, mi, f);
    cot_min[f] = mi.cot_min(f), cot_max[f] = mi.cot_max(f);
  }
}

// Under 5 degrees, from the cotangent of the smallest angle (a degenerate
// triangle, NaN, counts as under).
inline bool under_5(double cot_min, const CotEdges& e = cot_edges()) { return !(cot_min <= e.below[0]); }

struct Borrowed {
  int32_t tow, parent;
};

// What repair_quality gathers per output tow.
struct OutputParts {
  std::vector<Part> out, near;
  std::vector<int64_t> fresh, above;
  std::vector<std::vector<Borrowed>> under5_elsewhere;  // under 5 degrees, parent in another tow
  explicit OutputParts(size_t nt) : out(nt), near(nt), fresh(nt, 0), above(nt, 0), under5_elsewhere(nt) {}
};

// Tow t's output figures; `in_t`: input tow t's figures.
struct InputOfTow {
  const Tow& tow;
  const std::vector<double>& aspect;  // in[t].aspects, in triangle order
  const std::vector<double>& cot_min;
  const std::vector<double>& cot_max;
};
void output_figures(size_t t, const std::vector<Tow>& tows_in, const Tow& to, const std::vector<int32_t>& par,
                    const std::vector<int32_t>* src, const std::vector<char>& ring, double max_aspect,
                    const InputOfTow& in_t, OutputParts& o) {
  const size_t nt = tows_in.size();
  const CotEdges& e = cot_edges();
  o.out[t] = new_part(), o.near[t] = new_part();
  const size_t nf = to.triangles.size();
  if (nf == 0) return;
  if (par.size() != nf || (src && src->size() != nf) || ring.size() != nf) {
    throw Error("repair quality: the parent list does not match the output tow", {.tow = to.name});
  }
  o.out[t].aspects.reserve(nf);
  const auto nv = static_cast<uint64_t>(to.vertices.size());
  // Corners with the same bits, in the same order: the same figures.
  auto same = [](const Vec3& x, const Vec3& y) { return std::memcmp(x.data(), y.data(), sizeof(double) * 3) == 0; };
  for (size_t f = 0; f < nf; ++f) {
    const Tri& tri = to.triangles[f];
    auto where = [&] {  // (built on the error paths only)
      return ErrorContext{.tow = to.name, .element = static_cast<int64_t>(f), .element_kind = "triangle"};
    };
    for (int c = 0; c < 3; ++c) {
      if (static_cast<uint64_t>(static_cast<uint32_t>(tri[c])) >= nv) throw Error("vertex index out of range", where());
    }
    const auto from = src ? static_cast<size_t>((*src)[f]) : t;
    const int32_t p = par[f];
    if (from >= nt || p < 0 || static_cast<size_t>(p) >= tows_in[from].triangles.size()) {
      throw Error("repair quality: parent triangle " + std::to_string(p) + " out of range", where());
    }
    const Vec3* vo = to.vertices.data();
    double as, lo, hi;
    const Tri* pt = from == t ? &in_t.tow.triangles[static_cast<size_t>(p)] : nullptr;
    const Vec3* vi = in_t.tow.vertices.data();
    if (pt && same(vo[tri[0]], vi[(*pt)[0]]) && same(vo[tri[1]], vi[(*pt)[1]]) && same(vo[tri[2]], vi[(*pt)[2]])) {
      // (Most output triangles: their parent, unchanged. Its corners are
      // finite, or the input figures would have thrown.)
      as = in_t.aspect[p], lo = in_t.cot_min[p], hi = in_t.cot_max[p];
    } else {
      const TriangleCots q = triangle_cots(vo[tri[0]], vo[tri[1]], vo[tri[2]]);
      if (!q.finite) throw Error("non-finite coordinate (or overflow) in quality", where());
      as = q.aspect, lo = q.cot_min, hi = q.cot_max;
      if (under_5(lo, e)) {
        if (from == t) {
          o.fresh[t] += !under_5(in_t.cot_min[p], e);
        } else {
          o.under5_elsewhere[t].push_back({static_cast<int32_t>(from), p});
        }
      }
    }
    add(o.out[t], e, as, lo, hi);
    if (ring[f]) add(o.near[t], e, as, lo, hi);
    o.above[t] += as > max_aspect;
  }
}

RepairQuality finish(std::vector<Part>& in, const std::vector<std::vector<double>>& cot_min, OutputParts& o) {
  const size_t nt = in.size();
  for (size_t t = 0; t < nt; ++t) {
    for (const Borrowed& x : o.under5_elsewhere[t]) o.fresh[t] += !under_5(cot_min[x.tow][x.parent]);
  }
  RepairQuality r;
  tbb::parallel_invoke([&] { r.input = merge(in); }, [&] { r.output = merge(o.out); },
                       [&] { r.output_ring = merge(o.near); });
  for (size_t t = 0; t < nt; ++t) r.new_min_angle_below_5 += o.fresh[t], r.triangles_above_max_aspect += o.above[t];
  return r;
}

void check_sizes(size_t nt, const std::vector<Tow>& tows_in, const std::vector<const std::vector<int32_t>*>& parent,
                 const std::vector<std::vector<char>>& ring) {
  if (tows_in.size() != nt || parent.size() != nt || ring.size() != nt) {
    throw Error("repair quality: the input and output tows do not match");
  }
}

const std::vector<int32_t>* source_of(const std::vector<const std::vector<int32_t>*>& source, size_t t) {
  return t < source.size() && source[t] && !source[t]->empty() ? source[t] : nullptr;
}

}  // namespace

InputQuality::InputQuality() = default;
InputQuality::InputQuality(InputQuality&&) noexcept = default;
InputQuality& InputQuality::operator=(InputQuality&&) noexcept = default;
InputQuality::~InputQuality() = default;

InputQuality::InputQuality(const std::vector<Tow>& tows_in) : parts_(std::make_unique<Parts>()) {
  const size_t nt = tows_in.size();
  parts_->in.resize(nt);
  parts_->cot_min.resize(nt), parts_->cot_max.resize(nt);
  tbb::enumerable_thread_specific<QualityMetrics> metrics;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& range) {
    for (size_t t = range.begin(); t != range.end(); ++t) {
      input_figures(tows_in[t], metrics.local(), parts_->in[t], parts_->cot_min[t], parts_->cot_max[t]);
    }
  });
}

RepairQuality repair_quality(const std::vector<Tow>& tows_in, const std::vector<const Tow*>& tows_out,
                             const std::vector<const std::vector<int32_t>*>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect,
                             const std::vector<const std::vector<int32_t>*>& source) {
  check_sizes(tows_out.size(), tows_in, parent, ring);
  return repair_quality(tows_in, InputQuality(tows_in), tows_out, parent, ring, max_aspect, source);
}

RepairQuality repair_quality(const std::vector<Tow>& tows_in, InputQuality input,
                             const std::vector<const Tow*>& tows_out,
                             const std::vector<const std::vector<int32_t>*>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect,
                             const std::vector<const std::vector<int32_t>*>& source) {
  const size_t nt = tows_out.size();
  check_sizes(nt, tows_in, parent, ring);
  if (!input.parts_ || input.parts_->in.size() != nt) throw Error("repair quality: the input figures do not match");
  for (size_t t = 0; t < nt; ++t) {
    if (input.parts_->cot_min[t].size() != tows_in[t].triangles.size()) {
      throw Error("repair quality: the input figures do not match", {.tow = tows_in[t].name});
    }
  }
  OutputParts o(nt);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& range) {
    for (size_t t = range.begin(); t != range.end(); ++t) {
      output_figures(t, tows_in, *tows_out[t], *parent[t], source_of(source, t), ring[t], max_aspect,
                     {tows_in[t], input.parts_->in[t].aspects, input.parts_->cot_min[t], input.parts_->cot_max[t]}, o);
    }
  });
  return finish(input.parts_->in, input.parts_->cot_min, o);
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
