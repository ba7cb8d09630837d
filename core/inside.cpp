#include "core/inside.h"
#include "core/error.h"
#include "core/morton.h"

#include "core/predicates.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <array>
#include <cfenv>
#include <cmath>
#include <limits>
#include <numeric>

// Why one test per region is enough (notation of inside.h). Take two
// candidates u, w of A joined by an edge e that does not meet B's surface: e
// is a connected set missing the surface, so u and w lie on the same side of
// B; by induction a whole region does. An edge that does meet the surface
// either crosses it (then a crossing segment of the pair ends on e, or on one
// of its endpoints, and the curve point names e or that vertex: it is cut or
// the vertex is left out) or only touches it (then both ends stay on one
// side, and joining them is right). A vertex w of A outside box(B) is outside
// B, so a region with an uncut edge to such a vertex is outside with no test.
// Every other region gets one exact ray-parity test. A vertex the test finds
// on B's surface is not counted and the region is retried from its next
// vertex. A vertex that touches B's surface without being on any curve (a
// contact inside an inside region) is not looked for: it counts as inside, at
// depth ~0, which does not change the maximum.

namespace rve {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kFloatMax = std::numeric_limits<float>::max();


using TNode = TriangleTree::Node;

template <class Box>
bool box_overlaps(const Box& b, const double lo[3], const double hi[3]) {
  for (int k = 0; k < 3; ++k) {
    if (b.lo[k] > hi[k] || lo[k] > b.hi[k]) return false;
  }
  return true;
}

template <class Box>
double box_sq_dist(const Box& b, const Vec3& p) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max({static_cast<double>(b.lo[k]) - p[k], 0.0, p[k] - b.hi[k]});
    s += d * d;
  }
  return s;
}

// Squared distance from p to the farthest point of the box: every point in
// the box is at most this far.
template <class Box>
double box_far_sq_dist(const Box& b, const Vec3& p) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max(std::abs(p[k] - b.lo[k]), std::abs(b.hi[k] - p[k]));
    s += d * d;
  }
  return s;
}

// Conservative: true whenever the segment p + t d, t in [0, 1], may meet the
// box (the box is padded against rounding in the slab arithmetic).
template <class Box>
bool segment_meets_box(const Box& b, const Vec3& p, const Vec3& d, double pad) {
  double t0 = 0, t1 = 1;
  for (int k = 0; k < 3; ++k) {
    const double lo = b.lo[k] - pad, hi = b.hi[k] + pad;
    if (d[k] == 0) {
      if (p[k] < lo || p[k] > hi) return false;
      continue;
    }
    double ta = (lo - p[k]) / d[k], tb = (hi - p[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

// Depth of the traversal stacks (TriangleTree::kStack): a path from the
// root has at most 30 Morton splits (each fixes one more bit of the codes)
// and, below them, at most 28 splits in the middle (all codes equal, ranges
// of up to 2^31 slots halved down to leaves of 8), so a depth-first stack
// (one node popped, at most two pushed) and a root-to-leaf path hold at most
// 60 entries.
constexpr size_t kStack = TriangleTree::kStack;

// Calls fn(node index) for every leaf whose box passes `keep`, depth first,
// left before right (deterministic).
template <typename Keep, typename Fn>
void for_each_leaf(const TriangleTree& t, Keep&& keep, Fn&& fn) {
  if (t.empty()) return;
  std::array<int32_t, kStack> stack;
  size_t top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const int32_t id = stack[--top];
    const TNode& n = t.nodes[static_cast<size_t>(id)];
    if (!keep(n)) continue;
    if (n.right < 0) {
      fn(id);
      continue;
    }
    stack[top++] = n.right;
    stack[top++] = id + 1;
  }
}

double sq_dist_point_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).squaredNorm();
}

// Squared distance from p to the closed triangle (a, b, c): Ericson's
// closest-point regions; a zero-area triangle is its three edges.
double sq_dist_point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a;
  if (ab.cross(ac).squaredNorm() == 0) {
    return std::min({sq_dist_point_segment(p, a, b), sq_dist_point_segment(p, b, c),
                     sq_dist_point_segment(p, c, a)});
  }
  const Vec3 ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).squaredNorm();
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).squaredNorm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (p - (b + w * (c - b))).squaredNorm();
  }
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).squaredNorm();
}

// Ray directions tried in turn: fixed, in no symmetry plane of a grid, so a
// structured mesh rarely meets one degenerately.
constexpr std::array<std::array<double, 3>, 8> kDirections = {{
    {1.0, 0.3141592653589793, 0.2718281828459045},
    {-0.2236067977499790, 1.0, 0.1414213562373095},
    {0.1732050807568877, -0.3316624790355400, 1.0},
    {-1.0, -0.2645751311064591, 0.4123105625617661},
    {0.3605551275463989, -1.0, -0.2449489742783178},
    {-0.3872983346207417, 0.1110720734539592, -1.0},
    {0.7071067811865476, 0.5772156649015329, -0.6180339887498949},
    {-0.5528, -0.8412, 0.3779},
}};

