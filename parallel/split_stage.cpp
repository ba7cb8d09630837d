// The split stage (parallel/split_stage.h): the priority result, then every
// interface's free vertices moved part of the way towards the loser's
// dropped surface, halved where the exact check (split_check.cpp) finds a
// meeting.
//
// Notation: i an interface (w, l); wv / lv its vertices in w's / l's output;
// x0 their priority positions; dir the smoothed full move; t the fraction.
#include "parallel/split_stage.h"

#include "core/error.h"
#include "core/inside.h"
#include "core/quality.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

namespace rve::parallel {

const char* split_pair_status_name(SplitPairStatus s) {
  switch (s) {
    case SplitPairStatus::kSplit: return "split";
    case SplitPairStatus::kPriorityFallback: return "priority_fallback";
    case SplitPairStatus::kNoFreeVertex: return "no_free_vertex";
  }
  return "?";
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The full move is at most this times the distance to P_l: a ray within
// acos(1 / kRayCap) = 76 degrees of P_l's normal is taken as it is.
constexpr double kRayCap = 4;

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Distance along x + s d (s > 0) to triangle (a, b, c), or +inf
// (Moeller-Trumbore in floating point: it only sizes a move that is checked).
double ray_triangle(const Vec3& x, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (det == 0) return kInf;
  const Vec3 q = x - a;
  const double u = q.dot(p) / det;
  if (u < 0 || u > 1) return kInf;
  const Vec3 r = q.cross(e1);
  const double v = d.dot(r) / det;
  if (v < 0 || u + v > 1) return kInf;
  const double s = e2.dot(r) / det;
  return s > 0 ? s : kInf;
}

// Slab test of the ray against a float box, for s in (0, best).
bool ray_box(const Vec3& x, const Vec3& inv, const TriangleTree::Node& b, double best) {
  double lo = 0, hi = best;
  for (int k = 0; k < 3; ++k) {
    double s0 = (static_cast<double>(b.lo[k]) - x[k]) * inv[k], s1 = (static_cast<double>(b.hi[k]) - x[k]) * inv[k];
    if (std::isnan(s0) || std::isnan(s1)) {  // direction 0 along k, x on a slab face
      if (x[k] < b.lo[k] || x[k] > b.hi[k]) return false;
      continue;
    }
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0);
    hi = std::min(hi, s1);
    if (lo > hi) return false;
  }
  return true;
}

// The first hit of x + s d (s > 0) on the triangles of `t`, +inf if none.
// `hint` (>= 0: a triangle, tried first; a neighbouring ray's hit prunes most
// boxes) is set to the triangle hit, when there is one. The result does not
// depend on the hint: it is the least of the same per-triangle values.
double ray_hit(const Tow& t, const TriangleTree& tree, const Vec3& x, const Vec3& d, int32_t& hint) {
  if (tree.empty()) return kInf;
  const Vec3 inv(1.0 / d[0], 1.0 / d[1], 1.0 / d[2]);
  double best = kInf;
  int32_t best_tri = -1;
  if (hint >= 0) {
    const Tri& f = t.triangles[hint];
    best = ray_triangle(x, d, t.vertices[f[0]], t.vertices[f[1]], t.vertices[f[2]]);
    if (best < kInf) best_tri = hint;
  }
  std::array<int32_t, TriangleTree::kStack> stack;
  size_t top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const int32_t id = stack[--top];
    const TriangleTree::Node& n = tree.nodes[static_cast<size_t>(id)];
    if (!ray_box(x, inv, n, best)) continue;
    if (n.right < 0) {
      for (int32_t s = n.begin; s < n.end; ++s) {
        const Tri& f = t.triangles[tree.order[s]];
        const double h = ray_triangle(x, d, t.vertices[f[0]], t.vertices[f[1]], t.vertices[f[2]]);
        if (h < best) best = h, best_tri = tree.order[s];
      }
      continue;
    }
    stack[top++] = n.right;
    stack[top++] = id + 1;
  }
  if (best_tri >= 0) hint = best_tri;
  return best;
}

