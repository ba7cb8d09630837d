// Plans, shares and merges of the distributed pipeline (see distributed.h).
//
// Cost model (CPU seconds on one core; constants fitted with bench_distributed
// on the default generated RVE, 1.2 M triangles, 64 tows, 640 box pairs;
// kSelfPerTriangle refitted on the 5 M-triangle RVE at 2 ranks after the
// self-check moved to its own trees (parallel/self_check.h: ~4x cheaper; the
// ranks' busy times went from 2.0 / 2.8 s to 2.13 / 2.17 s); only the ratios
// matter, and only for speed: any assignment gives the same result):
//   self pair (t, t)        kSelfPerTriangle x #triangles (its tow's BVH,
//                           collide, narrow phase)
//   pair (a, b)             kPairPerVertex x vertices of a and b inside the
//                           overlap of the two tow boxes, every 8th counted
//                           (the overlap pieces' BVHs, collide, narrow,
//                           curves, depth queries)
//   tow setup on a rank     kSetupPerTriangle x #triangles, once per tow named
//                           by the rank's pairs (its tree for the pairs and the
//                           depth stage; none where the rank runs its self pair,
//                           whose tree the per-tow trees engine reuses)
//   repair of a tow         kCopyPerTriangle x #triangles (copy, quality) +
//                           kEmbedPerCrossed x triangles its curves cross +
//                           kEmbedPerPoint x curve points
#include "parallel/distributed.h"
#include "parallel/improve.h"

#include "core/error.h"
#include "parallel/depth.h"
#include "parallel/mpi_context.h"
#include "parallel/progress.h"
#include "parallel/serialize.h"
#include "parallel/tow_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

namespace rve::parallel {

namespace {

constexpr double kSelfPerTriangle = 0.3e-6;
constexpr double kPairPerVertex = 2.3e-6;
constexpr double kSetupPerTriangle = 0.15e-6;
constexpr double kCopyPerTriangle = 0.08e-6;
constexpr double kEmbedPerCrossed = 2.5e-6;
constexpr double kEmbedPerPoint = 0.3e-6;

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// About how many vertices of `tow` lie in `b`: every kVertexStride-th vertex
// counted, times the stride (a cost estimate only; the plan's speed mattered:
// counting every vertex of both tows of every box pair took ~0.4 s of a
// 5 M-triangle run on every rank, before any work was split).
constexpr size_t kVertexStride = 32;
int64_t vertices_in(const Tow& tow, const Box3& b) {
  int64_t n = 0;
  for (size_t i = 0; i < tow.vertices.size(); i += kVertexStride) {
    const Vec3& p = tow.vertices[i];
    n += (b.min.array() <= p.array()).all() && (p.array() <= b.max.array()).all();
  }
  return n * static_cast<int64_t>(kVertexStride);
}

// The triangles of one tow whose boxes overlap a box (inclusive), as a
// compact mesh: same coordinates, triangles in the tow's order.
struct Piece {
  Tow mesh;
  std::vector<int32_t> triangle;  // #mesh.triangles: the tow's triangle index
};

struct OverlapPiece {
  int32_t tow_a, tow_b;
  Piece a, b;  // a's triangles that overlap b's box, and b's that overlap a's
};

Box3 triangle_box(const Tow& t, const Tri& f) {
  Box3 b;
  for (int32_t v : f) b.extend(t.vertices[v]);
  return b;
}

Piece cut_piece(const Tow& tow, const Box3& box) {
  Piece p;
  p.mesh.name = tow.name;
  std::vector<int32_t> remap(tow.vertices.size(), -1);
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    if (!triangle_box(tow, tow.triangles[f]).overlaps(box)) continue;
    Tri g;
    for (int c = 0; c < 3; ++c) {
      int32_t& m = remap[tow.triangles[f][c]];
      if (m < 0) {
        m = static_cast<int32_t>(p.mesh.vertices.size());
        p.mesh.vertices.push_back(tow.vertices[tow.triangles[f][c]]);
      }
      g[c] = m;
    }
    p.mesh.triangles.push_back(g);
    p.triangle.push_back(static_cast<int32_t>(f));
  }
  return p;
}

// Tow boxes as the broad phase computes them (the box of the triangles).
Box3 tow_box(const Tow& t) {
  Box3 b;
  for (const Tri& f : t.triangles) b.extend(triangle_box(t, f));
  return b;
}

// For each pair (a, b), a != b: the pieces whose triangle pairs are exactly
// the pair's candidates (a candidate's triangle box overlaps the other's
// triangle box, which lies in the other tow's box).
std::vector<OverlapPiece> overlap_pieces(const std::vector<Tow>& tows, const std::vector<TowPair>& pairs) {
  std::vector<char> need(tows.size(), 0);
  for (const TowPair& p : pairs) need[p.tow_a] = need[p.tow_b] = 1;
  std::vector<Box3> boxes(tows.size());
  tbb::parallel_for(size_t(0), tows.size(), [&](size_t t) {
    if (need[t]) boxes[t] = tow_box(tows[t]);
  });
  std::vector<OverlapPiece> out(pairs.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, pairs.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const auto [a, b] = pairs[i];
      out[i].tow_a = a, out[i].tow_b = b;
      out[i].a = cut_piece(tows[a], boxes[b]);
      out[i].b = cut_piece(tows[b], boxes[a]);
    }
  });
  return out;
}