enum class RayResult { kCount, kOnSurface, kDegenerate };

// Parity of the crossings of segment (p, f) with the tow's triangles, f
// outside the tow's box.
RayResult cast(const Tow& tow, const TriangleTree& tree, const Vec3& p, const Vec3& f, double pad,
               int& crossings) {
  const Vec3 d = f - p;
  RayResult result = RayResult::kCount;
  crossings = 0;
  std::array<int32_t, kStack> stack;
  size_t top = 0;
  stack[top++] = 0;
  while (top > 0 && result == RayResult::kCount) {
    const TNode& n = tree.nodes[static_cast<size_t>(stack[--top])];
    if (!segment_meets_box(n, p, d, pad)) continue;
    if (n.right >= 0) {
      stack[top++] = n.right;
      stack[top++] = static_cast<int32_t>(&n - tree.nodes.data()) + 1;
      continue;
    }
    for (int32_t slot = n.begin; slot < n.end; ++slot) {
      const Tri& t = tow.triangles[tree.order[slot]];
      const Vec3& t0 = tow.vertices[t[0]];
      const Vec3& t1 = tow.vertices[t[1]];
      const Vec3& t2 = tow.vertices[t[2]];
      const int sp = orient3d(t0, t1, t2, p);
      const int sf = orient3d(t0, t1, t2, f);
      if (sp == sf && sp != 0) continue;  // the segment stays on one side of the plane
      if (sp == 0 && sf == 0) {
        if (collinear3d(t0, t1, t2)) continue;  // zero area: not part of the surface's area
        result = RayResult::kDegenerate;        // the segment lies in the triangle's plane
        break;
      }
      const int e0 = orient3d(p, f, t0, t1), e1 = orient3d(p, f, t1, t2), e2 = orient3d(p, f, t2, t0);
      const bool pos = e0 > 0 || e1 > 0 || e2 > 0, neg = e0 < 0 || e1 < 0 || e2 < 0;
      if (pos && neg) continue;  // the line misses the triangle
      if (sp == 0) {             // p in the plane, the line through the closed triangle: p is on it
        result = RayResult::kOnSurface;
        break;
      }
      const bool interior = (e0 != 0 && e1 != 0 && e2 != 0);
      if (!interior || sf == 0) {  // through an edge or vertex (or f on the plane)
        result = RayResult::kDegenerate;
        break;
      }
      ++crossings;
    }
  }
  return result;
}

}  // namespace

namespace detail {

namespace {

// Stable LSD radix sort of order[] by key[] (30-bit keys, 3 passes of 10
// bits; a pass whose digits are all equal moves nothing and is skipped).
void radix_sort(TreeBuild& b, std::vector<int32_t>& order, size_t n) {
  b.key_tmp.resize(n);
  b.order_tmp.resize(n);
  for (int shift = 0; shift < 30; shift += 10) {
    std::array<uint32_t, 1025> count{};
    for (size_t i = 0; i < n; ++i) ++count[((b.key[i] >> shift) & 0x3ff) + 1];
    if (count[((b.key[0] >> shift) & 0x3ff) + 1] == n) continue;
    for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    for (size_t i = 0; i < n; ++i) {
      const uint32_t at = count[(b.key[i] >> shift) & 0x3ff]++;
      b.key_tmp[at] = b.key[i];
      b.order_tmp[at] = order[i];
    }
    b.key.swap(b.key_tmp);
    order.swap(b.order_tmp);
  }
}

// The subtree over slots [begin, end) (boxes b.lo, b.hi in slot order);
// returns its index. key: the slots' Morton codes, sorted (split at the
// highest differing bit, in the middle where all are equal), or null (split
// in the middle).
int32_t build_node(const TreeBuild& b, std::vector<TNode>& nodes, const uint32_t* key, int32_t begin, int32_t end) {
  const auto id = static_cast<int32_t>(nodes.size());
  nodes.push_back({});
  if (end - begin <= TriangleTree::kLeaf) {
    TNode& n = nodes[static_cast<size_t>(id)];
    n.begin = begin, n.end = end, n.right = -1;
    for (int k = 0; k < 3; ++k) n.lo[k] = kFloatMax, n.hi[k] = -kFloatMax;
    for (int32_t i = begin; i < end; ++i) {
      for (int k = 0; k < 3; ++k) n.lo[k] = std::min(n.lo[k], b.lo[k][i]), n.hi[k] = std::max(n.hi[k], b.hi[k][i]);
    }
    return id;
  }
  int32_t mid = begin + (end - begin) / 2;
  if (key && key[begin] != key[end - 1]) {
    const uint32_t bit = uint32_t{1} << (31 - std::countl_zero(key[begin] ^ key[end - 1]));
    mid = static_cast<int32_t>(std::partition_point(key + begin, key + end, [&](uint32_t k) { return !(k & bit); }) -
                               key);
  }
  build_node(b, nodes, key, begin, mid);
  const int32_t right = build_node(b, nodes, key, mid, end);
  TNode& n = nodes[static_cast<size_t>(id)];
  const TNode& l = nodes[static_cast<size_t>(id) + 1];
  const TNode& r = nodes[static_cast<size_t>(right)];
  n.begin = begin, n.end = end, n.right = right;
  for (int k = 0; k < 3; ++k) n.lo[k] = std::min(l.lo[k], r.lo[k]), n.hi[k] = std::max(l.hi[k], r.hi[k]);
  return id;
}

// The rounding mode `mode` for a scope; the one before it restored after.
class RoundingScope {
 public:
  explicit RoundingScope(int mode) : saved_(std::fegetround()) { std::fesetround(mode); }
  ~RoundingScope() { std::fesetround(saved_); }
  RoundingScope(const RoundingScope&) = delete;
  RoundingScope& operator=(const RoundingScope&) = delete;

