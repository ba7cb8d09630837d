// Reading and writing throughput of the mesh formats and the HDF5 store, on
// the TexGen data and on a generated RVE of ~5 M triangles.
//
//   bench_io TEXGEN_DIR [TRIANGLES=5000000] [REPEATS=3]
//
// TEXGEN_DIR holds the TexGen sets (<set>/yarn_<i>.stl and <set>/clipped/...).
// The generated RVE (3D orthogonal weave, core/generator.h) is written once
// per format, one file per tow, into $RVE_BENCH_DIR (default: the system temp
// directory), then read back REPEATS times; the best time counts. MB/s are
// file bytes over wall time, 1 thread (the readers are serial per file).
// Every read-back is compared bit for bit (OBJ, PLY, OFF, HDF5) or to the
// float-rounded mesh (STL), so a fast wrong reader cannot pass.
#include "core/generator.h"
#include "io/h5_store.h"
#include "io/mesh_formats.h"
#include "parallel/generate.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double best_of(int repeats, const std::function<void()>& f) {
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

uint64_t total_bytes(const std::vector<std::string>& files) {
  uint64_t b = 0;
  for (const std::string& f : files) b += fs::file_size(f);
  return b;
}

bool same_mesh(const rve::Tow& a, const rve::Tow& b, bool float_rounded) {
  if (a.triangles != b.triangles || a.vertices.size() != b.vertices.size()) return false;
  for (size_t v = 0; v < a.vertices.size(); ++v) {
    const rve::Vec3 p = float_rounded ? rve::round_to_float(a.vertices[v]) : a.vertices[v];
    if (p != b.vertices[v]) return false;
  }
  return true;
}

void report(const char* what, uint64_t bytes, int64_t triangles, double s) {
  std::printf("%-34s %9.1f MB %8.3f s %9.1f MB/s %8.2f Mtri/s\n", what, bytes / 1e6, s,
              bytes / 1e6 / s, triangles / 1e6 / s);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s TEXGEN_DIR [TRIANGLES] [REPEATS]\n", argv[0]);
    return 1;
  }
  const fs::path texgen = argv[1];
  const int64_t target = argc > 2 ? std::atoll(argv[2]) : 5'000'000;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 3;
  tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);

  std::printf("== TexGen STL (binary, float32), read + weld, 1 thread\n");
  for (const char* set : {"plain_weave_2x2", "twill_2_2_4x4"}) {
    for (const char* sub : {"", "clipped"}) {
      std::vector<std::string> files;
      for (const auto& e : fs::directory_iterator(texgen / set / sub)) {
        if (e.path().extension() == ".stl") files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
      int64_t tris = 0;
      const double s = best_of(repeats, [&] {
        tris = 0;
        for (const std::string& f : files) tris += rve::io::read_mesh_file(f).at(0).triangles.size();
      });
      const std::string label = std::string(set) + (*sub ? "/clipped" : "");
      report(label.c_str(), total_bytes(files), tris, s);
    }
  }

  const rve::WeaveParams params =
      rve::params_for_triangles(rve::WeaveKind::kOrthogonal, target);
  const rve::Rve rve = rve::parallel::generate_rve(params);
  std::printf("\n== generated 3D orthogonal RVE: %zu tows, %zu triangles, %zu vertices\n",
              rve.tows.size(), rve.num_triangles(), rve.num_vertices());

  const char* env = std::getenv("RVE_BENCH_DIR");
  const fs::path dir = fs::path(env ? env : fs::temp_directory_path().string()) /
                       ("rve_bench_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);

  struct Variant {
    const char* label;
    rve::io::MeshFormat format;
    bool ascii;
    const char* ext;
  };
  const Variant variants[] = {
      {"STL binary", rve::io::MeshFormat::kStl, false, "stl"},
      {"STL ascii", rve::io::MeshFormat::kStl, true, "stl"},
      {"OBJ (%.17g)", rve::io::MeshFormat::kObj, false, "obj"},
      {"PLY binary (double)", rve::io::MeshFormat::kPly, false, "ply"},
      {"PLY ascii", rve::io::MeshFormat::kPly, true, "ply"},
      {"OFF", rve::io::MeshFormat::kOff, false, "off"},
  };
  int failures = 0;
  for (const Variant& v : variants) {
    std::vector<std::string> files;
    const fs::path sub = dir / (std::string(v.ext) + (v.ascii ? "_ascii" : ""));
    fs::create_directories(sub);
    for (size_t i = 0; i < rve.tows.size(); ++i) {
      files.push_back((sub / ("tow_" + std::to_string(i) + "." + v.ext)).string());
    }
    const double ws = best_of(1, [&] {
      for (size_t i = 0; i < rve.tows.size(); ++i) {
        rve::io::write_mesh_file(files[i], rve.tows[i], v.format, {}, {.ascii = v.ascii});
      }
    });
    std::vector<rve::Tow> back(rve.tows.size());
    const double rs = best_of(repeats, [&] {
      for (size_t i = 0; i < files.size(); ++i) back[i] = std::move(rve::io::read_mesh_file(files[i]).at(0));
    });
    bool ok = true;
    const bool is_stl = v.format == rve::io::MeshFormat::kStl;
    for (size_t i = 0; i < back.size() && ok; ++i) {
      // STL welds by float coordinates: compare triangle by triangle there.
      if (is_stl) {
        ok = back[i].triangles.size() == rve.tows[i].triangles.size();
        for (size_t f = 0; ok && f < back[i].triangles.size(); ++f) {
          for (int c = 0; c < 3 && ok; ++c) {
            ok = back[i].vertices[back[i].triangles[f][c]] ==
                 rve::round_to_float(rve.tows[i].vertices[rve.tows[i].triangles[f][c]]);
          }
        }
      } else {
        ok = same_mesh(rve.tows[i], back[i], false);
      }
    }
    failures += !ok;
    const uint64_t bytes = total_bytes(files);
    report((std::string("write ") + v.label).c_str(), bytes, int64_t(rve.num_triangles()), ws);
    report((std::string("read  ") + v.label + (ok ? "" : "  MISMATCH")).c_str(), bytes,
           int64_t(rve.num_triangles()), rs);
    fs::remove_all(sub);
  }

  const std::string h5 = (dir / "rve.h5").string();
  const double hw = best_of(repeats, [&] { rve::io::write_rve_hdf5(h5, rve); });
  rve::Rve h5back;
  const double hr = best_of(repeats, [&] { h5back = rve::io::read_rve_hdf5(h5); });
  bool ok = h5back.tows.size() == rve.tows.size();
  for (size_t i = 0; ok && i < rve.tows.size(); ++i) ok = same_mesh(rve.tows[i], h5back.tows[i], false);
  failures += !ok;
  const uint64_t bytes = fs::file_size(h5);
  report("write HDF5 (format 1, uncompressed)", bytes, int64_t(rve.num_triangles()), hw);
  report(ok ? "read  HDF5" : "read  HDF5  MISMATCH", bytes, int64_t(rve.num_triangles()), hr);
  fs::remove_all(dir);
  return failures == 0 ? 0 : 1;
}
