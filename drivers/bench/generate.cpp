// Generation time of textile RVEs (parallel/generate.h): the built-in
// default RVE (3D orthogonal, ~1.1 M triangles) and a 5 M-triangle 3D
// orthogonal RVE (params_for_triangles), at 1 and 2 threads.
//
// Counters: triangles, tows, and triangles_per_s (rate over wall time).
//
//   bench_generate [--benchmark_filter=5M]
#include "parallel/generate.h"

#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

namespace {

void run(benchmark::State& state, const rve::WeaveParams& p) {
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(state.range(0)));
  size_t triangles = 0, tows = 0;
  for (auto _ : state) {
    rve::Rve r = rve::parallel::generate_rve(p);
    triangles = r.num_triangles();
    tows = r.tows.size();
    benchmark::DoNotOptimize(r.tows.data());
  }
  state.counters["triangles"] = double(triangles);
  state.counters["tows"] = double(tows);
  state.counters["triangles_per_s"] =
      benchmark::Counter(double(triangles) * double(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_DefaultRve(benchmark::State& state) { run(state, rve::default_rve_params()); }

void BM_Orthogonal5M(benchmark::State& state) {
  static const rve::WeaveParams p = rve::params_for_triangles(rve::WeaveKind::kOrthogonal, 5'000'000);
  run(state, p);
}

BENCHMARK(BM_DefaultRve)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);
BENCHMARK(BM_Orthogonal5M)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