 private:
  int saved_;
};

// Per vertex its coordinates rounded down and up (b.vertex), per triangle
// its float box in input order (b.box); returns the tow's float box. Rounding
// is monotone, so it commutes with min and max: rounding each vertex once
// gives the rounded double boxes, with half the roundings. Vertices no
// triangle uses are rounded too: they are clamped to the float range (a NaN
// stays NaN, unused); used ones are within it (the precondition), where the
// clamp changes nothing.
TriangleTree::FBox triangle_boxes(const Tow& tow, TreeBuild& b) {
  const size_t n = tow.triangles.size();
  b.vertex.resize(6 * tow.vertices.size());
  // Each conversion in the rounding mode toward the side wanted (this file
  // is built with -frounding-math, as CGAL requires, so the conversions keep
  // to the mode; the mode is the thread's own): the largest float <= x, then
  // the smallest >= x, as round_down_to_float / round_up_to_float
  // (core/types.h) give, without their test and step per coordinate
  // (measured: 5 M RVE detection 0.59 -> 0.56 s at 2 threads).
  for (const int dir : {FE_DOWNWARD, FE_UPWARD}) {
    const RoundingScope scope(dir);
    const size_t off = dir == FE_DOWNWARD ? 0 : 3;
    for (size_t v = 0; v < tow.vertices.size(); ++v) {
      for (int k = 0; k < 3; ++k) {
        const double x = std::clamp(tow.vertices[v][k], -double{kFloatMax}, double{kFloatMax});
        b.vertex[6 * v + off + static_cast<size_t>(k)] = static_cast<float>(x);
      }
    }
  }
  b.box.resize(6 * n);
  TriangleTree::FBox all{{kFloatMax, kFloatMax, kFloatMax}, {-kFloatMax, -kFloatMax, -kFloatMax}};
  for (size_t f = 0; f < n; ++f) {
    const Tri& t = tow.triangles[f];
    const float* p = &b.vertex[6 * static_cast<size_t>(t[0])];
    const float* q = &b.vertex[6 * static_cast<size_t>(t[1])];
    const float* r = &b.vertex[6 * static_cast<size_t>(t[2])];
    float* o = &b.box[6 * f];
    for (int k = 0; k < 3; ++k) {
      o[k] = std::min({p[k], q[k], r[k]}), o[3 + k] = std::max({p[3 + k], q[3 + k], r[3 + k]});
      all.lo[k] = std::min(all.lo[k], o[k]), all.hi[k] = std::max(all.hi[k], o[3 + k]);
    }
  }
  return all;
}

// The slots' boxes (b.lo, b.hi) in the order of tree.order, padded.
void sorted_boxes(TreeBuild& b, const TriangleTree& tree, size_t pad) {
  const size_t n = tree.order.size();
  for (int k = 0; k < 3; ++k) b.lo[k].resize(n + pad), b.hi[k].resize(n + pad);
  for (size_t i = 0; i < n; ++i) {
    const float* o = &b.box[6 * static_cast<size_t>(tree.order[i])];
    for (int k = 0; k < 3; ++k) b.lo[k][i] = o[k], b.hi[k][i] = o[3 + k];
  }
  for (size_t i = n; i < n + pad; ++i) {
    for (int k = 0; k < 3; ++k) b.lo[k][i] = kFloatMax, b.hi[k][i] = -kFloatMax;
  }
}

}  // namespace

void build_morton_tree(const Tow& tow, TreeBuild& b, TriangleTree& tree, size_t pad) {
  // The keys' arithmetic rounds to nearest whatever the caller's mode, so
  // the tree does not depend on it; the caller's mode comes back on return.
  const RoundingScope nearest(FE_TONEAREST);
  const size_t n = tow.triangles.size();
  const TriangleTree::FBox all = triangle_boxes(tow, b);
  // Morton keys of the box centres; one scale for all axes: cubic cells, so
  // long tows are not cut into slivers.
  const double extent =
      std::max({double{all.hi[0]} - all.lo[0], double{all.hi[1]} - all.lo[1], double{all.hi[2]} - all.lo[2]});
  const double scale = extent > 0 ? 1023.0 / extent : 0.0;
  b.key.resize(n);
  tree.order.resize(n);
  for (size_t f = 0; f < n; ++f) {
    const float* o = &b.box[6 * f];
    uint32_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double c = (0.5 * (double{o[k]} + o[3 + k]) - all.lo[k]) * scale;
      const auto q = static_cast<uint32_t>(std::clamp(c, 0.0, 1023.0));
      code |= spread3(q) << (2 - k);
    }
    b.key[f] = code;
    tree.order[f] = static_cast<int32_t>(f);
  }
  radix_sort(b, tree.order, n);
  sorted_boxes(b, tree, pad);
  tree.num_triangles = static_cast<int32_t>(n);
  tree.nodes.clear();
  tree.nodes.reserve(2 * (n / TriangleTree::kLeaf + 1));
  build_node(b, tree.nodes, b.key.data(), 0, static_cast<int32_t>(n));
}

}  // namespace detail

