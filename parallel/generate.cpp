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
  rve.periodic = {true, true, false};
  rve.units = "mm";
  rve.provenance.parameters = format_params(p);
  return rve;
}

}  // namespace rve::parallel
