#include "parallel/self_check.h"

#include "core/fast_orient.h"

#include "parallel/tow_bvh.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <numeric>
#include <span>

namespace rve::parallel::detail {
namespace {

// (Leaf size: TriangleTree::kLeaf, 8; bigger leaves test more box pairs,
// smaller ones traverse more nodes, and 8 measured best on the generated
// RVEs.)
// A tow with at least this many triangles is traversed in parallel when
// there are too few tows to keep the threads busy.
constexpr size_t kParallelTriangles = size_t{1} << 15;
// Node pairs expanded before a large tow's traversal is split into tasks.
constexpr size_t kMinItems = 256;
// Padding of the per-triangle arrays: a leaf's lanes are read in two groups
// of 4 from its first triangle on.
constexpr size_t kPad = 8;

// 4 lanes (GCC/Clang vector extensions: SSE2 on x86-64, NEON elsewhere).
using F4 = float __attribute__((vector_size(16)));
using I4 = int32_t __attribute__((vector_size(16)));

inline F4 load_f4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline I4 load_i4(const int32_t* p) {
  I4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

using Node = TriangleTree::Node;  // here begin, end index the sorted triangles

inline bool overlap(const Node& a, const Node& b) {
  return a.lo[0] <= b.hi[0] && b.lo[0] <= a.hi[0] && a.lo[1] <= b.hi[1] && b.lo[1] <= a.hi[1] &&
         a.lo[2] <= b.hi[2] && b.lo[2] <= a.hi[2];
}

// One thread's buffers, reused from tow to tow.
struct Workspace {
  // The tree (core/inside.h; exported as the tow's TowTree) and its build's
  // scratch, whose per-slot boxes (build.lo, build.hi) the 4-lane leaf tests
  // read, padded with kPad entries that match nothing.
  TriangleTree tree;
  rve::detail::TreeBuild build;
  std::vector<int32_t> vid[3];  // per slot, the triangle's vertex ids (padded with -1)
  // Projection pruning (see injective_patch): per sorted triangle and per
  // node, the axis directions its projection is positive along (bit 2k:
  // positive after dropping coordinate k, bit 2k + 1: negative); per
  // half-edge 3 i + k of sorted triangle i, the sorted triangle across it
  // (-1 unless the edge has exactly that one other triangle, the other way).
  std::vector<uint8_t> tri_mask, node_mask, mask_in;
  std::vector<int32_t> mate;
  std::vector<int32_t> inc_begin, inc, inc_id;  // vertex -> half-edges out of it (end vertex, id)
};

// Sorted triangles, their boxes and the tree of one tow (>= 1 triangle).
void build_tree(const Tow& tow, Workspace& ws) {
  rve::detail::build_morton_tree(tow, ws.build, ws.tree, kPad);
  const size_t n = tow.triangles.size();
  for (int k = 0; k < 3; ++k) ws.vid[k].resize(n + kPad);
  for (size_t i = 0; i < n; ++i) {
    const Tri& t = tow.triangles[static_cast<size_t>(ws.tree.order[i])];
    for (int k = 0; k < 3; ++k) ws.vid[k][i] = t[k];
  }
  for (size_t i = n; i < n + kPad; ++i) {
    for (int k = 0; k < 3; ++k) ws.vid[k][i] = -1;
  }
}

}  // namespace

bool star_shaped_once(const Vec3* points, std::span<const int32_t> loop, const Vec3& c, int axis, int sign) {
  const int j = axis == 0 ? 2 : (axis == 1 ? 0 : 1);  // the second projected coordinate (cyclic after axis)
  int64_t crossings = 0;
  for (size_t e = 0; e < loop.size(); ++e) {
    const Vec3& pa = points[loop[e]];
    const Vec3& pb = points[loop[e + 1 < loop.size() ? e + 1 : 0]];
    if (fast_orient2d_drop(c, pa, pb, axis) != sign) return false;
    // Crossings of the ray from c along the first projected coordinate
    // (half-open in the second): every edge turns the same way about c, so
    // each crosses that ray at most once and all cross it the same way;
    // the count is the winding number.
    if (sign > 0 ? (pa[j] < c[j] && c[j] <= pb[j]) : (pb[j] < c[j] && c[j] <= pa[j])) ++crossings;
  }
  return crossings == 1;
}

namespace {

// The axes along which triangle (a, b, c) certainly projects with a strict
// orientation: bit 2k when its projection after dropping coordinate k (the
// other two in cyclic order, as orient2d_drop) is counterclockwise, bit
// 2k + 1 when clockwise. The filter alone (filtered_orient2d_drop): where it
// cannot decide, neither bit is set (no pruning along that axis), which
// spares the exact evaluation of the many components that are zero or nearly
// so on axis-aligned tows.
inline uint8_t certain_orientations(const Vec3& a, const Vec3& b, const Vec3& c) {
  uint8_t m = 0;
  for (int k = 0; k < 3; ++k) {
    const int o = filtered_orient2d_drop(a, b, c, k);
    if (o > 0) m |= uint8_t(1u << (2 * k));
    if (o < 0) m |= uint8_t(1u << (2 * k + 1));
  }
  return m;
}

// The masks and mates of injective_patch over the tree build_tree made.
void build_projection_data(const Tow& tow, Workspace& ws) {
  const size_t n = tow.triangles.size();
  ws.tri_mask.resize(n);
  // (In input order, where a triangle's vertices mostly lie near the last
  // one's; then into tree order.)
  ws.mask_in.resize(n);
  const Vec3* v = tow.vertices.data();
  for (size_t f = 0; f < n; ++f) {
    const Tri& t = tow.triangles[f];
    ws.mask_in[f] = certain_orientations(v[t[0]], v[t[1]], v[t[2]]);
  }
  for (size_t i = 0; i < n; ++i) ws.tri_mask[i] = ws.mask_in[static_cast<size_t>(ws.tree.order[i])];
  // Nodes are in depth-first order (children after their parent).
  ws.node_mask.resize(ws.tree.nodes.size());
  for (size_t id = ws.tree.nodes.size(); id-- > 0;) {
    const Node& nd = ws.tree.nodes[id];
    uint8_t m = 0x3f;
    if (nd.right < 0) {
      for (int32_t i = nd.begin; i < nd.end; ++i) m &= ws.tri_mask[i];
    } else {
      m = ws.node_mask[id + 1] & ws.node_mask[nd.right];
    }
    ws.node_mask[id] = m;
  }
  // Mates, through lists of the half-edges out of each vertex (their end
  // vertex and id 3 i + k, in a row per vertex). An edge a - b has a mate
  // pair when exactly one half-edge runs a -> b and exactly one b -> a: that
  // is, exactly one other triangle has both a and b, and it runs the other
  // way (a triangle with a repeated index, a -> a, has both directions or
  // none of a -> b, so it pairs with nothing here and lies in no pruned
  // node: it has no strict orientation).
  // (core/edge_map.h's EdgeMap gives the same mates, but its sorted buckets,
  // index checks and input-order numbering made the pruned self-check 7 %
  // slower on the default RVE: 0.153 against 0.143 s at 1 thread, a third of
  // what the pruning saves there.)
  const size_t nv = tow.vertices.size();
  ws.inc_begin.assign(nv + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) ++ws.inc_begin[static_cast<size_t>(ws.vid[k][i]) + 1];
  }
  for (size_t x = 0; x < nv; ++x) ws.inc_begin[x + 1] += ws.inc_begin[x];
  ws.inc.resize(3 * n);      // end vertex of each half-edge, by start vertex
  ws.inc_id.resize(3 * n);   // its id
  {
    std::vector<int32_t>& fill = ws.mate;  // (scratch: the mates come after)
    fill.assign(ws.inc_begin.begin(), ws.inc_begin.end() - 1);
    for (size_t i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        const auto at = static_cast<size_t>(fill[static_cast<size_t>(ws.vid[k][i])]++);
        ws.inc[at] = ws.vid[(k + 1) % 3][i];
        ws.inc_id[at] = static_cast<int32_t>(3 * i + static_cast<size_t>(k));
      }
    }
  }
  ws.mate.assign(3 * n, -1);
  // Each edge once, from its first half-edge a -> b with a < b in the list.
  for (size_t a = 0; a < nv; ++a) {
    const int32_t a0 = ws.inc_begin[a], a1 = ws.inc_begin[a + 1];
    for (int32_t x = a0; x < a1; ++x) {
      const int32_t b = ws.inc[x];
      if (b <= static_cast<int32_t>(a)) continue;
      int32_t same = 0;
      for (int32_t y = a0; y < a1; ++y) same += ws.inc[y] == b;
      if (same != 1) continue;
      int32_t back = -1, count = 0;
      for (int32_t y = ws.inc_begin[b]; y < ws.inc_begin[b + 1]; ++y) {
        if (ws.inc[y] == static_cast<int32_t>(a)) ++count, back = ws.inc_id[y];
      }
      const int32_t h = ws.inc_id[x];
      if (count != 1 || back / 3 == h / 3) continue;  // (a, b, a): no other triangle
      ws.mate[static_cast<size_t>(h)] = back / 3;
      ws.mate[static_cast<size_t>(back)] = h / 3;
    }
  }
}

struct NodePair {
  int32_t a, b;
};

// Traverses one tow's tree from the given node pairs; appends the pairs that
// meet to `hits` (unsorted).
class Traversal {
 public:
  Traversal(const Tow& tow, const Workspace& ws, std::vector<PairHit>& hits, SelfCheckStats& stats, bool prune)
      : tow_(tow), ws_(ws), hits_(hits), stats_(stats), prune_(prune) {}

