// The exact "no new meeting" check of the split stage (parallel/split_stage.h
// split_violations): the query triangles go into a hashed uniform grid (cell:
// twice their mean box extent; a triangle over more than kMaxCells cells is
// kept aside and tested by boxes), with a coarse occupancy bitmap in front of
// the hashed lookups; every triangle of every tow near the query box looks up
// its cells: the quality stage's grid (parallel/cell_grid.h).
#include "parallel/split_stage.h"

#include "core/shared_contact.h"
#include "parallel/cell_grid.h"
#include "parallel/tow_bvh.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>

namespace rve::parallel {

namespace {

using detail::TriBox;


const Vec3& base_of(const Tow& m, const MovedVertices& mv, int32_t v) {
  if (mv.slot.empty() || mv.slot[v] < 0) return m.vertices[v];
  return mv.base[mv.slot[v]];
}

}  // namespace

std::vector<SplitViolation> split_violations(const std::vector<Tow>& meshes, const std::vector<MovedVertices>& moved,
                                             const std::vector<std::array<int32_t, 2>>& query,
                                             const std::vector<std::vector<int32_t>>& group,
                                             const std::vector<std::vector<uint8_t>>& twin,
                                             const std::vector<char>& skip) {
  auto group_of = [&](int32_t t, int32_t f) { return group.empty() || group[t].empty() ? -1 : group[t][f]; };
  if (query.empty()) return {};
  const auto nt = static_cast<int32_t>(meshes.size());
  std::vector<TriBox> qbox(query.size());
  double extent = 0;
  TriBox all{{1e300, 1e300, 1e300}, {-1e300, -1e300, -1e300}};
  for (size_t r = 0; r < query.size(); ++r) {
    const Tow& m = meshes[query[r][0]];
    qbox[r] = detail::tri_box(m.vertices.data(), m.triangles[query[r][1]]);
    extent += std::max({qbox[r].hi[0] - qbox[r].lo[0], qbox[r].hi[1] - qbox[r].lo[1], qbox[r].hi[2] - qbox[r].lo[2]});
    for (int k = 0; k < 3; ++k) all.lo[k] = std::min(all.lo[k], qbox[r].lo[k]), all.hi[k] = std::max(all.hi[k], qbox[r].hi[k]);
  }
  const double h = std::max(2.0 * extent / static_cast<double>(query.size()), 1e-300);
  detail::CellGrid grid(Vec3(all.lo[0], all.lo[1], all.lo[2]), h);
  for (size_t r = 0; r < query.size(); ++r) grid.add(static_cast<uint32_t>(r), qbox[r]);
  grid.build();

  // Per tow with query triangles: triangle -> its index in query, or -1.
  std::vector<std::vector<int32_t>> qindex(nt);
  for (size_t r = 0; r < query.size(); ++r) {
    std::vector<int32_t>& qi = qindex[query[r][0]];
    if (qi.empty()) qi.assign(meshes[query[r][0]].triangles.size(), -1);
    qi[query[r][1]] = static_cast<int32_t>(r);
  }
  tbb::enumerable_thread_specific<std::vector<SplitViolation>> found;
  // Tasks: blocks of triangles of every tow near the query box.
  struct Block {
    int32_t tow, begin, end;
  };
  constexpr int32_t kBlock = 1024;
  std::vector<Block> blocks;
  for (int32_t t = 0; t < nt; ++t) {
    if (static_cast<size_t>(t) < skip.size() && skip[t]) continue;
    const Tow& m = meshes[t];
    const Box3 b = m.bounds();
    if (b.empty()) continue;
    const TriBox tb{{b.min[0], b.min[1], b.min[2]}, {b.max[0], b.max[1], b.max[2]}};
    if (!detail::overlap(tb, all)) continue;
    const auto nf = static_cast<int32_t>(m.triangles.size());
    for (int32_t f = 0; f < nf; f += kBlock) blocks.push_back({t, f, std::min(nf, f + kBlock)});
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, blocks.size(), 1), [&](const tbb::blocked_range<size_t>& br) {
    auto& out = found.local();
    for (size_t bi = br.begin(); bi != br.end(); ++bi) {
      const Block& blk = blocks[bi];
      const Tow& a = meshes[blk.tow];
      const MovedVertices& ma = moved[blk.tow];
      const std::vector<int32_t>& qa = qindex[blk.tow];
      // The box test is the caller's.
      auto test = [&](int32_t fa, uint32_t r) {
        const auto [tq, fq] = query[r];
        // Two query triangles: tested once, when the lower one is scanned.
        if (!qa.empty() && qa[fa] >= 0 && static_cast<uint32_t>(qa[fa]) > r) return;
        const Tow& q = meshes[tq];
        const Tri& A = a.triangles[fa];
        const Tri& Q = q.triangles[fq];
        if (tq == blk.tow) {
          int shared = 0;
          for (int32_t x : A) shared += x == Q[0] || x == Q[1] || x == Q[2];
          if (shared >= 2) return;  // itself, or an edge neighbour (the fold test's)
        } else if (const int32_t g = group_of(tq, fq); g >= 0 && g == group_of(blk.tow, fa)) {
          return;  // copies of one interface
        }
        if (!meet_beyond_shared(q.vertices[Q[0]], q.vertices[Q[1]], q.vertices[Q[2]], a.vertices[A[0]],
                                a.vertices[A[1]], a.vertices[A[2]])) {
          return;
        }
        const MovedVertices& mq = moved[tq];
        if (meet_beyond_shared(base_of(q, mq, Q[0]), base_of(q, mq, Q[1]), base_of(q, mq, Q[2]),
                               base_of(a, ma, A[0]), base_of(a, ma, A[1]), base_of(a, ma, A[2]))) {
          return;  // met before the moves: not the split's doing
        }
        out.push_back({tq, fq, blk.tow, fa});
      };
      const bool has_twins = !twin.empty() && !twin[blk.tow].empty();
      for (int32_t f = blk.begin; f < blk.end; ++f) {
        if (has_twins && twin[blk.tow][f]) continue;  // its twin is scanned
        const TriBox ba = detail::tri_box(a.vertices.data(), a.triangles[f]);
        for (uint32_t r : grid.large()) {
          if (detail::overlap(ba, qbox[r])) test(f, r);
        }
        if (!detail::overlap(ba, all)) continue;
        const detail::CellGrid::Cells c = grid.cells(ba);
        if (c.n > detail::CellGrid::kMaxCells) {
          for (size_t r = 0; r < query.size(); ++r) {
            if (detail::overlap(ba, qbox[r])) test(f, static_cast<uint32_t>(r));
          }
          continue;
        }
        if (!grid.maybe(c)) continue;
        // A pair is tested in one cell only: the one holding the low corner
        // of the two boxes' intersection.
        grid.for_each(c, [&](uint32_t r, int64_t x, int64_t y, int64_t z) {
          const TriBox& br2 = qbox[r];
          if (!detail::overlap(ba, br2)) return;
          if (grid.cell(std::max(ba.lo[0], br2.lo[0]), 0) != x || grid.cell(std::max(ba.lo[1], br2.lo[1]), 1) != y ||
              grid.cell(std::max(ba.lo[2], br2.lo[2]), 2) != z) {
            return;
          }
          test(f, r);
        });
      }
    }
  });
  std::vector<SplitViolation> v;
  for (auto& l : found) v.insert(v.end(), l.begin(), l.end());
  std::sort(v.begin(), v.end());  // the halving decisions must not depend on the threads
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

}  // namespace rve::parallel
