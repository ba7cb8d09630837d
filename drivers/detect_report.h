// JSON and table forms of the detection result (shared by detect and repair).
#pragma once

#include "core/rve.h"
#include "parallel/detect.h"

#include <nlohmann/json.hpp>

#include <string>

namespace rve::cli {

// The keys scripts rely on (README, "detect JSON"): tows, triangles,
// candidate_tow_pairs, intersecting_pairs, contact_pairs, curves,
// closed_curves, open_curves, curve_length, junctions, max_depth, pairs[...],
// self_intersections, refused_tows, timings_s; and nested_pairs, nested[...]
// (a, b, name_a, name_b, inside_a, inside_b, max_depth: pairs with no crossing
// curve where one tow lies inside the other, DetectResult::nested; their depth
// counts in max_depth). `read_seconds` goes into timings_s.read.
nlohmann::json detect_json(const Rve& rve, const parallel::DetectResult& r,
                           double read_seconds);

// One line for a nested pair: which tow lies inside which, how many of its
// vertices, how deep.
std::string nested_line(const Rve& rve, const parallel::NestedPair& n);
// One warning per nested pair (nested_line, then `tail`), the first 10, then
// how many more.
void warn_nested(const Rve& rve, const std::vector<parallel::NestedPair>& nested, const std::string& tail);

// A short human summary table.
std::string detect_table(const Rve& rve, const parallel::DetectResult& r,
                         bool all_pairs);

}  // namespace rve::cli
