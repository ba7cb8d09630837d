#include "drivers/input_check.h"

#include "core/validate.h"
#include "drivers/cli_common.h"
#include "io/mesh_formats.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstring>
#include <numeric>

#include <chrono>
#include <filesystem>
#include <map>

namespace rve::cli {

InputCheck check_inputs(const Rve& rve, bool keep_unusable, bool log, const char* fate) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = rve.tows.size();
  std::vector<TowValidation> val(n);
  // (A workspace per thread: no fresh pages per tow. Big tows first, so a
  // large one does not start last.)
  tbb::enumerable_thread_specific<ValidationWorkspace> ws;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    return rve.tows[x].triangles.size() > rve.tows[y].triangles.size();
  });
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k != r.end(); ++k) val[order[k]] = validate_tow(rve.tows[order[k]], {}, &ws.local());
  });
  InputCheck out;
  out.refuse.assign(n, std::string());
  out.closed.assign(n, true);
  out.shells.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const TowValidation& v = val[i];
    out.closed[i] = v.boundary_edges == 0;
    // (A tow's box spans its unused vertices too: only a tow with none has its
    // one shell's box; DetectOptions::tow_shells.)
    out.shells[i] = v.unreferenced_vertices == 0 ? static_cast<int32_t>(v.shells) : 0;
    if (v.usable) continue;
    ++out.unusable;
    // Broken data is the detection's input error; an empty tow has nothing to refuse.
    const bool broken = broken_data(v) || v.triangles == 0;
    const bool refused = !keep_unusable && !broken;
    std::string reasons;
    for (const std::string& r : v.reasons) reasons += (reasons.empty() ? "" : "; ") + r;
    if (refused) out.refuse[i] = "not usable (" + reasons + ")", ++out.refused;
    out.tows.push_back({{"index", i}, {"name", rve.tows[i].name}, {"refused", refused}, {"reasons", v.reasons}});
    if (log) {
      spdlog::warn("tow {} '{}' is not usable: {}{}", i, rve.tows[i].name, reasons,
                   refused ? fmt::format("; {} (`rverepair check` lists it; --keep-unusable processes it)", fate)
                           : std::string());
    }
  }
  std::vector<char> usable(n);
  for (size_t i = 0; i < n; ++i) usable[i] = val[i].usable;
  for (const auto& [i, j] : find_copies(rve.tows, usable)) {
    ++out.copies;
    out.refuse[i] = fmt::format("a copy of tow {} '{}' (the same {} triangles)", j, rve.tows[j].name,
                                rve.tows[i].triangles.size());
    out.copy_list.push_back(report_copy(rve.tows, i, j, fate, log));
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::vector<std::array<size_t, 2>> find_copies(const std::vector<Tow>& tows, const std::vector<char>& usable) {
  // Candidates by a cheap key: the triangle count and the box of the corners
  // (bits, -0 as 0), which copies share whatever their numbering; the exact
  // test (core/validate.h same_surface) only within a key's group.
  const size_t n = tows.size();
  using Key = std::array<uint64_t, 7>;
  std::vector<Key> key(n);
  tbb::parallel_for(size_t(0), n, [&](size_t i) {
    const Tow& t = tows[i];
    const auto nv = static_cast<int32_t>(t.vertices.size());
    Box3 box;
    for (const Tri& f : t.triangles) {
      for (int32_t v : f) {
        if (v >= 0 && v < nv) box.extend(t.vertices[v]);
      }
    }
    key[i][0] = t.triangles.size();
    for (int k = 0; k < 3; ++k) {
      const double lo = box.min[k] + 0.0, hi = box.max[k] + 0.0;  // (-0 + 0 = +0)
      std::memcpy(&key[i][1 + k], &lo, sizeof lo);
      std::memcpy(&key[i][4 + k], &hi, sizeof hi);
    }
  });
  std::vector<std::array<size_t, 2>> out;
  std::map<Key, std::vector<size_t>> originals;  // key -> the tows kept so far
  for (size_t i = 0; i < n; ++i) {
    if (!usable[i] || tows[i].triangles.empty()) continue;
    std::vector<size_t>& same = originals[key[i]];
    const auto it = std::find_if(same.begin(), same.end(), [&](size_t j) { return same_surface(tows[j], tows[i]); });
    if (it == same.end()) same.push_back(i);
    else out.push_back({i, *it});
  }
  return out;
}

nlohmann::json report_copy(const std::vector<Tow>& tows, size_t copy, size_t original, const char* fate, bool log) {
  const Tow& c = tows[copy];
  const Tow& o = tows[original];
  if (log) {
    spdlog::warn("tow {} '{}' is a copy of tow {} '{}': the same {} triangles at the same coordinates (the two would "
                 "lie on each other){}{}",
                 copy, c.name, original, o.name, c.triangles.size(), *fate ? "; " : "", fate);
  }
  return {{"index", copy}, {"name", c.name}, {"copy_of", original}, {"copy_of_name", o.name}};
}

void add_input_findings(Findings& f, int64_t repeated, const InputCheck& c, const std::string& fate,
                        const std::string& kept_one, const std::string& kept_many) {
  const std::string refused_one = "unusable tow (" + fate + ")", refused_many = "unusable tows (" + fate + ")";
  const std::string copy_one = "tow copying another (" + fate + ")", copy_many = "tows copying others (" + fate + ")";
  const std::string one = "unusable tow (" + kept_one + ")", many = "unusable tows (" + kept_many + ")";
  f.add(repeated, "input given twice", "inputs given twice");
  f.add(c.refused, refused_one.c_str(), refused_many.c_str());
  f.add(c.copies, copy_one.c_str(), copy_many.c_str());
  f.add(c.unusable - c.refused, one.c_str(), many.c_str());
}

int64_t warn_repeated_inputs(const std::vector<std::string>& files, bool log) {
  std::map<std::string, int> seen;
  int64_t repeats = 0;
  for (const std::string& f : files) {
    // (An index of files: its files are counted. A parallel file is one
    // mesh, but its piece files follow it: they are counted, so that one
    // also given alone counts.)
    if (io::is_multiblock(f) || io::is_parallel_vtk(f)) continue;
    std::error_code ec;
    const std::filesystem::path c = std::filesystem::weakly_canonical(f, ec);
    if (++seen[ec ? f : c.string()] == 2) {
      ++repeats;
      if (log) spdlog::warn("input '{}' is given more than once: its tows lie on each other (a finding)", f);
    }
  }
  return repeats;
}

nlohmann::json input_check_json(const InputCheck& c) {
  return {{"unusable_tows", c.unusable}, {"tows", c.tows}, {"copied_tows", c.copies}, {"copies", c.copy_list}};
}

}  // namespace rve::cli
