// What the benchmark programs share: the TexGen folders and the generated
// RVEs they read. Header only (each drivers/bench/<name>.cpp is a program).
#pragma once

#include "core/generator.h"
#include "core/rve.h"
#include "io/mesh_formats.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace rve::bench {

// The process's peak resident memory in MiB since start or since the last
// reset_peak_rss() (Linux VmHWM; 0 where /proc is not readable).
inline double peak_rss_since_reset_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;  // kB
  }
  return 0;
}

// Resets the peak to the current resident memory (Linux clear_refs 5);
// false where that is not possible (the peak then stays the process's).
inline bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  return static_cast<bool>(out << "5" << std::flush);
}

// The tows of a TexGen folder: yarn_<i>.stl in the order of i.
inline std::vector<Tow> load_folder(const std::filesystem::path& dir) {
  std::vector<std::pair<int, std::filesystem::path>> files;
  for (const std::filesystem::directory_entry& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.rfind("yarn_", 0) == 0 && e.path().extension() == ".stl") {
      files.emplace_back(std::stoi(name.substr(5)), e.path());
    }
  }
  std::sort(files.begin(), files.end());
  std::vector<Tow> tows;
  for (const auto& [i, p] : files) {
    for (Tow& t : io::read_mesh_file(p.string())) tows.push_back(std::move(t));
  }
  return tows;
}

// The tows of a generated RVE, generated in parallel.
inline std::vector<Tow> generated(const WeaveParams& p) {
  std::vector<Tow> tows(static_cast<size_t>(tow_count(p)));
  tbb::parallel_for(size_t(0), tows.size(), [&](size_t i) { tows[i] = generate_tow(p, int64_t(i)); });
  return tows;
}

// The RVE options two programs share: --generated (the default generated
// RVE) and --triangles N (one scaled to about N triangles). Reads argv[i]
// (and its value); returns false when it is neither.
struct RveChoice {
  bool generated = false;
  int64_t triangles = 0;
  bool parse(int argc, char** argv, int& i) {
    const std::string a = argv[i];
    if (a == "--generated") return generated = true;
    if (a == "--triangles" && i + 1 < argc) return triangles = std::atoll(argv[++i]), true;
    return false;
  }
};

// f(label, tows) for every TexGen folder of texgen_dir ("-": none) with
// yarn_<i>.stl files, in name order, then the generated RVEs chosen.
template <class F>
void for_each_rve(const std::string& texgen_dir, const RveChoice& c, F&& f) {
  if (texgen_dir != "-") {
    std::vector<std::filesystem::path> sets;
    for (const std::filesystem::directory_entry& e : std::filesystem::directory_iterator(texgen_dir)) {
      if (e.is_directory()) sets.push_back(e.path());
    }
    std::sort(sets.begin(), sets.end());
    for (const std::filesystem::path& s : sets) {
      std::vector<Tow> tows = load_folder(s);
      if (!tows.empty()) f("texgen/" + s.filename().string(), tows);
    }
  }
  if (c.generated) f(std::string("generated default_rve_params()"), generated(default_rve_params()));
  if (c.triangles > 0) {
    f("generated ~" + std::to_string(c.triangles) + " triangles",
      generated(scale_to_triangles(default_rve_params(), c.triangles)));
  }
}

}  // namespace rve::bench