// Greedy LPT: items by decreasing cost (ties by index), each to the rank
// where load + cost + setup is least (ties: the lower rank). setup(r, i) is
// the one-time cost item i adds on rank r. Deterministic: the same on every
// rank.
template <class Setup, class Commit>
std::vector<int32_t> assign(const std::vector<double>& cost, int ranks, std::vector<double>& load,
                            Setup setup, Commit commit) {
  std::vector<size_t> order(cost.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return cost[x] > cost[y]; });
  load.assign(ranks, 0.0);
  std::vector<int32_t> rank(cost.size(), 0);
  for (size_t i : order) {
    int best = 0;
    double best_load = std::numeric_limits<double>::infinity();
    for (int r = 0; r < ranks; ++r) {
      const double l = load[r] + cost[i] + setup(r, i);
      if (l < best_load) best = r, best_load = l;
    }
    load[best] = best_load;
    rank[i] = best;
    commit(best, i);
  }
  return rank;
}

}  // namespace

DetectPlan plan_detect(const std::vector<Tow>& tows, const DetectOptions& opt, int ranks) {
  if (ranks < 1) throw Error("rank count " + std::to_string(ranks) + " < 1");
  if (tows.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("more than 2^31-1 tows");
  }
  const auto nt = static_cast<int32_t>(tows.size());
  DetectPlan plan;
  plan.ranks = ranks;

  // Boxes with broad_phase()'s checks; the first bad tow (by index) fails.
  std::vector<Box3> boxes(nt);
  detail::FirstError error;
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      try {
        boxes[t] = detail::checked_tow_box(tows[t], detail::tow_label(tows, t));
      } catch (...) {
        error.record(t, std::current_exception());
      }
    }
  });
  error.rethrow_if_any();

  // Items: what broad_phase() would collide (nothing of a refused tow's:
  // merge_detect lists its pairs).
  const std::vector<char> refused = detail::refused_flags(tows, opt);
  auto is_refused = [&](int32_t t) { return !refused.empty() && refused[t]; };
  for (const TowPair& p : overlapping_box_pairs(boxes)) {
    if (tows[p.tow_a].triangles.empty() || tows[p.tow_b].triangles.empty()) continue;
    ++plan.candidate_tow_pairs;
    if (is_refused(p.tow_a) || is_refused(p.tow_b)) continue;
    plan.items.push_back(p);
  }
  if (opt.check_self) {
    for (int32_t t = 0; t < nt; ++t) {
      if (tows[t].triangles.size() >= 2 && !is_refused(t)) plan.items.push_back({t, t});
    }
  }
  std::sort(plan.items.begin(), plan.items.end());

  // Costs (parallel over items; each writes its slot).
  const size_t ni = plan.items.size();
  plan.cost.resize(ni);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, ni, 4), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const auto [a, b] = plan.items[i];
      if (a == b) {
        plan.cost[i] = kSelfPerTriangle * static_cast<double>(tows[a].triangles.size());
        continue;
      }
      Box3 o;
      o.min = boxes[a].min.cwiseMax(boxes[b].min);
      o.max = boxes[a].max.cwiseMin(boxes[b].max);
      plan.cost[i] = kPairPerVertex * static_cast<double>(vertices_in(tows[a], o) + vertices_in(tows[b], o));
    }
  });

  std::vector<std::vector<char>> has(ranks, std::vector<char>(nt, 0));
  auto setup_of = [&](int32_t t) { return kSetupPerTriangle * static_cast<double>(tows[t].triangles.size()); };
  plan.rank = assign(
      plan.cost, ranks, plan.load,
      [&](int r, size_t i) {
        const auto [a, b] = plan.items[i];
        // A self pair builds its own tow's tree (in its cost), which the
        // rank's other pairs of that tow reuse (the per-tow trees engine).
        if (a == b) return 0.0;
        return (has[r][a] ? 0.0 : setup_of(a)) + (has[r][b] ? 0.0 : setup_of(b));
      },
      [&](int r, size_t i) { has[r][plan.items[i].tow_a] = has[r][plan.items[i].tow_b] = 1; });
  return plan;
}