TriangleTree build_triangle_tree(const Tow& tow, std::vector<int32_t> order) {
  TriangleTree t;
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  if (nf == 0) return t;
  detail::TreeBuild b;
  if (order.empty()) {
    detail::build_morton_tree(tow, b, t);
    return t;
  }
  if (order.size() != static_cast<size_t>(nf)) throw Error("triangle tree: the given order is not a permutation");
  std::vector<char> seen(order.size(), 0);
  for (const int32_t f : order) {
    if (f < 0 || f >= nf || seen[f]) throw Error("triangle tree: the given order is not a permutation");
    seen[f] = 1;
  }
  t.order = std::move(order);
  t.num_triangles = nf;
  detail::triangle_boxes(tow, b);
  detail::sorted_boxes(b, t, 0);
  t.nodes.reserve(2 * (static_cast<size_t>(nf) / TriangleTree::kLeaf + 1));
  detail::build_node(b, t.nodes, nullptr, 0, nf);
  return t;
}

PointSide classify_point(const Tow& tow, const TriangleTree& tree, const Vec3& p) {
  if (tree.empty()) return PointSide::kOutside;
  const TNode& r = tree.root();
  Vec3 lo(r.lo[0], r.lo[1], r.lo[2]), hi(r.hi[0], r.hi[1], r.hi[2]);
  for (int k = 0; k < 3; ++k) {
    if (p[k] < lo[k] || p[k] > hi[k]) return PointSide::kOutside;
  }
  // f = p + s u with s larger than p's distance to any point of the box, so f
  // is outside the box and the segment (p, f) is as good as the ray.
  const double s = 2.0 * ((p - 0.5 * (lo + hi)).norm() + 0.5 * (hi - lo).norm()) + 1.0;
  const double pad = 1e-9 * (1.0 + lo.cwiseAbs().maxCoeff() + hi.cwiseAbs().maxCoeff() + s);
  for (const auto& dir : kDirections) {
    const Vec3 u = Vec3(dir[0], dir[1], dir[2]).normalized();
    const Vec3 f = p + s * u;
    int crossings = 0;
    switch (cast(tow, tree, p, f, pad, crossings)) {
      case RayResult::kOnSurface: return PointSide::kOnSurface;
      case RayResult::kCount: return crossings % 2 == 1 ? PointSide::kInside : PointSide::kOutside;
      case RayResult::kDegenerate: break;
    }
  }
  return PointSide::kUndecided;
}

