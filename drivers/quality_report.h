// Element quality of a whole RVE for the reports of `repair` (issue 5): the
// input, the output, the ring of output triangles around the curves, and the
// count the quality target is about (output triangles under 5 degrees whose
// input parent was not).
#pragma once

#include "core/rve.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace rve::cli {

// Quality over the triangles of many tows (all, or those with ring[t][f]);
// tows as parallel tasks, merged in tow order.
struct RveQuality {
  int64_t triangles = 0;
  int64_t degenerate = 0;         // zero area in floating point
  double min_angle_deg = 0;       // over the selection (0 when empty)
  double max_angle_deg = 0;
  double max_aspect_ratio = 0;    // +inf when a triangle is degenerate
  double p50_aspect_ratio = 0, p99_aspect_ratio = 0, p999_aspect_ratio = 0;  // nearest rank
  int64_t aspect_above[3] = {};   // > 5, 10, 100
  int64_t min_angle_below[2] = {};  // < 5, 10 degrees
  std::vector<int64_t> aspect_histogram;     // over kAspectBinEdges (core/quality.h)
  std::vector<int64_t> min_angle_histogram;  // over kMinAngleBinEdges
};

// `ring`: empty for every triangle, else #tows flags of #triangles each.
RveQuality rve_quality(const std::vector<const Tow*>& tows, const std::vector<std::vector<char>>& ring = {});

// The quality figures of a repair, computed together (each tow's input and
// output metrics once; tows as parallel tasks, merged in tow order, so the
// figures do not depend on the threads).
struct RepairQuality {
  RveQuality input, output, output_ring;  // output_ring: triangles with ring[t][f]
  // Output triangles with a min angle under 5 degrees whose parent (input
  // triangle parent[t][f] of tows_in[t], or of tows_in[source[t][f]]) has at least 5.
  int64_t new_min_angle_below_5 = 0;
  int64_t triangles_above_max_aspect = 0;  // output triangles above max_aspect
};

// ring: #tows flags of #triangles each (of the output). source (empty, or
// one entry per tow, null or an empty vector for "its own"): the input tow
// each output triangle's parent belongs to (the resolved meshes of --resolve
// borrow triangles of other tows).
RepairQuality repair_quality(const std::vector<Tow>& tows_in, const std::vector<const Tow*>& tows_out,
                             const std::vector<const std::vector<int32_t>*>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect,
                             const std::vector<const std::vector<int32_t>*>& source = {});

// The input's share of repair_quality (its figures, and which of its
// triangles are under 5 degrees), computed on its own so that it can run
// while the input is detected and repaired (it only reads the input).
class InputQuality {
 public:
  InputQuality();
  explicit InputQuality(const std::vector<Tow>& tows_in);
  InputQuality(InputQuality&&) noexcept;
  InputQuality& operator=(InputQuality&&) noexcept;
  ~InputQuality();

 private:
  struct Parts;
  std::unique_ptr<Parts> parts_;
  friend RepairQuality repair_quality(const std::vector<Tow>& tows_in, InputQuality input,
                                      const std::vector<const Tow*>& tows_out,
                                      const std::vector<const std::vector<int32_t>*>& parent,
                                      const std::vector<std::vector<char>>& ring, double max_aspect,
                                      const std::vector<const std::vector<int32_t>*>& source);
};

// As above with the input's share done (InputQuality(tows_in), consumed):
// the same figures (the version above is this one with InputQuality(tows_in)).
RepairQuality repair_quality(const std::vector<Tow>& tows_in, InputQuality input,
                             const std::vector<const Tow*>& tows_out,
                             const std::vector<const std::vector<int32_t>*>& parent,
                             const std::vector<std::vector<char>>& ring, double max_aspect,
                             const std::vector<const std::vector<int32_t>*>& source = {});

nlohmann::json quality_json(const RveQuality& q);

}  // namespace rve::cli
