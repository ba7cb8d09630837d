#include "drivers/resolve_verify.h"

#include "core/improve.h"  // kRoundingDistance
#include "drivers/detect_report.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <utility>

namespace rve::cli {

Verification verify_resolution(const Rve& rve, const std::vector<Tow>& resolved, parallel::DetectOptions opt,
                               const std::vector<std::string>& status, const parallel::RepairResult& rep,
                               const parallel::DetectResult& before,
                               const std::vector<std::array<int32_t, 2>>& contacts) {
  opt.skip_touching_corners = true;
  opt.tow_shells.clear();  // (the input's: a resolved tow may have a cavity, a shell more)
  const parallel::DetectResult after = parallel::detect(resolved, opt);
  Verification v;
  nlohmann::json pairs = nlohmann::json::array(), tows = nlohmann::json::array();
  nlohmann::json negligible = nlohmann::json::array();
  // (Resolved: repaired or untouched, and resolved; not failed, not refused.)
  auto resolved_tow = [&](int32_t t) {
    const parallel::TowRepairStatus r = rep.tows[t].status;
    return status[t] == "resolved" && r != parallel::TowRepairStatus::kFailed && r != parallel::TowRepairStatus::kRefused;
  };
  for (const PairCurves& pc : after.pairs) {
    if (pc.status != PairStatus::kIntersecting) continue;
    const double diag = resolved[pc.tow_a].bounds().diagonal();
    const bool left_out = std::find(contacts.begin(), contacts.end(), std::array<int32_t, 2>{pc.tow_a, pc.tow_b}) !=
                          contacts.end();
    if (pc.length() <= kRoundingDistance * diag || (left_out && pc.max_depth == 0)) {
      negligible.push_back({{"a", pc.tow_a}, {"b", pc.tow_b}, {"curve_length", pc.length()}});
      continue;
    }
    const bool both = resolved_tow(pc.tow_a) && resolved_tow(pc.tow_b);
    pairs.push_back({{"a", pc.tow_a},
                     {"b", pc.tow_b},
                     {"curve_length", pc.length()},
                     {"max_depth", pc.max_depth},
                     {"resolved", both}});
    if (both && ++v.crossing_pairs <= 10) {
      spdlog::warn("after the resolution, tows {} '{}' and {} '{}' still cross (curves {:.3g} long)", pc.tow_a,
                   rve.tows[pc.tow_a].name, pc.tow_b, rve.tows[pc.tow_b].name, pc.length());
    }
  }
  for (const parallel::SelfIntersection& x : after.self_intersections) {
    // (A tow crossing itself in the input already is a finding of its own, written unchanged.)
    if (std::any_of(before.self_intersections.begin(), before.self_intersections.end(),
                    [&](const parallel::SelfIntersection& y) { return y.tow == x.tow; })) {
      continue;
    }
    tows.push_back({{"tow", x.tow}, {"triangle_pairs", x.triangle_pairs}});
    ++v.crossing_tows;
    const auto [f1, f2] = x.examples.empty() ? std::pair<int32_t, int32_t>(-1, -1) : x.examples.front();
    spdlog::warn("after the resolution, tow {} '{}' crosses itself ({} triangle pairs, e.g. triangles {} and {})", x.tow,
                 rve.tows[x.tow].name, x.triangle_pairs, f1, f2);
  }
  if (v.crossing_pairs > 10) spdlog::warn("... and {} more pairs still crossing (see the report)", v.crossing_pairs - 10);
  nlohmann::json nested = nlohmann::json::array();
  for (const parallel::NestedPair& n : after.nested) {
    const bool both = resolved_tow(n.tow_a) && resolved_tow(n.tow_b);
    nested.push_back({{"a", n.tow_a},
                      {"b", n.tow_b},
                      {"inside_a", n.depth.inside_a},
                      {"inside_b", n.depth.inside_b},
                      {"max_depth", n.depth.max_depth},
                      {"resolved", both}});
    if (both && ++v.nested_pairs <= 10) spdlog::warn("after the resolution, {}", nested_line(rve, n));
  }
  if (v.nested_pairs > 10) {
    spdlog::warn("... and {} more pairs still one inside the other (see the report)", v.nested_pairs - 10);
  }
  v.json = {{"intersecting_pairs", pairs.size()},
            {"pairs", pairs},
            {"nested_pairs", nested},
            {"negligible_crossings", negligible},
            {"self_intersecting_tows", tows}};
  return v;
}

}  // namespace rve::cli