namespace {

// The search of distance_to_surface below: `best` and `slot` (of
// tree.order, -1: none) are the nearest triangle found so far and its
// squared distance, updated in place; stop2 as there. The search covers the
// subtrees of `start` (the root by default; several disjoint subtrees when
// a search goes up from a leaf already scanned, distance_from_slot).
void nearest_search(const Tow& tow, const TriangleTree& tree, const Vec3& p, double stop2, double& best,
                    int32_t& slot, std::span<const int32_t> start = {}) {
  auto tri_d2 = [&](int32_t k) {
    const Tri& t = tow.triangles[k];
    return sq_dist_point_triangle(p, tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
  };
  // Best-first by depth-first descent into the nearer child first (ties,
  // frequent for a point inside a thin tow whose boxes all contain it, by the
  // distance to the box's farthest corner), pruned by the best squared
  // distance so far. With a stop distance, a node whose farthest corner is
  // nearer than it proves that some triangle is: the search ends there.
  struct Entry {
    int32_t id;
    double d2, far2;
  };
  // Ties between triangles at one distance go to the smallest triangle index.
  auto nearer = [&](double d2, int32_t at) {
    return d2 < best || (d2 == best && (slot < 0 || tree.order[at] < tree.order[slot]));
  };
  // Farthest pushed first so the nearest is taken next; ties by the far
  // corner, then by index.
  auto before = [](const Entry& x, const Entry& y) {
    if (x.d2 != y.d2) return x.d2 > y.d2;
    if (x.far2 != y.far2) return x.far2 > y.far2;
    return x.id > y.id;
  };
  std::array<Entry, kStack> stack;
  size_t top = 0;
  // Entries of the nodes in `ids` nearer than best, pushed in that order.
  auto push_sorted = [&](std::span<const int32_t> ids) {
    const size_t first = top;
    for (const int32_t id : ids) {
      const TNode& n = tree.nodes[static_cast<size_t>(id)];
      const double d2 = box_sq_dist(n, p);
      if (d2 < best) stack[top++] = {id, d2, box_far_sq_dist(n, p)};
    }
    for (size_t i = first + 1; i < top; ++i) {  // insertion sort of a few entries
      for (size_t j = i; j > first && before(stack[j], stack[j - 1]); --j) std::swap(stack[j], stack[j - 1]);
    }
  };
  const int32_t root = 0;
  push_sorted(start.empty() ? std::span<const int32_t>(&root, 1) : start);
  while (top > 0 && !(best < stop2)) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    const TNode& n = tree.nodes[static_cast<size_t>(e.id)];
    if (e.far2 < stop2) {  // every triangle below is nearer than the stop distance
      best = e.far2, slot = n.begin;
      break;
    }
    if (n.right < 0) {
      for (int32_t at = n.begin; at < n.end; ++at) {
        const int32_t k = tree.order[at];
        const Tri& t = tow.triangles[k];
        const Vec3& t0 = tow.vertices[t[0]];
        // The distance to the triangle's plane is a lower bound: a cheap
        // rejection before the closest-point regions. Its slack is relative,
        // while h's rounding error is absolute (~eps |nv| |p - t0|): on tight
        // clusters of nearly coplanar triangles (a review measured 27 of
        // 180k searches) a triangle within ~1e-9 relative of the nearest can
        // be rejected, so the distance found is that much above the minimum
        // and may depend on where the search started (deterministically).
        const Vec3 nv = (tow.vertices[t[1]] - t0).cross(tow.vertices[t[2]] - t0);
        const double h = nv.dot(p - t0), nn = nv.squaredNorm();
        if (nn > 0 && h * h > best * nn * (1 + 1e-9)) continue;  // slack: rounding
        const double d2 = tri_d2(k);
        if (nearer(d2, at)) best = d2, slot = at;
      }
      continue;
    }
    const std::array<int32_t, 2> kids = {e.id + 1, n.right};
    push_sorted(kids);
  }
}

// Squared distances below the returned bound have square roots below
// stop_below (the square of the double before stop_below: sqrt(s^2) of a
// square s^2 rounded to nearest rounds to s or below, never up to
// stop_below); 0 without a stop distance.
double stop_square(double stop_below) {
  const double stop_prev = stop_below > 0 ? std::nextafter(stop_below, 0.0) : 0.0;
  return stop_prev * stop_prev;
}

}  // namespace

