#include "parallel/depth.h"

#include "core/inside.h"
#include "parallel/broad_phase.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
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

// `given`'s tree of tow t when it has one of this tow (compute_depths).
const TriangleTree* given_tree(const std::vector<TriangleTree>* given, const Tow& tow, int32_t t) {
  if (!given || static_cast<size_t>(t) >= given->size()) return nullptr;
  const TriangleTree& g = (*given)[t];
  return !g.empty() && static_cast<size_t>(g.num_triangles) == tow.triangles.size() ? &g : nullptr;
}

PairDepth depth_with(const Tow& a, const TriangleTree& ta, const Tow& b, const TriangleTree& tb,
                     const PairCurves& c, Buffers& buf, bool every_vertex = false) {
  PairDepth d;
  // Coplanar triangle pairs and edges touching along a line can carry a
  // surface from inside to outside with no crossing: classify vertex by vertex
  // there. A touch in one point cannot (a segment meeting a closed surface in
  // one point without crossing it keeps both ends on one side, and a vertex
  // where the surfaces cross is a curve point, so it cuts the regions).
  const bool line_or_area_contact = c.contacts > c.point_contacts;
  const bool per_vertex =
      every_vertex || line_or_area_contact || c.degenerate > 0 || c.touching_edge_segments > 0;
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
                            const std::vector<char>& compute, std::vector<TriangleTree>* given,
                            const std::function<void()>& tick) {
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
    if (given_tree(given, tows[t], t)) {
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
                        if (tick) tick();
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

namespace {

// The boxes of a tow's shells (triangles sharing a vertex are connected; the
// vertices no triangle uses are in none), in order of their smallest vertex;
// the tow's own box when `one` (one shell and every vertex used, known).
// `parent` is scratch (#V). (compute_shells labels every triangle, which
// the boxes do not need: this took half its time on 5 M triangles.)
void shell_boxes(const Tow& tow, bool one, std::vector<int32_t>& parent, std::vector<Box3>& out) {
  out.clear();
  if (one) {
    out.push_back(tow.bounds());
    return;
  }
  // Union-find over the vertices; -1: used by no triangle.
  const auto nv = static_cast<int32_t>(tow.vertices.size());
  parent.assign(static_cast<size_t>(nv), -1);
  auto find = [&](int32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Tri& t : tow.triangles) {
    for (int32_t v : t) {
      if (parent[v] < 0) parent[v] = v;
    }
    int32_t r = find(t[0]);
    for (int k = 1; k < 3; ++k) {
      const int32_t q = find(t[k]);
      if (q != r) parent[std::max(q, r)] = std::min(q, r), r = std::min(q, r);
    }
  }
  // Roots (parent[v] == v) become -2 - (their shell), every other used vertex points at its root.
  for (int32_t v = 0; v < nv; ++v) {
    if (parent[v] < 0) continue;
    if (parent[v] == v) {
      parent[v] = -2 - static_cast<int32_t>(out.size());
      out.emplace_back();
      out.back().extend(tow.vertices[v]);
      continue;
    }
    int32_t r = parent[v];  // (roots are below v: a root is its shell's smallest vertex, already coded)
    while (parent[r] >= 0) r = parent[r];
    parent[v] = r;
    out[static_cast<size_t>(-2 - parent[r])].extend(tow.vertices[v]);
  }
}

}  // namespace

std::vector<NestedPair> find_nested(const std::vector<Tow>& tows, const std::vector<PairCurves>& pairs,
                                    const std::vector<char>& usable, const NestedOptions& opt) {
  const auto nt = static_cast<int32_t>(tows.size());
  const std::vector<int32_t>& shells = opt.shells;
  const std::vector<TriangleTree>* given = opt.trees;
  // Shell boxes and tow boxes of the usable tows (a tow left out: empty, no pair).
  std::vector<std::vector<Box3>> shell_box(nt);
  std::vector<Box3> box(nt);
  tbb::enumerable_thread_specific<std::vector<int32_t>> scratch;
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      if (static_cast<size_t>(t) >= usable.size() || !usable[t] || tows[t].triangles.empty()) continue;
      const bool one = static_cast<size_t>(t) < shells.size() && shells[t] == 1;
      shell_box[t].clear();
      shell_boxes(tows[t], one, scratch.local(), shell_box[t]);
      for (const Box3& b : shell_box[t]) box[t].extend(b);
    }
  });
  auto by_tows = [](const PairCurves& p, const std::pair<int32_t, int32_t>& k) {
    return std::pair(p.tow_a, p.tow_b) < k;
  };
  // Pairs whose boxes overlap and whose surfaces do not cross, with the
  // detection's entry where there is one.
  struct Candidate {
    int32_t a, b;
    const PairCurves* curves;  // null: not listed (no triangle boxes overlap)
  };
  std::vector<Candidate> cand;
  for (const TowPair& p : overlapping_box_pairs(box)) {
    if (std::binary_search(opt.skip.begin(), opt.skip.end(), std::array<int32_t, 2>{p.tow_a, p.tow_b})) continue;
    const auto it = std::lower_bound(pairs.begin(), pairs.end(), std::pair(p.tow_a, p.tow_b), by_tows);
    const bool listed = it != pairs.end() && it->tow_a == p.tow_a && it->tow_b == p.tow_b;
    if (listed && it->status == PairStatus::kIntersecting) continue;
    cand.push_back({p.tow_a, p.tow_b, listed ? &*it : nullptr});
  }
  if (cand.empty()) return {};
  std::vector<char> concerned(nt, 0);
  auto some_shell_within = [&](int32_t t, const Box3& o) {
    return std::any_of(shell_box[t].begin(), shell_box[t].end(), [&](const Box3& s) { return o.contains(s); });
  };
  std::vector<Candidate> kept;
  for (const Candidate& c : cand) {
    if (!some_shell_within(c.a, box[c.b]) && !some_shell_within(c.b, box[c.a])) continue;
    kept.push_back(c);
    concerned[c.a] = concerned[c.b] = 1;
  }
  if (kept.empty()) return {};
  // The given trees where they fit, else built (once per tow concerned).
  std::vector<TriangleTree> built(nt);
  std::vector<const TriangleTree*> tree(nt, nullptr);
  tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
    if (!concerned[t]) return;
    tree[t] = given_tree(given, tows[t], t);
    if (!tree[t]) built[t] = build_triangle_tree(tows[t]), tree[t] = &built[t];
  });
  std::vector<PairDepth> depth(kept.size());
  tbb::enumerable_thread_specific<Buffers> buffers;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, kept.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    Buffers& buf = buffers.local();
    for (size_t k = r.begin(); k != r.end(); ++k) {
      const Candidate& c = kept[k];
      const PairCurves none;
      // Vertex by vertex where the surfaces touch at all (a touching vertex
      // joins no curve, so a region would count it inside), or where the
      // caller has no contacts to give.
      const bool every_vertex = opt.every_vertex || (c.curves && c.curves->contacts > 0);
      depth[k] = depth_with(tows[c.a], *tree[c.a], tows[c.b], *tree[c.b], c.curves ? *c.curves : none, buf,
                            every_vertex);
    }
  });
  std::vector<NestedPair> out;
  for (size_t k = 0; k < kept.size(); ++k) {
    if (depth[k].inside_a + depth[k].inside_b == 0) continue;
    out.push_back({kept[k].a, kept[k].b, depth[k]});
  }
  return out;
}

}  // namespace rve::parallel
