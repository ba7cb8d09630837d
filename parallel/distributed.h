// Detection and repair split over MPI ranks (`mpirun -np K rverepair ...`),
// built from the per-pair and per-tow stages of parallel/detect.h and
// parallel/repair.h. The result is exactly what detect() and repair() give in
// one process, for any K (tests/parallel/distributed_test.cpp simulates the
// ranks in one process and compares field by field; tests/drivers/mpi_test.cpp
// compares the CLI's files under mpirun).
//
// Design (measured with bench_distributed and the CLI on the default
// generated RVE: 1.2 M triangles, 64 tows, 640 box pairs, 2 cores):
// - Every rank reads the whole input (0.28 s of a 3.0 s single-process run):
//   every rank then has the tow boxes and any tow its work needs without
//   shipping meshes around.
// - Detection: the items are the self pairs (t, t) and the pairs of distinct
//   tows whose boxes overlap (all ranks compute the same list from the
//   boxes). Each gets an estimated cost (distributed.cpp); a deterministic
//   greedy longest-processing-time assignment gives each item to the rank
//   where it adds the least. Self pairs are 3/4 of the detection work and run
//   on the whole tow (its BVH built once, on its rank). With the per-tow
//   trees (the default engine) a rank builds the trees of every tow its
//   pairs touch and collides its pairs on them, as detect() does: a tree is
//   one linear pass (all 128 trees of the 5 M-triangle RVE: 0.05 s), while
//   cutting overlap pieces cost 0.7 s per rank there. With Embree, whose
//   BVHs were half the detection time, a pair of distinct tows runs on its
//   overlap pieces: the triangles of a whose boxes overlap b's box and vice
//   versa, which give exactly the pair's candidates (0.3 x the RVE's
//   vertices over all pairs). Each rank then runs narrow phase, curves and
//   depth for its pairs.
// - Refusal (a self-intersecting tow) is known only once every rank's
//   self-check is in; instead of a barrier between the self-check and the
//   pairs, pairs are computed speculatively and those of refused tows are
//   rebuilt without hits in the merge (as detect() builds them). Self-
//   intersections are rare, so this wastes nothing in the normal case and
//   saves one synchronisation.
// - One exchange: every rank's pairs and self-intersections, as bytes
//   (parallel/serialize.h), to every rank (allgather: each rank needs the
//   pairs of its tows for the repair). The merge sorts by (tow_a, tow_b)
//   exactly as detect() orders its pairs, then junctions and skipped pairs.
// - Repair: tows go to ranks by estimated embedding cost (greedy LPT); each
//   rank gathers, embeds and measures its tows; the embeddings go to rank 0
//   relative to the input tows (new vertices and sub-triangles only), which
//   derives the constraints (~0.01 s) and writes the one HDF5 file.
// - Quality stage (repair --quality, parallel/improve.h ImproveDistribution):
//   the embeddings go to every rank instead, every rank derives the same
//   constraints, coarsens, improves and checks the tows it embedded (the
//   coarsening, which edits both tows of a pair in one fixed order, exchanges
//   its candidates, evaluations and neighbourhoods each pass and decides
//   alike everywhere), and after each round sends only what the others'
//   checks need (the changed triangles and the bounds of its tows) and the
//   violations it found; the improved meshes go to rank 0 once, at the end. Sending whole meshes after
//   each round instead cost more than the improvement it split (the receiving
//   ranks' first touch of the memory). For the same reason the large
//   exchanges (the changed triangles, 42 MB each way on 5 M triangles, and
//   the coarsening's records) leave from where the data lies and are read
//   where they arrive (MpiContext::allgather_others): no message buffer, no
//   copy of the sender's own part, no copy out (0.31 -> 0.08 s there).
// - One writer, not parallel HDF5: Debian's libhdf5-dev is the serial build;
//   writing the repaired default RVE (40 MB, XDMF and report included) takes
//   ~0.3 s, a tenth of the run, and parallel HDF5 on one node would write to
//   the same disk through the same page cache. Rank 0 needs every tow's
//   embedding anyway: a pair's constraints number the vertices of both of
//   its tows.
//
// Errors: each stage catches on every rank and checks collectively
// (MpiContext::check), so an error on any rank ends every rank with the same
// exception (and exit code) instead of a hang.
#pragma once

