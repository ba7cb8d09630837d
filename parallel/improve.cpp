// improve_repaired: improve -> check -> freeze rounds (see parallel/improve.h).
#include "parallel/improve.h"

#include "core/error.h"
#include "core/quality.h"
#include "core/shared_contact.h"
#include "parallel/tow_bvh.h"
#include "parallel/coarsen.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <tuple>
#include <vector>

namespace rve::parallel {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Curve vertices and chain edges of one repaired tow: every vertex appended
// by the embedding, every vertex of a chain, every chain edge.
struct TowLocks {
  std::vector<char> locked;
  std::vector<std::array<int32_t, 2>> edges;
};

void add_chain(const std::vector<int64_t>& offsets, const std::vector<int32_t>& chain,
               const std::vector<int8_t>& closed, TowLocks& l) {
  for (size_t c = 0; c + 1 < offsets.size(); ++c) {
    const int64_t b = offsets[c], e = offsets[c + 1];
    for (int64_t i = b; i < e; ++i) {
      l.locked[chain[i]] = 1;
      if (i + 1 < e) l.edges.push_back({chain[i], chain[i + 1]});
    }
    if (closed[c] && e - b > 2) l.edges.push_back({chain[e - 1], chain[b]});
  }
}

// A triangle pair found meeting beyond its shared corners: triangle fa of the
// current mesh of tow i and triangle fb (changed) of tow j.
struct Violation {
  int32_t i, fa, j, fb;
  friend auto operator<=>(const Violation&, const Violation&) = default;
};

// The changed triangles of every tow against every triangle of every other
// tow, for the tow pairs with a tow in `redo`. Sorted violations. The
// changed triangles go into a hashed uniform grid (cell: twice their mean
// box extent; a triangle over more than 64 cells is tested by its box
// alone), and every triangle of every tow near one looks up its cells: one
// pass over the meshes and no BVH (an Embree BVH of every tow took more time
// and memory than the rest of the stage).
//
// Not checked: a tow against itself. Every operation keeps its vertices on
// the tow's input surface (a snap moves a vertex to a curve vertex, which lies
// on it; smoothing projects onto it) and changes only a star, whose normals
// stay within max_normal_turn_deg of the input's, so a new self-crossing
// would need another sheet of the same tow within that star's chord
// deviation; a self-check of every changed triangle cost more than all the
// rest of the stage (measured on the default RVE).
// A hashed uniform grid over some triangles (refs): each cell key maps to its
// run of refs; triangles over more than kMaxCells cells are kept aside.
class CellGrid {
 public:
  static constexpr int64_t kMaxCells = 64;
  struct Cells {
    int64_t lo[3], hi[3], n;
  };

  static constexpr int kCoarse = 2;            // coarse cell: 2^2 fine cells per axis
  static constexpr int kOccupancyBits = 21;    // 2^21-bit occupancy map (256 KiB)

  CellGrid(const Vec3& origin, double h)
      : origin_(origin), inv_h_(1.0 / h), occupied_(size_t{1} << (kOccupancyBits - 6), 0) {}

  Cells cells(const detail::TriBox& b) const {
    Cells c;
    c.n = 1;
    for (int k = 0; k < 3; ++k) {
      c.lo[k] = cell(b.lo[k], k);
      c.hi[k] = cell(b.hi[k], k);
      c.n *= c.hi[k] - c.lo[k] + 1;
    }
    return c;
  }
  int64_t cell(double x, int k) const { return static_cast<int64_t>(std::floor((x - origin_[k]) * inv_h_)); }
  static uint64_t key(int64_t i, int64_t j, int64_t k) {
    return static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(j) * 0xC2B2AE3D27D4EB4Full ^
           static_cast<uint64_t>(k) * 0x165667B19E3779F9ull;
  }