std::vector<TowPair> share_of(const DetectPlan& plan, int rank) {
  std::vector<TowPair> out;
  for (size_t i = 0; i < plan.items.size(); ++i) {
    if (plan.rank[i] == rank) out.push_back(plan.items[i]);
  }
  return out;
}

DetectShare detect_share(const std::vector<Tow>& tows, const DetectOptions& opt,
                         const DetectPlan& plan, int rank, const ProgressFn& progress) {
  const auto t_start = Clock::now();
  auto report = [&](const char* stage, int64_t done, int64_t total) {
    if (progress) progress(stage, done, total);
  };
  DetectShare out;
  std::vector<TowPair> self_items, cross_items;
  for (const TowPair& p : share_of(plan, rank)) (p.tow_a == p.tow_b ? self_items : cross_items).push_back(p);
  // On the per-tow trees (the default engine) a rank builds the trees of the
  // tows its pairs touch, a linear pass each (cheaper than cutting overlap
  // pieces), and collides its self and cross pairs on them as detect() does.
  // With Embree, whose scenes cost far more, the pairs of distinct tows run
  // on their overlap pieces instead (below).
  const bool on_trees = opt.broad.pair_engine == PairEngine::kTrees;
  out.candidate_tow_pairs = static_cast<int64_t>(cross_items.size());
  if (on_trees) {
    self_items.insert(self_items.end(), cross_items.begin(), cross_items.end());
    cross_items.clear();
  } else {
    report("broad phase", 0, 1);  // (the trees' path reports per tow and pair, as detect())
  }

  // Self pairs on the whole tows (each tow's self pair is on one rank only),
  // narrowed inside the collide as detect() does.
  std::vector<detail::SelfHits> self_hits;
  BroadPhaseResult bp =
      detail::broad_phase_self_narrow(tows, &self_items, opt.broad, self_hits, on_trees ? progress : ProgressFn());
  // Pairs of distinct tows on their overlap pieces: same candidates, a
  // fraction of the BVH work, and no tow built on every rank.
  auto t0 = Clock::now();
  std::vector<OverlapPiece> pieces = overlap_pieces(tows, cross_items);
  const double cut_s = seconds_since(t0);
  std::vector<Tow> piece_tows(2 * pieces.size());
  std::vector<TowPair> piece_pairs;
  for (size_t i = 0; i < pieces.size(); ++i) {
    piece_tows[2 * i] = std::move(pieces[i].a.mesh);
    piece_tows[2 * i + 1] = std::move(pieces[i].b.mesh);
    piece_pairs.push_back({static_cast<int32_t>(2 * i), static_cast<int32_t>(2 * i + 1)});
  }
  // On the pieces' own trees (no Embree scene), as detect() does for whole
  // tows: the same candidates as broad_phase_for_pairs (parallel/tow_bvh.h).
  std::vector<detail::SelfHits> no_self_hits;  // (the list has no self pairs)
  BroadPhaseResult cp = detail::broad_phase_self_narrow(piece_tows, &piece_pairs, opt.broad, no_self_hits);
  piece_tows.clear();
  piece_tows.shrink_to_fit();
  for (TowPairCandidates& c : cp.pairs) {
    const OverlapPiece& piece = pieces[c.tow_a / 2];
    // The piece keeps its tow's triangle order, so the mapped list stays sorted.
    for (CandidatePair& x : c.pairs) x.tri_a = piece.a.triangle[x.tri_a], x.tri_b = piece.b.triangle[x.tri_b];
    c.tow_a = piece.tow_a, c.tow_b = piece.tow_b;
    bp.pairs.push_back(std::move(c));
  }
  out.timings.bvh = bp.bvh_seconds + cp.bvh_seconds + cut_s;
  out.timings.broad = bp.collide_seconds - bp.self_seconds + cp.collide_seconds - cp.self_seconds;
  if (!on_trees) report("broad phase", 1, 1);

  std::vector<const TowPairCandidates*> cross;
  for (const TowPairCandidates& c : bp.pairs) {
    cross.push_back(&c);
    out.candidate_triangle_pairs += static_cast<int64_t>(c.pairs.size());
  }
  t0 = Clock::now();
  out.self = detail::self_intersections_from_hits(self_hits, &out.self_contacts);
  out.timings.self = bp.self_seconds + cp.self_seconds + seconds_since(t0);

  // Speculative: a pair of a tow that another rank finds self-intersecting
  // is rebuilt without hits by merge_detect.
  const size_t np = cross.size();
  std::vector<std::vector<PairHit>> hits(np);
  t0 = Clock::now();
  {
    StageProgress narrowing(progress, "narrow phase", static_cast<int64_t>(np));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k, narrowing.add()) hits[k] = narrow_phase(tows, *cross[k]);
    });
    narrowing.finish();
  }
  out.timings.narrow = seconds_since(t0);

  t0 = Clock::now();
  out.pairs.resize(np);
  {
    StageProgress chaining(progress, "curves", static_cast<int64_t>(np));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k, chaining.add()) {
        out.pairs[k] = pair_curves(tows, cross[k]->tow_a, cross[k]->tow_b, std::move(hits[k]), opt);
      }
    });
    chaining.finish();
  }
  out.timings.curves = seconds_since(t0);

  std::vector<char> want(np, 0);
  for (size_t k = 0; k < np; ++k) want[k] = wants_depth(out.pairs[k], opt);
  StageProgress depths(progress, "depth", std::count(want.begin(), want.end(), char(1)));  // (this rank's share)
  t0 = Clock::now();
  compute_depths(tows, out.pairs, want, &bp.depth_trees, [&] { depths.add(); });
  out.timings.depth = seconds_since(t0);
  depths.finish();
  out.timings.total = seconds_since(t_start);
  return out;
}