  void run(NodePair start) {
    stack_.clear();
    stack_.push_back(start);
    while (!stack_.empty()) {
      const NodePair p = stack_.back();
      stack_.pop_back();
      step(p, stack_);
    }
  }

  // One step: expands p into `out` or tests its leaves.
  void step(NodePair p, std::vector<NodePair>& out) {
    const Node& a = ws_.tree.nodes[p.a];
    if (p.a == p.b) {
      if (a.right < 0) {
        leaf_self(a);
        return;
      }
      if (prune_ && ws_.node_mask[p.a] && injective_patch(a, ws_.node_mask[p.a])) {
        ++stats_.pruned_nodes;
        stats_.pruned_triangles += a.end - a.begin;
        return;
      }
      out.push_back({p.a + 1, p.a + 1});
      out.push_back({a.right, a.right});
      out.push_back({p.a + 1, a.right});
      return;
    }
    const Node& b = ws_.tree.nodes[p.b];
    if (!overlap(a, b)) return;
    if (a.right < 0 && b.right < 0) {
      leaf_pair(a, b);
      return;
    }
    // Descend the bigger node (a leaf is never split).
    if (b.right < 0 || (a.right >= 0 && a.end - a.begin >= b.end - b.begin)) {
      out.push_back({p.a + 1, p.b});
      out.push_back({a.right, p.b});
    } else {
      out.push_back({p.a, p.b + 1});
      out.push_back({p.a, b.right});
    }
  }

