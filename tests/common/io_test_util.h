// Helpers for the io tests: a scratch folder and mesh checks that do not
// depend on the code under test.
#pragma once

#include "core/rve.h"

#include <gtest/gtest.h>

#include <string>

namespace rve::test {

// A fresh folder under the system temp dir, removed with everything in it
// when the object dies. Names carry the process id, so parallel ctest runs
// do not collide.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  // Writes `bytes` to file(name) (plainly, not atomically) and returns its path.
  std::string write(const std::string& name, const std::string& bytes) const;

 private:
  std::string path_;
};

std::string read_bytes(const std::string& path);

// True when every directed edge (a, b) occurs once and (b, a) once: a closed,
// consistently oriented, edge-manifold surface.
bool is_closed_oriented(const Tow& tow);

// Bit-for-bit equality of coordinates (so -0.0 differs from 0.0) and
// equality of triangles.
::testing::AssertionResult same_bits(const Tow& expected, const Tow& actual);

}  // namespace rve::test