std::vector<char> serialize_share(const DetectShare& s) {
  ByteWriter w;
  w.pod(static_cast<uint64_t>(s.pairs.size()));
  for (const PairCurves& p : s.pairs) write_pair_curves(w, p);
  w.pod(static_cast<uint64_t>(s.self.size()));
  for (const SelfIntersection& x : s.self) write_self_intersection(w, x);
  w.pod(static_cast<uint64_t>(s.self_contacts.size()));
  for (const SelfIntersection& x : s.self_contacts) write_self_intersection(w, x);
  w.pod(s.candidate_tow_pairs);
  w.pod(s.candidate_triangle_pairs);
  w.pod(s.timings);
  return w.take();
}

DetectShare deserialize_share(const std::vector<char>& bytes) {
  ByteReader r(bytes);
  DetectShare s;
  s.pairs.resize(r.count(1));
  for (PairCurves& p : s.pairs) p = read_pair_curves(r);
  s.self.resize(r.count(1));
  for (SelfIntersection& x : s.self) x = read_self_intersection(r);
  s.self_contacts.resize(r.count(1));
  for (SelfIntersection& x : s.self_contacts) x = read_self_intersection(r);
  s.candidate_tow_pairs = r.pod<int64_t>();
  s.candidate_triangle_pairs = r.pod<int64_t>();
  s.timings = r.pod<DetectTimings>();
  if (!r.at_end()) throw Error("detection share: trailing bytes");
  return s;
}

