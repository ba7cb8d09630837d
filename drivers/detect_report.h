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
// self_intersections, refused_tows, timings_s. `read_seconds` goes into timings_s.read.
nlohmann::json detect_json(const Rve& rve, const parallel::DetectResult& r,
                           double read_seconds);

// A short human summary table.
std::string detect_table(const Rve& rve, const parallel::DetectResult& r,
                         bool all_pairs);

}  // namespace rve::cli
