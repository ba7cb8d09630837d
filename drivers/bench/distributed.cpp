// bench_distributed INPUT [RANKS...]: how the MPI split (parallel/distributed.h)
// balances, measured in CPU seconds on one thread, so the figures hold on a
// loaded machine where wall times do not. For each rank count it runs every
// rank's detection share and repair share one after the other in this
// process and prints, per rank, the plan's estimate and the CPU time taken,
// against detect() and repair() of the whole RVE. The ideal wall-clock
// speed-up of K ranks is then
//   (read + detect + repair + write) / (read + max_r share_r + write + exchange),
// with read and write repeated (read on every rank, write on rank 0).
#include "io/read_inputs.h"
#include "parallel/distributed.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

namespace {

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rve;
  using namespace rve::parallel;
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_distributed INPUT [RANKS...]\n");
    return 1;
  }
  std::vector<int> rank_counts;
  for (int i = 2; i < argc; ++i) rank_counts.push_back(std::atoi(argv[i]));
  if (rank_counts.empty()) rank_counts = {2, 3, 4};
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);

  double c0 = cpu_now();
  const Rve rve = io::read_inputs({argv[1]});
  const double read_s = cpu_now() - c0;
  c0 = cpu_now();
  const DetectResult det = detect(rve.tows);
  const double detect_s = cpu_now() - c0;
  c0 = cpu_now();
  const RepairResult rep = repair(rve.tows, det);
  const double repair_s = cpu_now() - c0;
  std::printf("%zu tows, %zu triangles; CPU s (1 thread): read %.3f  detect %.3f (bvh %.3f broad %.3f "
              "self %.3f narrow %.3f curves %.3f depth %.3f)  repair %.3f (embed %.3f quality %.3f)\n",
              rve.tows.size(), rve.num_triangles(), read_s, detect_s, det.timings.bvh, det.timings.broad,
              det.timings.self, det.timings.narrow, det.timings.curves, det.timings.depth, repair_s,
              rep.timings.embed, rep.timings.quality);

  {
    // Calibration: self pairs on rank 0, pairs of distinct tows on rank 1.
    DetectPlan cal = plan_detect(rve.tows, {}, 2);
    double tri = 0, overlap = 0;
    for (size_t i = 0; i < cal.items.size(); ++i) {
      const bool self = cal.items[i].tow_a == cal.items[i].tow_b;
      cal.rank[i] = self ? 0 : 1;
      if (self) tri += static_cast<double>(rve.tows[cal.items[i].tow_a].triangles.size());
      else overlap += cal.cost[i];
    }
    c0 = cpu_now();
    const DetectShare s0 = detect_share(rve.tows, {}, cal, 0);
    const double self_cpu = cpu_now() - c0;
    c0 = cpu_now();
    const DetectShare s1 = detect_share(rve.tows, {}, cal, 1);
    const double cross_cpu = cpu_now() - c0;
    std::printf("calibration: self pairs %.3f s CPU (%.3g s per triangle); other pairs %.3f s CPU "
                "(%.3g CPU s per estimated s; depth %.3f s of it)\n",
                self_cpu, self_cpu / tri, cross_cpu, cross_cpu / overlap, s1.timings.depth);
  }
  for (int k : rank_counts) {
    c0 = cpu_now();
    const DetectPlan dp = plan_detect(rve.tows, {}, k);
    const double plan_s = cpu_now() - c0;
    double setup_triangles = 0;  // of tows named in a rank's pairs of distinct tows (depth trees)
    std::vector<double> detect_cpu(k), repair_cpu(k);
    // Last rank first: the first share in the process pays the first touch of
    // its memory, which a rank of its own pays as well; the runs after it
    // reuse freed pages. Reversing shows whether an imbalance is that.
    for (int r = k - 1; r >= 0; --r) {
      std::vector<char> has(rve.tows.size(), 0);
      for (const TowPair& p : share_of(dp, r)) {
        if (p.tow_a != p.tow_b) has[p.tow_a] = has[p.tow_b] = 1;
      }
      for (size_t t = 0; t < has.size(); ++t) setup_triangles += has[t] ? rve.tows[t].triangles.size() : 0;
      c0 = cpu_now();
      const DetectShare s = detect_share(rve.tows, {}, dp, r);
      detect_cpu[r] = cpu_now() - c0;
    }
    c0 = cpu_now();
    const RepairPlan rp = plan_repair(rve.tows, det, k);
    const double rplan_s = cpu_now() - c0;
    for (int r = 0; r < k; ++r) {
      c0 = cpu_now();
      const std::vector<TowEmbedding> e = repair_tows(rve.tows, det, tows_of(rp, r));
      repair_cpu[r] = cpu_now() - c0;
    }
    double overlap = 0, verts = 0;
    for (size_t i = 0; i < dp.items.size(); ++i) {
      if (dp.items[i].tow_a != dp.items[i].tow_b) overlap += dp.cost[i] / 2.3e-6;  // kPairPerVertex
    }
    for (const Tow& t : rve.tows) verts += static_cast<double>(t.vertices.size());
    std::printf("\npair box overlaps hold %.2f x the vertices of the RVE\n", overlap / verts);
    std::printf("\n%d ranks: plans %.3f + %.3f s; tows in pairs on %.2f ranks on average\n", k, plan_s, rplan_s,
                setup_triangles / static_cast<double>(rve.num_triangles()));
    std::printf("  rank  detect est  detect cpu  repair est  repair cpu\n");
    for (int r = 0; r < k; ++r) {
      std::printf("  %4d  %10.3f  %10.3f  %10.3f  %10.3f\n", r, dp.load[r], detect_cpu[r], rp.load[r],
                  repair_cpu[r]);
    }
    const double dmax = *std::max_element(detect_cpu.begin(), detect_cpu.end());
    const double rmax = *std::max_element(repair_cpu.begin(), repair_cpu.end());
    double dsum = 0;
    for (double d : detect_cpu) dsum += d;
    std::printf("  detect: max %.3f (work %.3f vs %.3f in one process); repair: max %.3f\n", dmax, dsum,
                detect_s, rmax);
    std::printf("  compute speed-up (detect + repair, plans included): %.2fx\n",
                (detect_s + repair_s) / (plan_s + rplan_s + dmax + rmax));
  }
  return 0;
}