 private:
  // Whether no two triangles of node n that share no vertex index can meet,
  // shown by a projection along a coordinate axis that is one-to-one on
  // them. Along one of the axes in `mask` (those along which every triangle
  // of n projects with one strict orientation, exact signs), the boundary
  // chain of n (the sum of its triangles' directed edges, where an edge and
  // its mate cancel) must be one closed loop through distinct vertices whose
  // projection is strictly star-shaped about a point c with winding number 1
  // (every edge turns strictly the same way about c, exact signs, and the
  // loop crosses a ray from c once in all), hence a simple polygon. The
  // chain is taken as the half-edges whose mate (the one other triangle on
  // the edge, running the other way) is outside n or missing; an edge whose
  // triangles do not pair so comes out of it twice where the true chain has
  // it once or not at all, and no single loop through distinct vertices can
  // take that (see below).
  // Why that suffices: summed over the triangles, each projected
  // triangle's indicator, signed by its orientation, is the winding number
  // of the projected boundary chain; with one orientation and a simple loop,
  // every point of the plane is covered at most once. Two triangles meeting
  // in a point p of the surface both cover p's projection q. If they share
  // no vertex, the angles at q of the triangles containing q add to more
  // than one turn, or some of them reach the outside of the loop, where
  // nothing is covered: p inside the first triangle (a full turn already);
  // p on an edge of it (that edge is paired in n, and its mate, which covers
  // the other half turn, shares vertices with the first so is not the
  // second; or it is a boundary edge, the outside beyond it); p a vertex
  // of it (its fan in n closes through mated edges to a full turn, the
  // coverage bound allowing no more than one; or, at a boundary vertex, the
  // fan fills exactly the inside angle of the loop there). So the pairs of n
  // need no test (their exact test would say disjoint; zero-area triangles
  // have no strict orientation and are never in such a node).
  bool injective_patch(const Node& n, uint8_t mask) {
    const auto& w = ws_;
    boundary_.clear();
    for (int32_t i = n.begin; i < n.end; ++i) {
      for (int k = 0; k < 3; ++k) {
        // No mate (an open edge, a non-manifold one, or one whose other
        // triangle runs the same way): a boundary edge too. For an open edge
        // that is its part of the boundary chain; otherwise the edge comes
        // out twice (a to b and b to a, or a to b twice) where the chain has
        // it once or not at all, which no single loop through distinct
        // vertices can take (a vertex with two edges out, or a two-edge
        // cycle of its own).
        const int32_t m = w.mate[3 * static_cast<size_t>(i) + k];
        if (m < n.begin || m >= n.end) boundary_.push_back({w.vid[k][i], w.vid[(k + 1) % 3][i]});
      }
    }
    if (boundary_.size() < 3) return false;
    std::sort(boundary_.begin(), boundary_.end());
    for (size_t e = 1; e < boundary_.size(); ++e) {
      // A vertex where the boundary meets itself (an early out: the walk
      // below could not take both edges out of it either).
      if (boundary_[e][0] == boundary_[e - 1][0]) return false;
    }
    // One loop through every boundary edge.
    loop_.clear();
    int32_t at = boundary_[0][0];
    for (size_t step = 0; step < boundary_.size(); ++step) {
      loop_.push_back(at);
      const auto next = std::lower_bound(boundary_.begin(), boundary_.end(), std::array<int32_t, 2>{at, INT32_MIN});
      if (next == boundary_.end() || (*next)[0] != at) return false;
      at = (*next)[1];
      if (at == boundary_[0][0]) {
        if (step + 1 != boundary_.size()) return false;  // a shorter loop: more than one
        break;
      }
      if (step + 1 == boundary_.size()) return false;
    }
    const Vec3* v = tow_.vertices.data();
    Vec3 c(0, 0, 0);
    for (int32_t x : loop_) c += v[x];
    c /= static_cast<double>(loop_.size());
    for (int k = 0; k < 3; ++k) {
      for (int sign = 0; sign < 2; ++sign) {
        if ((mask & (1u << (2 * k + sign))) && star_shaped_once(v, loop_, c, k, sign == 0 ? 1 : -1)) return true;
      }
    }
    return false;
  }
  void leaf_self(const Node& n) {
    for (int32_t i = n.begin; i + 1 < n.end; ++i) lanes(i, i + 1, n.end);
  }
  void leaf_pair(const Node& a, const Node& b) {
    // A triangle of a whose box misses b's box meets none of b's triangles.
    const auto& w = ws_;
    for (int32_t i = a.begin; i < a.end; ++i) {
      if (w.build.lo[0][i] <= b.hi[0] && b.lo[0] <= w.build.hi[0][i] && w.build.lo[1][i] <= b.hi[1] && b.lo[1] <= w.build.hi[1][i] &&
          w.build.lo[2][i] <= b.hi[2] && b.lo[2] <= w.build.hi[2][i]) {
        lanes(i, b.begin, b.end);
      }
    }
  }
  // Sorted triangle i against sorted triangles [begin, end) (at most 8), four
  // at a time: float boxes overlap and no shared vertex index.
  void lanes(int32_t i, int32_t begin, int32_t end) {
    const auto& w = ws_;
    const F4 ilo0 = F4{} + w.build.lo[0][i], ilo1 = F4{} + w.build.lo[1][i], ilo2 = F4{} + w.build.lo[2][i];
    const F4 ihi0 = F4{} + w.build.hi[0][i], ihi1 = F4{} + w.build.hi[1][i], ihi2 = F4{} + w.build.hi[2][i];
    const I4 v0 = I4{} + w.vid[0][i], v1 = I4{} + w.vid[1][i], v2 = I4{} + w.vid[2][i];
    for (int32_t j = begin; j < end; j += 4) {
      const I4 box = (load_f4(&w.build.lo[0][j]) <= ihi0) & (ilo0 <= load_f4(&w.build.hi[0][j])) &
                     (load_f4(&w.build.lo[1][j]) <= ihi1) & (ilo1 <= load_f4(&w.build.hi[1][j])) &
                     (load_f4(&w.build.lo[2][j]) <= ihi2) & (ilo2 <= load_f4(&w.build.hi[2][j]));
      const I4 x = load_i4(&w.vid[0][j]), y = load_i4(&w.vid[1][j]), z = load_i4(&w.vid[2][j]);
      const I4 shared = (x == v0) | (x == v1) | (x == v2) | (y == v0) | (y == v1) | (y == v2) | (z == v0) |
                        (z == v1) | (z == v2);
      const I4 keep = box & ~shared;
      for (int l = 0; l < 4; ++l) {
        if (keep[l] && j + l < end) candidate(i, j + l);
      }
    }
  }
  // Sorted triangles i and j: float boxes overlap, no shared vertex index.
  void candidate(int32_t i, int32_t j) {
    ++stats_.box_pairs;
    const int32_t fa = std::min(ws_.tree.order[i], ws_.tree.order[j]);
    const int32_t fb = std::max(ws_.tree.order[i], ws_.tree.order[j]);
    const Vec3* v = tow_.vertices.data();
    const Tri& ta = tow_.triangles[fa];
    const Tri& tb = tow_.triangles[fb];
    const TriRef ra{{&v[ta[0]], &v[ta[1]], &v[ta[2]]}, {ta[0], ta[1], ta[2]}, fa};
    const TriRef rb{{&v[tb[0]], &v[tb[1]], &v[tb[2]]}, {tb[0], tb[1], tb[2]}, fb};
    if (certainly_disjoint(ra, rb)) return;
    // The double boxes (inclusive), as broad_phase's candidates: two zero-area
    // triangles with overlapping boxes are reported kDegenerate.
    if (!rve::parallel::detail::overlap(tri_box(v, ta), tri_box(v, tb))) return;
    ++stats_.exact_pairs;
    const TriTriResult r = intersect_triangles(ra, rb);
    if (r.kind != TriTriKind::kDisjoint) hits_.push_back({fa, fb, r});
  }