  // Adds ref r with box b (before build()).
  void add(uint32_t r, const detail::TriBox& b) {
    const Cells c = cells(b);
    if (c.n > kMaxCells) {
      large_.push_back(r);
      return;
    }
    all_.push_back(r);
    for (int64_t i = c.lo[0] >> kCoarse; i <= c.hi[0] >> kCoarse; ++i)
      for (int64_t j = c.lo[1] >> kCoarse; j <= c.hi[1] >> kCoarse; ++j)
        for (int64_t k = c.lo[2] >> kCoarse; k <= c.hi[2] >> kCoarse; ++k) {
          const uint64_t bit = key(i, j, k) >> (64 - kOccupancyBits);
          occupied_[bit >> 6] |= uint64_t{1} << (bit & 63);
        }
    for (int64_t i = c.lo[0]; i <= c.hi[0]; ++i)
      for (int64_t j = c.lo[1]; j <= c.hi[1]; ++j)
        for (int64_t k = c.lo[2]; k <= c.hi[2]; ++k) entries_.push_back({key(i, j, k), r});
  }

  void build() {
    // A total order on (key, ref), so the parallel sort is deterministic.
    tbb::parallel_sort(entries_.begin(), entries_.end(), [](const Entry& x, const Entry& y) {
      return x.key != y.key ? x.key < y.key : x.ref < y.ref;
    });
    for (size_t e = 0; e < entries_.size(); ++e) {
      if (e == 0 || entries_[e].key != entries_[e - 1].key) run_begin_.push_back(e), run_key_.push_back(entries_[e].key);
    }
    run_begin_.push_back(entries_.size());
    cap_ = 16;
    while (cap_ < 2 * run_key_.size()) cap_ *= 2;
    table_.assign(cap_, -1);
    for (size_t r = 0; r < run_key_.size(); ++r) {
      size_t sl = slot(run_key_[r]);
      while (table_[sl] >= 0) sl = (sl + 1) & (cap_ - 1);
      table_[sl] = static_cast<int64_t>(r);
    }
  }

  // False when no ref lies in the coarse cells (4 x 4 x 4 fine cells) around
  // c: a test on a bitmap that stays in cache, before the hashed lookups.
  bool maybe(const Cells& c) const {
    for (int64_t i = c.lo[0] >> kCoarse; i <= c.hi[0] >> kCoarse; ++i)
      for (int64_t j = c.lo[1] >> kCoarse; j <= c.hi[1] >> kCoarse; ++j)
        for (int64_t k = c.lo[2] >> kCoarse; k <= c.hi[2] >> kCoarse; ++k) {
          const uint64_t bit = key(i, j, k) >> (64 - kOccupancyBits);
          if (occupied_[bit >> 6] >> (bit & 63) & 1) return true;
        }
    return false;
  }

  // Calls f(ref, cell i, j, k) for every ref in the cells of c.
  template <class F>
  void for_each(const Cells& c, F&& f) const {
    for (int64_t i = c.lo[0]; i <= c.hi[0]; ++i)
      for (int64_t j = c.lo[1]; j <= c.hi[1]; ++j)
        for (int64_t k = c.lo[2]; k <= c.hi[2]; ++k) {
          const uint64_t kk = key(i, j, k);
          for (size_t sl = slot(kk);; sl = (sl + 1) & (cap_ - 1)) {
            const int64_t run = table_[sl];
            if (run < 0) break;
            if (run_key_[run] != kk) continue;
            for (size_t e = run_begin_[run]; e < run_begin_[run + 1]; ++e) f(entries_[e].ref, i, j, k);
            break;
          }
        }
  }
  const std::vector<uint32_t>& large() const { return large_; }
  const std::vector<uint32_t>& all() const { return all_; }
  bool empty() const { return all_.empty() && large_.empty(); }

