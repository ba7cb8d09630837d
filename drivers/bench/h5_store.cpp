// Throughput of the HDF5 RVE store (io/h5_store.h): write and read a synthetic
// RVE of 200 tori (tessellated tubes), 25 000 triangles each, 5 M triangles
// and 2.5 M vertices in all (120 MB of vertex and index data), uncompressed
// and with gzip level 1.
//
// bytes_per_second counts the mesh payload (24 B per vertex, 12 B per
// triangle), not the file size; file_MB is the size on disk. The file goes to
// $RVE_BENCH_DIR (default: the system temp directory) and is removed at exit.
//
//   bench_h5_store [--benchmark_filter=Write]
#include "io/h5_store.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;

constexpr int kTows = 200;
constexpr int kMajor = 250;  // segments around the tube's axis circle
constexpr int kMinor = 50;   // segments around the tube

// A closed torus: 2 * kMajor * kMinor outward triangles.
rve::Tow make_torus(const rve::Vec3& center, double major, double minor, const std::string& name) {
  rve::Tow t;
  t.name = name;
  t.vertices.reserve(size_t(kMajor) * kMinor);
  t.triangles.reserve(size_t(2) * kMajor * kMinor);
  const double pi = std::numbers::pi;
  for (int i = 0; i < kMajor; ++i) {
    const double u = 2 * pi * i / kMajor;
    for (int j = 0; j < kMinor; ++j) {
      const double v = 2 * pi * j / kMinor;
      const double r = major + minor * std::cos(v);
      t.vertices.push_back(center +
                           rve::Vec3(r * std::cos(u), r * std::sin(u), minor * std::sin(v)));
    }
  }
  auto id = [](int i, int j) { return int32_t((i % kMajor) * kMinor + (j % kMinor)); };
  for (int i = 0; i < kMajor; ++i) {
    for (int j = 0; j < kMinor; ++j) {
      t.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return t;
}

const rve::Rve& synthetic_rve() {
  static const rve::Rve rve = [] {
    rve::Rve r;
    for (int k = 0; k < kTows; ++k) {
      const rve::Vec3 c(3.0 * (k % 20), 3.0 * (k / 20), 0.1 * (k % 3));
      r.tows.push_back(make_torus(c, 1.0, 0.3, "tow " + std::to_string(k)));
    }
    r.domain = r.bounds();
    r.provenance.parameters = {{"generator", "bench_h5_store"}, {"tows", std::to_string(kTows)}};
    return r;
  }();
  return rve;
}

int64_t payload_bytes(const rve::Rve& r) {
  return int64_t(r.num_vertices() * sizeof(rve::Vec3) + r.num_triangles() * sizeof(rve::Tri));
}

std::string bench_path(int gzip) {
  const char* dir = std::getenv("RVE_BENCH_DIR");
  const fs::path base = dir != nullptr ? fs::path(dir) : fs::temp_directory_path();
  return (base / ("bench_h5_store_" + std::to_string(::getpid()) + "_gz" + std::to_string(gzip) +
                  ".h5"))
      .string();
}

void remove_outputs(const std::string& path) {
  std::error_code ec;
  fs::remove(path, ec);
  fs::remove(rve::io::xdmf_path_for(path), ec);
}

void set_counters(benchmark::State& state, const rve::Rve& r, const std::string& path) {
  state.SetBytesProcessed(state.iterations() * payload_bytes(r));
  state.counters["triangles"] = double(r.num_triangles());
  state.counters["file_MB"] = double(fs::file_size(path)) / 1e6;
}

void BM_Write(benchmark::State& state) {
  const rve::Rve& r = synthetic_rve();
  const int gzip = int(state.range(0));
  const std::string path = bench_path(gzip);
  const rve::io::H5WriteOptions options{.gzip_level = gzip};
  for (auto _ : state) rve::io::write_rve_hdf5(path, r, options);
  set_counters(state, r, path);
  remove_outputs(path);
}

void BM_Read(benchmark::State& state) {
  const rve::Rve& r = synthetic_rve();
  const int gzip = int(state.range(0));
  const std::string path = bench_path(gzip);
  rve::io::write_rve_hdf5(path, r, {.gzip_level = gzip});
  for (auto _ : state) {
    rve::Rve back = rve::io::read_rve_hdf5(path);
    benchmark::DoNotOptimize(back.tows.data());
    if (back.num_triangles() != r.num_triangles()) state.SkipWithError("wrong triangle count");
  }
  set_counters(state, r, path);
  remove_outputs(path);
}

BENCHMARK(BM_Write)->ArgName("gzip")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()
    ->MinTime(2.0);
BENCHMARK(BM_Read)->ArgName("gzip")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
