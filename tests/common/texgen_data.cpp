#include "texgen_data.h"

#include "io/mesh_formats.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <utility>

namespace rve::test {

std::vector<Tow> read_texgen(const std::string& folder) {
  namespace fs = std::filesystem;
  const fs::path dir = data_path("texgen/" + folder);
  std::vector<std::pair<int, fs::path>> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || name.rfind("yarn_", 0) != 0 || e.path().extension() != ".stl") continue;
    files.emplace_back(std::stoi(name.substr(5)), e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<Tow> tows;
  for (const auto& [index, path] : files) {
    std::vector<Tow> t = io::read_mesh_file(path.string());
    EXPECT_EQ(t.size(), 1u) << path;
    for (Tow& x : t) tows.push_back(std::move(x));
  }
  return tows;
}

}  // namespace rve::test