  const Tow& tow_;
  const Workspace& ws_;
  std::vector<PairHit>& hits_;
  SelfCheckStats& stats_;
  const bool prune_;
  std::vector<NodePair> stack_;
  std::vector<std::array<int32_t, 2>> boundary_;  // injective_patch's scratch
  std::vector<int32_t> loop_;
};

void sort_hits(std::vector<PairHit>& v) {
  // Sorted for determinism: the traversal order depends on the tree.
  std::sort(v.begin(), v.end(), [](const PairHit& x, const PairHit& y) {
    return x.tri_a < y.tri_a || (x.tri_a == y.tri_a && x.tri_b < y.tri_b);
  });
}

struct Local {
  std::vector<PairHit> hits;
  SelfCheckStats stats;
};

// One tow: its tree, exported to `tree` when given, and with `self` its
// self-check; `parallel`: split the traversal into tasks.
void check_tow(const Tow& tow, Workspace& ws, bool self, bool parallel, bool prune, TowTree* tree, SelfHits& out,
               SelfCheckStats& stats) {
  if (tow.triangles.empty()) return;
  build_tree(tow, ws);
  if (tree) *tree = ws.tree;  // (a copy: the workspace keeps its capacity for the next tow)
  if (!self || tow.triangles.size() < 2) return;
  if (prune) build_projection_data(tow, ws);
  if (!parallel) {
    Traversal(tow, ws, out.hits, stats, prune).run({0, 0});
    sort_hits(out.hits);
    return;
  }
  // Breadth-first expansion until there are enough independent node pairs.
  std::vector<NodePair> items = {{0, 0}}, next;
  Traversal expand(tow, ws, out.hits, stats, prune);
  while (!items.empty() && items.size() < kMinItems) {
    next.clear();
    for (const NodePair& p : items) expand.step(p, next);
    items.swap(next);
  }
  tbb::enumerable_thread_specific<Local> locals;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, items.size(), 1), [&](const auto& r) {
    Local& l = locals.local();
    Traversal t(tow, ws, l.hits, l.stats, prune);
    for (size_t k = r.begin(); k != r.end(); ++k) t.run(items[k]);
  });
  for (const Local& l : locals) {
    out.hits.insert(out.hits.end(), l.hits.begin(), l.hits.end());
    stats.box_pairs += l.stats.box_pairs;
    stats.exact_pairs += l.stats.exact_pairs;
    stats.pruned_nodes += l.stats.pruned_nodes;
    stats.pruned_triangles += l.stats.pruned_triangles;
  }
  sort_hits(out.hits);
}

}  // namespace