namespace detail {

// The hint's own triangle is tried first and, when it is nearer than the
// stop distance, its distance is returned at once (`slot` unchanged); then
// the other triangles of the hint's leaf (the triangles of one leaf are
// neighbours, so a nearby point's nearest triangle is often among them and a
// search with a stop distance ends there), then the tree upwards from that
// leaf (measured on the 5 M-triangle RVE's depth pass: 1 thread 0.39 ->
// 0.36 s against a search from the root; of its 268k searches that stop
// early, half end at the hint's triangle or leaf, a fifth at the leaf's
// parent or grandparent). On
// return `slot` holds the slot of the triangle the search ended on (the
// nearest found) and the result is the computed distance to it, or, when the
// search stopped at a node wholly nearer than the stop distance, the
// distance to the node's far corner (`slot` is then the node's first
// triangle): up to rounding, an upper bound of the distance to that
// triangle either way.
double distance_from_slot(const Tow& tow, const TriangleTree& tree, const Vec3& p, int32_t& slot,
                          double stop_below) {
  if (tree.empty()) return kInf;
  const double stop2 = stop_square(stop_below);
  double best = kInf;
  if (slot >= 0 && slot < tree.num_triangles) {
    // The hint's own triangle first: below the stop distance it settles the
    // search alone (a third of the searches on the generated RVEs); else it
    // is the leaf's first candidate.
    const Tri& h = tow.triangles[tree.order[slot]];
    best = sq_dist_point_triangle(p, tow.vertices[h[0]], tow.vertices[h[1]], tow.vertices[h[2]]);
    if (best < stop2) return std::sqrt(best);
    const int32_t hint = slot;
    // The path from the root to the hint's leaf (node ranges nest).
    std::array<int32_t, kStack> path;
    size_t depth = 0;
    int32_t id = 0;
    for (;;) {
      path[depth++] = id;
      const TNode& n = tree.nodes[static_cast<size_t>(id)];
      if (n.right < 0) break;
      id = hint < tree.nodes[static_cast<size_t>(n.right)].begin ? id + 1 : n.right;
    }
    const TNode& leaf = tree.nodes[static_cast<size_t>(id)];
    for (int32_t at = leaf.begin; at < leaf.end; ++at) {
      if (at == hint) continue;
      const Tri& t = tow.triangles[tree.order[at]];
      const double d2 = sq_dist_point_triangle(p, tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
      if (d2 < best || (d2 == best && (slot < 0 || tree.order[at] < tree.order[slot]))) best = d2, slot = at;
    }
    // Then upwards from the hint's leaf: at each ancestor, the subtree of its
    // other child (a nearby point's near triangles are mostly the hint's
    // neighbours in the tree). Every triangle lies in the leaf or in exactly
    // one such subtree, so a search that runs to the root without stopping
    // has met, or pruned by a lower bound, every triangle, as one from the
    // root does: the same distance (but for the plane test's slack, in
    // nearest_search).
    for (size_t up = depth - 1; up-- > 0 && !(best < stop2);) {
      const int32_t parent = path[up], child = path[up + 1];
      const int32_t other = child == parent + 1 ? tree.nodes[static_cast<size_t>(parent)].right : parent + 1;
      nearest_search(tow, tree, p, stop2, best, slot, std::span<const int32_t>(&other, 1));
    }
    return std::sqrt(best);
  }
  slot = -1;
  nearest_search(tow, tree, p, stop2, best, slot);
  return std::sqrt(best);
}

}  // namespace detail

double distance_to_surface(const Tow& tow, const TriangleTree& tree, const Vec3& p, int32_t* hint,
                           double stop_below) {
  if (tree.empty()) return kInf;
  const double stop2 = stop_square(stop_below);
  double best = kInf;
  int32_t slot = -1;
  if (hint && *hint >= 0 && *hint < tree.num_triangles) {
    const Tri& t = tow.triangles[*hint];
    best = sq_dist_point_triangle(p, tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
    // The hint's slot is not known (no inverse of tree.order is kept): a
    // triangle at the same distance found below replaces it only when its
    // index is smaller, as before.
  }
  int32_t nearest = hint && *hint >= 0 && *hint < tree.num_triangles ? *hint : -1;
  const double before = best;
  nearest_search(tow, tree, p, stop2, best, slot);
  if (slot >= 0 && (best < before || nearest < 0 || tree.order[slot] < nearest)) nearest = tree.order[slot];
  if (hint) *hint = nearest;
  return std::sqrt(best);
}

InsideResult vertices_inside(const Tow& a, const TriangleTree& tree_a, const Tow& b,
                             const TriangleTree& tree_b,
                             std::span<const std::pair<int32_t, int32_t>> cut_edges,
                             std::span<const int32_t> surface_vertices, InsideScratch& s,
                             bool per_vertex) {
  InsideResult r;
  if (tree_a.empty() || tree_b.empty()) return r;
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::max(tree_a.root().lo[k], tree_b.root().lo[k]);
    hi[k] = std::min(tree_a.root().hi[k], tree_b.root().hi[k]);
    if (lo[k] > hi[k]) return r;
  }
  auto in_box = [&](const Vec3& p) {
    return p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1] && p[2] >= lo[2] &&
           p[2] <= hi[2];
  };
  constexpr int32_t kFree = -1, kOnB = -2;
  if (s.local.size() < a.vertices.size()) s.local.resize(a.vertices.size(), kFree);
  s.touched.clear(), s.vertex.clear(), s.leaves.clear();
  for (int32_t v : surface_vertices) s.local[v] = kOnB, s.touched.push_back(v);
  // Endpoints of cut edges, so most edges skip the binary search below.
  if (s.cut_end.size() < a.vertices.size()) s.cut_end.resize(a.vertices.size(), 0);
  for (const auto& [u, w] : cut_edges) s.cut_end[u] = s.cut_end[w] = 1;

