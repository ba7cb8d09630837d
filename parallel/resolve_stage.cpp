#include "parallel/resolve_stage.h"

#include "core/error.h"
#include "core/inside.h"
#include "core/validate.h"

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

ResolveStageResult resolve_priority_stage(std::vector<Tow> repaired,
                                          const std::vector<PairConstraints>& constraints,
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
  for (const PairConstraints& c : constraints) {
    if (c.tow_a < 0 || c.tow_a >= nt || c.tow_b < 0 || c.tow_b >= nt) {
      throw Error("resolve: constraint names tows " + std::to_string(c.tow_a) + ", " +
                      std::to_string(c.tow_b) + " of " + std::to_string(nt),
                  {});
    }
    in_pair[c.tow_a] = in_pair[c.tow_b] = 1;
  }
  std::vector<TriangleTree> trees(nt);
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      if (in_pair[t]) trees[t] = build_triangle_tree(repaired[t]);
    }
  });
  // One task per tow, each into its own slot.
  out.tows.resize(nt);
  out.volume_before.assign(nt, 0);
  out.volume_after.assign(nt, 0);
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      PriorityResult& p = out.tows[t];
      p = resolve_priority_tow(repaired, constraints, rank, t, trees);
      if (p.status == ResolveStatus::kResolved) {
        out.volume_before[t] = p.volume_before;
        out.volume_after[t] = p.winners.empty() ? p.volume_before : p.volume_after;
      } else {
        out.volume_before[t] = out.volume_after[t] = validate_tow(repaired[t]).volume;
      }
    }
  });
  trees.clear();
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
  for (auto& [key, ri] : by_pair) {
    std::sort(ri.vertex_pairs.begin(), ri.vertex_pairs.end());  // determinism (and lookup)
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