DetectResult merge_detect(const std::vector<Tow>& tows, const DetectOptions& opt,
                          std::vector<DetectShare> shares) {
  DetectResult out;
  const auto nt = static_cast<int32_t>(tows.size());
  for (DetectShare& s : shares) {
    out.candidate_tow_pairs += s.candidate_tow_pairs;
    out.candidate_triangle_pairs += s.candidate_triangle_pairs;
    for (PairCurves& p : s.pairs) out.pairs.push_back(std::move(p));
    for (SelfIntersection& x : s.self) out.self_intersections.push_back(std::move(x));
    for (SelfIntersection& x : s.self_contacts) out.self_contacts.push_back(std::move(x));
    DetectTimings& t = out.timings;
    t.bvh = std::max(t.bvh, s.timings.bvh), t.broad = std::max(t.broad, s.timings.broad);
    t.self = std::max(t.self, s.timings.self), t.narrow = std::max(t.narrow, s.timings.narrow);
    t.curves = std::max(t.curves, s.timings.curves), t.depth = std::max(t.depth, s.timings.depth);
  }
  // detect()'s orders: pairs by (tow_a, tow_b), self-intersections by tow.
  auto by_tows = [](const PairCurves& x, const PairCurves& y) {
    return std::tie(x.tow_a, x.tow_b) < std::tie(y.tow_a, y.tow_b);
  };
  // Refused tows (DetectOptions::refuse): no rank collided their pairs;
  // detect() lists those whose boxes overlap, skipped. (Added before the
  // checks below, so a share that names a refused tow's pair is refused as a
  // duplicate.)
  const std::vector<char> flags = detail::refused_flags(tows, opt);
  out.refused_tows = detail::refused_tows(opt);
  if (!flags.empty()) {
    std::vector<Box3> boxes(tows.size());
    tbb::parallel_for(int32_t(0), nt, [&](int32_t t) { boxes[t] = detail::checked_tow_box(tows[t], detail::tow_label(tows, t)); });
    for (const TowPair& p : overlapping_box_pairs(boxes)) {
      if (tows[p.tow_a].triangles.empty() || tows[p.tow_b].triangles.empty()) continue;
      if (!flags[p.tow_a] && !flags[p.tow_b]) continue;
      PairCurves pc;
      pc.tow_a = p.tow_a, pc.tow_b = p.tow_b;
      out.pairs.push_back(std::move(pc));
      ++out.candidate_tow_pairs;
    }
  }
  std::sort(out.pairs.begin(), out.pairs.end(), by_tows);
  auto by_tow = [](const SelfIntersection& x, const SelfIntersection& y) { return x.tow < y.tow; };
  std::sort(out.self_intersections.begin(), out.self_intersections.end(), by_tow);
  std::sort(out.self_contacts.begin(), out.self_contacts.end(), by_tow);
  for (size_t k = 0; k < out.pairs.size(); ++k) {
    const PairCurves& p = out.pairs[k];
    if (p.tow_a < 0 || p.tow_a >= p.tow_b || p.tow_b >= nt ||
        (k > 0 && !by_tows(out.pairs[k - 1], p))) {
      throw Error("detection shares: pair (" + std::to_string(p.tow_a) + ", " + std::to_string(p.tow_b) +
                  ") out of range or found twice");
    }
  }
  std::vector<bool> refused(nt, false);
  for (const SelfIntersection& s : out.self_intersections) {
    if (s.tow < 0 || s.tow >= nt || refused[s.tow]) {
      throw Error("detection shares: self-intersection of tow " + std::to_string(s.tow) +
                  " out of range or found twice");
    }
    refused[s.tow] = true;
  }
  for (const RefusedTow& r : out.refused_tows) refused[r.tow] = true;
  // Pairs of refused tows as detect() builds them: no narrow phase, no depth.
  for (size_t k = 0; k < out.pairs.size(); ++k) {
    PairCurves& p = out.pairs[k];
    if (!refused[p.tow_a] && !refused[p.tow_b]) continue;
    p = pair_curves(tows, p.tow_a, p.tow_b, {}, opt);
    out.skipped_pairs.push_back(static_cast<int32_t>(k));
  }
  out.junctions = find_junctions(out.pairs);
  // The nested pairs, as detect() finds them (every process: the same answer).
  const auto t0 = Clock::now();
  NestedOptions no;
  no.shells = opt.tow_shells;
  out.nested = find_nested(tows, out.pairs, detail::nested_candidates(tows.size(), opt, refused), no);
  out.timings.depth += seconds_since(t0);
  return out;
}

