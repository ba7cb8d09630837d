// find_triple_points (see core/triple_points.h).
//
// Notation: an Entry files one pair's segment under the triangle of one of
// its two tows (side 0: the pair's tow_a, 1: tow_b); entries are sorted by
// (tow, triangle, pair, segment), so each triangle's segments are contiguous.
// X the candidate point; in a triangle's 2D frame, (a, b) and (c, d) the two
// segments that cross at X.
#include "core/triple_points.h"

#include "core/predicates.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

namespace rve {
namespace {

constexpr long double kMinDet = 1e-6L;  // |det| of the three unit normals below which X is ill-conditioned
constexpr double kMargin = 1e-9;        // relative distances X keeps (to edges, ends, other segments)
constexpr double kMinSine = 1e-7;       // |sine| of the angles between the four pieces at X
constexpr double kMaxSpread = 1e-4;     // of a cluster's triples from their mean, relative to its segments (float32
                                        // input off its axes: 4.5e-6 measured on a rotated TexGen plain weave)
// Where every corner of the junction's triangles is a float (float input:
// binary STL), the spread may also reach this many float steps at the
// point's largest coordinate: the input's own rounding (a float32 plain
// weave moved by 1e3: triple points 6e-4 apart, 0.1 of the segments).
constexpr double kMaxFloatSteps = 8;

struct Entry {
  int32_t tow, tri, pair, seg;
  int8_t side;
};

using L3 = std::array<long double, 3>;

L3 to_l3(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
L3 sub(const L3& a, const L3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
L3 cross(const L3& a, const L3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
long double dot(const L3& a, const L3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
long double norm(const L3& a) { return std::sqrt(dot(a, a)); }

// The point on the planes of the three triangles, or false when the planes
// are close to sharing a line. Computed relative to the first corner of the
// first triangle, in long double, in this one order.
bool plane_intersection(const std::array<const Tow*, 3>& tow, const std::array<int32_t, 3>& tri, Vec3& x) {
  const L3 o = to_l3(tow[0]->vertices[tow[0]->triangles[tri[0]][0]]);
  std::array<L3, 3> n;
  std::array<long double, 3> r;
  long double scale = 1;
  for (int i = 0; i < 3; ++i) {
    const Tri& t = tow[i]->triangles[tri[i]];
    const L3 v0 = sub(to_l3(tow[i]->vertices[t[0]]), o);
    const L3 v1 = sub(to_l3(tow[i]->vertices[t[1]]), o);
    const L3 v2 = sub(to_l3(tow[i]->vertices[t[2]]), o);
    n[i] = cross(sub(v1, v0), sub(v2, v0));
    r[i] = dot(n[i], v0);
    scale *= norm(n[i]);
  }
  const L3 c12 = cross(n[1], n[2]), c20 = cross(n[2], n[0]), c01 = cross(n[0], n[1]);
  const long double det = dot(n[0], c12);
  if (!(scale > 0) || !(std::abs(det) > kMinDet * scale)) return false;
  for (int k = 0; k < 3; ++k) {
    x[k] = static_cast<double>(o[k] + (r[0] * c12[k] + r[1] * c20[k] + r[2] * c01[k]) / det);
  }
  return x.allFinite();
}

struct Frame {
  int ix = 0, iy = 1;
  double sign = 1;  // orientation of the corners in (ix, iy)
};

double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

// The 2D distance from p to segment (e, f).
double distance_2d(const Frame& fr, const Vec3& p, const Vec3& e, const Vec3& f) {
  const double ux = f[fr.ix] - e[fr.ix], uy = f[fr.iy] - e[fr.iy];
  const double wx = p[fr.ix] - e[fr.ix], wy = p[fr.iy] - e[fr.iy];
  const double l2 = ux * ux + uy * uy;
  const double t = l2 > 0 ? std::clamp((wx * ux + wy * uy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(wx - t * ux, wy - t * uy);
}

// A triple found from tow A's side, before clustering.
struct Candidate {
  std::array<int32_t, 3> tow, tri;
  std::array<std::array<int32_t, 2>, 3> seg;  // (pair, segment) of (A,B), (A,C), (B,C)
  Vec3 position;
};

int32_t find_root(std::vector<int32_t>& up, int32_t i) {
  while (up[i] != i) i = up[i] = up[up[i]];
  return i;
}

class Finder {
 public:
  Finder(const std::vector<Tow>& tows, const std::vector<PairCurves>& pairs, const std::vector<int32_t>& usable)
      : tows_(tows), pairs_(pairs), usable_(usable) {}

  TriplePointSet run() {
    index();
    for (size_t i = 0; i < entries_.size();) {
      size_t j = i;
      while (j < entries_.size() && entries_[j].tow == entries_[i].tow && entries_[j].tri == entries_[i].tri) ++j;
      scan_group(i, j);
      i = j;
    }
    cluster();
    return std::move(out_);
  }

 private:
  void index() {
    seg_index_.resize(pairs_.size());
    for (int32_t k : usable_) {
      const PairCurves& pc = pairs_[k];
      pair_index_.push_back({pc.tow_a, pc.tow_b, k});
      auto& si = seg_index_[k];
      for (int32_t s = 0; s < static_cast<int32_t>(pc.segments.size()); ++s) {
        const CurveSegment& cs = pc.segments[s];
        entries_.push_back({pc.tow_a, cs.tri_a, k, s, 0});
        entries_.push_back({pc.tow_b, cs.tri_b, k, s, 1});
        si.push_back({cs.tri_a, cs.tri_b, s});
      }
      std::sort(si.begin(), si.end());
    }
    std::sort(pair_index_.begin(), pair_index_.end());
    // Sorted so each triangle's segments are contiguous, in a fixed order.
    std::sort(entries_.begin(), entries_.end(), [](const Entry& x, const Entry& y) {
      return std::tie(x.tow, x.tri, x.pair, x.seg, x.side) < std::tie(y.tow, y.tri, y.pair, y.seg, y.side);
    });
  }

  int32_t find_pair(int32_t a, int32_t b) const {
    auto it = std::lower_bound(pair_index_.begin(), pair_index_.end(), std::array<int32_t, 3>{a, b, -1});
    return it != pair_index_.end() && (*it)[0] == a && (*it)[1] == b ? (*it)[2] : -1;
  }

  int32_t find_segment(int32_t k, int32_t ta, int32_t tb) const {
    const auto& si = seg_index_[k];
    auto it = std::lower_bound(si.begin(), si.end(), std::array<int32_t, 3>{ta, tb, -1});
    return it != si.end() && (*it)[0] == ta && (*it)[1] == tb ? (*it)[2] : -1;
  }

  // Candidates among the side-0 segments of triangle group [i, j): the
  // group's tow is then the smallest of the three.
  void scan_group(size_t i, size_t j) {
    for (size_t u = i; u < j; ++u) {
      if (entries_[u].side != 0) continue;
      for (size_t w = u + 1; w < j; ++w) {
        if (entries_[w].side != 0 || entries_[w].pair == entries_[u].pair) continue;
        const Entry* e1 = &entries_[u];
        const Entry* e2 = &entries_[w];
        if (pairs_[e1->pair].tow_b > pairs_[e2->pair].tow_b) std::swap(e1, e2);
        const PairCurves& p1 = pairs_[e1->pair];
        const PairCurves& p2 = pairs_[e2->pair];
        if (!segments_cross(e1->tow, e1->tri, p1, p1.segments[e1->seg], p2, p2.segments[e2->seg])) continue;
        ++out_.candidates;
        const int32_t k3 = find_pair(p1.tow_b, p2.tow_b);
        const int32_t tb = p1.segments[e1->seg].tri_b, tc = p2.segments[e2->seg].tri_b;
        const int32_t s3 = k3 < 0 ? -1 : find_segment(k3, tb, tc);
        Candidate c;
        c.tow = {e1->tow, p1.tow_b, p2.tow_b};
        c.tri = {e1->tri, tb, tc};
        c.seg = {{{e1->pair, e1->seg}, {e2->pair, e2->seg}, {k3, s3}}};
        const std::array<const Tow*, 3> tw = {&tows_[c.tow[0]], &tows_[c.tow[1]], &tows_[c.tow[2]]};
        if (s3 < 0 || !plane_intersection(tw, c.tri, c.position)) {
          ++out_.rejected;
          continue;
        }
        cand_.push_back(c);
      }
    }
  }

  // Do the two segments cross properly on triangle `tri` of `tow` (exact
  // signs on their projections dropping the dominant axis of its normal)?
  bool segments_cross(int32_t tow, int32_t tri, const PairCurves& p1, const CurveSegment& s1,
                      const PairCurves& p2, const CurveSegment& s2) const {
    const Vec3 &a = p1.positions[s1.p], &b = p1.positions[s1.q];
    const Vec3 &c = p2.positions[s2.p], &d = p2.positions[s2.q];
    for (int k = 0; k < 3; ++k) {
      if (std::max(a[k], b[k]) < std::min(c[k], d[k]) || std::max(c[k], d[k]) < std::min(a[k], b[k])) {
        return false;
      }
    }
    const Tow& tw = tows_[tow];
    const Tri& t = tw.triangles[tri];
    const Vec3 n = (tw.vertices[t[1]] - tw.vertices[t[0]]).cross(tw.vertices[t[2]] - tw.vertices[t[0]]);
    int axis = 0;
    n.cwiseAbs().maxCoeff(&axis);
    const int o1 = orient2d_drop(a, b, c, axis), o2 = orient2d_drop(a, b, d, axis);
    if (o1 == 0 || o2 == 0 || o1 == o2) return false;
    const int o3 = orient2d_drop(c, d, a, axis), o4 = orient2d_drop(c, d, b, axis);
    return o3 != 0 && o4 != 0 && o3 != o4;
  }

  // Candidates that share a segment are one junction (four or more tows
  // meeting at one place give a triple for each three of them); each
  // cluster becomes one point or is rejected whole.
  void cluster() {
    const int32_t n = static_cast<int32_t>(cand_.size());
    std::vector<std::array<int32_t, 3>> keys;  // (pair, segment, candidate)
    for (int32_t i = 0; i < n; ++i) {
      for (const auto& ps : cand_[i].seg) keys.push_back({ps[0], ps[1], i});
    }
    std::sort(keys.begin(), keys.end());
    std::vector<int32_t> up(n);
    for (int32_t i = 0; i < n; ++i) up[i] = i;
    for (size_t k = 1; k < keys.size(); ++k) {
      if (keys[k][0] != keys[k - 1][0] || keys[k][1] != keys[k - 1][1]) continue;
      const int32_t x = find_root(up, keys[k][2]), y = find_root(up, keys[k - 1][2]);
      if (x != y) up[std::max(x, y)] = std::min(x, y);  // the root is the smallest member
    }
    std::vector<std::vector<int32_t>> members(n);
    for (int32_t i = 0; i < n; ++i) members[find_root(up, i)].push_back(i);
    for (int32_t r = 0; r < n; ++r) {
      if (members[r].empty()) continue;
      TriplePoint tp;
      if (make_point(members[r], tp)) {
        out_.points.push_back(std::move(tp));
      } else {
        out_.rejected += static_cast<int64_t>(members[r].size());
      }
    }
  }

  // One point for the cluster `ids` (ascending; the point of its first
  // candidate), or false when it does not fit every tow.
  bool make_point(const std::vector<int32_t>& ids, TriplePoint& tp) const {
    std::vector<std::array<int32_t, 2>> tow_tri;
    for (int32_t i : ids) {
      for (int j = 0; j < 3; ++j) tow_tri.push_back({cand_[i].tow[j], cand_[i].tri[j]});
      for (const auto& ps : cand_[i].seg) tp.seg.push_back(ps);
    }
    std::sort(tow_tri.begin(), tow_tri.end());
    tow_tri.erase(std::unique(tow_tri.begin(), tow_tri.end()), tow_tri.end());
    std::sort(tp.seg.begin(), tp.seg.end());
    tp.seg.erase(std::unique(tp.seg.begin(), tp.seg.end()), tp.seg.end());
    for (size_t k = 1; k < tow_tri.size(); ++k) {
      if (tow_tri[k][0] == tow_tri[k - 1][0]) return false;  // two triangles of one tow
    }
    // Every two of its tows meet in one segment of their pair there.
    const size_t nt = tow_tri.size();
    if (tp.seg.size() != nt * (nt - 1) / 2) return false;
    for (size_t k = 1; k < tp.seg.size(); ++k) {
      if (tp.seg[k][0] == tp.seg[k - 1][0]) return false;
    }
    for (const auto& [t, f] : tow_tri) tp.tow.push_back(t), tp.tri.push_back(f);
    // The mean of the triples' points (in candidate order): they coincide
    // for three tows, and for more tows they differ by the rounding of the
    // input (TexGen's float coordinates: four planes are not quite
    // concurrent), which moves the curves by at most the spread.
    Vec3 sum = Vec3::Zero();
    for (int32_t i : ids) sum += cand_[i].position;
    tp.position = sum / static_cast<double>(ids.size());
    double spread = 0;
    for (int32_t i : ids) spread = std::max(spread, (cand_[i].position - tp.position).norm());
    for (size_t j = 0; j < nt; ++j) {
      if (!fits(tp, j, spread)) return false;
    }
    return true;
  }

  // The largest spread a cluster at tp may have (kMaxSpread, kMaxFloatSteps).
  double max_spread(const TriplePoint& tp, double len) const {
    bool floats = true;
    for (size_t j = 0; j < tp.tow.size() && floats; ++j) {
      const Tow& tow = tows_[tp.tow[j]];
      for (int32_t v : tow.triangles[tp.tri[j]]) {
        const Vec3& p = tow.vertices[v];
        for (int k = 0; k < 3; ++k) floats = floats && static_cast<double>(static_cast<float>(p[k])) == p[k];
      }
    }
    const double by_length = kMaxSpread * len;
    if (!floats) return by_length;
    const double step = std::numeric_limits<float>::epsilon() * tp.position.cwiseAbs().maxCoeff();
    return std::max(by_length, kMaxFloatSteps * step);
  }

  // X against tow j's triangle and the point's segments on it; `spread` is
  // how far the cluster's triples lie from X.
  bool fits(const TriplePoint& tp, size_t j, double spread) const {
    const int32_t tow_id = tp.tow[j];
    const Tow& tow = tows_[tow_id];
    const Tri& tri = tow.triangles[tp.tri[j]];
    const Vec3& x = tp.position;
    const std::array<Vec3, 3> c = {tow.vertices[tri[0]], tow.vertices[tri[1]], tow.vertices[tri[2]]};
    const Vec3 n = (c[1] - c[0]).cross(c[2] - c[0]);
    int axis = 0;
    n.cwiseAbs().maxCoeff(&axis);
    Frame fr;
    fr.ix = (axis + 1) % 3;
    fr.iy = (axis + 2) % 3;
    auto orient = [&](const Vec3& p, const Vec3& q, const Vec3& r) {
      return cross2(q[fr.ix] - p[fr.ix], q[fr.iy] - p[fr.iy], r[fr.ix] - p[fr.ix], r[fr.iy] - p[fr.iy]);
    };
    const double area = orient(c[0], c[1], c[2]);
    if (!(area != 0)) return false;
    fr.sign = area > 0 ? 1 : -1;
    double h = 0, largest = max_abs_coordinate(x);
    for (int k = 0; k < 3; ++k) {
      h = std::max(h, (c[(k + 1) % 3] - c[k]).norm());
      largest = std::max(largest, max_abs_coordinate(c[k]));
    }
    // The distances X keeps also allow the coordinates' rounding there (no
    // junction of the TexGen plain weave moved by (1e6, -2e6, 3e5) was found).
    const double rounding = coordinate_rounding(largest);
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = c[(k + 1) % 3] - c[k];
      const double le = std::hypot(e[fr.ix], e[fr.iy]);
      if (!(fr.sign * orient(c[k], c[(k + 1) % 3], x) > (kMargin * h + rounding) * le)) return false;
    }
    // The segments on this tow: those of the pairs that contain it.
    std::vector<std::array<const Vec3*, 2>> segs;
    double len = 0;
    for (const auto& [k, s] : tp.seg) {
      const PairCurves& pc = pairs_[k];
      if (pc.tow_a != tow_id && pc.tow_b != tow_id) continue;
      const CurveSegment& cs = pc.segments[s];
      segs.push_back({&pc.positions[cs.p], &pc.positions[cs.q]});
      len = std::max(len, (pc.positions[cs.q] - pc.positions[cs.p]).norm());
    }
    if (segs.size() != tp.tow.size() - 1 || !(len > 0) || !(spread <= max_spread(tp, len))) return false;
    // In 3D, X lies on every segment's line (it is on all their planes, up
    // to the spread).
    const double near = kMargin * len + 2 * spread + rounding;
    for (const auto& [a, b] : segs) {
      if (!((x - *a).cross(*b - *a).norm() <= near * (*b - *a).norm())) return false;
    }
    // The pieces at X: each long enough; every two segments cross at X (their
    // four pieces turn one way around it, in the order a, c, b, d), so no two
    // pieces share a direction.
    auto ray_len = [&](const Vec3& p) { return std::hypot(p[fr.ix] - x[fr.ix], p[fr.iy] - x[fr.iy]); };
    for (const auto& [a, b] : segs) {
      if (!(ray_len(*a) > 2 * near) || !(ray_len(*b) > 2 * near)) return false;
    }
    for (size_t u = 0; u < segs.size(); ++u) {
      for (size_t w = u + 1; w < segs.size(); ++w) {
        const std::array<const Vec3*, 4> ends = {segs[u][0], segs[w][0], segs[u][1], segs[w][1]};
        double turn = 0;
        for (int k = 0; k < 4; ++k) {
          const Vec3& p = *ends[k];
          const Vec3& q = *ends[(k + 1) % 4];
          const double s = orient(x, p, q) / (ray_len(p) * ray_len(q));
          if (!(std::abs(s) > kMinSine)) return false;
          if (k == 0) turn = s;
          if ((s > 0) != (turn > 0)) return false;
        }
      }
    }
    // Apart from every other segment on this triangle.
    auto group = std::equal_range(entries_.begin(), entries_.end(), Entry{tow_id, tp.tri[j], 0, 0, 0},
                                  [](const Entry& e, const Entry& f) {
                                    return std::tie(e.tow, e.tri) < std::tie(f.tow, f.tri);
                                  });
    for (auto it = group.first; it != group.second; ++it) {
      if (std::binary_search(tp.seg.begin(), tp.seg.end(), std::array<int32_t, 2>{it->pair, it->seg})) continue;
      const PairCurves& po = pairs_[it->pair];
      const CurveSegment& so = po.segments[it->seg];
      if (!(distance_2d(fr, x, po.positions[so.p], po.positions[so.q]) > 2 * near)) return false;
    }
    return true;
  }

  const std::vector<Tow>& tows_;
  const std::vector<PairCurves>& pairs_;
  const std::vector<int32_t>& usable_;
  std::vector<Entry> entries_;
  std::vector<std::array<int32_t, 3>> pair_index_;             // (tow_a, tow_b, pair)
  std::vector<std::vector<std::array<int32_t, 3>>> seg_index_;  // per pair: (tri_a, tri_b, segment)
  std::vector<Candidate> cand_;
  TriplePointSet out_;
};

}  // namespace

TriplePointSet find_triple_points(const std::vector<Tow>& tows, const std::vector<PairCurves>& pairs,
                                  const std::vector<int32_t>& usable) {
  return Finder(tows, pairs, usable).run();
}

}  // namespace rve
