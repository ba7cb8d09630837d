// coarsen_curves: passes of list -> evaluate (per tow, TBB) -> accept (in
// candidate order) -> apply (per tow, TBB) over the shared points of every
// pair's curves (see parallel/coarsen.h).
#include "parallel/coarsen.h"

#include "core/error.h"
#include "parallel/mpi_context.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <span>
#include <type_traits>
#include <vector>

namespace rve::parallel::detail {
namespace {

// The shared points of one curve of a pair, in order: (vertex on a, vertex on
// b), whether each may be merged, and the positions (on a) of the points
// merged away since, between each point and the next.
struct SharedCurve {
  std::vector<std::array<int32_t, 2>> points;
  std::vector<char> mergeable;
  std::vector<std::vector<Vec3>> hidden;
  bool closed = false;
};

// A point is mergeable when its vertex has one partner on each side: where
// two curve points coincide on one tow (one vertex there, two on the
// other), merging one of them would leave its twin unmatched.
// A point is also kept when a chain neighbour on either side is an unshared
// vertex (a crossing with another pair's curve): the chain there is not the
// list of shared points, so the deviation would be measured to the wrong
// chord.
std::vector<SharedCurve> shared_curves(const PairConstraints& c) {
  std::vector<SharedCurve> out(c.num_curves());
  std::vector<int32_t> rows_b;  // vertex_pairs' b column, sorted
  for (const auto& vp : c.vertex_pairs) rows_b.push_back(vp[1]);
  std::sort(rows_b.begin(), rows_b.end());
  auto shared_a = [&](int32_t va) {
    auto it = std::lower_bound(c.vertex_pairs.begin(), c.vertex_pairs.end(), std::array<int32_t, 2>{va, INT32_MIN});
    return it != c.vertex_pairs.end() && (*it)[0] == va;
  };
  auto shared_b = [&](int32_t vb) { return std::binary_search(rows_b.begin(), rows_b.end(), vb); };
  // Whether both chain neighbours of position i (of [b, e)) are shared.
  auto neighbours_shared = [](const std::vector<int32_t>& ch, int64_t b, int64_t e, int64_t i, bool closed,
                              const auto& is_shared) {
    const int64_t n = e - b;
    if (n < 2) return false;  // (a closed curve of 2: both neighbours are the other point)
    const int64_t ip = i > b ? i - 1 : (closed ? e - 1 : -1), in = i + 1 < e ? i + 1 : (closed ? b : -1);
    return ip >= 0 && in >= 0 && is_shared(ch[ip]) && is_shared(ch[in]);
  };
  for (size_t k = 0; k < c.num_curves(); ++k) {
    const bool closed = c.chain_closed[k] != 0;
    out[k].closed = closed;
    const int64_t ba = c.chain_offsets_a[k], ea = c.chain_offsets_a[k + 1];
    const int64_t bb = c.chain_offsets_b[k], eb = c.chain_offsets_b[k + 1];
    std::vector<std::pair<int32_t, int64_t>> pos_b;  // (vertex, position) on b, sorted
    for (int64_t i = bb; i < eb; ++i) pos_b.emplace_back(c.chain_b[i], i);
    std::sort(pos_b.begin(), pos_b.end());
    for (int64_t i = ba; i < ea; ++i) {
      const int32_t va = c.chain_a[i];
      // vertex_pairs is sorted: the rows of va are contiguous.
      auto it = std::lower_bound(c.vertex_pairs.begin(), c.vertex_pairs.end(), std::array<int32_t, 2>{va, INT32_MIN});
      if (it == c.vertex_pairs.end() || (*it)[0] != va) continue;
      const int32_t vb = (*it)[1];
      const bool single_a = it + 1 == c.vertex_pairs.end() || (*(it + 1))[0] != va;
      const auto rb = std::equal_range(rows_b.begin(), rows_b.end(), vb);
      auto pb = std::lower_bound(pos_b.begin(), pos_b.end(), std::pair<int32_t, int64_t>{vb, INT64_MIN});
      const bool once_b = pb != pos_b.end() && pb->first == vb && (pb + 1 == pos_b.end() || (pb + 1)->first != vb);
      bool ok = single_a && rb.second - rb.first == 1 && once_b;
      ok = ok && neighbours_shared(c.chain_a, ba, ea, i, closed, shared_a) &&
           neighbours_shared(c.chain_b, bb, eb, pb->second, closed, shared_b);
      out[k].points.push_back(*it);
      out[k].mergeable.push_back(ok);
    }
    out[k].hidden.resize(out[k].points.size());
  }
  return out;
}

double distance_to_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

struct Candidate {
  int32_t pair, curve, index;   // the point: curves[pair][curve].points[index]
  int32_t va, vb, ca, cb;       // the point and its target on both tows
  double deviation;
  CollapseEval ea, eb;
  bool rounding;                // the point lies within kRoundingDistance of its target
};

// The exchanges of a split run move arrays of PODs. This process's records
// go to every other rank straight from `mine` (MpiContext::allgather_others)
// and the others' are read where they arrive: no copy into a message, none
// of its own slot, no concatenation unless asked for (in pass 0 on 5 M
// triangles every one of those was a fresh page, ~0.1 s per exchange).
// Returns what every other rank sent (this rank's slot empty), checked to be
// whole records.
template <class T>
std::vector<std::vector<char>> exchange_records(const CoarsenSplit& s, const std::vector<T>& mine) {
  static_assert(std::is_trivially_copyable_v<T> && alignof(T) <= alignof(std::max_align_t));
  std::vector<std::vector<char>> others =
      s.mpi->allgather_others({{reinterpret_cast<const char*>(mine.data()), mine.size() * sizeof(T)}});
  for (const std::vector<char>& b : others) {
    if (b.size() % sizeof(T) != 0) throw Error("coarsening share: truncated record");
  }
  return others;
}

// Rank r's records of an exchange: `mine` for this rank, else read in place
// (MpiContext::allgather_others: the bytes lie in operator new's storage,
// aligned for any T of at most max_align_t, written by MPI, where the
// compiler sees no store of another type).
template <class T>
std::span<const T> records_of(const CoarsenSplit& s, int r, const std::vector<T>& mine,
                              const std::vector<std::vector<char>>& others) {
  if (r == s.mpi->rank()) return mine;
  return {reinterpret_cast<const T*>(others[r].data()), others[r].size() / sizeof(T)};
}

// f(record) for every rank's records, in rank order.
template <class T, class F>
void for_each_shared(const CoarsenSplit& s, const std::vector<T>& mine, F&& f) {
  const std::vector<std::vector<char>> others = exchange_records(s, mine);
  for (int r = 0; r < static_cast<int>(others.size()); ++r) {
    for (const T& x : records_of(s, r, mine, others)) f(x);
  }
}

// Every rank's records, concatenated in rank order.
template <class T>
std::vector<T> share_all(const CoarsenSplit& s, const std::vector<T>& mine) {
  const std::vector<std::vector<char>> others = exchange_records(s, mine);
  size_t n = 0;
  for (int r = 0; r < static_cast<int>(others.size()); ++r) n += records_of(s, r, mine, others).size();
  std::vector<T> all;
  all.reserve(n);
  for (int r = 0; r < static_cast<int>(others.size()); ++r) {
    const std::span<const T> x = records_of(s, r, mine, others);
    all.insert(all.end(), x.begin(), x.end());
  }
  return all;
}

// What a candidate's lister shares (the evaluations follow separately): a
// fifth of the Candidate's bytes.
struct CandidateRecord {
  int32_t pair, curve, index, va, vb, ca, cb, rounding;
  double deviation;
};
static_assert(sizeof(CandidateRecord) == 40);

// A value computed on one side of candidate i by the owner of that side's tow.
template <class T>
struct SideValue {
  uint32_t i;
  uint32_t side;  // 0: tow_a, 1: tow_b
  T value;
};

}  // namespace

CoarsenOutcome coarsen_curves(const std::vector<PairConstraints>& constraints, const std::vector<char>& banned,
                              std::vector<MeshImprover*>& improvers, const ImproveOptions& opt,
                              const CoarsenSplit* split, const std::function<void()>& between,
                              const std::function<void()>& pass_done) {
  CoarsenOutcome out;
  const size_t nt = improvers.size();
  out.drops.resize(nt);
  const size_t np = constraints.size();
  if (split && (split->owner.size() != nt || split->improved.size() != nt)) {
    throw Error("coarsening: the split does not match the tows");
  }
  // This process edits tow t; tow t takes part (an improver exists somewhere).
  auto mine = [&](int32_t t) { return !split || split->owner[t] == split->mpi->rank(); };
  auto present = [&](int32_t t) { return split ? split->improved[t] != 0 : improvers[t] != nullptr; };
  // A step without exchanges; in a split run checked on every rank before the
  // next exchange, so that an error on one rank leaves none waiting.
  auto local = [&](auto&& step) {
    if (split) checked_stage(split->mpi, step);
    else step();
  };
  std::vector<std::vector<SharedCurve>> curves(np);
  std::vector<char> active(np, 0);
  tbb::parallel_for(size_t(0), np, [&](size_t k) {
    const PairConstraints& c = constraints[k];
    if (banned[k] >= 2 || !present(c.tow_a) || !present(c.tow_b)) return;  // 1: rounding merges only
    active[k] = 1;
    if (mine(c.tow_a) || mine(c.tow_b)) curves[k] = shared_curves(c);
  });
  if (split) {
    for (size_t t = 0; t < nt; ++t) {
      if (split->improved[t] && mine(static_cast<int32_t>(t)) != (improvers[t] != nullptr)) {
        throw Error("coarsening: a process must hold exactly the improvers of its own tows");
      }
    }
  }
  const int rounds = between ? 2 : 1;
  int64_t next_id = 0;  // CurveDrop::id: candidates numbered over every pass of both rounds
  // One process: the mean free edge length at each curve point of a pair's
  // tow a, kept from pass to pass while the point lies in no merged point's
  // zone: a merge v -> c changes the stars, and the curve edges, of v's
  // neighbours and c only (its side's zone), and moves nothing. The listing
  // computed every point's length in every pass: 9 of the 5 M RVE's passes
  // took 0.024-0.030 s each with no more than 16,000 candidates.
  const bool keep_lengths = !split;
  struct KeptLen {
    double len = 0;
    int32_t pass = -1;  // the pass it was computed in (-1: none)
  };
  std::vector<std::vector<KeptLen>> kept_len(nt);  // per tow, by curve-point slot (below)
  std::vector<std::vector<int32_t>> pairs_as_a(nt);
  // One process too: each side's evaluation (MeshImprover::
  // evaluate_curve_collapse of point v into c), kept while neither v nor c
  // lies in the zone of a merge applied since: it reads the stars of v and c
  // (their triangles, corners and the curve edges at v) and positions, which
  // only such a merge changes, and the frozen marks, which do not change here.
  // The kept lengths and evaluations together, 5 M RVE, --quality all
  // --resolve none, 2 threads, 3 runs each taken in turns: the process's
  // user CPU time 7.83-7.87 -> 7.58-7.65 s (the wall time is within this
  // VM's noise, 4.6-5.2 s either way), the same bytes.
  struct KeptEval {
    int32_t c = -1, pass = -1;  // the target, and the pass it was evaluated in (-1: none)
    CollapseEval e;
  };
  // Per tow: its curve points' vertices sorted (their slots), and by slot
  // the kept lengths and evaluations (not per vertex: a tow's curve points
  // are a small part of its vertices, and on this VM every fresh page costs
  // time).
  std::vector<std::vector<int32_t>> point_vertices(nt);
  std::vector<std::vector<KeptEval>> kept_eval(nt);
  if (!split) {
    tbb::parallel_for(size_t(0), nt, [&](size_t t) {
      std::vector<int32_t>& pv = point_vertices[t];
      for (size_t k = 0; k < np; ++k) {
        if (!active[k] || (constraints[k].tow_a != static_cast<int32_t>(t) && constraints[k].tow_b != static_cast<int32_t>(t))) continue;
        const int side = constraints[k].tow_a == static_cast<int32_t>(t) ? 0 : 1;
        for (const SharedCurve& sc : curves[k]) {
          for (const auto& p : sc.points) pv.push_back(p[side]);
        }
      }
      std::sort(pv.begin(), pv.end());
      pv.erase(std::unique(pv.begin(), pv.end()), pv.end());
      kept_eval[t].resize(pv.size());
      kept_len[t].resize(pv.size());
    });
  }
  // Curve point v's slot on tow t (-1: not a curve point).
  auto slot = [&](size_t t, int32_t v) -> int64_t {
    const std::vector<int32_t>& pv = point_vertices[t];
    const auto it = std::lower_bound(pv.begin(), pv.end(), v);
    return it != pv.end() && *it == v ? it - pv.begin() : -1;
  };
  auto slot_of = [&](size_t t, int32_t v) -> KeptEval* {
    const int64_t i = slot(t, v);
    return i >= 0 ? &kept_eval[t][static_cast<size_t>(i)] : nullptr;
  };
  std::vector<std::vector<int32_t>> zoned(nt);  // per tow, per vertex: the last pass whose merges' zones held it
  int32_t pass_no = 0;                          // passes over both rounds
  // Whether vertex x of tow t lay in a merged point's zone in pass `since` or later.
  auto zoned_since = [&](size_t t, int32_t x, int32_t since) {
    const std::vector<int32_t>& z = zoned[t];
    return static_cast<size_t>(x) < z.size() && z[static_cast<size_t>(x)] >= since;
  };
  for (size_t k = 0; k < np; ++k) {
    if (active[k]) pairs_as_a[constraints[k].tow_a].push_back(static_cast<int32_t>(k));
  }
  for (int round = 0; round < rounds; ++round) {
  if (round == 1) {
    if (!out.mismatched.empty()) break;  // the caller starts again (on every rank: shared)
    local(between);
    for (auto& kl : kept_len) std::fill(kl.begin(), kl.end(), KeptLen());  // (the snap moved vertices: every length anew)
    for (auto& ke : kept_eval) std::fill(ke.begin(), ke.end(), KeptEval());  // (and every evaluation)
  }
  for (int pass = 0; pass < opt.coarsen_passes; ++pass) {
    if (pass_done && pass > 0) pass_done();
    if (keep_lengths) {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          for (int32_t k : pairs_as_a[t]) {
            for (const SharedCurve& sc : curves[k]) {
              for (size_t i = 0; i < sc.points.size(); ++i) {
                if (!sc.mergeable[i]) continue;
                const int32_t v = sc.points[i][0];
                KeptLen& kl = kept_len[t][static_cast<size_t>(slot(t, v))];  // (a curve point: it has one)
                if (kl.pass < 0 || zoned_since(t, v, kl.pass)) kl = {improvers[t]->mean_free_edge(v), pass_no};
              }
            }
          }
        }
      });
    }
    // 0. Split runs: the owner of tow b gives the mean free edge length at
    // every mergeable point of its side (the owner of a lists the pair).
    std::vector<std::vector<double>> len_b(np);
    if (split) {
      struct Len {
        uint32_t pair, at;
        double len;
      };
      std::vector<std::vector<Len>> part(np);
      local([&] { tbb::parallel_for(size_t(0), np, [&](size_t k) {
        const int32_t tb = constraints[k].tow_b;
        if (!active[k] || !mine(tb) || mine(constraints[k].tow_a)) return;
        uint32_t at = 0;
        for (const SharedCurve& sc : curves[k]) {
          for (size_t i = 0; i < sc.points.size(); ++i, ++at) {
            if (sc.mergeable[i]) part[k].push_back({static_cast<uint32_t>(k), at, improvers[tb]->mean_free_edge(sc.points[i][1])});
          }
        }
      }); });
      std::vector<Len> flat;
      for (const auto& v : part) flat.insert(flat.end(), v.begin(), v.end());
      for_each_shared(*split, flat, [&](const Len& x) {
        if (x.pair >= np || !mine(constraints[x.pair].tow_a)) return;
        auto& l = len_b[x.pair];
        if (l.size() <= x.at) l.resize(x.at + 1, 0.0);
        l[x.at] = x.len;
      });
    }
    // 1. Candidates, in (pair, curve, point) order: listed per pair (TBB
    // tasks; they only read the meshes) as records, then concatenated in pair
    // order (split runs: every rank's, shared first).
    std::vector<std::vector<CandidateRecord>> per_pair(np);
    local([&] { tbb::parallel_for(size_t(0), np, [&](size_t k) {
      if (!active[k] || !mine(constraints[k].tow_a)) return;
      std::vector<CandidateRecord>& cand = per_pair[k];
      MeshImprover& ma = *improvers[constraints[k].tow_a];
      MeshImprover* mb = mine(constraints[k].tow_b) ? improvers[constraints[k].tow_b] : nullptr;
      uint32_t at = 0;  // the point's position over all curves of the pair
      for (size_t ci = 0; ci < curves[k].size(); ++ci) {
        const SharedCurve& sc = curves[k][ci];
        const auto n = static_cast<int32_t>(sc.points.size());
        const uint32_t first = at;
        at += static_cast<uint32_t>(n);
        // A closed curve of no length (its perimeter on tow a within
        // kRoundingDistance of the tow's size, as the resolution's
        // negligible pairs): where two tows touch and rounding made them
        // cross (a randomly rotated TexGen twill: closed curves of 4 points
        // within 1e-13), every merge is one at rounding distance, down to one
        // point, a point contact on both tows. Otherwise a closed curve of
        // fewer than 4 points loses only points at rounding distance of a
        // neighbour. Its 2 or 3 last points left needles of aspect ~1e12 to
        // 1e15 (new triangles under 5 degrees on 6 rotations, default
        // settings, 22-49 -> 0, largest aspect 50.8 as unrotated).
        if (n < (sc.closed ? 2 : 3)) continue;
        bool no_length = false;
        if (sc.closed) {
          double perimeter = 0;
          for (int32_t i = 0; i < n; ++i) perimeter += (ma.position(sc.points[i][0]) - ma.position(sc.points[(i + 1) % n][0])).norm();
          no_length = perimeter <= kRoundingDistance * ma.diagonal();
        }
        for (int32_t i = sc.closed ? 0 : 1; i < (sc.closed ? n : n - 1); ++i) {
          if (!sc.mergeable[i]) continue;
          const auto& p = sc.points[i];
          const int32_t ip = (i + n - 1) % n, in = (i + 1) % n;
          const auto& prev = sc.points[ip];
          const auto& next = sc.points[in];
          // len = min(la, lb) <= la: a point too far from its neighbours
          // for la alone is so for len, and most are (b's length unasked).
          const auto ta = static_cast<size_t>(constraints[k].tow_a);
          const double la = keep_lengths ? kept_len[ta][static_cast<size_t>(slot(ta, p[0]))].len : ma.mean_free_edge(p[0]);
          if (!(la > 0)) continue;
          const Vec3 x = ma.position(p[0]), xp = ma.position(prev[0]), xn = ma.position(next[0]);
          const double dp = (x - xp).norm(), dn = (x - xn).norm();
          if (std::min(dp, dn) > opt.snap_tolerance * la) continue;
          const double lb = mb ? mb->mean_free_edge(p[1]) : len_b[k][first + static_cast<uint32_t>(i)];
          const double len = std::min(la, lb);
          if (!(len > 0)) continue;
          if (std::min(dp, dn) > opt.snap_tolerance * len) continue;
          // The curve moves from every point merged away between prev and
          // next (this one and those merged before) to the chord.
          double dev = distance_to_segment(x, xp, xn);
          for (const Vec3& h : sc.hidden[ip]) dev = std::max(dev, distance_to_segment(h, xp, xn));
          for (const Vec3& h : sc.hidden[i]) dev = std::max(dev, distance_to_segment(h, xp, xn));
          if (dev > opt.coarsen_deviation * len) continue;
          const auto& t = dp <= dn ? prev : next;
          const bool rounding = no_length || std::min(dp, dn) <= kRoundingDistance * len;
          if (banned[k] && !rounding) continue;
          if (sc.closed && n < 4 && !rounding) continue;
          // Merges at rounding distance belong to the first round: a
          // reverted tow replays them without the snap (parallel/improve.cpp).
          if (round == 1 && rounding) continue;
          cand.push_back({static_cast<int32_t>(k), static_cast<int32_t>(ci), i, p[0], p[1], t[0], t[1], rounding, dev});
        }
      }
    }); });
    std::vector<CandidateRecord> rec;
    {
      size_t n = 0;
      for (const auto& v : per_pair) n += v.size();
      rec.reserve(n);
      for (auto& v : per_pair) rec.insert(rec.end(), v.begin(), v.end());
      std::vector<std::vector<CandidateRecord>>().swap(per_pair);
    }
    // Every rank's candidates: each pair is listed by one rank, so sorting by
    // pair (stable) gives the single-process order.
    if (split) {
      rec = share_all(*split, rec);
      std::stable_sort(rec.begin(), rec.end(), [](const CandidateRecord& x, const CandidateRecord& y) { return x.pair < y.pair; });
    }
    std::vector<Candidate> cand;
    cand.reserve(rec.size());
    for (const CandidateRecord& r : rec) {
      cand.push_back({r.pair, r.curve, r.index, r.va, r.vb, r.ca, r.cb, r.deviation, {}, {}, r.rounding != 0});
    }
    std::vector<CandidateRecord>().swap(rec);
    if (cand.empty()) break;
    const int64_t id_base = next_id;  // (every rank sees the same candidates: the same numbers)
    next_id += static_cast<int64_t>(cand.size());
    // 2. Evaluate on every tow (each tow's candidates by one task).
    std::vector<std::vector<size_t>> by_tow(nt);
    for (size_t i = 0; i < cand.size(); ++i) {
      by_tow[constraints[cand[i].pair].tow_a].push_back(i);
      by_tow[constraints[cand[i].pair].tow_b].push_back(i);
    }
    std::vector<double> room(nt, 0);
    local([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t != r.end(); ++t) {
        if (!mine(static_cast<int32_t>(t))) continue;
        for (size_t i : by_tow[t]) {
          Candidate& c = cand[i];
          const bool side_a = constraints[c.pair].tow_a == static_cast<int32_t>(t);
          const int32_t v = side_a ? c.va : c.vb, to = side_a ? c.ca : c.cb;
          CollapseEval& e = side_a ? c.ea : c.eb;
          if (!keep_lengths || v < 0 || to < 0) {
            e = improvers[t]->evaluate_curve_collapse(v, to);
            continue;
          }
          KeptEval* k = slot_of(t, v);
          if (k && k->pass >= 0 && k->c == to && !zoned_since(t, v, k->pass) && !zoned_since(t, to, k->pass)) {
            e = k->e;
          } else {
            e = improvers[t]->evaluate_curve_collapse(v, to);
            if (k) *k = {to, pass_no, e};
          }
        }
      }
    });
    // The evaluations, and the volume room of the tows, to every rank.
    for (size_t t = 0; t < nt; ++t) {
      if (improvers[t] && mine(static_cast<int32_t>(t)) && !by_tow[t].empty()) room[t] = improvers[t]->volume_room();
    }
    });
    if (split) {
      std::vector<SideValue<CollapseEval>> ev;
      struct Room {
        int32_t t;
        double v;
      };
      std::vector<Room> rooms;
      for (size_t t = 0; t < nt; ++t) {
        if (!mine(static_cast<int32_t>(t))) continue;
        if (!by_tow[t].empty() && improvers[t]) rooms.push_back({static_cast<int32_t>(t), room[t]});
        for (size_t i : by_tow[t]) {
          const bool a = constraints[cand[i].pair].tow_a == static_cast<int32_t>(t);
          ev.push_back({static_cast<uint32_t>(i), a ? 0u : 1u, a ? cand[i].ea : cand[i].eb});
        }
      }
      for_each_shared(*split, ev, [&](const SideValue<CollapseEval>& x) {
        if (x.i >= cand.size() || x.side > 1) throw Error("coarsening share: bad evaluation record");
        (x.side == 0 ? cand[x.i].ea : cand[x.i].eb) = x.value;
      });
      for_each_shared(*split, rooms, [&](const Room& x) {
        if (x.t < 0 || static_cast<size_t>(x.t) >= nt) throw Error("coarsening share: bad volume record");
        room[x.t] = x.v;
      });
    }
    // 3. Accept in candidate order: valid on both sides, acceptable to both
    // (passes), within both volume budgets, disjoint from earlier acceptances.
    // Two merges v1 -> c1, v2 -> c2 on one tow do not interact when their
    // stars share no triangle and neither's v or c lies in the other's zone
    // (v, c and v's neighbours): each one's evaluation then holds after the
    // other. Marks per tow: zones, keys (v, c) and star triangles.
    struct Marks {
      std::vector<char> zone, key, tri;
    };
    std::vector<Marks> marks(nt);
    auto hit = [](const std::vector<char>& m, std::span<const int32_t> xs) {
      for (int32_t x : xs) {
        if (static_cast<size_t>(x) < m.size() && m[x]) return true;
      }
      return false;
    };
    auto set = [](std::vector<char>& m, std::span<const int32_t> xs) {
      for (int32_t x : xs) {
        if (static_cast<size_t>(x) >= m.size()) m.resize(static_cast<size_t>(x) + 1, 0);
        m[x] = 1;
      }
    };
    struct Side {
      std::vector<int32_t> zone, key, star;
    };
    // A side as the accept loop reads it: a record of the flat arrays
    // below (this process's, or received from another rank), without a copy.
    struct SideView {
      std::span<const int32_t> zone, key, star;
    };
    auto side_of = [&](MeshImprover& m, int32_t v, int32_t c) {
      Side s;
      s.zone = m.closed_neighbourhood(v);
      s.zone.push_back(c);
      s.key = {v, c};
      s.star = m.star(v);
      return s;
    };
    auto clashes = [&](const Marks& mk, const SideView& s) {
      return hit(mk.zone, s.key) || hit(mk.key, s.zone) || hit(mk.tri, s.star);
    };
    auto take = [&](Marks& mk, const SideView& s) {
      set(mk.zone, s.zone);
      set(mk.key, s.key);
      set(mk.tri, s.star);
    };
    // Whether candidate i passes the tests that do not depend on the others.
    auto passes = [&](const Candidate& c) {
      if (!c.ea.ok || !c.eb.ok) return false;
      if (c.rounding) return true;  // a needle's removal: no quality test
      // Both stars as one (worst_acceptable, core/improve.h).
      return c.ea.new_deficit + c.eb.new_deficit < c.ea.old_deficit + c.eb.old_deficit &&
             worst_acceptable(std::min(c.ea.old_worst, c.eb.old_worst), std::min(c.ea.new_worst, c.eb.new_worst),
                              c.ea.old_poor + c.eb.old_poor, c.ea.new_poor + c.eb.new_poor);
    };
    // The sides of every candidate that passes (what side_of finds: the
    // meshes do not change while accepting), each tow's by one task (split
    // runs: the owner of the tow's, shared). Computed in the accept loop
    // before, one candidate after another: 0.20 of the 5 M RVE's 1.3 s of
    // coarsening on 2 threads, its largest serial part.
    // sides[i][s]: where side s of candidate i starts (its #zone), in this
    // process's `flat` or in the bytes received from another rank (`others`,
    // read in place).
    // Per tow: (i, side, #zone, zone..., #key, key..., #star, star...).
    std::vector<std::vector<int32_t>> per_tow(nt);
    std::vector<int32_t> flat;  // split runs: per_tow's, tows ascending, as sent
    std::vector<std::vector<char>> others;
    std::vector<std::array<const int32_t*, 2>> sides(cand.size(), {nullptr, nullptr});
    local([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          if (!mine(static_cast<int32_t>(t))) continue;
          std::vector<int32_t>& f = per_tow[t];
          for (size_t i : by_tow[t]) {
            const Candidate& c = cand[i];
            if (!passes(c)) continue;
            const int s = constraints[c.pair].tow_a == static_cast<int32_t>(t) ? 0 : 1;
            const Side x = s == 0 ? side_of(*improvers[t], c.va, c.ca) : side_of(*improvers[t], c.vb, c.cb);
            f.push_back(static_cast<int32_t>(i));
            f.push_back(s);
            for (const std::vector<int32_t>* v : {&x.zone, &x.key, &x.star}) {
              f.push_back(static_cast<int32_t>(v->size()));
              f.insert(f.end(), v->begin(), v->end());
            }
          }
        }
      });
      if (!split) return;
      size_t n = 0;
      for (const std::vector<int32_t>& f : per_tow) n += f.size();
      flat.reserve(n);
      for (std::vector<int32_t>& f : per_tow) {
        flat.insert(flat.end(), f.begin(), f.end());
        std::vector<int32_t>().swap(f);
      }
    });
    if (split) others = exchange_records(*split, flat);
    auto index = [&](const int32_t* p, size_t size) {
      for (size_t at = 0; at < size;) {
        if (size - at < 2) throw Error("coarsening share: truncated side record");
        const auto i = static_cast<size_t>(p[at]), s = static_cast<size_t>(p[at + 1]);
        at += 2;
        if (i >= cand.size() || s > 1 || sides[i][s]) throw Error("coarsening share: bad side record");
        sides[i][s] = p + at;
        for (int part = 0; part < 3; ++part) {
          if (at >= size) throw Error("coarsening share: truncated side record");
          const auto n = static_cast<size_t>(p[at++]);
          if (n > size - at) throw Error("coarsening share: truncated side record");
          at += n;
        }
      }
    };
    if (split) {
      for (int r = 0; r < static_cast<int>(others.size()); ++r) {
        const std::span<const int32_t> x = records_of(*split, r, flat, others);
        index(x.data(), x.size());
      }
    } else {
      for (const std::vector<int32_t>& f : per_tow) index(f.data(), f.size());  // (in place)
    }
    // Side s of candidate i as shared (checked above).
    auto shared_side = [&](size_t i, int s) {
      const int32_t* p = sides[i][s];
      if (!p) throw Error("coarsening share: a side of a passing candidate is missing");
      std::span<const int32_t> part[3];
      for (auto& x : part) {
        const auto n = static_cast<size_t>(*p++);
        x = std::span<const int32_t>(p, n);
        p += n;
      }
      return SideView{part[0], part[1], part[2]};
    };
    std::vector<char> accepted(cand.size(), 0);
    for (size_t i = 0; i < cand.size(); ++i) {
      Candidate& c = cand[i];
      if (!passes(c)) continue;
      const int32_t ta = constraints[c.pair].tow_a, tb = constraints[c.pair].tow_b;
      if (std::abs(c.ea.dvolume) > room[ta] || std::abs(c.eb.dvolume) > room[tb]) continue;
      const SideView sa = shared_side(i, 0), sb = shared_side(i, 1);
      if (clashes(marks[ta], sa) || clashes(marks[tb], sb)) continue;
      take(marks[ta], sa);
      take(marks[tb], sb);
      room[ta] -= std::abs(c.ea.dvolume);
      room[tb] -= std::abs(c.eb.dvolume);
      accepted[i] = 1;
    }
    // The positions of the points about to merge (on a), for the hidden lists.
    std::vector<std::vector<std::vector<Vec3>>> pre_merge_position(np);
    for (size_t i = 0; i < cand.size(); ++i) {
      if (!accepted[i] || !mine(constraints[cand[i].pair].tow_a)) continue;  // (the lister's hidden lists)
      auto& pm = pre_merge_position[cand[i].pair];
      if (pm.empty()) pm.resize(curves[cand[i].pair].size());
      auto& pc = pm[cand[i].curve];
      if (pc.empty()) pc.resize(curves[cand[i].pair][cand[i].curve].points.size());
      pc[cand[i].index] = improvers[constraints[cand[i].pair].tow_a]->position(cand[i].va);
    }
    // 4. Apply on every tow in candidate order.
    std::vector<std::vector<char>> applied(nt);
    std::vector<uint32_t> failed;
    local([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t != r.end(); ++t) {
        if (!mine(static_cast<int32_t>(t))) continue;
        for (size_t i : by_tow[t]) {
          if (!accepted[i]) continue;
          const Candidate& c = cand[i];
          const bool side_a = constraints[c.pair].tow_a == static_cast<int32_t>(t);
          const int32_t v = side_a ? c.va : c.vb, to = side_a ? c.ca : c.cb;
          const bool ok = improvers[t]->curve_collapse(v, to);
          if (ok) {
            const auto& pts = curves[c.pair][c.curve].points;
            const size_t n = pts.size();
            const std::array<int32_t, 4> ids = {c.va, c.ca, pts[(static_cast<size_t>(c.index) + n - 1) % n][0],
                                                pts[(static_cast<size_t>(c.index) + 1) % n][0]};
            out.drops[t].push_back({v, to, c.pair, c.deviation, c.rounding, round == 1, id_base + static_cast<int64_t>(i), ids});
          }
          if (applied[t].empty()) applied[t].assign(cand.size(), 0);
          applied[t][i] = ok;
        }
      }
    });
    // Split runs: every rank's failed merges (applied is only known to the
    // owner of each side).
    for (size_t i = 0; i < cand.size(); ++i) {
      if (!accepted[i]) continue;
      const Candidate& c = cand[i];
      for (const int32_t t : {constraints[c.pair].tow_a, constraints[c.pair].tow_b}) {
        if (mine(t) && !applied[t][i]) failed.push_back(static_cast<uint32_t>(i));
      }
    }
    });
    if (split) failed = share_all(*split, failed);
    for (const uint32_t i : failed) out.mismatched.push_back(cand[i].pair);
    if (keep_lengths) {  // the merged points' zones: lengths and evaluations to compute again
      tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          std::vector<int32_t>& zt = zoned[t];
          for (size_t i : by_tow[t]) {
            if (!accepted[i]) continue;
            const int s = constraints[cand[i].pair].tow_a == static_cast<int32_t>(t) ? 0 : 1;
            const int32_t* z = sides[i][s];
            const auto nz = static_cast<size_t>(*z++);
            for (size_t j = 0; j < nz; ++j) {
              const auto x = static_cast<size_t>(z[j]);
              if (x >= zt.size()) zt.resize(x + 1, -1);
              zt[x] = pass_no;
            }
          }
        }
      });
    }
    ++pass_no;
    if (std::find(accepted.begin(), accepted.end(), 1) == accepted.end()) break;
    if (!out.mismatched.empty()) {
      std::sort(out.mismatched.begin(), out.mismatched.end());
      out.mismatched.erase(std::unique(out.mismatched.begin(), out.mismatched.end()), out.mismatched.end());
      return out;
    }
    // 5. The merged points leave their curves.
    std::vector<std::vector<std::vector<char>>> gone(np);
    for (size_t i = 0; i < cand.size(); ++i) {
      const PairConstraints& pc = constraints[cand[i].pair];
      if (!accepted[i] || !(mine(pc.tow_a) || mine(pc.tow_b))) continue;  // (curves kept where used)
      auto& g = gone[cand[i].pair];
      if (g.empty()) g.resize(curves[cand[i].pair].size());
      auto& gc = g[cand[i].curve];
      if (gc.empty()) gc.assign(curves[cand[i].pair][cand[i].curve].points.size(), 0);
      gc[cand[i].index] = 1;
    }
    for (size_t k = 0; k < np; ++k) {
      if (gone[k].empty()) continue;
      for (size_t ci = 0; ci < gone[k].size(); ++ci) {
        if (gone[k][ci].empty()) continue;
        SharedCurve& sc = curves[k][ci];
        const size_t n = sc.points.size();
        // A merged point and what it hid join the hidden list of the point
        // before it (no two neighbours merge in one pass).
        for (size_t i = 0; i < n && mine(constraints[k].tow_a); ++i) {
          if (!gone[k][ci][i]) continue;
          auto& to = sc.hidden[(i + n - 1) % n];
          to.push_back(pre_merge_position[k][ci][i]);
          to.insert(to.end(), sc.hidden[i].begin(), sc.hidden[i].end());
        }
        size_t w = 0;
        for (size_t i = 0; i < n; ++i) {
          if (gone[k][ci][i]) continue;
          if (w != i) {  // a self-move would empty the list
            sc.points[w] = sc.points[i];
            sc.mergeable[w] = sc.mergeable[i];
            sc.hidden[w] = std::move(sc.hidden[i]);
          }
          ++w;
        }
        sc.points.resize(w);
        sc.mergeable.resize(w);
        sc.hidden.resize(w);
      }
    }
  }
  }  // rounds
  return out;
}

std::vector<FailedDrop> replay_drops(MeshImprover& m, const std::vector<CurveDrop>& drops, bool after_snap) {
  std::vector<FailedDrop> failed;
  for (const CurveDrop& d : drops) {
    if (d.after_snap != after_snap) continue;
    if (!m.curve_collapse(d.v, d.c, d.rounding)) failed.push_back({d.pair, 0, d.id});
  }
  return failed;
}

}  // namespace rve::parallel::detail
