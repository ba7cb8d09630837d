#include "parallel/self_check.h"

#include "core/morton.h"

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

namespace rve::parallel::detail {
namespace {

// Leaf size: bigger leaves test more box pairs, smaller ones traverse more
// nodes; 8 measured best on the generated RVEs.
constexpr int32_t kLeaf = 8;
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

using Node = TowTree::Node;  // here begin, end index the sorted triangles

inline bool overlap(const Node& a, const Node& b) {
  return a.lo[0] <= b.hi[0] && b.lo[0] <= a.hi[0] && a.lo[1] <= b.hi[1] && b.lo[1] <= a.hi[1] &&
         a.lo[2] <= b.hi[2] && b.lo[2] <= a.hi[2];
}

// One thread's buffers, reused from tow to tow.
struct Workspace {
  std::vector<uint32_t> key, key_tmp;
  std::vector<int32_t> order, order_tmp;
  std::vector<float> vertex;  // 6 per vertex: rounded down xyz, rounded up xyz
  std::vector<float> box;     // 6 per triangle in input order (lo xyz, hi xyz)
  // Per sorted triangle, structure of arrays for the 4-lane leaf tests, each
  // padded with kPad entries that match nothing: box bounds and vertex ids.
  std::vector<float> lo[3], hi[3];
  std::vector<int32_t> vid[3];
  std::vector<int32_t> orig;  // the input index
  std::vector<Node> nodes;
};

// Stable LSD radix sort of order[] by key[] (30-bit keys, 3 passes of 10 bits).
void radix_sort(Workspace& ws, size_t n) {
  ws.key_tmp.resize(n);
  ws.order_tmp.resize(n);
  for (int shift = 0; shift < 30; shift += 10) {
    std::array<uint32_t, 1025> count{};
    for (size_t i = 0; i < n; ++i) ++count[((ws.key[i] >> shift) & 0x3ff) + 1];
    if (count[((ws.key[0] >> shift) & 0x3ff) + 1] == n) continue;  // one bucket: nothing moves
    for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    for (size_t i = 0; i < n; ++i) {
      const uint32_t at = count[(ws.key[i] >> shift) & 0x3ff]++;
      ws.key_tmp[at] = ws.key[i];
      ws.order_tmp[at] = ws.order[i];
    }
    ws.key.swap(ws.key_tmp);
    ws.order.swap(ws.order_tmp);
  }
}

// Builds the subtree over sorted triangles [begin, end); returns its index.
int32_t build_node(Workspace& ws, int32_t begin, int32_t end) {
  const auto id = static_cast<int32_t>(ws.nodes.size());
  ws.nodes.push_back({});
  if (end - begin <= kLeaf) {
    Node& n = ws.nodes[id];
    n.begin = begin, n.end = end, n.right = -1;
    for (int k = 0; k < 3; ++k) n.lo[k] = kFloatMax, n.hi[k] = -kFloatMax;
    for (int32_t i = begin; i < end; ++i) {
      for (int k = 0; k < 3; ++k) n.lo[k] = std::min(n.lo[k], ws.lo[k][i]), n.hi[k] = std::max(n.hi[k], ws.hi[k][i]);
    }
    return id;
  }
  // Split at the highest Morton bit that differs in the range (a spatial
  // cell boundary), or in the middle when all keys are equal.
  int32_t mid = begin + (end - begin) / 2;
  const uint32_t first = ws.key[begin], last = ws.key[end - 1];
  if (first != last) {
    const uint32_t bit = uint32_t{1} << (31 - std::countl_zero(first ^ last));
    mid = static_cast<int32_t>(
        std::partition_point(ws.key.begin() + begin, ws.key.begin() + end, [&](uint32_t k) { return !(k & bit); }) -
        ws.key.begin());
  }
  build_node(ws, begin, mid);
  const int32_t right = build_node(ws, mid, end);
  Node& n = ws.nodes[id];
  const Node& l = ws.nodes[id + 1];
  const Node& r = ws.nodes[right];
  n.begin = begin, n.end = end, n.right = right;
  for (int k = 0; k < 3; ++k) n.lo[k] = std::min(l.lo[k], r.lo[k]), n.hi[k] = std::max(l.hi[k], r.hi[k]);
  return id;
}

// Sorted triangles, their boxes and the tree of one tow (>= 2 triangles).
void build_tree(const Tow& tow, Workspace& ws) {
  const size_t n = tow.triangles.size();
  ws.box.resize(6 * n);
  ws.key.resize(n);
  ws.order.resize(n);
  // Float boxes (outward) and the tow's box, then Morton keys of the box
  // centres.
  // Rounding is monotone, so it commutes with min and max: rounding each
  // vertex once gives the rounded double boxes, with half the roundings.
  // Vertices no triangle uses are rounded too: broad_phase's input checks
  // look only at used ones, so these are clamped (a NaN stays NaN, unused).
  ws.vertex.resize(6 * tow.vertices.size());
  for (size_t v = 0; v < tow.vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      const double x = std::clamp(tow.vertices[v][k], -double{kFloatMax}, double{kFloatMax});
      ws.vertex[6 * v + k] = round_down(x), ws.vertex[6 * v + 3 + k] = round_up(x);
    }
  }
  float lo[3] = {kFloatMax, kFloatMax, kFloatMax}, hi[3] = {-kFloatMax, -kFloatMax, -kFloatMax};
  for (size_t f = 0; f < n; ++f) {
    const Tri& t = tow.triangles[f];
    const float* p = &ws.vertex[6 * static_cast<size_t>(t[0])];
    const float* q = &ws.vertex[6 * static_cast<size_t>(t[1])];
    const float* r = &ws.vertex[6 * static_cast<size_t>(t[2])];
    float* o = &ws.box[6 * f];
    for (int k = 0; k < 3; ++k) {
      o[k] = std::min({p[k], q[k], r[k]}), o[3 + k] = std::max({p[3 + k], q[3 + k], r[3 + k]});
      lo[k] = std::min(lo[k], o[k]), hi[k] = std::max(hi[k], o[3 + k]);
    }
  }
  // One scale for all axes: cubic cells, so long tows are not cut into slivers.
  const double extent = std::max({double{hi[0]} - lo[0], double{hi[1]} - lo[1], double{hi[2]} - lo[2]});
  const double scale = extent > 0 ? 1023.0 / extent : 0.0;
  for (size_t f = 0; f < n; ++f) {
    const float* o = &ws.box[6 * f];
    uint32_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double c = (0.5 * (double{o[k]} + o[3 + k]) - lo[k]) * scale;
      const auto q = static_cast<uint32_t>(std::clamp(c, 0.0, 1023.0));
      code |= spread3(q) << (2 - k);
    }
    ws.key[f] = code;
    ws.order[f] = static_cast<int32_t>(f);
  }
  radix_sort(ws, n);
  ws.orig.resize(n);
  for (int k = 0; k < 3; ++k) {
    ws.lo[k].resize(n + kPad);
    ws.hi[k].resize(n + kPad);
    ws.vid[k].resize(n + kPad);
  }
  for (size_t i = 0; i < n; ++i) {
    const int32_t f = ws.order[i];
    const Tri& t = tow.triangles[f];
    ws.orig[i] = f;
    const float* o = &ws.box[6 * static_cast<size_t>(f)];
    for (int k = 0; k < 3; ++k) ws.lo[k][i] = o[k], ws.hi[k][i] = o[3 + k], ws.vid[k][i] = t[k];
  }
  for (size_t i = n; i < n + kPad; ++i) {
    for (int k = 0; k < 3; ++k) ws.lo[k][i] = kFloatMax, ws.hi[k][i] = -kFloatMax, ws.vid[k][i] = -1;
  }
  ws.nodes.clear();
  ws.nodes.reserve(2 * (n / kLeaf + 1));
  build_node(ws, 0, static_cast<int32_t>(n));
}