 private:
  struct Entry {
    uint64_t key;
    uint32_t ref;
  };
  size_t slot(uint64_t k) const { return static_cast<size_t>((k ^ (k >> 29)) * 0xBF58476D1CE4E5B9ull >> 20) & (cap_ - 1); }
  Vec3 origin_;
  double inv_h_;
  std::vector<Entry> entries_;
  std::vector<uint32_t> large_, all_;
  std::vector<size_t> run_begin_;
  std::vector<uint64_t> run_key_;
  std::vector<int64_t> table_;
  size_t cap_ = 16;
  std::vector<uint64_t> occupied_;
};

std::vector<Violation> check(const std::vector<const Tow*>& meshes,
                             const std::vector<const std::vector<char>*>& changed, const std::vector<char>& redo) {
  const auto nt = static_cast<int32_t>(meshes.size());
  // The changed triangles, and a cell size from their mean box extent.
  struct Ref {
    int32_t tow, tri;
    detail::TriBox box;
  };
  std::vector<Ref> refs;
  double extent = 0;
  for (int32_t t = 0; t < nt; ++t) {
    if (!changed[t]) continue;
    const Tow& m = *meshes[t];
    for (size_t f = 0; f < m.triangles.size(); ++f) {
      if (!(*changed[t])[f]) continue;
      const detail::TriBox b = detail::tri_box(m.vertices.data(), m.triangles[f]);
      refs.push_back({t, static_cast<int32_t>(f), b});
      extent += std::max({b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], b.hi[2] - b.lo[2]});
    }
  }
  if (refs.empty()) return {};
  const double h = std::max(2.0 * extent / static_cast<double>(refs.size()), 1e-300);
  Box3 domain;
  for (const Tow* m : meshes) domain.extend(m->bounds());
  // Two grids: every changed triangle (scanned by the redone tows) and those
  // of the redone tows (scanned by the others: their pairs were checked
  // before unless one side was redone).
  CellGrid every(domain.min, h), of_redo(domain.min, h);
  for (size_t r = 0; r < refs.size(); ++r) {
    every.add(static_cast<uint32_t>(r), refs[r].box);
    if (redo[refs[r].tow]) of_redo.add(static_cast<uint32_t>(r), refs[r].box);
  }
  tbb::parallel_invoke([&] { every.build(); }, [&] { of_redo.build(); });
  std::vector<Box3> boxes(nt);
  for (int32_t t = 0; t < nt; ++t) boxes[t] = meshes[t]->bounds();
  tbb::enumerable_thread_specific<std::vector<Violation>> found;
  tbb::parallel_for(int32_t(0), nt, [&](int32_t i) {
    const CellGrid& grid = redo[i] ? every : of_redo;
    if (grid.empty()) return;
    bool near = false;
    for (int32_t t = 0; t < nt && !near; ++t) near = t != i && changed[t] && (redo[i] || redo[t]) && boxes[t].overlaps(boxes[i]);
    if (!near) return;
    const Tow& a = *meshes[i];
    auto& out = found.local();
    auto test = [&](int32_t fa, const detail::TriBox& ba, uint32_t r) {
      const Ref& x = refs[r];
      if (x.tow == i || !detail::overlap(ba, x.box)) return;
      const Tow& b = *meshes[x.tow];
      const Tri& ta = a.triangles[fa];
      const Tri& tb = b.triangles[x.tri];
      if (meet_beyond_shared(a.vertices[ta[0]], a.vertices[ta[1]], a.vertices[ta[2]], b.vertices[tb[0]],
                             b.vertices[tb[1]], b.vertices[tb[2]])) {
        out.push_back({i, fa, x.tow, x.tri});
      }
    };
    for (size_t f = 0; f < a.triangles.size(); ++f) {
      const detail::TriBox ba = detail::tri_box(a.vertices.data(), a.triangles[f]);
      const CellGrid::Cells c = grid.cells(ba);
      const auto fa = static_cast<int32_t>(f);
      if (c.n <= CellGrid::kMaxCells) {
        if (!grid.maybe(c)) {
          for (uint32_t r : grid.large()) test(fa, ba, r);
          continue;
        }
        // A pair is tested in one cell only: the one holding the low corner
        // of the two boxes' intersection.
        grid.for_each(c, [&](uint32_t r, int64_t x, int64_t y, int64_t z) {
          const detail::TriBox& br = refs[r].box;
          if (grid.cell(std::max(ba.lo[0], br.lo[0]), 0) != x || grid.cell(std::max(ba.lo[1], br.lo[1]), 1) != y ||
              grid.cell(std::max(ba.lo[2], br.lo[2]), 2) != z) {
            return;
          }
          test(fa, ba, r);
        });
      } else {
        for (uint32_t r : grid.all()) test(fa, ba, r);  // a large triangle: by boxes
      }
      for (uint32_t r : grid.large()) test(fa, ba, r);
    }
  });
  std::vector<Violation> v;
  for (auto& l : found) v.insert(v.end(), l.begin(), l.end());
  std::sort(v.begin(), v.end());  // the freezing order must not depend on the threads
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// Renumbers chains through `map`, dropping repeats of a vertex next to
// itself (a merged curve point) and a closed curve's last vertex when it is
// its first.
void remap_chains(const std::vector<int32_t>& map, std::vector<int64_t>& offsets, std::vector<int32_t>& chain) {
  std::vector<int32_t> out;
  std::vector<int64_t> off = {0};
  out.reserve(chain.size());
  for (size_t c = 0; c + 1 < offsets.size(); ++c) {
    const size_t begin = out.size();
    for (int64_t i = offsets[c]; i < offsets[c + 1]; ++i) {
      const int32_t v = map[chain[i]];
      if (out.size() == begin || out.back() != v) out.push_back(v);
    }
    if (out.size() - begin > 1 && out.back() == out[begin]) out.pop_back();
    off.push_back(static_cast<int64_t>(out.size()));
  }
  chain = std::move(out);
  offsets = std::move(off);
}

// Marks every vertex of the embedded mesh within one edge of a seed.
void freeze_ring(const Tow& embedded, const std::vector<int32_t>& seeds, std::vector<char>& frozen) {
  if (frozen.empty()) frozen.assign(embedded.vertices.size(), 0);
  std::vector<char> seed(embedded.vertices.size(), 0);
  for (int32_t s : seeds) seed[s] = 1;
  for (const Tri& t : embedded.triangles) {
    if (seed[t[0]] || seed[t[1]] || seed[t[2]]) frozen[t[0]] = frozen[t[1]] = frozen[t[2]] = 1;
  }
}

}  // namespace