Vec3 tri_normal(const Vec3& a, const Vec3& b, const Vec3& c) { return (b - a).cross(c - a); }

double signed_volume(const Vec3& a, const Vec3& b, const Vec3& c) { return a.dot(b.cross(c)) / 6.0; }

struct Iface {
  int32_t w = -1, l = -1;
  std::vector<int32_t> wv, lv;  // free vertices, ascending wv
  std::vector<Vec3> x0, full, dir;
  std::vector<std::vector<int32_t>> nbr;  // per free vertex: free neighbours (local), -1 for fixed ones
  std::vector<uint8_t> frozen;             // per free vertex: kept at x0 (d = 0, like a fixed one)
  std::vector<uint8_t> changed;            // per free vertex: moved since the last exact check
  int64_t frozen_count = 0;                // frozen for a fold (not those of unanchored shells)
  std::vector<std::array<int32_t, 2>> tri_w;  // moved triangles of w (tow, triangle)
  // Per free vertex: the fraction of dir it moves by (halved near a
  // meeting, 0 after max_halvings: its priority place) and its halvings.
  std::vector<double> tk;
  std::vector<uint8_t> hk;
  double t = 0;  // the largest tk: 0 when every free vertex is at its priority place
};

// dir: `smoothing` rounds of d <- (d + mean of the neighbours' d) / 2 from
// full, fixed and frozen vertices at 0.
void smooth(Iface& f, int rounds) {
  const size_t n = f.full.size();
  f.dir.assign(n, Vec3::Zero());
  for (size_t k = 0; k < n; ++k) {
    if (!f.frozen[k]) f.dir[k] = f.full[k];
  }
  std::vector<Vec3> e(n);
  for (int it = 0; it < rounds; ++it) {
    for (size_t k = 0; k < n; ++k) {
      if (f.frozen[k] || f.nbr[k].empty()) {
        e[k] = f.dir[k];
        continue;
      }
      Vec3 sum = Vec3::Zero();
      int32_t count = 0;
      for (int32_t u : f.nbr[k]) {
        if (u >= 0 && !f.frozen[u]) sum += f.dir[u], ++count;
      }
      e[k] = count == 0 ? f.dir[k] : Vec3(0.5 * f.dir[k] + 0.5 * sum / static_cast<double>(count));
    }
    f.dir.swap(e);
  }
}

}  // namespace

