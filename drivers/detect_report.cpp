#include "drivers/detect_report.h"

#include "drivers/cli_common.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>

namespace rve::cli {

namespace {

const char* status_name(PairStatus s, bool skipped) {
  if (skipped) return "skipped";
  switch (s) {
    case PairStatus::kIntersecting: return "intersecting";
    case PairStatus::kContact: return "contact";
    default: return "disjoint";
  }
}

}  // namespace

std::string nested_line(const Rve& rve, const parallel::NestedPair& n) {
  // (Both ways at once only with shells of each inside the other.)
  const bool a_in = n.depth.inside_a > 0;
  const int32_t in = a_in ? n.tow_a : n.tow_b, out = a_in ? n.tow_b : n.tow_a;
  const int64_t count = a_in ? n.depth.inside_a : n.depth.inside_b;
  std::string s = fmt::format("tow {} '{}' lies inside tow {} '{}' with no crossing curve ({} of its vertices, "
                              "depth {:.4g})",
                              in, rve.tows[in].name, out, rve.tows[out].name, count, n.depth.max_depth);
  if (a_in && n.depth.inside_b > 0) {
    s += fmt::format("; and {} vertices of tow {} inside tow {}", n.depth.inside_b, out, in);
  }
  return s;
}

void warn_nested(const Rve& rve, const std::vector<parallel::NestedPair>& nested, const std::string& tail) {
  for (size_t k = 0; k < std::min<size_t>(nested.size(), 10); ++k) {
    spdlog::warn("{}{}", nested_line(rve, nested[k]), tail);
  }
  if (nested.size() > 10) spdlog::warn("... and {} more nested pairs (see the report)", nested.size() - 10);
}

nlohmann::json detect_json(const Rve& rve, const parallel::DetectResult& r,
                           double read_seconds) {
  using nlohmann::json;
  json pairs = json::array();
  int64_t open = 0;
  for (size_t k = 0; k < r.pairs.size(); ++k) {
    const PairCurves& p = r.pairs[k];
    bool skipped = std::binary_search(r.skipped_pairs.begin(), r.skipped_pairs.end(), static_cast<int32_t>(k));
    const double d = p.max_depth;
    json opens = json::array();
    for (const Curve& c : p.curves) {
      if (!c.closed) opens.push_back(c.open_reason);
    }
    open += static_cast<int64_t>(opens.size());
    if (p.status == PairStatus::kDisjoint && !skipped) continue;
    pairs.push_back({{"a", p.tow_a},
                     {"b", p.tow_b},
                     {"name_a", rve.tows[p.tow_a].name},
                     {"name_b", rve.tows[p.tow_b].name},
                     {"curves", p.curves.size()},
                     {"closed_curves", p.closed_curves()},
                     {"curve_length", p.length()},
                     {"crossed_triangles_a", p.crossed_a.size()},
                     {"crossed_triangles_b", p.crossed_b.size()},
                     {"contacts", p.contacts},
                     {"max_depth", d},
                     {"status", status_name(p.status, skipped)},
                     {"open_curves", opens}});
  }
  json self = json::array();
  for (const auto& s : r.self_intersections) {
    json ex = json::array();
    for (auto [a, b] : s.examples) ex.push_back({a, b});
    self.push_back({{"tow", s.tow},
                    {"name", rve.tows[s.tow].name},
                    {"triangle_pairs", s.triangle_pairs},
                    {"contact_pairs", s.contact_pairs},
                    {"examples", ex}});
  }
  json self_contacts = json::array();  // touching itself only: reported, not refused
  for (const auto& s : r.self_contacts) {
    self_contacts.push_back({{"tow", s.tow}, {"name", rve.tows[s.tow].name}, {"contact_pairs", s.contact_pairs}});
  }
  json refused = json::array();  // refused by the caller (the input validation): left out
  for (const parallel::RefusedTow& x : r.refused_tows) {
    refused.push_back({{"tow", x.tow}, {"name", rve.tows[x.tow].name}, {"reason", x.reason}});
  }
  json nested = json::array();  // no crossing, yet one inside the other
  for (const parallel::NestedPair& n : r.nested) {
    nested.push_back({{"a", n.tow_a},
                      {"b", n.tow_b},
                      {"name_a", rve.tows[n.tow_a].name},
                      {"name_b", rve.tows[n.tow_b].name},
                      {"inside_a", n.depth.inside_a},
                      {"inside_b", n.depth.inside_b},
                      {"max_depth", n.depth.max_depth}});
  }
  const auto& t = r.timings;
  return json{{"tows", rve.tows.size()},
              {"triangles", rve.num_triangles()},
              {"candidate_tow_pairs", r.candidate_tow_pairs},
              {"candidate_triangle_pairs", r.candidate_triangle_pairs},
              {"intersecting_pairs", r.intersecting_pairs()},
              {"contact_pairs", r.contact_pairs()},
              {"curves", r.curves()},
              {"closed_curves", r.closed_curves()},
              {"open_curves", open},
              {"curve_length", r.curve_length()},
              {"junctions", r.junctions.size()},
              {"nested_pairs", r.nested.size()},
              {"nested", nested},
              {"max_depth", r.max_depth()},
              {"self_intersecting_tows", r.self_intersections.size()},
              {"self_intersections", self},
              {"self_contacts", self_contacts},
              {"refused_tows", refused},
              {"pairs", pairs},
              {"timings_s",
               {{"read", read_seconds},
                {"bvh", t.bvh},
                {"broad", t.broad},
                {"self", t.self},
                {"narrow", t.narrow},
                {"curves", t.curves},
                {"depth", t.depth},
                {"total", t.total + read_seconds}}}};
}

std::string detect_table(const Rve& rve, const parallel::DetectResult& r,
                         bool all_pairs) {
  std::string s;
  s += fmt::format("{:>5} {:>5}  {:<14} {:>6} {:>6} {:>12} {:>8} {:>8} {:>10}\n", "a", "b", "status",
                   "curves", "closed", "length", "cross_a", "cross_b", "max_depth");
  size_t shown = 0, hidden = 0;
  for (size_t k = 0; k < r.pairs.size(); ++k) {
    const PairCurves& p = r.pairs[k];
    bool skipped = std::binary_search(r.skipped_pairs.begin(), r.skipped_pairs.end(), static_cast<int32_t>(k));
    if (p.status == PairStatus::kDisjoint && !skipped) continue;
    if (!all_pairs && shown >= 20) {
      ++hidden;
      continue;
    }
    ++shown;
    s += fmt::format("{:>5} {:>5}  {:<14} {:>6} {:>6} {:>12.6g} {:>8} {:>8} {:>10.4g}\n", p.tow_a, p.tow_b,
                     status_name(p.status, skipped), p.curves.size(), p.closed_curves(), p.length(),
                     p.crossed_a.size(), p.crossed_b.size(), p.max_depth);
  }
  if (hidden) s += fmt::format("  ... {} more pairs (--all-pairs or --json for the full list)\n", hidden);
  s += fmt::format(
      "{} tows, {} triangles: {} candidate tow pairs, {} intersecting, {} in contact{}; {} curves "
      "({} closed), length {:.6g}, {} junctions, max depth {:.4g}\n",
      rve.tows.size(), rve.num_triangles(), r.candidate_tow_pairs, r.intersecting_pairs(), r.contact_pairs(),
      r.nested.empty() ? std::string() : fmt::format(", {} nested", r.nested.size()), r.curves(), r.closed_curves(),
      r.curve_length(), r.junctions.size(), r.max_depth());
  for (const auto& si : r.self_intersections) {
    s += fmt::format("tow {} '{}' intersects itself ({} triangle pairs, e.g. {} x {}): its pairs were skipped\n",
                     si.tow, rve.tows[si.tow].name, si.triangle_pairs, si.examples[0].first,
                     si.examples[0].second);
  }
  for (const parallel::RefusedTow& x : r.refused_tows) {
    s += fmt::format("tow {} '{}' was left out, {}: its pairs were skipped\n", x.tow, rve.tows[x.tow].name, x.reason);
  }
  return s;
}

}  // namespace rve::cli
