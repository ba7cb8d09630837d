// coarsen_curves: passes of list -> evaluate (per tow, TBB) -> accept (in
// candidate order) -> apply (per tow, TBB) over the shared points of every
// pair's curves (see parallel/coarsen.h).
#include "parallel/coarsen.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace rve::parallel::detail {
namespace {

// The shared points of one curve of a pair, in order: (vertex on a, vertex on b).
struct SharedCurve {
  std::vector<std::array<int32_t, 2>> points;
  bool closed = false;
};

std::vector<SharedCurve> shared_curves(const PairConstraints& c) {
  std::vector<SharedCurve> out(c.num_curves());
  for (size_t k = 0; k < c.num_curves(); ++k) {
    out[k].closed = c.chain_closed[k] != 0;
    for (int64_t i = c.chain_offsets_a[k]; i < c.chain_offsets_a[k + 1]; ++i) {
      const int32_t va = c.chain_a[i];
      // vertex_pairs is sorted: the rows of va are contiguous.
      auto it = std::lower_bound(c.vertex_pairs.begin(), c.vertex_pairs.end(), std::array<int32_t, 2>{va, INT32_MIN});
      if (it != c.vertex_pairs.end() && (*it)[0] == va) out[k].points.push_back(*it);
    }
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
};

}  // namespace

CoarsenOutcome coarsen_curves(const std::vector<PairConstraints>& constraints, const std::vector<char>& banned,
                              std::vector<MeshImprover*>& improvers, const ImproveOptions& opt) {
  CoarsenOutcome out;
  const size_t nt = improvers.size();
  out.drops.resize(nt);
  const size_t np = constraints.size();
  std::vector<std::vector<SharedCurve>> curves(np);
  std::vector<char> active(np, 0);
  tbb::parallel_for(size_t(0), np, [&](size_t k) {
    const PairConstraints& c = constraints[k];
    if (banned[k] || !improvers[c.tow_a] || !improvers[c.tow_b]) return;
    active[k] = 1;
    curves[k] = shared_curves(c);
  });
  for (int pass = 0; pass < opt.coarsen_passes; ++pass) {
    // 1. Candidates, in (pair, curve, point) order.
    std::vector<Candidate> cand;
    for (size_t k = 0; k < np; ++k) {
      if (!active[k]) continue;
      MeshImprover& ma = *improvers[constraints[k].tow_a];
      MeshImprover& mb = *improvers[constraints[k].tow_b];
      for (size_t ci = 0; ci < curves[k].size(); ++ci) {
        const SharedCurve& sc = curves[k][ci];
        const auto n = static_cast<int32_t>(sc.points.size());
        if (n < (sc.closed ? 4 : 3)) continue;
        for (int32_t i = sc.closed ? 0 : 1; i < (sc.closed ? n : n - 1); ++i) {
          const auto& p = sc.points[i];
          const auto& prev = sc.points[(i + n - 1) % n];
          const auto& next = sc.points[(i + 1) % n];
          const double len = std::min(ma.mean_free_edge(p[0]), mb.mean_free_edge(p[1]));
          if (!(len > 0)) continue;
          const Vec3 x = ma.position(p[0]), xp = ma.position(prev[0]), xn = ma.position(next[0]);
          const double dp = (x - xp).norm(), dn = (x - xn).norm();
          if (std::min(dp, dn) > opt.snap_tolerance * len) continue;
          const double dev = distance_to_segment(x, xp, xn);
          if (dev > opt.coarsen_deviation * len) continue;
          const auto& t = dp <= dn ? prev : next;
          cand.push_back({static_cast<int32_t>(k), static_cast<int32_t>(ci), i, p[0], p[1], t[0], t[1], dev, {}, {}});
        }
      }
    }
    if (cand.empty()) break;
    // 2. Evaluate on every tow (each tow's candidates by one task).
    std::vector<std::vector<size_t>> by_tow(nt);
    for (size_t i = 0; i < cand.size(); ++i) {
      by_tow[constraints[cand[i].pair].tow_a].push_back(i);
      by_tow[constraints[cand[i].pair].tow_b].push_back(i);
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t != r.end(); ++t) {
        for (size_t i : by_tow[t]) {
          Candidate& c = cand[i];
          if (constraints[c.pair].tow_a == static_cast<int32_t>(t)) c.ea = improvers[t]->evaluate_curve_collapse(c.va, c.ca);
          else c.eb = improvers[t]->evaluate_curve_collapse(c.vb, c.cb);
        }
      }
    });
    // 3. Accept in candidate order: valid on both sides, the worse side
    // better, within both volume budgets, disjoint from earlier acceptances.
    // Two merges v1 -> c1, v2 -> c2 on one tow do not interact when their
    // stars share no triangle and neither's v or c lies in the other's zone
    // (v, c and v's neighbours): each one's evaluation then holds after the
    // other. Marks per tow: zones, keys (v, c) and star triangles.
    struct Marks {
      std::vector<char> zone, key, tri;
    };
    std::vector<Marks> marks(nt);
    auto hit = [](const std::vector<char>& m, const std::vector<int32_t>& xs) {
      for (int32_t x : xs) {
        if (static_cast<size_t>(x) < m.size() && m[x]) return true;
      }
      return false;
    };
    auto set = [](std::vector<char>& m, const std::vector<int32_t>& xs) {
      for (int32_t x : xs) {
        if (static_cast<size_t>(x) >= m.size()) m.resize(static_cast<size_t>(x) + 1, 0);
        m[x] = 1;
      }
    };
    struct Side {
      std::vector<int32_t> zone, key, star;
    };
    auto side_of = [&](MeshImprover& m, int32_t v, int32_t c) {
      Side s;
      s.zone = m.closed_neighbourhood(v);
      s.zone.push_back(c);
      s.key = {v, c};
      s.star = m.star(v);
      return s;
    };
    auto clashes = [&](const Marks& mk, const Side& s) {
      return hit(mk.zone, s.key) || hit(mk.key, s.zone) || hit(mk.tri, s.star);
    };
    auto take = [&](Marks& mk, const Side& s) {
      set(mk.zone, s.zone);
      set(mk.key, s.key);
      set(mk.tri, s.star);
    };
    std::vector<double> room(nt, 0);
    for (size_t t = 0; t < nt; ++t) {
      if (improvers[t] && !by_tow[t].empty()) room[t] = improvers[t]->volume_room();
    }
    std::vector<char> accepted(cand.size(), 0);
    for (size_t i = 0; i < cand.size(); ++i) {
      Candidate& c = cand[i];
      if (!c.ea.ok || !c.eb.ok) continue;
      if (!(std::min(c.ea.new_worst, c.eb.new_worst) >= 0.999 * std::min(c.ea.old_worst, c.eb.old_worst)) ||
          !(c.ea.new_deficit + c.eb.new_deficit < c.ea.old_deficit + c.eb.old_deficit)) {
        continue;
      }
      const int32_t ta = constraints[c.pair].tow_a, tb = constraints[c.pair].tow_b;
      if (std::abs(c.ea.dvolume) > room[ta] || std::abs(c.eb.dvolume) > room[tb]) continue;
      const Side sa = side_of(*improvers[ta], c.va, c.ca), sb = side_of(*improvers[tb], c.vb, c.cb);
      if (clashes(marks[ta], sa) || clashes(marks[tb], sb)) continue;
      take(marks[ta], sa);
      take(marks[tb], sb);
      room[ta] -= std::abs(c.ea.dvolume);
      room[tb] -= std::abs(c.eb.dvolume);
      accepted[i] = 1;
    }
    // 4. Apply on every tow in candidate order.
    std::vector<std::vector<char>> applied(nt);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t t = r.begin(); t != r.end(); ++t) {
        for (size_t i : by_tow[t]) {
          if (!accepted[i]) continue;
          const Candidate& c = cand[i];
          const bool side_a = constraints[c.pair].tow_a == static_cast<int32_t>(t);
          const int32_t v = side_a ? c.va : c.vb, to = side_a ? c.ca : c.cb;
          const bool ok = improvers[t]->curve_collapse(v, to);
          if (ok) out.drops[t].push_back({v, to, c.pair, c.deviation});
          if (applied[t].empty()) applied[t].assign(cand.size(), 0);
          applied[t][i] = ok;
        }
      }
    });
    for (size_t i = 0; i < cand.size(); ++i) {
      if (!accepted[i]) continue;
      const Candidate& c = cand[i];
      if (!applied[constraints[c.pair].tow_a][i] || !applied[constraints[c.pair].tow_b][i]) {
        out.mismatched.push_back(c.pair);
      }
    }
    if (std::find(accepted.begin(), accepted.end(), 1) == accepted.end()) break;
    if (!out.mismatched.empty()) {
      std::sort(out.mismatched.begin(), out.mismatched.end());
      out.mismatched.erase(std::unique(out.mismatched.begin(), out.mismatched.end()), out.mismatched.end());
      return out;
    }
    // 5. The merged points leave their curves.
    std::vector<std::vector<std::vector<char>>> gone(np);
    for (size_t i = 0; i < cand.size(); ++i) {
      if (!accepted[i]) continue;
      auto& g = gone[cand[i].pair];
      if (g.empty()) g.resize(curves[cand[i].pair].size());
      auto& gc = g[cand[i].curve];
      if (gc.empty()) gc.assign(curves[cand[i].pair][cand[i].curve].points.size(), 0);
      gc[cand[i].index] = 1;
    }
    for (size_t k = 0; k < np; ++k) {
      for (size_t ci = 0; ci < gone[k].size(); ++ci) {
        if (gone[k][ci].empty()) continue;
        auto& pts = curves[k][ci].points;
        size_t w = 0;
        for (size_t i = 0; i < pts.size(); ++i) {
          if (!gone[k][ci][i]) pts[w++] = pts[i];
        }
        pts.resize(w);
      }
    }
  }
  return out;
}

std::vector<int32_t> replay_drops(MeshImprover& m, const std::vector<CurveDrop>& drops) {
  std::vector<int32_t> failed;
  for (const CurveDrop& d : drops) {
    if (!m.curve_collapse(d.v, d.c)) failed.push_back(d.pair);
  }
  std::sort(failed.begin(), failed.end());
  failed.erase(std::unique(failed.begin(), failed.end()), failed.end());
  return failed;
}

}  // namespace rve::parallel::detail