SplitStageResult resolve_split_stage(std::vector<Tow> repaired, const std::vector<PairConstraints>& constraints,
                                     const std::vector<int32_t>& rank, const SplitStageOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto nt = static_cast<int32_t>(repaired.size());
  SplitStageResult out;
  // 1. Priority, on a copy: the loser's dropped triangles (P_l) are read from
  // the repaired meshes afterwards.
  std::vector<Tow> copy(nt);
  tbb::parallel_for(int32_t(0), nt, [&](int32_t t) { copy[t] = repaired[t]; });
  out.base = resolve_priority_stage(std::move(copy), constraints, rank, options.priority);
  ResolveStageResult& b = out.base;
  std::vector<Tow>& meshes = b.meshes;
  out.priority_seconds = since(t0);
  const auto t1 = std::chrono::steady_clock::now();

  // 2. Free vertices: on no chain (of any pair) and in one interface only.
  std::vector<std::vector<uint8_t>> uses(nt);  // per output vertex: chain (2) or interfaces, saturating at 2
  for (int32_t t = 0; t < nt; ++t) uses[t].assign(meshes[t].vertices.size(), 0);
  auto map_of = [&](int32_t t, int32_t v) { return b.vertex_map[t].empty() ? v : b.vertex_map[t][v]; };
  for (const PairConstraints* c : pair_list(constraints, b)) {
    for (int side = 0; side < 2; ++side) {
      const int32_t t = side == 0 ? c->tow_a : c->tow_b;
      for (int32_t v : side == 0 ? c->chain_a : c->chain_b) {
        const int32_t o = map_of(t, v);
        if (o >= 0) uses[t][o] = 2;
      }
    }
  }
  for (const ResolvedInterface& ri : b.interfaces) {
    for (const auto& [wv, lv] : ri.vertex_pairs) {
      uses[ri.winner][wv] = static_cast<uint8_t>(std::min(2, uses[ri.winner][wv] + 1));
      uses[ri.loser][lv] = static_cast<uint8_t>(std::min(2, uses[ri.loser][lv] + 1));
    }
  }
  const auto ni = static_cast<int32_t>(b.interfaces.size());
  std::vector<Iface> ifs(ni);
  out.pairs.resize(ni);
  std::vector<std::vector<int32_t>> vif(nt);  // per output vertex: interface whose free vertex it is, or -1
  std::vector<std::vector<int32_t>> vloc(nt);
  for (int32_t i = 0; i < ni; ++i) {
    const ResolvedInterface& ri = b.interfaces[i];
    Iface& f = ifs[i];
    SplitPair& sp = out.pairs[i];
    f.w = sp.winner = ri.winner;
    f.l = sp.loser = ri.loser;
    for (const auto& [wv, lv] : ri.vertex_pairs) {
      if (uses[f.w][wv] == 1 && uses[f.l][lv] == 1) {
        f.wv.push_back(wv);
        f.lv.push_back(lv);
      } else {
        ++sp.fixed_vertices;
      }
    }
    sp.free_vertices = static_cast<int64_t>(f.wv.size());
    for (int32_t t : {f.w, f.l}) {
      if (vif[t].empty() && !f.wv.empty()) vif[t].assign(meshes[t].vertices.size(), -1), vloc[t].assign(meshes[t].vertices.size(), -1);
    }
    for (size_t k = 0; k < f.wv.size(); ++k) {
      vif[f.w][f.wv[k]] = vif[f.l][f.lv[k]] = i;
      vloc[f.w][f.wv[k]] = vloc[f.l][f.lv[k]] = static_cast<int32_t>(k);
    }
  }
  // Interfaces sharing a (fixed) vertex: where three tows meet.
  {
    std::vector<std::array<int32_t, 3>> at;  // (tow, vertex, interface)
    for (int32_t i = 0; i < ni; ++i) {
      const ResolvedInterface& ri = b.interfaces[i];
      for (const auto& [wv, lv] : ri.vertex_pairs) at.push_back({ri.winner, wv, i}), at.push_back({ri.loser, lv, i});
    }
    std::sort(at.begin(), at.end());
    std::vector<std::array<int32_t, 2>> link;
    for (size_t s = 0, e; s < at.size(); s = e) {
      for (e = s; e < at.size() && at[e][0] == at[s][0] && at[e][1] == at[s][1]; ++e) {}
      for (size_t x = s; x < e; ++x)
        for (size_t y = s; y < e; ++y)
          if (at[x][2] != at[y][2]) link.push_back({at[x][2], at[y][2]});
    }
    std::sort(link.begin(), link.end());
    link.erase(std::unique(link.begin(), link.end()), link.end());
    for (const auto& [i, j] : link) out.pairs[i].shares_vertices_with.push_back(j);
  }
  // Moved triangles and the inward normals at the free vertices, one pass per tow.
  std::vector<std::vector<int32_t>> tif(nt);  // per output triangle: interface moving it, or -1
  std::vector<std::vector<Vec3>> normal(ni);
  for (int32_t i = 0; i < ni; ++i) normal[i].assign(ifs[i].wv.size(), Vec3::Zero());
  tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
    if (vif[t].empty()) return;
    const Tow& m = meshes[t];
    tif[t].assign(m.triangles.size(), -1);
    for (size_t f = 0; f < m.triangles.size(); ++f) {
      const Tri& tr = m.triangles[f];
      int32_t i = -1;
      for (int32_t v : tr) i = std::max(i, vif[t][v]);
      if (i < 0) continue;
      tif[t][f] = i;
      if (ifs[i].w != t) continue;
      const Vec3 n = tri_normal(m.vertices[tr[0]], m.vertices[tr[1]], m.vertices[tr[2]]);
      for (int32_t v : tr) {
        if (vif[t][v] == i) normal[i][vloc[t][v]] -= n;  // (each interface's entries belong to this task)
      }
    }
  });
  for (int32_t t = 0; t < nt; ++t) {
    for (size_t f = 0; f < tif[t].size(); ++f) {
      const int32_t i = tif[t][f];
      if (i >= 0 && ifs[i].w == t) ifs[i].tri_w.push_back({t, static_cast<int32_t>(f)});
    }
  }
  // twin[t][f]: a loser's copy of a moved interface triangle whose winner
  // triangle (the same corners, moved alike) stands for it in the check:
  // the interface's facets (ResolvedInterface::triangle_pairs), so a copy
  // without its winner triangle is scanned itself.
  std::vector<std::vector<uint8_t>> twin(nt);
  for (int32_t i = 0; i < ni; ++i) {
    const int32_t l = ifs[i].l;
    if (tif[l].empty()) continue;
    for (const auto& [fw, fl] : b.interfaces[i].triangle_pairs) {
      if (tif[l][fl] != i || tif[ifs[i].w].empty() || tif[ifs[i].w][fw] != i) continue;
      if (twin[l].empty()) twin[l].assign(tif[l].size(), 0);
      twin[l][fl] = 1;
    }
  }
  // Full moves: along the inward normal to P_l (the loser's triangles dropped
  // inside w), smoothed; one task per interface.
  tbb::parallel_for(int32_t(0), ni, [&](int32_t i) {
    Iface& f = ifs[i];
    if (f.wv.empty()) return;
    const Tow& lr = repaired[f.l];
    Tow pl;
    std::vector<int32_t> at(lr.vertices.size(), -1);
    for (const auto& [tri, w] : b.tows[f.l].removed_inside) {
      if (w != f.w) continue;
      Tri o;
      for (int k = 0; k < 3; ++k) {
        int32_t& a = at[lr.triangles[tri][k]];
        if (a < 0) a = static_cast<int32_t>(pl.vertices.size()), pl.vertices.push_back(lr.vertices[lr.triangles[tri][k]]);
        o[k] = a;
      }
      pl.triangles.push_back(o);
    }
    if (pl.triangles.empty()) {
      f.wv.clear(), f.lv.clear(), f.tri_w.clear();
      return;
    }
    const TriangleTree tree = build_triangle_tree(pl);
    const Tow& wm = meshes[f.w];
    const size_t n = f.wv.size();
    // Neighbours over P_w (-1: a fixed vertex, which carries 0), and the
    // components of the free vertices: one with no fixed vertex (a whole
    // shell, e.g. a cavity) does not move.
    f.nbr.assign(n, {});
    std::vector<int32_t> parent(n);
    for (size_t k = 0; k < n; ++k) parent[k] = static_cast<int32_t>(k);
    auto root = [&](int32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    std::vector<uint8_t> anchored(n, 0);
    for (const auto& [t, tri] : f.tri_w) {
      const Tri& tr = wm.triangles[tri];
      int32_t loc[3];
      bool fixed = false;
      for (int k = 0; k < 3; ++k) {
        loc[k] = vif[t][tr[k]] == i ? vloc[t][tr[k]] : -2 - tr[k];  // fixed: distinct negatives
        fixed |= loc[k] < 0;
      }
      for (int k = 0; k < 3; ++k) {
        if (loc[k] < 0) continue;
        f.nbr[loc[k]].push_back(loc[(k + 1) % 3]), f.nbr[loc[k]].push_back(loc[(k + 2) % 3]);
        for (int j = 0; j < 3; ++j) {
          if (loc[j] >= 0) parent[root(loc[j])] = root(loc[k]);
        }
      }
      if (fixed) {
        for (int k = 0; k < 3; ++k) {
          if (loc[k] >= 0) anchored[loc[k]] = 1;
        }
      }
    }
    for (size_t k = 0; k < n; ++k) {
      if (anchored[k]) anchored[root(static_cast<int32_t>(k))] = 1;
    }
    f.frozen.assign(n, 0);
    for (size_t k = 0; k < n; ++k) f.frozen[k] = !anchored[root(static_cast<int32_t>(k))];
    for (auto& nb : f.nbr) std::sort(nb.begin(), nb.end()), nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    // Full moves: along the inward normal to the first hit on P_l, at most
    // kRayCap times the distance to P_l (a ray nearly tangent to P_l); that
    // bound where the ray misses.
    f.full.assign(n, Vec3::Zero());
    f.x0.resize(n);
    for (size_t k = 0; k < n; ++k) f.x0[k] = wm.vertices[f.wv[k]];
    // Fixed blocks of vertices, each starting without hints: the hints follow
    // the same sequence at any thread count (a search's result does not
    // depend on its hint in exact arithmetic; in floating point, a box test
    // and a triangle's value at a tie could).
    constexpr size_t kBlock = 64;
    tbb::parallel_for(size_t(0), (n + kBlock - 1) / kBlock, [&](size_t blk) {
      int32_t hint = -1, hit_hint = -1;  // the previous vertex's nearest and hit triangles (neighbours: near)
      for (size_t k = blk * kBlock; k < std::min(n, (blk + 1) * kBlock); ++k) {
        const double len = normal[i][k].norm();
        if (len == 0 || f.frozen[k]) continue;
        const Vec3 d = normal[i][k] / len;
        const double hit = ray_hit(pl, tree, f.x0[k], d, hit_hint);
        // min(hit, kRayCap closest): the search for the closest may stop at
        // hit / kRayCap (the hit stands unless something is nearer).
        double closest = distance_to_surface(pl, tree, f.x0[k], &hint, std::isfinite(hit) ? hit / kRayCap : 0.0);
        if (std::isfinite(hit) && closest < hit / kRayCap) closest = distance_to_surface(pl, tree, f.x0[k], &hint);  // stopped early
        f.full[k] = std::min(hit, kRayCap * closest) * d;
      }
    });
    smooth(f, options.split.smoothing);
    f.t = options.split.fraction;
    f.tk.assign(n, f.t);
    f.hk.assign(n, 0);
  });
  repaired.clear();
  repaired.shrink_to_fit();
  // The positions before the moves, for the check.
  std::vector<MovedVertices> moved(nt);
  for (int32_t i = 0; i < ni; ++i) {
    const Iface& f = ifs[i];
    for (size_t k = 0; k < f.wv.size(); ++k) {
      for (auto [t, v] : {std::pair(f.w, f.wv[k]), std::pair(f.l, f.lv[k])}) {
        MovedVertices& mv = moved[t];
        if (mv.slot.empty()) mv.slot.assign(meshes[t].vertices.size(), -1);
        mv.slot[v] = static_cast<int32_t>(mv.base.size());
        mv.base.push_back(f.x0[k]);
      }
    }
  }
  // Moves interface i to its fractions; changed[k] |= vertex k now has other bits.
  auto apply = [&](int32_t i) {
    Iface& f = ifs[i];
    f.changed.resize(f.wv.size(), 0);
    for (size_t k = 0; k < f.wv.size(); ++k) {
      const Vec3 x = f.tk[k] > 0 ? Vec3(f.x0[k] + f.tk[k] * f.dir[k]) : f.x0[k];
      Vec3& y = meshes[f.w].vertices[f.wv[k]];
      f.changed[k] |= std::memcmp(x.data(), y.data(), sizeof(double) * 3) != 0;
      y = x;
      meshes[f.l].vertices[f.lv[k]] = x;
    }
  };
  tbb::parallel_for(int32_t(0), ni, [&](int32_t i) { apply(i); });
  out.move_seconds = since(t1);
  const auto t2 = std::chrono::steady_clock::now();

  // 3. Check, halve, check the changed interfaces again.
  if (!(options.max_normal_turn_deg > 0 && options.max_normal_turn_deg < 180)) {
    throw Error("split: max_normal_turn_deg must lie in (0, 180), not " + std::to_string(options.max_normal_turn_deg), {});
  }
  const double cos_max = std::cos(options.max_normal_turn_deg * std::numbers::pi / 180.0);
  std::vector<int32_t> todo;
  for (int32_t i = 0; i < ni; ++i) {
    if (ifs[i].t > 0) todo.push_back(i);
  }
  // The triangles whose corners moved since the last exact check (every
  // other pair was checked then, as it is now); w's side only: l's copies are
  // the same triangles (their twins). Also `again`: the triangles of the
  // last check's meetings, whose halving may not have changed a bit.
  std::vector<std::array<int32_t, 2>> again;
  auto changed_triangles = [&](const std::vector<int32_t>& which) {
    std::vector<std::array<int32_t, 2>> q = again;
    for (int32_t i : which) {
      const Iface& f = ifs[i];
      for (const auto& [t, tri] : f.tri_w) {
        bool moved_now = false;
        for (int32_t v : meshes[t].triangles[tri]) moved_now |= vif[t][v] == i && f.changed[vloc[t][v]];
        if (moved_now) q.push_back({t, tri});
      }
    }
    std::sort(q.begin(), q.end());
    q.erase(std::unique(q.begin(), q.end()), q.end());
    return q;
  };
  // Folds: a moved triangle whose normal turned too far (or vanished), or
  // that the move made a sliver: its
  // free vertices are frozen and the interface smoothed again. Local and
  // cheap, so it runs to the end before each exact check (folds, slivers
  // along the curves turning over, would otherwise make the check run
  // again over the whole re-smoothed interface). Returns the interfaces
  // smoothed again (sorted).
  auto freeze_folds = [&](const std::vector<std::array<int32_t, 2>>& q) {
    std::vector<int32_t> refrozen;
    for (const auto& [t, tri] : q) {
      const Tow& m = meshes[t];
      const Tri& tr = m.triangles[tri];
      const MovedVertices& mv = moved[t];
      auto base = [&](int32_t v) -> const Vec3& { return mv.slot[v] >= 0 ? mv.base[mv.slot[v]] : m.vertices[v]; };
      const Vec3 n1 = tri_normal(m.vertices[tr[0]], m.vertices[tr[1]], m.vertices[tr[2]]);
      const Vec3 n0 = tri_normal(base(tr[0]), base(tr[1]), base(tr[2]));
      if (n0.squaredNorm() == 0) continue;
      const bool turned = !(n1.dot(n0) > cos_max * n1.norm() * n0.norm());
      // A move that makes a sliver (under 5 degrees where the triangle at its
      // priority place is not) is taken back the same way: on the default
      // RVE the moves made 64 of the 437 new slivers (4 of the 4x4 plain
      // weave's 60, 4 of the twill's 80, 22 of the 5 M RVE's 170).
      // (The report's measure and threshold, core/quality.h.)
      auto poor = [](const Vec3& a, const Vec3& b, const Vec3& c) {
        return triangle_quality(a, b, c).min_angle < kMinAngleThresholds[0];
      };
      const bool sliver = !turned && poor(m.vertices[tr[0]], m.vertices[tr[1]], m.vertices[tr[2]]) &&
                          !poor(base(tr[0]), base(tr[1]), base(tr[2]));
      if (!turned && !sliver) continue;
      const int32_t i = tif[t][tri];
      Iface& f = ifs[i];
      bool froze = false;
      for (int32_t v : tr) {
        if (vif[t][v] == i && !f.frozen[vloc[t][v]]) f.frozen[vloc[t][v]] = 1, ++f.frozen_count, froze = true;
      }
      if (froze) refrozen.push_back(i);  // (a triangle with every free vertex frozen is at its place: no fold)
      ++(turned ? out.folds : out.slivers);
    }
    std::sort(refrozen.begin(), refrozen.end());
    refrozen.erase(std::unique(refrozen.begin(), refrozen.end()), refrozen.end());
    return refrozen;
  };
  while (!todo.empty()) {
    std::vector<std::array<int32_t, 2>> query = changed_triangles(todo);
    // Folds first, until there are none (each freezes at least one free vertex).
    for (std::vector<int32_t> refrozen = freeze_folds(query); !refrozen.empty(); refrozen = freeze_folds(query)) {
      std::vector<int32_t> resmoothed;
      for (int32_t i : refrozen) {
        if (ifs[i].t > 0) smooth(ifs[i], options.split.smoothing), resmoothed.push_back(i);
      }
      tbb::parallel_for(size_t(0), resmoothed.size(), [&](size_t x) { apply(resmoothed[x]); });
      std::vector<int32_t> all = todo;
      all.insert(all.end(), resmoothed.begin(), resmoothed.end());
      std::sort(all.begin(), all.end());
      all.erase(std::unique(all.begin(), all.end()), all.end());
      todo = std::move(all);
      query = changed_triangles(todo);
    }
    ++out.rounds;
    out.checked_triangles += static_cast<int64_t>(query.size());
    const std::vector<SplitViolation> v = split_violations(meshes, moved, query, tif, twin, options.unchecked);
    for (int32_t i : todo) std::fill(ifs[i].changed.begin(), ifs[i].changed.end(), 0);
    again.clear();
    // Each triangle in a violation names the free vertices to halve: its own
    // and their neighbours on the interface (one ring, so the move tapers).
    std::vector<std::array<int32_t, 2>> halve;  // (interface, free vertex)
    auto blame = [&](int32_t t, int32_t tri) {
      if (tif[t].empty() || tif[t][tri] < 0) return;
      const int32_t i = tif[t][tri];
      const Iface& f = ifs[i];
      if (f.tk.empty()) return;  // no P_l: nothing moved (its triangles are at their priority place)
      if (t == f.w) again.push_back({t, tri});
      for (int32_t u : meshes[t].triangles[tri]) {
        if (vif[t][u] != i) continue;
        const int32_t k = vloc[t][u];
        halve.push_back({i, k});
        for (int32_t j : f.nbr[k]) {
          if (j >= 0) halve.push_back({i, j});
        }
      }
    };
    for (const SplitViolation& x : v) blame(x.ta, x.fa), blame(x.tb, x.fb);
    std::sort(halve.begin(), halve.end());
    halve.erase(std::unique(halve.begin(), halve.end()), halve.end());
    out.violations += static_cast<int64_t>(v.size());
    todo.clear();
    for (size_t s0 = 0, s1; s0 < halve.size(); s0 = s1) {
      const int32_t i = halve[s0][0];
      for (s1 = s0; s1 < halve.size() && halve[s1][0] == i; ++s1) {}
      Iface& f = ifs[i];
      bool any = false;
      for (size_t x = s0; x < s1; ++x) {
        const int32_t k = halve[x][1];
        if (f.tk[k] == 0) continue;  // at its priority place already: the others halve
        ++f.hk[k];
        f.tk[k] = f.hk[k] > options.split.max_halvings ? 0.0 : 0.5 * f.tk[k];
        any = true;
      }
      if (!any) continue;
      ++out.pairs[i].halvings;
      f.t = *std::max_element(f.tk.begin(), f.tk.end());
      todo.push_back(i);
    }
    // A meeting needs a moved triangle, so some blamed vertex had a fraction
    // left; should none have had one, every interface blamed goes back to
    // its priority place, so that no meeting is ever left unchecked.
    if (todo.empty() && !v.empty()) {
      for (const auto& [i, k] : halve) {
        Iface& f = ifs[i];
        if (f.t == 0) continue;
        std::fill(f.tk.begin(), f.tk.end(), 0.0);
        f.t = 0;
        todo.push_back(i);
      }
      todo.erase(std::unique(todo.begin(), todo.end()), todo.end());
      if (todo.empty()) throw Error("split: a meeting of moved triangles remains at every priority place", {});
    }
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t x) { apply(todo[x]); });
  }
  out.check_seconds = since(t2);

  // 4. Report: per interface and per tow.
  out.max_displacement.assign(nt, 0);
  out.moved_vertices.resize(nt);
  for (int32_t i = 0; i < ni; ++i) {
    const Iface& f = ifs[i];
    SplitPair& sp = out.pairs[i];
    // The mean fraction over the free vertices (the initial one where nothing was halved).
    double sum = 0;
    for (double x : f.tk) sum += x;
    sp.fraction = f.tk.empty() ? 0.0 : sum / static_cast<double>(f.tk.size());
    sp.halved_vertices = std::count_if(f.hk.begin(), f.hk.end(), [](uint8_t h) { return h > 0; });
    sp.frozen_vertices = f.frozen_count;
    bool any_moved = false;  // (every free vertex frozen or at 0: the priority interface)
    for (size_t k = 0; k < f.wv.size() && !any_moved; ++k) any_moved = f.tk[k] > 0 && f.dir[k] != Vec3::Zero();
    sp.status = f.wv.empty() ? SplitPairStatus::kNoFreeVertex
                : !any_moved ? SplitPairStatus::kPriorityFallback
                             : SplitPairStatus::kSplit;
    if (f.wv.empty()) sp.free_vertices = 0;
    for (size_t k = 0; k < f.wv.size() && f.t > 0; ++k) sp.max_displacement = std::max(sp.max_displacement, f.tk[k] * f.dir[k].norm());
    for (int32_t t : {f.w, f.l}) out.max_displacement[t] = std::max(out.max_displacement[t], sp.max_displacement);
    for (size_t k = 0; k < f.wv.size(); ++k) {  // the free vertices that left their priority place
      if (f.tk[k] > 0 && f.dir[k] != Vec3::Zero()) {
        out.moved_vertices[f.w].push_back(f.wv[k]);
        out.moved_vertices[f.l].push_back(f.lv[k]);
      }
    }
    const Tow& wm = meshes[f.w];
    const MovedVertices& mv = moved[f.w];
    // About a point near the triangles (their change sums to the same for
    // any point: the moved patch's rim stays), so that coordinates far from
    // the origin (an RVE at 1e6) keep their digits.
    auto base = [&](int32_t v) -> const Vec3& { return mv.slot[v] >= 0 ? mv.base[mv.slot[v]] : wm.vertices[v]; };
    const Vec3 o = f.tri_w.empty() ? Vec3::Zero() : Vec3(base(wm.triangles[f.tri_w.front()[1]][0]));
    for (const auto& [t, tri] : f.tri_w) {
      const Tri& tr = wm.triangles[tri];
      sp.volume_returned += signed_volume(base(tr[0]) - o, base(tr[1]) - o, base(tr[2]) - o) -
                            signed_volume(wm.vertices[tr[0]] - o, wm.vertices[tr[1]] - o, wm.vertices[tr[2]] - o);
    }
    b.volume_after[f.w] -= sp.volume_returned;
    b.volume_after[f.l] += sp.volume_returned;
  }
  for (int32_t i = 0; i < ni; ++i) out.pairs[i].overlap_volume = b.interfaces[i].given_up;
  for (auto& m : out.moved_vertices) std::sort(m.begin(), m.end());
  for (int32_t t = 0; t < nt; ++t) {
    if (b.volume_after[t] <= 0 && b.changed[t]) {
      throw Error("split: tow " + std::to_string(t) + " '" + meshes[t].name + "' has no volume left after the moves",
                  {.tow = meshes[t].name});
    }
  }
  out.seconds = since(t0);
  return out;
}

}  // namespace rve::parallel
