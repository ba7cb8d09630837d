#include "parallel/depth.h"

#include "core/inside.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <utility>

namespace rve::parallel {

namespace {

using EdgeList = std::vector<std::pair<int32_t, int32_t>>;

// From the pair's curve points: the edges of one side that meet the other
// surface and that side's vertices lying on it, sorted and unique.
void cuts_of_side(const PairCurves& c, bool side_a, EdgeList& edges, std::vector<int32_t>& on) {
  edges.clear(), on.clear();
  for (const SymPoint& p : c.points) {
    const Simplex& s = side_a ? p.on_a : p.on_b;
    if (s.dim == 1) edges.emplace_back(s.a, s.b);
    if (s.dim == 0) on.push_back(s.a);
  }
  // Sorted for the binary searches of vertices_inside (points are sorted by
  // on_a, so side A is already in order; side B is not).
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::sort(on.begin(), on.end());
  on.erase(std::unique(on.begin(), on.end()), on.end());
}

struct Buffers {
  InsideScratch scratch;
  EdgeList edges;
  std::vector<int32_t> on;
};

PairDepth depth_with(const Tow& a, const TriangleTree& ta, const Tow& b, const TriangleTree& tb,
                     const PairCurves& c, Buffers& buf) {
  PairDepth d;
  // Coplanar triangle pairs and edges touching along a line can carry a
  // surface from inside to outside with no crossing: classify vertex by vertex
  // there. A touch in one point cannot (a segment meeting a closed surface in
  // one point without crossing it keeps both ends on one side, and a vertex
  // where the surfaces cross is a curve point, so it cuts the regions).
  const bool line_or_area_contact = c.contacts > c.point_contacts;
  const bool per_vertex = line_or_area_contact || c.degenerate > 0 || c.touching_edge_segments > 0;
  cuts_of_side(c, true, buf.edges, buf.on);
  const InsideResult ra = vertices_inside(a, ta, b, tb, buf.edges, buf.on, buf.scratch, per_vertex);
  cuts_of_side(c, false, buf.edges, buf.on);
  const InsideResult rb = vertices_inside(b, tb, a, ta, buf.edges, buf.on, buf.scratch, per_vertex);
  d.depth_a = ra.max_depth, d.deepest_a = ra.deepest, d.inside_a = ra.inside;
  d.depth_b = rb.max_depth, d.deepest_b = rb.deepest, d.inside_b = rb.inside;
  d.max_depth = std::max(ra.max_depth, rb.max_depth);
  d.ray_tests = ra.ray_tests + rb.ray_tests;
  d.undecided = ra.undecided + rb.undecided;
  d.bounded = ra.bounded + rb.bounded;
  return d;
}

}  // namespace

PairDepth pair_depth(const Tow& a, const Tow& b, const PairCurves& curves) {
  const TriangleTree ta = build_triangle_tree(a), tb = build_triangle_tree(b);
  Buffers buf;
  return depth_with(a, ta, b, tb, curves, buf);
}

DepthSummary compute_depths(const std::vector<Tow>& tows, std::vector<PairCurves>& pairs,
                            const std::vector<char>& compute, std::vector<TriangleTree>* given) {
  const auto t0 = std::chrono::steady_clock::now();
  DepthSummary out;
  out.pairs.resize(pairs.size());
  std::vector<int32_t> work;
  std::vector<char> needed(tows.size(), 0);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const bool want = compute.empty() ? pairs[k].status == PairStatus::kIntersecting
                                      : (k < compute.size() && compute[k]);
    if (!want) continue;
    work.push_back(static_cast<int32_t>(k));
    needed[pairs[k].tow_a] = needed[pairs[k].tow_b] = 1;
  }
  std::vector<int32_t> tow_list;
  for (size_t i = 0; i < tows.size(); ++i) {
    if (needed[i]) tow_list.push_back(static_cast<int32_t>(i));
  }

  // Trees for the tows involved (given, or one linear pass each), then
  // pairs: one slot per pair, so the schedule does not matter. Pairs are
  // grain 1: their cost varies by orders of magnitude with the size of the
  // overlap.
  std::vector<TriangleTree> trees(tows.size());
  tbb::parallel_for(size_t(0), tow_list.size(), [&](size_t i) {
    const int32_t t = tow_list[i];
    if (given && static_cast<size_t>(t) < given->size() && !(*given)[t].empty() &&
        static_cast<size_t>((*given)[t].num_triangles) == tows[t].triangles.size()) {
      trees[t] = std::move((*given)[t]);
    } else {
      trees[t] = build_triangle_tree(tows[t]);
    }
  });
  tbb::enumerable_thread_specific<Buffers> buffers;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, work.size(), 1),
                    [&](const tbb::blocked_range<size_t>& r) {
                      Buffers& buf = buffers.local();
                      for (size_t i = r.begin(); i != r.end(); ++i) {
                        const int32_t k = work[i];
                        const int32_t a = pairs[k].tow_a, b = pairs[k].tow_b;
                        out.pairs[k] = depth_with(tows[a], trees[a], tows[b], trees[b], pairs[k], buf);
                        pairs[k].max_depth = out.pairs[k].max_depth;
                      }
                    });
  for (int32_t k : work) {  // fixed order
    const PairDepth& d = out.pairs[k];
    out.inside_vertices += d.inside_a + d.inside_b;
    out.ray_tests += d.ray_tests;
    out.undecided += d.undecided;
  }
  out.pairs_computed = static_cast<int64_t>(work.size());
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace rve::parallel
