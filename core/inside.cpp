#include "core/inside.h"
#include "core/error.h"
#include "core/morton.h"

#include "core/predicates.h"

#include <algorithm>
#include <climits>
#include <array>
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

float round_down(double x) {
  if (x > kFloatMax) return kFloatMax;
  if (x < -kFloatMax) return -std::numeric_limits<float>::infinity();
  float f = static_cast<float>(x);
  if (static_cast<double>(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}
float round_up(double x) { return -round_down(-x); }

using FBox = TriangleTree::FBox;

bool box_overlaps(const FBox& b, const double lo[3], const double hi[3]) {
  for (int k = 0; k < 3; ++k) {
    if (b.lo[k] > hi[k] || lo[k] > b.hi[k]) return false;
  }
  return true;
}

double box_sq_dist(const FBox& b, const Vec3& p) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max({static_cast<double>(b.lo[k]) - p[k], 0.0, p[k] - b.hi[k]});
    s += d * d;
  }
  return s;
}

// Squared distance from p to the farthest point of the box: every point in
// the box is at most this far.
double box_far_sq_dist(const FBox& b, const Vec3& p) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max(std::abs(p[k] - b.lo[k]), std::abs(b.hi[k] - p[k]));
    s += d * d;
  }
  return s;
}

// Conservative: true whenever the segment p + t d, t in [0, 1], may meet the
// box (the box is padded against rounding in the slab arithmetic).
bool segment_meets_box(const FBox& b, const Vec3& p, const Vec3& d, double pad) {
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

// Node (level, index) packed for the traversal stacks.
struct Node {
  int32_t level, index;
};

int32_t level_size(const TriangleTree& t, int32_t l) { return t.level_begin[l + 1] - t.level_begin[l]; }
const FBox& box_of(const TriangleTree& t, Node n) { return t.boxes[t.level_begin[n.level] + n.index]; }

// Calls fn(leaf index) for every leaf whose box passes `keep`, depth first in
// index order (deterministic).
template <typename Keep, typename Fn>
void for_each_leaf(const TriangleTree& t, Keep&& keep, Fn&& fn) {
  if (t.empty()) return;
  std::array<Node, 64> stack;
  int top = 0;
  stack[top++] = {t.levels() - 1, 0};
  while (top > 0) {
    const Node n = stack[--top];
    if (!keep(box_of(t, n))) continue;
    if (n.level == 0) {
      fn(n.index);
      continue;
    }
    const int32_t c0 = n.index * TriangleTree::kFan;
    const int32_t c1 = std::min(c0 + TriangleTree::kFan, level_size(t, n.level - 1));
    for (int32_t c = c1 - 1; c >= c0; --c) stack[top++] = {n.level - 1, c};
  }
}

std::pair<int32_t, int32_t> leaf_range(const TriangleTree& t, int32_t leaf) {
  const int32_t f0 = leaf * TriangleTree::kLeaf;
  return {f0, std::min(f0 + TriangleTree::kLeaf, t.num_triangles)};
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
  std::array<Node, 64> stack;
  int top = 0;
  stack[top++] = {tree.levels() - 1, 0};
  while (top > 0 && result == RayResult::kCount) {
    const Node n = stack[--top];
    if (!segment_meets_box(box_of(tree, n), p, d, pad)) continue;
    if (n.level > 0) {
      const int32_t c0 = n.index * TriangleTree::kFan;
      const int32_t c1 = std::min(c0 + TriangleTree::kFan, level_size(tree, n.level - 1));
      for (int32_t c = c1 - 1; c >= c0; --c) stack[top++] = {n.level - 1, c};
      continue;
    }
    const auto [f0, f1] = leaf_range(tree, n.index);
    for (int32_t slot = f0; slot < f1; ++slot) {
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

// Triangle indices sorted by the Morton code of their centroids in the box of
// the tow's vertices; LSD radix sort (3 passes of 10 bits), stable, so equal
// codes keep index order: deterministic.
std::vector<int32_t> morton_order(const Tow& tow) {
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  for (const Tri& f : tow.triangles) {
    for (int32_t v : f) lo = lo.cwiseMin(tow.vertices[v]), hi = hi.cwiseMax(tow.vertices[v]);
  }
  Vec3 scale;
  for (int k = 0; k < 3; ++k) scale[k] = hi[k] > lo[k] ? 1023.0 / (3.0 * (hi[k] - lo[k])) : 0.0;
  std::vector<uint32_t> code(nf), code2(nf);
  std::vector<int32_t> idx(nf), idx2(nf);
  for (int32_t f = 0; f < nf; ++f) {
    const Tri& t = tow.triangles[f];
    const Vec3 c3 = tow.vertices[t[0]] + tow.vertices[t[1]] + tow.vertices[t[2]];  // 3 x centroid
    uint32_t m = 0;
    for (int k = 0; k < 3; ++k) {
      const double q = std::clamp((c3[k] - 3.0 * lo[k]) * scale[k], 0.0, 1023.0);
      m |= spread3(static_cast<uint32_t>(q)) << k;
    }
    code[f] = m;
    idx[f] = f;
  }
  for (int shift = 0; shift < 30; shift += 10) {
    std::array<int32_t, 1025> count{};
    for (int32_t i = 0; i < nf; ++i) ++count[((code[i] >> shift) & 1023) + 1];
    for (int b = 0; b < 1024; ++b) count[b + 1] += count[b];
    for (int32_t i = 0; i < nf; ++i) {
      const int32_t at = count[(code[i] >> shift) & 1023]++;
      code2[at] = code[i];
      idx2[at] = idx[i];
    }
    code.swap(code2);
    idx.swap(idx2);
  }
  return idx;
}

}  // namespace

namespace {

// The number of nodes of a tree over n leaves (every level, root included).
size_t node_count(int32_t n) {
  size_t total = 0;
  for (int32_t m = n;; m = (m + TriangleTree::kFan - 1) / TriangleTree::kFan) {
    total += m;
    if (m == 1) break;
  }
  return total;
}

// The levels above the leaves (t.boxes holds the n leaf boxes, level 0).
void add_upper_levels(TriangleTree& t, int32_t n) {
  while (n > 1) {
    const int32_t begin = t.level_begin.back();
    t.level_begin.push_back(static_cast<int32_t>(t.boxes.size()));
    const int32_t m = (n + TriangleTree::kFan - 1) / TriangleTree::kFan;
    for (int32_t j = 0; j < m; ++j) {
      FBox b = t.boxes[begin + j * TriangleTree::kFan];
      for (int32_t c = j * TriangleTree::kFan + 1; c < std::min(n, (j + 1) * TriangleTree::kFan); ++c) {
        const FBox& o = t.boxes[begin + c];
        for (int k = 0; k < 3; ++k) b.lo[k] = std::min(b.lo[k], o.lo[k]), b.hi[k] = std::max(b.hi[k], o.hi[k]);
      }
      t.boxes.push_back(b);
    }
    n = m;
  }
  t.level_begin.push_back(static_cast<int32_t>(t.boxes.size()));
}

}  // namespace

TriangleTree build_triangle_tree(const Tow& tow, std::vector<int32_t> order) {
  TriangleTree t;
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  t.num_triangles = nf;
  if (nf == 0) return t;
  const int32_t n = (nf + TriangleTree::kLeaf - 1) / TriangleTree::kLeaf;
  if (order.empty()) {
    t.order = morton_order(tow);
  } else {
    if (order.size() != static_cast<size_t>(nf)) throw Error("triangle tree: the given order is not a permutation");
    std::vector<char> seen(order.size(), 0);
    for (const int32_t f : order) {
      if (f < 0 || f >= nf || seen[f]) throw Error("triangle tree: the given order is not a permutation");
      seen[f] = 1;
    }
    t.order = std::move(order);
  }
  t.boxes.reserve(node_count(n));
  t.level_begin.push_back(0);
  for (int32_t i = 0; i < n; ++i) {
    double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
    const auto [f0, f1] = leaf_range(t, i);
    for (int32_t f = f0; f < f1; ++f) {
      for (int32_t v : tow.triangles[t.order[f]]) {
        const Vec3& p = tow.vertices[v];
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
      }
    }
    FBox b;
    for (int k = 0; k < 3; ++k) b.lo[k] = round_down(lo[k]), b.hi[k] = round_up(hi[k]);
    t.boxes.push_back(b);
  }
  add_upper_levels(t, n);
  return t;
}

TriangleTree triangle_tree_from_boxes(std::vector<int32_t> order, const float* const lo[3],
                                      const float* const hi[3]) {
  TriangleTree t;
  const auto nf = static_cast<int32_t>(order.size());
  t.num_triangles = nf;
  if (nf == 0) return t;
  t.order = std::move(order);
  const int32_t n = (nf + TriangleTree::kLeaf - 1) / TriangleTree::kLeaf;
  t.boxes.reserve(node_count(n));
  t.level_begin.push_back(0);
  // Rounding outward is monotone, so the rounded box of a leaf is the hull
  // of its triangles' rounded boxes.
  for (int32_t i = 0; i < n; ++i) {
    const auto [f0, f1] = leaf_range(t, i);
    FBox b;
    for (int k = 0; k < 3; ++k) {
      b.lo[k] = lo[k][f0], b.hi[k] = hi[k][f0];
      for (int32_t f = f0 + 1; f < f1; ++f) b.lo[k] = std::min(b.lo[k], lo[k][f]), b.hi[k] = std::max(b.hi[k], hi[k][f]);
    }
    t.boxes.push_back(b);
  }
  add_upper_levels(t, n);
  return t;
}

PointSide classify_point(const Tow& tow, const TriangleTree& tree, const Vec3& p) {
  if (tree.empty()) return PointSide::kOutside;
  const FBox& r = tree.root();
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
                    int32_t& slot, std::span<const Node> start = {}) {
  auto tri_d2 = [&](int32_t k) {
    const Tri& t = tow.triangles[k];
    return sq_dist_point_triangle(p, tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
  };
  // Best-first by depth-first descent into the nearer children first (ties,
  // frequent for a point inside a thin tow whose boxes all contain it, by the
  // distance to the box's farthest corner), pruned by the best squared
  // distance so far. With a stop distance, a node whose farthest corner is
  // nearer than it proves that some triangle is: the search ends there.
  struct Entry {
    Node node;
    double d2, far2;
  };
  auto first_slot = [&](Node n) {
    int64_t leaf = n.index;
    for (int32_t l = 0; l < n.level; ++l) leaf *= TriangleTree::kFan;
    return static_cast<int32_t>(leaf * TriangleTree::kLeaf);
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
    return x.node.index > y.node.index;
  };
  // Entries of the nodes in `nodes` nearer than best, pushed in that order.
  std::array<Entry, 64> stack;
  int top = 0;
  auto push_sorted = [&](std::span<const Node> nodes) {
    const int first = top;
    for (const Node& n : nodes) {
      const FBox& bx = box_of(tree, n);
      const double d2 = box_sq_dist(bx, p);
      if (d2 < best) stack[top++] = {n, d2, box_far_sq_dist(bx, p)};
    }
    for (int i = first + 1; i < top; ++i) {  // insertion sort of <= kFan entries
      for (int j = i; j > first && before(stack[j], stack[j - 1]); --j) std::swap(stack[j], stack[j - 1]);
    }
  };
  const Node root{tree.levels() - 1, 0};
  if (start.empty()) {
    stack[top++] = {root, box_sq_dist(tree.root(), p), box_far_sq_dist(tree.root(), p)};
  } else {
    push_sorted(start);
  }
  while (top > 0 && !(best < stop2)) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    if (e.far2 < stop2) {  // every triangle below is nearer than the stop distance
      best = e.far2, slot = first_slot(e.node);
      break;
    }
    if (e.node.level == 0) {
      const auto [f0, f1] = leaf_range(tree, e.node.index);
      for (int32_t at = f0; at < f1; ++at) {
        const int32_t k = tree.order[at];
        const Tri& t = tow.triangles[k];
        const Vec3& t0 = tow.vertices[t[0]];
        // The distance to the triangle's plane is a lower bound: a cheap
        // rejection before the closest-point regions.
        const Vec3 n = (tow.vertices[t[1]] - t0).cross(tow.vertices[t[2]] - t0);
        const double h = n.dot(p - t0), nn = n.squaredNorm();
        if (nn > 0 && h * h > best * nn * (1 + 1e-9)) continue;  // slack: rounding
        const double d2 = tri_d2(k);
        if (nearer(d2, at)) best = d2, slot = at;
      }
      continue;
    }
    const int32_t c0 = e.node.index * TriangleTree::kFan;
    const int32_t c1 = std::min(c0 + TriangleTree::kFan, level_size(tree, e.node.level - 1));
    std::array<Node, TriangleTree::kFan> kids;
    for (int32_t c = c0; c < c1; ++c) kids[static_cast<size_t>(c - c0)] = {e.node.level - 1, c};
    push_sorted(std::span<const Node>(kids.data(), static_cast<size_t>(c1 - c0)));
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
    const auto [f0, f1] = leaf_range(tree, slot / TriangleTree::kLeaf);
    for (int32_t at = f0; at < f1; ++at) {
      if (at == hint) continue;
      const Tri& t = tow.triangles[tree.order[at]];
      const double d2 = sq_dist_point_triangle(p, tow.vertices[t[0]], tow.vertices[t[1]], tow.vertices[t[2]]);
      if (d2 < best || (d2 == best && (slot < 0 || tree.order[at] < tree.order[slot]))) best = d2, slot = at;
    }
    // Then upwards from the hint's leaf: at each ancestor, its other
    // children's subtrees (a nearby point's near triangles are mostly the
    // hint's neighbours in the tree). Every triangle lies in the leaf or in
    // exactly one such subtree, so a search that runs to the root without
    // stopping has met, or pruned by a lower bound, every triangle, as one
    // from the root does: the same distance.
    Node at{0, hint / TriangleTree::kLeaf};
    while (!(best < stop2) && at.level + 1 < tree.levels()) {
      const Node up{at.level + 1, at.index / TriangleTree::kFan};
      const int32_t c0 = up.index * TriangleTree::kFan;
      const int32_t c1 = std::min(c0 + TriangleTree::kFan, level_size(tree, at.level));
      std::array<Node, TriangleTree::kFan> others;
      size_t k = 0;
      for (int32_t c = c0; c < c1; ++c) {
        if (c != at.index) others[k++] = {at.level, c};
      }
      nearest_search(tow, tree, p, stop2, best, slot, std::span<const Node>(others.data(), k));
      at = up;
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
  for_each_leaf(tree_a, [&](const FBox& bx) { return box_overlaps(bx, lo, hi); },
                [&](int32_t leaf) { s.leaves.push_back(leaf); });
  for (int32_t leaf : s.leaves) {
    const auto [f0, f1] = leaf_range(tree_a, leaf);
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
    const auto [f0, f1] = leaf_range(tree_a, leaf);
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
  // full search is the minimum over every triangle whatever its start, and
  // ties go to the smallest vertex index.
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
