#include "io_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include <unistd.h>

namespace rve::test {

namespace fs = std::filesystem;

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  fs::path p = fs::temp_directory_path() /
               ("rve_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  path_ = p.string();
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& bytes) const {
  const std::string p = file(name);
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return p;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool is_closed_oriented(const Tow& tow) {
  std::vector<std::pair<int32_t, int32_t>> edges;
  edges.reserve(3 * tow.triangles.size());
  for (const Tri& t : tow.triangles) {
    for (int k = 0; k < 3; ++k) edges.emplace_back(t[k], t[(k + 1) % 3]);
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size(); ++i) {
    if (i + 1 < edges.size() && edges[i] == edges[i + 1]) return false;  // used twice
    if (!std::binary_search(edges.begin(), edges.end(),
                            std::make_pair(edges[i].second, edges[i].first))) {
      return false;  // no opposite half-edge
    }
  }
  return true;
}

::testing::AssertionResult same_bits(const Tow& expected, const Tow& actual) {
  if (expected.vertices.size() != actual.vertices.size()) {
    return ::testing::AssertionFailure() << "vertex count " << actual.vertices.size()
                                         << ", expected " << expected.vertices.size();
  }
  for (size_t i = 0; i < expected.vertices.size(); ++i) {
    if (std::memcmp(expected.vertices[i].data(), actual.vertices[i].data(), 3 * sizeof(double)) !=
        0) {
      return ::testing::AssertionFailure()
             << "vertex " << i << " is (" << actual.vertices[i].transpose() << "), expected ("
             << expected.vertices[i].transpose() << ")";
    }
  }
  if (expected.triangles != actual.triangles) {
    return ::testing::AssertionFailure() << "triangles differ";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace rve::test