std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 SelfCheckStats* stats, bool prune, const std::function<void()>& tick) {
  std::vector<TowTree> none;
  return self_check(tows, ids, {}, none, stats, prune, tick);
}

size_t self_check_items(size_t num_tows, const std::vector<int32_t>& ids, const std::vector<char>& keep) {
  std::vector<char> in(num_tows, 0);
  for (int32_t i : ids) in[static_cast<size_t>(i)] = 1;
  size_t n = 0;
  for (size_t i = 0; i < num_tows; ++i) n += in[i] || (!keep.empty() && keep[i]);
  return n;
}

std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 const std::vector<char>& keep, std::vector<TowTree>& trees,
                                 SelfCheckStats* stats, bool prune, const std::function<void()>& tick) {
  std::vector<SelfHits> out(ids.size());
  // Work items: every tow to check or keep; slot[i] its entry in `out` or -1.
  std::vector<int64_t> slot(tows.size(), -1);
  for (size_t s = 0; s < ids.size(); ++s) slot[ids[s]] = static_cast<int64_t>(s), out[s].tow = ids[s];
  std::vector<int32_t> work;
  for (size_t i = 0; i < tows.size(); ++i) {
    if (slot[i] >= 0 || (!keep.empty() && keep[i])) work.push_back(static_cast<int32_t>(i));
  }
  if (!keep.empty()) trees.assign(tows.size(), {});
  std::vector<SelfCheckStats> per(work.size());
  // Big tows first, so a large one does not start last and run alone.
  std::stable_sort(work.begin(), work.end(), [&](int32_t x, int32_t y) {
    return tows[x].triangles.size() > tows[y].triangles.size();
  });
  const bool few = work.size() < 4 * static_cast<size_t>(tbb::this_task_arena::max_concurrency());
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, work.size(), 1),
      [&](const auto& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) {
          const int32_t i = work[k];
          const Tow& tow = tows[i];
          SelfHits scratch;
          SelfHits& hits = slot[i] >= 0 ? out[static_cast<size_t>(slot[i])] : scratch;
          TowTree* tree = !keep.empty() && keep[i] ? &trees[i] : nullptr;
          // Isolated: while this thread waits inside a tow's own parallel
          // traversal it must not start another tow in its workspace.
          tbb::this_task_arena::isolate([&] {
            thread_local Workspace ws;  // reused: no fresh pages per tow
            check_tow(tow, ws, slot[i] >= 0, few && tow.triangles.size() >= kParallelTriangles, prune, tree, hits,
                      per[k]);
          });
          if (tick) tick();
        }
      },
      tbb::simple_partitioner());
  if (stats) {
    *stats = {};
    for (const SelfCheckStats& s : per) {
      stats->box_pairs += s.box_pairs, stats->exact_pairs += s.exact_pairs;
      stats->pruned_nodes += s.pruned_nodes, stats->pruned_triangles += s.pruned_triangles;
    }
  }
  return out;
}

}  // namespace rve::parallel::detail