#include "core/rve.h"
#include "parallel/broad_phase.h"
#include "parallel/detect.h"
#include "parallel/repair.h"

#include <cstdint>
#include <vector>

namespace rve::parallel {

class MpiContext;

// --- Detection ----------------------------------------------------------------

struct DetectPlan {
  int ranks = 1;
  std::vector<TowPair> items;  // self pairs (t, t) and box pairs (a < b), sorted
  std::vector<double> cost;    // #items: estimated seconds of the item's own work
  std::vector<int32_t> rank;   // #items: the rank that runs it
  std::vector<double> load;    // #ranks: estimated seconds, setup included
  int64_t candidate_tow_pairs = 0;  // box pairs of distinct tows with triangles on both sides (refused ones too)
};

// The same plan on every rank for the same tows, options and rank count.
// Checks every tow as broad_phase() does (same errors: index out of range,
// coordinate not finite or beyond float range), so a bad input fails on every
// rank alike.
DetectPlan plan_detect(const std::vector<Tow>& tows, const DetectOptions& opt, int ranks);

// The items of `rank`, sorted.
std::vector<TowPair> share_of(const DetectPlan& plan, int rank);

// What one rank found.
struct DetectShare {
  std::vector<PairCurves> pairs;               // its pairs with candidates, sorted, depth set
  std::vector<SelfIntersection> self;          // its tows that intersect themselves, sorted
  std::vector<SelfIntersection> self_contacts; // its tows that only touch themselves, sorted
  int64_t candidate_tow_pairs = 0;             // broad_phase_for_pairs' count
  int64_t candidate_triangle_pairs = 0;        // of its pairs of distinct tows
  DetectTimings timings;                       // its stages (total: the whole share)
};

// Runs the share of `rank` on the current TBB arena. `progress` as for detect().
DetectShare detect_share(const std::vector<Tow>& tows, const DetectOptions& opt,
                         const DetectPlan& plan, int rank, const ProgressFn& progress = {});

std::vector<char> serialize_share(const DetectShare& s);
DetectShare deserialize_share(const std::vector<char>& bytes);  // throws rve::Error if malformed

// detect()'s result from the shares of every rank of one plan (moved from).
// Timings: per stage the largest over the shares; total is left 0.
DetectResult merge_detect(const std::vector<Tow>& tows, const DetectOptions& opt,
                          std::vector<DetectShare> shares);

// --- Repair -------------------------------------------------------------------

struct RepairPlan {
  std::vector<double> cost;   // #tows: estimated seconds
  std::vector<int32_t> rank;  // #tows
  std::vector<double> load;   // #ranks
};

// Tows over ranks by estimated cost (greedy LPT); the same on every rank.
RepairPlan plan_repair(const std::vector<Tow>& tows, const DetectResult& det, int ranks);

// The tows of `rank`, ascending.
std::vector<int32_t> tows_of(const RepairPlan& plan, int rank);

// --- Under MPI ------------------------------------------------------------------

// Per-rank figures of a distributed run (for the report and load balance).
struct DistributedStats {
  int ranks = 1;
  std::vector<double> detect_estimate, detect_busy;  // #ranks: plan load, measured share time
  std::vector<double> repair_estimate, repair_busy;  // #ranks
  double plan_seconds = 0;      // plans (every rank, the same work)
  double exchange_seconds = 0;  // waiting + sending + merging (this rank)
};

// detect() over the ranks of `mpi` (collective). Every rank returns the full
// result. Throws on every rank when any rank fails (see MpiContext::check).
DetectResult distributed_detect(const MpiContext& mpi, const std::vector<Tow>& tows,
                                const DetectOptions& opt = {}, const ProgressFn& progress = {},
                                DistributedStats* stats = nullptr);

// repair() over the ranks of `mpi` (collective) with `det` from
// distributed_detect. Rank 0 returns the full result; the others an empty one.
RepairResult distributed_repair(const MpiContext& mpi, const std::vector<Tow>& tows,
                                const DetectResult& det, const RepairOptions& opt = {},
                                const ProgressFn& progress = {}, DistributedStats* stats = nullptr);

}  // namespace rve::parallel