  // Candidates, numbered in order of first appearance in A's leaves met.
  for_each_leaf(tree_a, [&](const TNode& bx) { return box_overlaps(bx, lo, hi); },
                [&](int32_t leaf) { s.leaves.push_back(leaf); });
  for (int32_t leaf : s.leaves) {
    const TNode& nl = tree_a.nodes[static_cast<size_t>(leaf)];
    const int32_t f0 = nl.begin, f1 = nl.end;
    for (int32_t f = f0; f < f1; ++f) {
      for (int32_t v : a.triangles[tree_a.order[f]]) {
        if (s.local[v] == kFree && in_box(a.vertices[v])) {
          s.local[v] = static_cast<int32_t>(s.vertex.size());
          s.vertex.push_back(v);
          s.touched.push_back(v);
        }
      }
    }
  }
  const auto n = static_cast<int32_t>(s.vertex.size());
  r.candidates = n;
  // The triangles met, once more, as their corners' local codes (candidate
  // index, kOnB or kFree) and which of their edges (k, k + 1) are cut (bit
  // k; only the regions read them, which per_vertex skips): the passes below
  // read these in a row instead of A's triangles and the vertex-indexed
  // marks in tree order (same triangles, same order).
  s.corners.clear();
  s.cut_bits.clear();
  for (int32_t leaf : s.leaves) {
    const TNode& nl = tree_a.nodes[static_cast<size_t>(leaf)];
    const int32_t f0 = nl.begin, f1 = nl.end;
    for (int32_t f = f0; f < f1; ++f) {
      const Tri& t = a.triangles[tree_a.order[f]];
      uint8_t bits = 0;
      for (int e = 0; e < 3; ++e) {
        const int32_t u = t[e], w = t[(e + 1) % 3];
        s.corners.push_back(s.local[u]);
        if (!per_vertex && s.cut_end[u] && s.cut_end[w] &&
            std::binary_search(cut_edges.begin(), cut_edges.end(),
                               std::pair<int32_t, int32_t>(std::min(u, w), std::max(u, w)))) {
          bits |= uint8_t(1u << e);
        }
      }
      s.cut_bits.push_back(bits);
    }
  }
  const size_t nt_met = s.cut_bits.size();
  s.parent.resize(n);
  std::iota(s.parent.begin(), s.parent.end(), 0);
  constexpr uint8_t kOut = 1, kIn = 2, kTested = 4, kOnSurface = 8;
  s.flags.assign(n, 0);
  auto find = [&](int32_t x) {
    while (s.parent[x] != x) x = s.parent[x] = s.parent[s.parent[x]];
    return x;
  };

  // Regions: join candidates by uncut edges; an uncut edge to a vertex
  // outside the box (left kFree: every vertex of a triangle met was looked at)
  // marks its region outside.
  for (size_t g = 0; g < (per_vertex ? size_t{0} : nt_met); ++g) {
    const int32_t* lc = &s.corners[3 * g];
    for (int e = 0; e < 3; ++e) {
      const int32_t lu = lc[e], lw = lc[(e + 1) % 3];
      if (lu < 0 && lw < 0) continue;
      if (lu == kOnB || lw == kOnB) continue;
      if (s.cut_bits[g] >> e & 1) continue;
      if (lu >= 0 && lw >= 0) {
        const int32_t ru = find(lu), rw = find(lw);
        if (ru != rw) s.parent[std::max(ru, rw)] = std::min(ru, rw);
      } else {
        s.flags[lu >= 0 ? lu : lw] |= kOut;
      }
    }
  }
  for (int32_t i = 0; i < n; ++i) {
    const int32_t root = find(i);
    if (root == i) ++r.regions;
    s.flags[root] |= (s.flags[i] & kOut);
  }

  // One inside test per region (retried on vertices found on B's surface).
  for (int32_t i = 0; i < n; ++i) {
    const int32_t root = find(i);
    if (s.flags[root] & (kOut | kTested)) continue;
    ++r.ray_tests;
    switch (classify_point(b, tree_b, a.vertices[s.vertex[i]])) {
      case PointSide::kInside: s.flags[root] |= kIn | kTested; break;
      case PointSide::kOutside: s.flags[root] |= kTested; break;
      case PointSide::kOnSurface: s.flags[i] |= kOnSurface; break;
      case PointSide::kUndecided: s.flags[root] |= kTested, ++r.undecided; break;
    }
  }

