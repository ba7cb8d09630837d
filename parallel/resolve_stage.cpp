#include "parallel/resolve_stage.h"

#include "core/error.h"
#include "core/inside.h"
#include "core/validate.h"
#include "parallel/depth.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>

namespace rve::parallel {

std::vector<int32_t> priority_ranks(const std::vector<std::string>& names,
                                    const std::vector<std::string>& order) {
  for (const std::string& s : order) {
    if (s.empty()) throw Error("priority order: empty name substring", {});
  }
  std::vector<int32_t> rank(names.size(), 0);
  if (order.empty()) return rank;
  for (size_t t = 0; t < names.size(); ++t) {
    rank[t] = static_cast<int32_t>(order.size());
    for (size_t k = 0; k < order.size(); ++k) {
      if (names[t].find(order[k]) != std::string::npos) {
        rank[t] = static_cast<int32_t>(k);
        break;
      }
    }
  }
  return rank;
}

std::vector<PairConstraints> nested_pairs(const std::vector<Tow>& tows,
                                          const std::vector<PairConstraints>& constraints,
                                          const std::vector<std::array<int32_t, 2>>& not_nested,
                                          const std::vector<TriangleTree>& trees) {
  // detect()'s test (parallel/depth.h find_nested: a shell's box within the
  // other tow's box, then exact inside tests), every vertex on its own (no
  // contacts known here), the crossing and refused pairs skipped.
  NestedOptions no;
  no.skip = not_nested;
  for (const PairConstraints& c : constraints) no.skip.push_back({std::min(c.tow_a, c.tow_b), std::max(c.tow_a, c.tow_b)});
  std::sort(no.skip.begin(), no.skip.end());
  no.skip.erase(std::unique(no.skip.begin(), no.skip.end()), no.skip.end());
  if (!trees.empty()) no.trees = &trees;
  no.every_vertex = true;
  const std::vector<NestedPair> found = find_nested(tows, {}, std::vector<char>(tows.size(), 1), no);
  std::vector<PairConstraints> out;
  for (const NestedPair& n : found) {
    PairConstraints c;
    c.tow_a = n.tow_a;
    c.tow_b = n.tow_b;
    c.chain_offsets_a = {0};
    c.chain_offsets_b = {0};
    out.push_back(std::move(c));
  }
  std::sort(out.begin(), out.end(), [](const PairConstraints& x, const PairConstraints& y) {
    return std::pair(x.tow_a, x.tow_b) < std::pair(y.tow_a, y.tow_b);
  });
  return out;
}

ResolveStageResult resolve_priority_stage(std::vector<Tow> repaired,
                                          const std::vector<PairConstraints>& repair_constraints,
                                          const std::vector<int32_t>& rank,
                                          const ResolveStageOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int32_t nt = static_cast<int32_t>(repaired.size());
  if (rank.size() != repaired.size()) {
    throw Error("resolve: " + std::to_string(rank.size()) + " ranks for " + std::to_string(nt) + " tows", {});
  }
  ResolveStageResult out;
  out.rank = rank;
  // Trees of the tows in a pair, once (each is read-only afterwards).
  std::vector<uint8_t> in_pair(nt, 0);
  for (const PairConstraints& c : repair_constraints) {
    if (c.tow_a < 0 || c.tow_a >= nt || c.tow_b < 0 || c.tow_b >= nt) {
      throw Error("resolve: constraint names tows " + std::to_string(c.tow_a) + ", " +
                      std::to_string(c.tow_b) + " of " + std::to_string(nt),
                  {});
    }
    in_pair[c.tow_a] = in_pair[c.tow_b] = 1;
  }
  // Trees and edge maps of the tows in a pair, once (a winner is cut by the
  // chains of each of its losers in turn).
  std::vector<TriangleTree> trees(nt);
  std::vector<EdgeMap> edge_maps(nt);
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      if (!in_pair[t]) continue;
      trees[t] = build_triangle_tree(repaired[t]);
      edge_maps[t].build(repaired[t].triangles, static_cast<int32_t>(repaired[t].vertices.size()));
    }
  });
  // Nested pairs join the constraints (sorted by pair, as the repair's are).
  std::vector<PairConstraints> merged;
  if (options.nested) out.nested = nested_pairs(repaired, repair_constraints, options.not_nested, trees);
  if (!out.nested.empty()) {
    merged = repair_constraints;
    merged.insert(merged.end(), out.nested.begin(), out.nested.end());
    std::sort(merged.begin(), merged.end(), [](const PairConstraints& x, const PairConstraints& y) {
      return std::pair(x.tow_a, x.tow_b) < std::pair(y.tow_a, y.tow_b);
    });
    for (const PairConstraints& c : out.nested) {
      for (int32_t t : {c.tow_a, c.tow_b}) {
        if (trees[t].empty()) trees[t] = build_triangle_tree(repaired[t]);
      }
    }
  }
  const std::vector<PairConstraints>& constraints = merged.empty() ? repair_constraints : merged;
  // One task per tow, each into its own slot.
  out.tows.resize(nt);
  out.volume_before.assign(nt, 0);
  out.volume_after.assign(nt, 0);
  std::vector<std::vector<std::pair<int32_t, double>>> given_up(nt);  // per loser: (winner, volume), ascending
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      PriorityResult& p = out.tows[t];
      p = resolve_priority_tow(repaired, constraints, rank, t, trees, edge_maps);
      if (p.status == ResolveStatus::kResolved) {
        auto vol = [](const Tow& m, const Tri& f) {
          return m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
        };
        for (int32_t w : p.winners) given_up[t].push_back({w, 0.0});
        auto slot = [&](int32_t w) -> double& {
          return std::lower_bound(given_up[t].begin(), given_up[t].end(), std::pair(w, -1e300))->second;
        };
        for (const auto& [f, w] : p.removed_inside) slot(w) += vol(repaired[t], repaired[t].triangles[f]);
        for (size_t f = 0; f < p.source_triangle.size(); ++f) {
          if (p.source_triangle[f][0] != t) slot(p.source_triangle[f][0]) -= vol(p.mesh, p.mesh.triangles[f]);
        }
        out.volume_before[t] = p.volume_before;
        out.volume_after[t] = p.winners.empty() ? p.volume_before : p.volume_after;
      } else {
        out.volume_before[t] = out.volume_after[t] = tow_volume(repaired[t]);
      }
    }
  });
  trees.clear();
  edge_maps.clear();
  if (options.pair_volumes) {
    const size_t np = constraints.size();
    out.pair_overlap.assign(np, 0);
    out.pair_status.assign(np, ResolveStatus::kResolved);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const PairConstraints& c = constraints[k];
        const bool b_wins = std::pair(rank[c.tow_b], c.tow_b) < std::pair(rank[c.tow_a], c.tow_a);
        const PriorityResult p = resolve_priority(repaired[c.tow_a], repaired[c.tow_b], c, b_wins ? 1 : 0);
        out.pair_status[k] = p.status;
        out.pair_overlap[k] =
            p.status == ResolveStatus::kResolved ? p.overlap_volume : std::numeric_limits<double>::quiet_NaN();
      }
    });
  }

  out.changed.assign(nt, 0);
  out.vertex_map.resize(nt);
  for (int32_t t = 0; t < nt; ++t) {
    PriorityResult& p = out.tows[t];
    if (p.status != ResolveStatus::kResolved) ++out.failed;
    if (p.status != ResolveStatus::kResolved || p.winners.empty()) continue;
    out.changed[t] = 1;
    std::vector<int32_t>& m = out.vertex_map[t];
    m.assign(repaired[t].vertices.size(), -1);
    for (size_t v = 0; v < p.source_vertex.size(); ++v) {
      if (p.source_vertex[v][0] == t) m[p.source_vertex[v][1]] = static_cast<int32_t>(v);
    }
  }
  // Interfaces, winner vertices renumbered through the winner's own map.
  std::map<std::pair<int32_t, int32_t>, ResolvedInterface> by_pair;  // ordered: sorted output
  for (int32_t l = 0; l < nt; ++l) {
    if (!out.changed[l]) continue;
    for (const auto& [w, wv, mv] : out.tows[l].interface) {
      ResolvedInterface& ri = by_pair[{std::min(w, l), std::max(w, l)}];
      if (ri.winner < 0) {
        for (const auto& [gw, v] : given_up[l]) {
          if (gw == w) ri.given_up = v;
        }
      }
      ri.winner = w;
      ri.loser = l;
      const std::vector<int32_t>& mw = out.vertex_map[w];
      const int32_t ow = mw.empty() ? wv : mw[wv];
      if (ow < 0) {
        ++ri.unmapped;
        continue;
      }
      ri.vertex_pairs.push_back({ow, mv});
    }
  }
  // Facets: every triangle a loser borrowed, with the winner's output
  // triangle it copies (through the winner's own map when it changed too).
  std::vector<std::vector<int32_t>> own_triangle(nt);  // changed tows: repaired triangle -> output, or -1
  for (int32_t t = 0; t < nt; ++t) {
    if (!out.changed[t]) continue;
    own_triangle[t].assign(repaired[t].triangles.size(), -1);
    const auto& st = out.tows[t].source_triangle;
    for (size_t f = 0; f < st.size(); ++f) {
      if (st[f][0] == t) own_triangle[t][st[f][1]] = static_cast<int32_t>(f);
    }
  }
  for (int32_t l = 0; l < nt; ++l) {
    if (!out.changed[l]) continue;
    const auto& st = out.tows[l].source_triangle;
    for (size_t f = 0; f < st.size(); ++f) {
      const int32_t w = st[f][0];
      if (w == l) continue;
      auto it = by_pair.find({std::min(w, l), std::max(w, l)});
      if (it == by_pair.end()) continue;  // (a borrowed triangle always has its interface)
      const int32_t ow = own_triangle[w].empty() ? st[f][1] : own_triangle[w][st[f][1]];
      if (ow < 0) {
        ++it->second.unmapped_triangles;
        continue;
      }
      it->second.triangle_pairs.push_back({ow, static_cast<int32_t>(f)});
    }
  }
  for (auto& [key, ri] : by_pair) {
    std::sort(ri.vertex_pairs.begin(), ri.vertex_pairs.end());  // determinism (and lookup)
    std::sort(ri.triangle_pairs.begin(), ri.triangle_pairs.end());
    out.interfaces.push_back(std::move(ri));
  }

  out.meshes = std::move(repaired);
  for (int32_t t = 0; t < nt; ++t) {
    if (out.changed[t]) {
      out.meshes[t] = std::move(out.tows[t].mesh);
      out.tows[t].mesh = Tow{};
    } else {
      out.tows[t].mesh = Tow{};  // the unchanged copy is not needed
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::vector<const PairConstraints*> pair_list(const std::vector<PairConstraints>& constraints,
                                              const ResolveStageResult& res) {
  std::vector<const PairConstraints*> out;
  for (const PairConstraints& c : constraints) out.push_back(&c);
  for (const PairConstraints& c : res.nested) out.push_back(&c);
  std::stable_sort(out.begin(), out.end(), [](const PairConstraints* x, const PairConstraints* y) {
    return std::pair(x->tow_a, x->tow_b) < std::pair(y->tow_a, y->tow_b);
  });
  return out;
}

std::vector<PairConstraints> map_constraints(const std::vector<PairConstraints>& constraints,
                                             const std::vector<std::vector<int32_t>>& vertex_map) {
  auto map_of = [&](int32_t tow, int32_t v) {
    const std::vector<int32_t>& m = vertex_map.at(tow);
    return m.empty() ? v : m.at(v);
  };
  auto map_chains = [&](int32_t tow, const std::vector<int64_t>& off, const std::vector<int32_t>& chain,
                        std::vector<int64_t>& off_out, std::vector<int32_t>& chain_out) {
    off_out.assign(1, 0);
    chain_out.clear();
    for (size_t c = 0; c + 1 < off.size(); ++c) {
      for (int64_t i = off[c]; i < off[c + 1]; ++i) {
        const int32_t v = map_of(tow, chain[i]);
        if (v >= 0) chain_out.push_back(v);
      }
      off_out.push_back(static_cast<int64_t>(chain_out.size()));
    }
  };
  std::vector<PairConstraints> out;
  out.reserve(constraints.size());
  for (const PairConstraints& c : constraints) {
    PairConstraints m;
    m.tow_a = c.tow_a;
    m.tow_b = c.tow_b;
    m.chain_closed = c.chain_closed;
    m.unshared_a = c.unshared_a;
    m.unshared_b = c.unshared_b;
    for (const auto& [a, b] : c.vertex_pairs) {
      const int32_t ma = map_of(c.tow_a, a), mb = map_of(c.tow_b, b);
      if (ma >= 0 && mb >= 0) m.vertex_pairs.push_back({ma, mb});
    }
    std::sort(m.vertex_pairs.begin(), m.vertex_pairs.end());  // the stored order
    map_chains(c.tow_a, c.chain_offsets_a, c.chain_a, m.chain_offsets_a, m.chain_a);
    map_chains(c.tow_b, c.chain_offsets_b, c.chain_b, m.chain_offsets_b, m.chain_b);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace rve::parallel