ImproveStageReport improve_repaired(const std::vector<Tow>& tows, RepairResult& out,
                                    const ImproveStageOptions& opt) {
  const auto nt = static_cast<int32_t>(out.tows.size());
  if (static_cast<int32_t>(tows.size()) != nt) throw Error("improve: the repair result does not match the tows");
  ImproveStageReport rep;
  std::vector<int32_t> subject;
  for (int32_t t = 0; t < nt; ++t) {
    if (out.tows[t].status == TowRepairStatus::kRepaired) subject.push_back(t);
  }
  // Locks per subject tow.
  std::vector<TowLocks> locks(nt);
  tbb::parallel_for(size_t(0), subject.size(), [&](size_t k) {
    const int32_t t = subject[k];
    TowLocks& l = locks[t];
    l.locked.assign(out.tows[t].mesh.vertices.size(), 0);
    for (size_t v = tows[t].vertices.size(); v < l.locked.size(); ++v) l.locked[v] = 1;
  });
  for (const PairConstraints& pc : out.constraints) {
    if (out.tows[pc.tow_a].status == TowRepairStatus::kRepaired) {
      add_chain(pc.chain_offsets_a, pc.chain_a, pc.chain_closed, locks[pc.tow_a]);
    }
    if (out.tows[pc.tow_b].status == TowRepairStatus::kRepaired) {
      add_chain(pc.chain_offsets_b, pc.chain_b, pc.chain_closed, locks[pc.tow_b]);
    }
  }

  std::vector<std::vector<char>> frozen(nt);
  std::vector<ImproveResult> res(nt);
  std::vector<char> has(nt, 0), dirty(nt, 0), reverted(nt, 0);
  std::vector<char> banned(out.constraints.size(), 0);  // pairs whose curves are not coarsened
  std::vector<std::vector<detail::CurveDrop>> drops(nt);
  std::vector<std::vector<int32_t>> pairs_of(nt);
  for (size_t k = 0; k < out.constraints.size(); ++k) {
    pairs_of[out.constraints[k].tow_a].push_back(static_cast<int32_t>(k));
    pairs_of[out.constraints[k].tow_b].push_back(static_cast<int32_t>(k));
  }
  std::vector<ImproveInput> inputs(nt);
  for (int32_t t : subject) {
    ImproveInput& in = inputs[t];
    in.mesh = &out.tows[t].mesh;
    in.parent_triangle = &out.tows[t].parent_triangle;
    in.input = &tows[t];
    in.locked = std::move(locks[t].locked);
    in.locked_edges = std::move(locks[t].edges);
    dirty[t] = 1;
  }
  std::vector<std::unique_ptr<MeshImprover>> imp(nt);
  auto build = [&](const std::vector<int32_t>& list) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, list.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const int32_t t = list[k];
        inputs[t].frozen = frozen[t];
        imp[t] = reverted[t] ? nullptr : std::make_unique<MeshImprover>(inputs[t], opt.improve);
      }
    });
  };
  // Bans the coarsening of pair k: both tows are redone without its merges.
  auto ban = [&](int32_t k) {
    if (banned[k]) return;
    banned[k] = 1;
    for (int32_t t : {out.constraints[k].tow_a, out.constraints[k].tow_b}) {
      dirty[t] = 1;
      auto& d = drops[t];
      d.erase(std::remove_if(d.begin(), d.end(), [&](const detail::CurveDrop& x) { return x.pair == k; }), d.end());
    }
  };
  for (int round = 0;; ++round) {
    auto t0 = std::chrono::steady_clock::now();
    std::vector<int32_t> work;
    // Coarsening (planned in round 0, replayed after), until both sides of
    // every pair agree.
    for (;;) {
      work.clear();
      for (int32_t t : subject) {
        if (dirty[t]) work.push_back(t);
      }
      build(work);
      bool again = false;
      if (round == 0 && opt.improve.coarsen) {
        std::vector<MeshImprover*> ptrs(nt, nullptr);
        for (int32_t t : work) ptrs[t] = imp[t].get();
        detail::CoarsenOutcome co = detail::coarsen_curves(out.constraints, banned, ptrs, opt.improve);
        drops = std::move(co.drops);
        for (int32_t k : co.mismatched) ban(k);
        again = !co.mismatched.empty();
      } else {
        std::vector<std::vector<int32_t>> failed(nt);
        tbb::parallel_for(size_t(0), work.size(), [&](size_t k) {
          const int32_t t = work[k];
          if (imp[t]) failed[t] = detail::replay_drops(*imp[t], drops[t]);
        });
        for (int32_t t : work) {
          for (int32_t k : failed[t]) ban(k), again = true;
        }
      }
      if (!again) break;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, work.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const int32_t t = work[k];
        if (!imp[t]) {
          res[t] = ImproveResult();
          has[t] = 0;
          continue;
        }
        imp[t]->improve(opt.improve);
        res[t] = imp[t]->finish();
        imp[t].reset();
        has[t] = 1;
      }
    });
    std::fill(dirty.begin(), dirty.end(), 0);
    rep.improve_seconds += seconds_since(t0);
    ++rep.rounds;

    // Check the current meshes.
    t0 = std::chrono::steady_clock::now();
    std::vector<const Tow*> meshes(nt);
    std::vector<const std::vector<char>*> changed(nt, nullptr);
    for (int32_t t = 0; t < nt; ++t) {
      meshes[t] = has[t] ? &res[t].mesh : &out.tows[t].mesh;
      if (has[t]) changed[t] = &res[t].changed;
    }
    std::vector<char> redo(nt, 0);
    for (int32_t t : work) redo[t] = 1;
    const std::vector<Violation> v = check(meshes, changed, redo);
    rep.check_seconds += seconds_since(t0);
    if (v.empty()) break;
    rep.violations += static_cast<int64_t>(v.size());

    // Freeze around each violation (both sides where both changed), or revert.
    std::vector<std::vector<int32_t>> seeds(nt);
    auto blame = [&](int32_t t, int32_t f) {
      if (!has[t] || !res[t].changed[f]) return;
      if (round + 1 >= opt.max_rounds) {
        reverted[t] = 1;
        for (int32_t k : pairs_of[t]) ban(k);
      } else {
        for (int32_t k : res[t].mesh.triangles[f]) {
          if (res[t].source_vertex[k] >= 0) seeds[t].push_back(res[t].source_vertex[k]);  // not a Steiner point
        }
      }
      dirty[t] = 1;
    };
    for (const Violation& x : v) {
      blame(x.j, x.fb);
      blame(x.i, x.fa);
    }
    tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
      if (!seeds[t].empty()) freeze_ring(out.tows[t].mesh, seeds[t], frozen[t]);
    });
  }

  // Apply: meshes, numbering, constraints, quality.
  for (int32_t t : subject) {
    for (char f : frozen[t]) rep.frozen_vertices += f;
    if (!has[t]) {
      if (reverted[t]) ++rep.reverted_tows;
      continue;
    }
    const ImproveStats& s = res[t].stats;
    rep.collapses += s.collapses;
    rep.flips += s.flips;
    rep.smoothed_vertices += s.smoothed_vertices;
    rep.max_displacement = std::max(rep.max_displacement, s.max_displacement);
    if (s.curve_collapses + s.collapses + s.flips + s.smoothed_vertices > 0) ++rep.improved_tows;
    if (s.volume_before != 0) {
      rep.max_relative_volume_change =
          std::max(rep.max_relative_volume_change, std::abs(s.volume_after - s.volume_before) / std::abs(s.volume_before));
    }
  }
  for (int32_t t : subject) {
    for (const detail::CurveDrop& d : drops[t]) {
      if (!has[t] || banned[d.pair] || out.constraints[d.pair].tow_a != t) continue;
      ++rep.curve_points_merged;
      rep.curve_deviation = std::max(rep.curve_deviation, d.deviation);
    }
  }
  tbb::parallel_for(size_t(0), out.constraints.size(), [&](size_t k) {
    PairConstraints& pc = out.constraints[k];
    const bool ma = has[pc.tow_a], mb = has[pc.tow_b];
    for (auto& vp : pc.vertex_pairs) {
      if (ma) vp[0] = res[pc.tow_a].vertex_map[vp[0]];
      if (mb) vp[1] = res[pc.tow_b].vertex_map[vp[1]];
    }
    // Merged curve points map onto their neighbour: one row, one chain entry.
    std::sort(pc.vertex_pairs.begin(), pc.vertex_pairs.end());
    pc.vertex_pairs.erase(std::unique(pc.vertex_pairs.begin(), pc.vertex_pairs.end()), pc.vertex_pairs.end());
    if (ma) remap_chains(res[pc.tow_a].vertex_map, pc.chain_offsets_a, pc.chain_a);
    if (mb) remap_chains(res[pc.tow_b].vertex_map, pc.chain_offsets_b, pc.chain_b);
  });
  tbb::enumerable_thread_specific<QualityMetrics> metrics;
  tbb::parallel_for(size_t(0), subject.size(), [&](size_t k) {
    const int32_t t = subject[k];
    if (!has[t]) return;
    TowRepair& tr = out.tows[t];
    const size_t nin = tows[t].vertices.size();
    tr.source_vertex.resize(res[t].source_vertex.size());
    for (size_t v = 0; v < tr.source_vertex.size(); ++v) {
      const int32_t s = res[t].source_vertex[v];
      tr.source_vertex[v] = static_cast<size_t>(s) < nin ? s : -1;
    }
    tr.mesh = std::move(res[t].mesh);
    tr.parent_triangle = std::move(res[t].parent_triangle);
    res[t] = ImproveResult();
    QualityMetrics& m = metrics.local();
    m.compute(tr.mesh);
    const QualitySummary q = m.summarize();
    tr.min_angle_deg = q.min_angle.min;
    tr.max_aspect_ratio = q.aspect.max;
  });
  return rep;
}

}  // namespace rve::parallel