RepairPlan plan_repair(const std::vector<Tow>& tows, const DetectResult& det, int ranks) {
  if (ranks < 1) throw Error("rank count " + std::to_string(ranks) + " < 1");
  const auto nt = static_cast<int32_t>(tows.size());
  std::vector<bool> refused(nt, false);
  for (const SelfIntersection& s : det.self_intersections) {
    if (s.tow >= 0 && s.tow < nt) refused[s.tow] = true;
  }
  for (const RefusedTow& r : det.refused_tows) {
    if (r.tow >= 0 && r.tow < nt) refused[r.tow] = true;
  }
  std::vector<double> crossed(nt, 0.0), points(nt, 0.0);
  for (const PairCurves& p : det.pairs) {
    if (p.status != PairStatus::kIntersecting || p.tow_a < 0 || p.tow_b >= nt) continue;
    if (refused[p.tow_a] || refused[p.tow_b]) continue;
    crossed[p.tow_a] += static_cast<double>(p.crossed_a.size());
    crossed[p.tow_b] += static_cast<double>(p.crossed_b.size());
    points[p.tow_a] += static_cast<double>(p.points.size());
    points[p.tow_b] += static_cast<double>(p.points.size());
  }
  RepairPlan plan;
  plan.cost.resize(nt);
  for (int32_t t = 0; t < nt; ++t) {
    plan.cost[t] = kCopyPerTriangle * static_cast<double>(tows[t].triangles.size()) +
                   kEmbedPerCrossed * crossed[t] + kEmbedPerPoint * points[t];
  }
  plan.rank = assign(plan.cost, ranks, plan.load, [](int, size_t) { return 0.0; }, [](int, size_t) {});
  return plan;
}

std::vector<int32_t> tows_of(const RepairPlan& plan, int rank) {
  std::vector<int32_t> out;
  for (size_t t = 0; t < plan.rank.size(); ++t) {
    if (plan.rank[t] == rank) out.push_back(static_cast<int32_t>(t));
  }
  return out;
}

DetectResult distributed_detect(const MpiContext& mpi, const std::vector<Tow>& tows,
                                const DetectOptions& opt, const ProgressFn& progress,
                                DistributedStats* stats) {
  const auto t_start = Clock::now();
  DetectPlan plan;
  auto t0 = Clock::now();
  deferred_stage(&mpi, [&] { plan = plan_detect(tows, opt, mpi.size()); });  // checked with the share
  const double plan_s = seconds_since(t0);

  std::vector<char> mine;
  double busy = 0;
  checked_stage(&mpi, [&] {
    DetectShare s = detect_share(tows, opt, plan, mpi.rank(), progress);
    busy = s.timings.total;
    mine = serialize_share(s);
  });

  t0 = Clock::now();
  const std::vector<std::vector<char>> all = mpi.allgather(std::move(mine));
  mine.clear();
  DetectResult out;
  std::vector<double> busy_all(mpi.size(), 0.0);
  checked_stage(&mpi, [&] {
    std::vector<DetectShare> shares;
    for (size_t r = 0; r < all.size(); ++r) {
      shares.push_back(deserialize_share(all[r]));
      busy_all[r] = shares.back().timings.total;
    }
    out = merge_detect(tows, opt, std::move(shares));
  });
  if (stats) {
    stats->ranks = mpi.size();
    stats->detect_estimate = plan.load;
    stats->detect_busy = busy_all;
    stats->plan_seconds += plan_s;
    stats->exchange_seconds += seconds_since(t0);
  }
  out.timings.total = seconds_since(t_start);
  return out;
}