struct NodePair {
  int32_t a, b;
};

// Traverses one tow's tree from the given node pairs; appends the pairs that
// meet to `hits` (unsorted).
class Traversal {
 public:
  Traversal(const Tow& tow, const Workspace& ws, std::vector<PairHit>& hits, SelfCheckStats& stats)
      : tow_(tow), ws_(ws), hits_(hits), stats_(stats) {}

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
    const Node& a = ws_.nodes[p.a];
    if (p.a == p.b) {
      if (a.right < 0) {
        leaf_self(a);
        return;
      }
      out.push_back({p.a + 1, p.a + 1});
      out.push_back({a.right, a.right});
      out.push_back({p.a + 1, a.right});
      return;
    }
    const Node& b = ws_.nodes[p.b];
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
  void leaf_self(const Node& n) {
    for (int32_t i = n.begin; i + 1 < n.end; ++i) lanes(i, i + 1, n.end);
  }
  void leaf_pair(const Node& a, const Node& b) {
    // A triangle of a whose box misses b's box meets none of b's triangles.
    const auto& w = ws_;
    for (int32_t i = a.begin; i < a.end; ++i) {
      if (w.lo[0][i] <= b.hi[0] && b.lo[0] <= w.hi[0][i] && w.lo[1][i] <= b.hi[1] && b.lo[1] <= w.hi[1][i] &&
          w.lo[2][i] <= b.hi[2] && b.lo[2] <= w.hi[2][i]) {
        lanes(i, b.begin, b.end);
      }
    }
  }
  // Sorted triangle i against sorted triangles [begin, end) (at most 8), four
  // at a time: float boxes overlap and no shared vertex index.
  void lanes(int32_t i, int32_t begin, int32_t end) {
    const auto& w = ws_;
    const F4 ilo0 = F4{} + w.lo[0][i], ilo1 = F4{} + w.lo[1][i], ilo2 = F4{} + w.lo[2][i];
    const F4 ihi0 = F4{} + w.hi[0][i], ihi1 = F4{} + w.hi[1][i], ihi2 = F4{} + w.hi[2][i];
    const I4 v0 = I4{} + w.vid[0][i], v1 = I4{} + w.vid[1][i], v2 = I4{} + w.vid[2][i];
    for (int32_t j = begin; j < end; j += 4) {
      const I4 box = (load_f4(&w.lo[0][j]) <= ihi0) & (ilo0 <= load_f4(&w.hi[0][j])) &
                     (load_f4(&w.lo[1][j]) <= ihi1) & (ilo1 <= load_f4(&w.hi[1][j])) &
                     (load_f4(&w.lo[2][j]) <= ihi2) & (ilo2 <= load_f4(&w.hi[2][j]));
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
    const int32_t fa = std::min(ws_.orig[i], ws_.orig[j]);
    const int32_t fb = std::max(ws_.orig[i], ws_.orig[j]);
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
  std::vector<NodePair> stack_;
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
void check_tow(const Tow& tow, Workspace& ws, bool self, bool parallel, TowTree* tree, SelfHits& out,
               SelfCheckStats& stats) {
  if (tow.triangles.empty()) return;
  build_tree(tow, ws);
  if (tree) {
    tree->nodes = ws.nodes;
    const float* const lo[3] = {ws.lo[0].data(), ws.lo[1].data(), ws.lo[2].data()};
    const float* const hi[3] = {ws.hi[0].data(), ws.hi[1].data(), ws.hi[2].data()};
    tree->slots = triangle_tree_from_boxes(ws.orig, lo, hi);
  }
  if (!self || tow.triangles.size() < 2) return;
  if (!parallel) {
    Traversal(tow, ws, out.hits, stats).run({0, 0});
    sort_hits(out.hits);
    return;
  }
  // Breadth-first expansion until there are enough independent node pairs.
  std::vector<NodePair> items = {{0, 0}}, next;
  Traversal expand(tow, ws, out.hits, stats);
  while (!items.empty() && items.size() < kMinItems) {
    next.clear();
    for (const NodePair& p : items) expand.step(p, next);
    items.swap(next);
  }
  tbb::enumerable_thread_specific<Local> locals;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, items.size(), 1), [&](const auto& r) {
    Local& l = locals.local();
    Traversal t(tow, ws, l.hits, l.stats);
    for (size_t k = r.begin(); k != r.end(); ++k) t.run(items[k]);
  });
  for (const Local& l : locals) {
    out.hits.insert(out.hits.end(), l.hits.begin(), l.hits.end());
    stats.box_pairs += l.stats.box_pairs;
    stats.exact_pairs += l.stats.exact_pairs;
  }
  sort_hits(out.hits);
}

}  // namespace

std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 SelfCheckStats* stats) {
  std::vector<TowTree> none;
  return self_check(tows, ids, {}, none, stats);
}

std::vector<SelfHits> self_check(const std::vector<Tow>& tows, const std::vector<int32_t>& ids,
                                 const std::vector<char>& keep, std::vector<TowTree>& trees,
                                 SelfCheckStats* stats) {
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
            check_tow(tow, ws, slot[i] >= 0, few && tow.triangles.size() >= kParallelTriangles, tree, hits,
                      per[k]);
          });
        }
      },
      tbb::simple_partitioner());
  if (stats) {
    *stats = {};
    for (const SelfCheckStats& s : per) stats->box_pairs += s.box_pairs, stats->exact_pairs += s.exact_pairs;
  }
  return out;
}

}  // namespace rve::parallel::detail
