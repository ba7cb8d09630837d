#include "parallel/generate.h"

#include "core/error.h"

#include <tbb/parallel_for.h>

#include <exception>
#include <optional>

namespace rve::parallel {

Rve generate_rve(const WeaveParams& p) {
  const int64_t n = tow_count(p);  // checks the parameters
  Rve rve;
  rve.tows.resize(size_t(n));
  // An exception must not leave the parallel loop half-way with others'
  // results unknown: record per tow, rethrow the first by index.
  std::vector<std::optional<Error>> errors(static_cast<size_t>(n));
  tbb::parallel_for(int64_t(0), n, [&](int64_t i) {
    try {
      rve.tows[size_t(i)] = generate_tow(p, i);
    } catch (const Error& e) {
      errors[size_t(i)] = e;
    }
  });
  for (const auto& e : errors) {
    if (e) throw *e;
  }
  rve.domain = weave_domain(p);
  if (p.periodic_copies == 1) {
    // The 8 neighbouring cells' copies, shift by shift (see WeaveParams).
    const Vec3 period = rve.domain.max - rve.domain.min;
    const std::vector<std::pair<int, int>> shifts = {{-1, -1}, {0, -1}, {1, -1}, {-1, 0},
                                                     {1, 0},   {-1, 1}, {0, 1},  {1, 1}};
    rve.tows.resize(size_t(n) * (shifts.size() + 1));
    tbb::parallel_for(size_t(0), shifts.size() * size_t(n), [&](size_t k) {
      const auto [si, sj] = shifts[k / size_t(n)];
      const Tow& base = rve.tows[k % size_t(n)];
      Tow& copy = rve.tows[size_t(n) + k];
      copy.name = base.name + "@" + std::to_string(si) + "," + std::to_string(sj);
      copy.triangles = base.triangles;
      const Vec3 shift(si * period.x(), sj * period.y(), 0.0);
      copy.vertices.resize(base.vertices.size());
      for (size_t v = 0; v < base.vertices.size(); ++v) copy.vertices[v] = base.vertices[v] + shift;
    });
  }
  rve.periodic = {true, true, false};
  rve.units = "mm";
  rve.provenance.parameters = format_params(p);
  return rve;
}

}  // namespace rve::parallel