RepairResult distributed_repair(const MpiContext& mpi, const std::vector<Tow>& tows,
                                const DetectResult& det, const RepairOptions& opt,
                                const ProgressFn& progress, DistributedStats* stats) {
  const auto t_start = Clock::now();
  auto report = [&](const char* stage, int64_t done, int64_t total) {
    if (progress) progress(stage, done, total);
  };
  const auto nt = static_cast<int64_t>(tows.size());
  RepairPlan plan;
  auto t0 = Clock::now();
  checked_stage(&mpi, [&] { plan = plan_repair(tows, det, mpi.size()); });
  const double plan_s = seconds_since(t0);

  // Each rank keeps its own embeddings as they are and sends them relative to
  // the input tows, which every rank has (serialize.h: new vertices and
  // sub-triangles only; the whole meshes took ~0.2 s of 2.2 on the default
  // RVE at 2 ranks): to rank 0 alone, or, when the quality stage follows, to
  // every rank, since that stage is split over the ranks too
  // (parallel/improve.h ImproveDistribution).
  const bool everyone = opt.improve;
  report("repair: sub-meshing", 0, nt);
  std::vector<TowEmbedding> own;
  std::vector<char> mine;
  double embed_s = 0;
  checked_stage(&mpi, [&] {
    t0 = Clock::now();
    own = repair_tows(tows, det, tows_of(plan, mpi.rank()), opt);
    embed_s = seconds_since(t0);
    ByteWriter w;
    w.pod(embed_s);
    if (everyone) {
      w.pod(static_cast<uint64_t>(own.size()));
      for (const TowEmbedding& x : own) write_tow_embedding_delta(w, x, tows[x.tow]);
    } else if (!mpi.is_root()) {
      w.pod(static_cast<uint64_t>(own.size()));
      for (const TowEmbedding& x : own) write_tow_embedding_delta(w, x, tows[x.tow]);
      own.clear();
      own.shrink_to_fit();
    }
    mine = w.take();
  });
  report("repair: sub-meshing", nt, nt);

  t0 = Clock::now();
  std::vector<std::vector<char>> all = everyone ? mpi.allgather(std::move(mine)) : mpi.gather(mine, 0);
  const double exchange_s = seconds_since(t0);
  mine.clear();
  mine.shrink_to_fit();
  RepairResult out;
  std::vector<double> busy(mpi.size(), 0.0);
  // Rank 0 (every rank when the quality stage follows) decodes and finishes;
  // the check tells every rank how it went.
  checked_stage(&mpi, [&] {
    if (!mpi.is_root() && !everyone) return;
    std::vector<TowEmbedding> embeddings = std::move(own);
    for (size_t r = 0; r < all.size(); ++r) {
      ByteReader rd(all[r]);
      busy[r] = rd.pod<double>();
      if (static_cast<int>(r) != mpi.rank()) {
        const uint64_t n = rd.count(1);
        for (uint64_t i = 0; i < n; ++i) embeddings.push_back(read_tow_embedding_delta(rd, tows));
        if (!rd.at_end()) throw Error("repair share: trailing bytes");
      }  // (this rank's own embeddings are in `own`)
      std::vector<char>().swap(all[r]);
    }
    out = repair_from_embeddings(tows, det, std::move(embeddings), mpi.is_root() ? progress : ProgressFn());
    // Embedding and quality ran together on each rank: embed is the slowest
    // rank's time for both, quality stays 0.
    out.timings.embed = *std::max_element(busy.begin(), busy.end());
  });
  if (opt.improve) {
    // Every rank, its own tows (the plan's); only rank 0's result is complete.
    const auto ti = Clock::now();
    ImproveDistribution dist{&mpi, plan.rank};
    ImproveStageOptions q = opt.quality;
    q.contact_tows = tows_in_contact(det, tows.size());
    const ProgressFn none;
    checked_stage(&mpi, [&] { out.improvement = improve_repaired(tows, out, q, &dist, mpi.is_root() ? progress : none); });
    out.timings.improve = seconds_since(ti);
  }
  if (stats) {
    stats->ranks = mpi.size();
    stats->repair_estimate = plan.load;
    stats->repair_busy = busy;
    stats->plan_seconds += plan_s;
    stats->exchange_seconds += exchange_s;
  }
  out.timings.total = seconds_since(t_start);
  return out;
}

}  // namespace rve::parallel
