#include "mesh_checks.h"

#include "core/validate.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <iterator>
#include <string>
#include <vector>

namespace rve::test {
namespace {

::testing::AssertionResult verdict(const Tow& tow, bool ok, const TowValidation& v,
                                   const char* what) {
  if (ok) return ::testing::AssertionSuccess();
  auto r = ::testing::AssertionFailure() << "tow '" << tow.name << "' is not " << what;
  for (const std::string& s : v.reasons) r << "\n  " << s;
  return r;
}

std::array<uint64_t, 3> bits(const Vec3& p) {
  return {std::bit_cast<uint64_t>(p.x()), std::bit_cast<uint64_t>(p.y()),
          std::bit_cast<uint64_t>(p.z())};
}

std::vector<std::array<uint64_t, 3>> bit_set(const Tow& t) {
  std::vector<std::array<uint64_t, 3>> s;
  s.reserve(t.vertices.size());
  for (const Vec3& p : t.vertices) s.push_back(bits(p));
  std::sort(s.begin(), s.end());
  s.erase(std::unique(s.begin(), s.end()), s.end());
  return s;
}

::testing::AssertionResult prefix_equal(const Tow& a, const Tow& b, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (bits(a.vertices[i]) != bits(b.vertices[i])) {
      return ::testing::AssertionFailure()
             << "vertex " << i << " differs: (" << a.vertices[i].transpose() << ") in '"
             << a.name << "' vs (" << b.vertices[i].transpose() << ") in '" << b.name << "'";
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace

::testing::AssertionResult is_closed(const Tow& tow) {
  const TowValidation v = validate_tow(tow);
  return verdict(tow, v.closed, v, "closed");
}

::testing::AssertionResult is_manifold(const Tow& tow) {
  const TowValidation v = validate_tow(tow);
  return verdict(tow, v.manifold, v, "manifold");
}

::testing::AssertionResult is_consistently_oriented(const Tow& tow) {
  const TowValidation v = validate_tow(tow);
  return verdict(tow, v.consistently_oriented, v, "consistently oriented");
}

::testing::AssertionResult is_outward(const Tow& tow) {
  const TowValidation v = validate_tow(tow);
  return verdict(tow, v.outward, v, "outward oriented");
}

::testing::AssertionResult is_closed_manifold_outward(const Tow& tow) {
  const TowValidation v = validate_tow(tow);
  const bool ok = v.closed && v.manifold && v.consistently_oriented && v.outward &&
                  v.nonfinite_vertices == 0 && v.beyond_float_vertices == 0 && v.duplicate_triangles == 0 &&
                  v.repeated_index_triangles == 0;
  return verdict(tow, ok, v, "a closed, manifold, outward surface");
}

::testing::AssertionResult vertices_bitwise_equal(const Tow& a, const Tow& b) {
  if (a.vertices.size() != b.vertices.size()) {
    return ::testing::AssertionFailure() << "'" << a.name << "' has " << a.vertices.size()
                                         << " vertices, '" << b.name << "' has "
                                         << b.vertices.size();
  }
  return prefix_equal(a, b, a.vertices.size());
}

::testing::AssertionResult keeps_vertices_bitwise(const Tow& before, const Tow& after) {
  if (after.vertices.size() < before.vertices.size()) {
    return ::testing::AssertionFailure() << "'" << after.name << "' has "
                                         << after.vertices.size() << " vertices, fewer than the "
                                         << before.vertices.size() << " it started with";
  }
  return prefix_equal(before, after, before.vertices.size());
}

::testing::AssertionResult same_vertex_set_bitwise(const Tow& a, const Tow& b) {
  const auto sa = bit_set(a), sb = bit_set(b);
  if (sa == sb) return ::testing::AssertionSuccess();
  std::vector<std::array<uint64_t, 3>> only_a, only_b;
  std::set_difference(sa.begin(), sa.end(), sb.begin(), sb.end(), std::back_inserter(only_a));
  std::set_difference(sb.begin(), sb.end(), sa.begin(), sa.end(), std::back_inserter(only_b));
  return ::testing::AssertionFailure() << only_a.size() << " coordinate triples only in '"
                                       << a.name << "', " << only_b.size() << " only in '"
                                       << b.name << "'";
}

}  // namespace rve::test
