// The verification after `repair --resolve` (drivers/cmd_repair.cpp runs it
// beside the write). Its own file so that tests can feed it meshes.
#pragma once

#include "core/rve.h"
#include "parallel/detect.h"
#include "parallel/repair.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rve::cli {

// The verification after the resolution: the resolved meshes detected again
// (with the detection's options: refused tows stay out, the self-check only
// without --no-self-check) for pairs that still cross and tows that cross
// themselves. The stages' own checks cover what they move; this covers
// everything, for about a third of the whole run even beside the write
// (3.5x the first detection on the default RVE: the interfaces' shared
// triangles make many near pairs; those that can only touch by their shared
// corners are not tested, parallel::DetectOptions::skip_touching_corners).
// A pair whose curves have no length (as resolve.negligible_pairs) is a
// contact at rounding level, and so is a pair the resolution left out as
// such (`contacts`: those negligible_pairs) while no vertex of either tow
// lies inside the other (max_depth 0): the sub-meshing's rounding makes such
// nearly tangent surfaces cross over curves a few 1e-6 long (the rotated
// TexGen twill's side-by-side neighbours: 5e-15 in the input, 2e-6 after
// the conforming repair). Only pairs of two resolved tows count as
// findings (a failed tow is one already), and tows crossing themselves that
// did not in the input; each is warned about by name (the first 10 pairs).
struct Verification {
  int64_t crossing_pairs = 0;  // of two resolved tows
  int64_t crossing_tows = 0;
  int64_t nested_pairs = 0;  // of two resolved tows, one inside the other
  nlohmann::json json;
};

// `status`: the resolution's per-tow status ("resolved", ...); `before`:
// the detection of the input; `contacts`: the pairs the resolution left out
// as contacts at rounding level (resolve.negligible_pairs).
Verification verify_resolution(const Rve& rve, const std::vector<Tow>& resolved, parallel::DetectOptions opt,
                               const std::vector<std::string>& status, const parallel::RepairResult& rep,
                               const parallel::DetectResult& before,
                               const std::vector<std::array<int32_t, 2>>& contacts);

}  // namespace rve::cli
