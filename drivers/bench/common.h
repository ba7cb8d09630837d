// What the benchmark programs share: the TexGen folders and the generated
// RVEs they read. Header only (each drivers/bench/<name>.cpp is a program).
#pragma once

#include "core/generator.h"
#include "core/rve.h"
#include "io/mesh_formats.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace rve::bench {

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

}  // namespace rve::bench
