// Presets, triangle-count scaling, and the generator's parameters as names
// and key=value pairs (see core/generator.h).
#include "core/generator.h"

#include "core/error.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>

namespace rve {

WeaveParams preset_params(WeaveKind kind) {
  WeaveParams p;
  p.weave = kind;
  switch (kind) {
    case WeaveKind::kPlain:
      p.warp_count = p.weft_count = 8;
      break;
    case WeaveKind::kTwill:
      p.warp_count = p.weft_count = 8;
      break;  // 2/2 twill, repeat 4
    case WeaveKind::kSatin:
      p.warp_count = p.weft_count = 10;
      break;  // 5-harness, step 2
    case WeaveKind::kOrthogonal:
    case WeaveKind::kAngleInterlock:
      p.warp_count = p.weft_count = 8, p.layers = 3;
      break;
  }
  return p;
}

WeaveParams default_rve_params() {
  WeaveParams p = preset_params(WeaveKind::kOrthogonal);
  p.points_per_section = 40;
  p.sections_per_spacing = 24;
  p.overlap = 0.1;
  p.jitter = 0.005;
  p.seed = 2024;
  return p;
}

WeaveParams scale_to_triangles(const WeaveParams& base, int64_t target) {
  check_params(base);
  if (target < 1) throw Error("triangle target must be >= 1");
  // Near-equilateral: sections about one section-point spacing apart.
  const double a = base.width / 2, b = base.thickness / 2;
  const double perimeter = std::numbers::pi * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
  const double ratio = base.spacing / perimeter;  // sections per spacing per section point
  WeaveParams best = base;
  double best_err = std::numeric_limits<double>::infinity();
  for (int64_t c = 1; c <= 64; ++c) {
    WeaveParams q = base;
    q.warp_count = int(base.warp_count * c);
    q.weft_count = int(base.weft_count * c);
    if (c > 1 && tow_count(q) > 1000) break;
    for (int np = 6; np <= 64; np += 2) {
      // Sections per spacing within 20 % of the near-equilateral ratio refine the count.
      q.points_per_section = np;
      const int lo = std::max(1, int(std::floor(np * ratio * 0.8))),
                hi = std::max(lo, int(std::ceil(np * ratio * 1.2)));
      for (int ns = lo; ns <= hi; ++ns) {
        q.sections_per_spacing = ns;
        const double err = std::abs(std::log(double(triangle_count(q)) / double(target)));
        if (err < best_err - 1e-3) best_err = err, best = q;
      }
    }
    if (best_err < 0.02) break;
    q.points_per_section = 6;
    q.sections_per_spacing = std::max(1, int(std::lround(6 * ratio)));
    if (triangle_count(q) > target) break;  // more yarns only overshoot
  }
  return best;
}

WeaveParams params_for_triangles(WeaveKind kind, int64_t target) {
  return scale_to_triangles(preset_params(kind), target);
}

// --- names and key=value pairs ----------------------------------------------

std::string weave_name(WeaveKind kind) {
  switch (kind) {
    case WeaveKind::kPlain:
      return "plain";
    case WeaveKind::kTwill:
      return "twill";
    case WeaveKind::kSatin:
      return "satin";
    case WeaveKind::kOrthogonal:
      return "orthogonal";
    case WeaveKind::kAngleInterlock:
      return "interlock";
  }
  return "?";
}

WeaveKind parse_weave(const std::string& name) {
  for (WeaveKind k :
       {WeaveKind::kPlain, WeaveKind::kTwill, WeaveKind::kSatin, WeaveKind::kOrthogonal, WeaveKind::kAngleInterlock}) {
    if (weave_name(k) == name) return k;
  }
  throw Error("unknown weave '" + name + "' (plain, twill, satin, orthogonal, interlock)");
}

std::string section_name(SectionKind kind) {
  switch (kind) {
    case SectionKind::kEllipse:
      return "ellipse";
    case SectionKind::kLenticular:
      return "lenticular";
    case SectionKind::kPowerEllipse:
      return "power";
  }
  return "?";
}

SectionKind parse_section(const std::string& name) {
  for (SectionKind k : {SectionKind::kEllipse, SectionKind::kLenticular, SectionKind::kPowerEllipse}) {
    if (section_name(k) == name) return k;
  }
  throw Error("unknown section '" + name + "' (ellipse, lenticular, power)");
}

namespace {

std::string to_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

template <class T>
T from_text(const std::string& key, const std::string& v) {
  T out{};
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || v.empty()) {
    throw Error("weave parameter " + key + ": malformed value '" + v + "'");
  }
  return out;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> format_params(const WeaveParams& p) {
  using S = std::string;
  return {{"weave", weave_name(p.weave)},
          {"twill_over", std::to_string(p.twill_over)},
          {"twill_under", std::to_string(p.twill_under)},
          {"satin_harness", std::to_string(p.satin_harness)},
          {"satin_step", std::to_string(p.satin_step)},
          {"warp_count", std::to_string(p.warp_count)},
          {"weft_count", std::to_string(p.weft_count)},
          {"layers", std::to_string(p.layers)},
          {"spacing", to_text(p.spacing)},
          {"width", to_text(p.width)},
          {"thickness", to_text(p.thickness)},
          {"binder_width", to_text(p.binder_width)},
          {"binder_thickness", to_text(p.binder_thickness)},
          {"binder_radius", to_text(p.binder_radius)},
          {"section", section_name(p.section)},
          {"power", to_text(p.power)},
          {"transition", to_text(p.transition)},
          {"points_per_section", std::to_string(p.points_per_section)},
          {"sections_per_spacing", std::to_string(p.sections_per_spacing)},
          {"overlap", to_text(p.overlap)},
          {"jitter", to_text(p.jitter)},
          {"seed", std::to_string(p.seed)},
          {"end_extension", to_text(p.end_extension)},
          {"periodic_copies", std::to_string(p.periodic_copies)},
          {"generator", S("rverepair generate")}};
}

WeaveParams parse_params(const std::vector<std::pair<std::string, std::string>>& kv) {
  WeaveParams p;
  for (const auto& [k, v] : kv) {
    auto i = [&] { return from_text<int>(k, v); };
    auto d = [&] { return from_text<double>(k, v); };
    if (k == "weave")
      p.weave = parse_weave(v);
    else if (k == "twill_over")
      p.twill_over = i();
    else if (k == "twill_under")
      p.twill_under = i();
    else if (k == "satin_harness")
      p.satin_harness = i();
    else if (k == "satin_step")
      p.satin_step = i();
    else if (k == "warp_count")
      p.warp_count = i();
    else if (k == "weft_count")
      p.weft_count = i();
    else if (k == "layers")
      p.layers = i();
    else if (k == "spacing")
      p.spacing = d();
    else if (k == "width")
      p.width = d();
    else if (k == "thickness")
      p.thickness = d();
    else if (k == "binder_width")
      p.binder_width = d();
    else if (k == "binder_thickness")
      p.binder_thickness = d();
    else if (k == "binder_radius")
      p.binder_radius = d();
    else if (k == "section")
      p.section = parse_section(v);
    else if (k == "power")
      p.power = d();
    else if (k == "transition")
      p.transition = d();
    else if (k == "points_per_section")
      p.points_per_section = i();
    else if (k == "sections_per_spacing")
      p.sections_per_spacing = i();
    else if (k == "overlap")
      p.overlap = d();
    else if (k == "jitter")
      p.jitter = d();
    else if (k == "seed")
      p.seed = from_text<uint64_t>(k, v);
    else if (k == "end_extension")
      p.end_extension = d();
    else if (k == "periodic_copies")
      p.periodic_copies = i();
    else if (k == "generator")
      continue;
    else
      throw Error("unknown weave parameter '" + k + "'");
  }
  return p;
}

}  // namespace rve