  // Depth: the distance of every inside vertex to B's surface. Only the
  // maximum is wanted and a search stops at the first triangle nearer than
  // the running maximum, so the likely deepest vertices go first: by
  // decreasing number of edges from the nearest vertex that is not inside
  // (breadth-first layers from the region borders, over the edges of the
  // triangles met). A vertex visited later mostly has an already visited
  // neighbour (its layer or a deeper one) whose nearest triangle is within an
  // edge length of its own: the search starts there and, below the maximum,
  // ends at once. The order only changes how soon searches stop, never the
  // result: a search stops early only strictly below the running maximum, a
  // full search is the minimum over every triangle whatever its start (up to
  // the plane test's slack on near-coplanar clusters, see nearest_search),
  // and ties go to the smallest vertex index.
  constexpr int32_t kNotInside = -1, kUnreached = INT32_MAX;
  auto inside = [&](int32_t i) { return (s.flags[find(i)] & kIn) && !(s.flags[i] & kOnSurface); };
  s.level.assign(n, kNotInside);
  for (int32_t i = 0; i < n; ++i) {
    if (inside(i)) s.level[i] = kUnreached;
  }
  // Edges among inside candidates (both ways, compressed rows); a vertex with
  // an edge to anything else borders its region (layer 0).
  s.adj_begin.assign(n + 1, 0);
  // f(local code of u, local code of w) for every edge (u, w) of the
  // triangles met.
  auto each_edge = [&](auto&& f) {
    for (size_t g = 0; g < nt_met; ++g) {
      const int32_t* lc = &s.corners[3 * g];
      f(lc[0], lc[1]), f(lc[1], lc[2]), f(lc[2], lc[0]);
    }
  };
  s.queue.clear();
  each_edge([&](int32_t lu, int32_t lw) {
    const bool iu = lu >= 0 && s.level[lu] != kNotInside, iw = lw >= 0 && s.level[lw] != kNotInside;
    if (iu && iw) {
      ++s.adj_begin[lu + 1], ++s.adj_begin[lw + 1];
    } else if (iu || iw) {
      const int32_t x = iu ? lu : lw;
      if (s.level[x] == kUnreached) s.level[x] = 0, s.queue.push_back(x);
    }
  });
  for (int32_t i = 0; i < n; ++i) s.adj_begin[i + 1] += s.adj_begin[i];
  s.adj.resize(static_cast<size_t>(s.adj_begin[n]));
  s.adj_fill.assign(s.adj_begin.begin(), s.adj_begin.end() - 1);
  each_edge([&](int32_t lu, int32_t lw) {
    if (lu >= 0 && lw >= 0 && s.level[lu] != kNotInside && s.level[lw] != kNotInside) {
      s.adj[s.adj_fill[lu]++] = lw, s.adj[s.adj_fill[lw]++] = lu;
    }
  });
  // Breadth-first layers; a component with no border vertex (a whole shell
  // inside) starts from its first vertex.
  auto spread = [&](size_t head) {
    for (; head < s.queue.size(); ++head) {
      const int32_t x = s.queue[head];
      for (int32_t k = s.adj_begin[x]; k < s.adj_begin[x + 1]; ++k) {
        const int32_t y = s.adj[k];
        if (s.level[y] == kUnreached) s.level[y] = s.level[x] + 1, s.queue.push_back(y);
      }
    }
  };
  spread(0);
  for (int32_t i = 0; i < n; ++i) {
    if (s.level[i] == kUnreached) s.level[i] = 0, s.queue.push_back(i), spread(s.queue.size() - 1);
  }
  // The queue reversed: components with no border vertex (whole shells
  // inside, appended last) first, then the bordered ones deepest layer first.
  //
  // Bounds: a visited vertex keeps the slot of the triangle its search ended
  // on and an upper bound of its distance to it (its reach). A neighbour at
  // distance l is within reach + l of that triangle (triangle inequality).
  // When that bound, plus a margin far above the rounding of any distance
  // computed here, is below the running maximum, the neighbour's computed
  // distance is too, so it cannot raise the maximum and needs no search; it
  // keeps the slot and the bound for its own neighbours. The hint is the
  // slot of the visited neighbour with the smallest bound. The maximum and
  // its vertex are those of the full scan wherever the computed distance to
  // a triangle exceeds the true one by less than the margin: everywhere but
  // near-degenerate slivers (relative height ~1e-13 or less), where the
  // closest-point formula can overshoot by up to the sliver's length; a
  // vertex whose full scan that overshoot would have made the deepest may
  // then be skipped, and the reported maximum is the truer one.
  constexpr int32_t kNotDone = -2;
  s.nearest.assign(n, kNotDone);  // per candidate: slot of B's tree of the nearest triangle found, once visited
  s.reach.assign(n, kInf);
  double scale = 1;
  for (int k = 0; k < 3; ++k) {
    scale = std::max({scale, std::abs(double{tree_a.root().lo[k]}), std::abs(double{tree_a.root().hi[k]}),
                      std::abs(double{tree_b.root().lo[k]}), std::abs(double{tree_b.root().hi[k]})});
  }
  const double margin = 1e-10 * scale;
  int32_t hint = -1;
  for (auto it = s.queue.rbegin(); it != s.queue.rend(); ++it) {
    const int32_t i = *it;
    const int32_t v = s.vertex[i];
    const Vec3& x = a.vertices[v];
    double bound = kInf;
    for (int32_t k = s.adj_begin[i]; k < s.adj_begin[i + 1]; ++k) {
      const int32_t j = s.adj[k];
      if (s.nearest[j] < 0) continue;  // not visited yet
      const double ub = s.reach[j] + (x - a.vertices[s.vertex[j]]).norm() + margin;
      if (ub < bound) bound = ub, hint = s.nearest[j];
    }
    ++r.inside;
    if (bound < r.max_depth) {
      s.nearest[i] = hint, s.reach[i] = bound;
      ++r.bounded;
      if (s.bounded_log) s.bounded_log->push_back({v, bound});
      continue;
    }
    const double d = detail::distance_from_slot(b, tree_b, x, hint, r.max_depth);
    s.nearest[i] = hint, s.reach[i] = d + margin;
    if (d < r.max_depth) continue;  // stopped early: cannot raise the maximum
    ++r.searches;
    if (d > r.max_depth || (d == r.max_depth && v < r.deepest)) r.max_depth = d, r.deepest = v;
  }

  for (int32_t v : s.touched) s.local[v] = kFree;
  for (const auto& [u, w] : cut_edges) s.cut_end[u] = s.cut_end[w] = 0;
  return r;
}

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double sum = va + vb + vc;
  if (!(sum > 0)) return a;  // zero area: fall back to a corner
  return a + ab * (vb / sum) + ac * (vc / sum);
}

}  // namespace rve
