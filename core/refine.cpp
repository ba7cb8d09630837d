// MeshImprover::Work::refine_pass: Steiner points where a triangle is under
// refine_angle_deg after snapping, before flips and moves (the regions of
// the input triangles are still flat then; see core/improve.h, "refine").
//
// Notation: a "plane" is that of the seed triangle's input (parent)
// triangle, with its outward unit normal n and an orthonormal basis (e1, e2),
// e1 x e2 = n, for 2D coordinates. A triangle is "in the plane" when it is
// alive, all three corners are complete, not kFrozen, within `tol` of the
// plane (kPlaneTol of the parent's longest edge: the input triangle's own
// pieces, and those of neighbours meeting it at a small dihedral angle), and
// it is positively oriented in 2D. Only triangles in the plane change, and
// every new vertex is a convex combination of the corners of a triangle in
// the plane, so it lies on the current surface. A Delaunay flip among
// corners on the plane to rounding (kFlatTol) keeps the surface and costs
// nothing; one among corners only within `tol` moves it by at most 2 tol
// (old and new triangles both lie within tol of the plane): its volume
// change is charged to the flips' budget (max_flip_volume_change), its new
// triangles' normals stay within max_normal_turn_deg of the plane's, and the
// stage's exact crossing check sees every new triangle. Curves never change.
//
// For a bad triangle whose smallest angle lies at an end of a chain edge e
// with the third corner nearer to e than the apex of the isosceles triangle
// on e with base angles kApexAngle (a long curve edge next to a corner close
// to one of its ends: where two curves leave a junction, the triangle between
// them), that apex s is inserted, on the triangle's side of e, into the
// triangle in the plane that holds it (a neighbour across one of the bad
// triangle's two other edges, never the bad one, which lies below the apex;
// not within kApexMargin, in barycentric terms, of that triangle's edges): no
// point inside the bad triangle could do (any has an angle at e's end
// smaller than the triangle's own). Measured (new triangles under 5
// degrees, --resolve none / split): TexGen plain weave
// 12 -> 0 / 12 -> 0 (with kPlaneTol 1e-4; 6 with 1e-9), default RVE
// 31 -> 29 / 4 -> 2, the default RVE at 100 k triangles 85 -> 27 / 57 -> 0,
// clipped TexGen plain weave 918 -> 894 / 918 -> 894, clipped twill 364 ->
// 345 / 374 -> 354; the others the same (5 M RVE 4 / 4, TexGen twill 0 / 0,
// generated plain, twill, satin, orthogonal 0, interlock 181 / 202).
// Otherwise, for a bad triangle (p, q, r), pq its shortest edge (the
// smallest angle is at r): s = m + a (r - m), m the midpoint of pq, at
// distance d = |pq| / (2 tan(kOffCentreAngle / 2)) from pq (Ungor's
// off-centre, taken along the median so s is always inside), a at most 1/2.
// The triangle holding s is split in three at s and Lawson flips restore the
// Delaunay property in the plane around s (2D in-circle), never across a
// chain edge or out of the plane. The triangles at s still under the angle
// are refined in turn (not below kMinEdge of the seed's shortest edge, at
// most kMaxPerSeed points).
// Not refined: a triangle whose small angle lies between two chain edges (no
// Steiner point opens an angle of the curve), one whose long edges both
// cannot flip (a point would only split it into two thinner ones).
// Each seed's refinement is tentative: it is undone (flips' budget included)
// unless fewer of the triangles it changed are under the angle and their
// smallest angle does not drop (or as many, and it rises). Seeds and queues
// are in index order, new vertices and triangles are appended: deterministic.
#include "core/improve.h"
#include "core/improve_work.h"
#include "core/quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace rve {

using namespace improve_detail;  // this file's helpers (core/improve_work.h)


using namespace improve_detail;

namespace {

constexpr double kOffCentreAngle = 30 * kPi / 180;  // the angle at s of the new triangle (p, q, s)
constexpr double kApexAngle = 30 * kPi / 180;       // base angles of the apex point's triangle on a chain edge
constexpr double kApexMargin = 0.05;                // the apex's barycentric coordinates in its triangle: above this
// Measured on the default RVE (new triangles under 5 degrees, refine CPU
// time at 1 thread): 24 points per seed and 2 passes 2480 in 0.15 s; 64
// points 2480 at twice the time; 12 points 2512; kMinEdge 0.25 or 0.9 did
// not do better.
constexpr int kMaxPerSeed = 24;     // Steiner points per seed triangle at most
constexpr double kMinEdge = 0.5;    // no point in a triangle whose shortest edge is under this * the seed's
constexpr int kPasses = 2;          // refinement passes (the second over new poor triangles)
// On the plane: distance <= this * the parent's longest edge. Not rounding
// only: the corners of a fan across two input triangles that meet at a
// small dihedral angle count too, and a Delaunay flip among them changes the
// surface by at most that (charged to the flips' volume budget). Measured
// (new triangles under 5 degrees, --resolve none, with the apex points):
// 1e-9 -> 1e-4 took the TexGen plain weave 6 -> 0 (its junctions).
constexpr double kPlaneTol = 1e-4;
// The final pass (ImproveOptions::final_refine), after the flips and moves:
// a smoothed free vertex lies on the surface but may sit on a neighbouring
// input triangle, off its old parent's plane by more than kPlaneTol (the
// default RVE's last sliver under the default --resolve split: 9.6e-6
// off, with 7.2e-6 allowed). 3e-4 and 1e-3 measured the same (README).
constexpr double kFinalPlaneTol = 3e-4;
constexpr double kFlatTol = 1e-9;  // on the plane to rounding (the tolerance until 0.4.8): a flip there is free

struct P2 {
  double x, y;
};
double orient2(const P2& a, const P2& b, const P2& c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }
// > 0 when d lies inside the circle through a, b, c (counter-clockwise).
double in_circle(const P2& a, const P2& b, const P2& c, const P2& d) {
  const double adx = a.x - d.x, ady = a.y - d.y, bdx = b.x - d.x, bdy = b.y - d.y, cdx = c.x - d.x, cdy = c.y - d.y;
  const double al = adx * adx + ady * ady, bl = bdx * bdx + bdy * bdy, cl = cdx * cdx + cdy * cdy;
  return adx * (bdy * cl - bl * cdy) - ady * (bdx * cl - bl * cdx) + al * (bdx * cdy - bdy * cdx);
}

// The shortest edge of (x, y, z) runs corner k -> k + 1 (the first of
// equals); its squared length.
std::pair<int, double> shortest_edge(const Vec3& x, const Vec3& y, const Vec3& z) {
  const double l[3] = {(y - x).squaredNorm(), (z - y).squaredNorm(), (x - z).squaredNorm()};
  const int k = l[1] < l[0] ? (l[2] < l[1] ? 2 : 1) : (l[2] < l[0] ? 2 : 0);
  return {k, l[k]};
}

}  // namespace

struct MeshImprover::Work::Plane {
  Vec3 o, n, e1, e2;
  double tol = 0;   // "in the plane": within this of it
  double flat = 0;  // on it, to rounding
  P2 uv(const Vec3& p) const {
    const Vec3 d = p - o;
    return {d.dot(e1), d.dot(e2)};
  }
};

int32_t MeshImprover::Work::add_vertex(const Vec3& p) {
  const auto v = static_cast<int32_t>(v_.size());
  v_.push_back(p);
  locked_.push_back(0);
  frozen_.push_back(0);
  v1_.push_back(0);  // a Steiner point is never moved or snapped
  moved_.push_back(0);
  no_outward_.push_back(1);
  shifted_out_.push_back(0);
  merged_into_.push_back(-1);
  slot_.push_back(inc_.add_list());
  return v;
}

int32_t MeshImprover::Work::add_triangle(const Tri& t, int32_t parent) {
  const auto f = static_cast<int32_t>(f_.size());
  f_.push_back(t);
  parent_.push_back(parent);
  alive_.push_back(1);
  changed_.push_back(1);
  for (int32_t k : t) push_inc(k, f);
  return f;
}

bool MeshImprover::Work::in_plane(int32_t t, const Plane& pl) const {
  if (!alive_[t]) return false;
  const Tri& tri = f_[t];
  for (int32_t k : tri) {
    if (!complete(k) || frozen_[k] == kFrozen || merged_into_[k] >= 0) return false;
    if (!(std::abs(pl.n.dot(v_[k] - pl.o)) <= pl.tol)) return false;
  }
  return orient2(pl.uv(v_[tri[0]]), pl.uv(v_[tri[1]]), pl.uv(v_[tri[2]])) > 0;
}

void MeshImprover::Work::touch(int32_t t) {
  if (static_cast<size_t>(t) >= seed_nf_ || is_touched_[t]) return;  // new ones are dropped on undo
  is_touched_[t] = 1;
  touched_.push_back({t, f_[t], changed_[t]});
}

// Back to the mesh before the seed: the triangles from nf on and the
// vertices from nv on go, the touched ones get their corners back.
void MeshImprover::Work::undo_refinement(size_t nf, size_t nv, int64_t flips, double flip_used) {
  flip_used_ = flip_used;
  while (f_.size() > nf) {
    const auto f = static_cast<int32_t>(f_.size()) - 1;
    for (int32_t k : f_[f]) remove_inc(k, f);
    f_.pop_back();
    parent_.pop_back();
    alive_.pop_back();
    changed_.pop_back();
  }
  for (auto it = touched_.rbegin(); it != touched_.rend(); ++it) {
    for (int32_t k : f_[it->t]) remove_inc(k, it->t);
    f_[it->t] = it->old;
    for (int32_t k : it->old) push_inc(k, it->t);
    changed_[it->t] = it->changed;
  }
  v_.resize(nv);
  locked_.resize(nv);
  frozen_.resize(nv);
  v1_.resize(nv);
  moved_.resize(nv);
  no_outward_.resize(nv);
  shifted_out_.resize(nv);
  merged_into_.resize(nv);
  slot_.resize(nv);  // their (empty) lists stay in the arena, unused
  stats_.flips = flips;
}

void MeshImprover::Work::split_triangle(int32_t t, int32_t s) {
  touch(t);
  const Tri tri = f_[t];
  remove_inc(tri[2], t);
  f_[t] = {tri[0], tri[1], s};
  push_inc(s, t);
  changed_[t] = 1;
  add_triangle({tri[1], tri[2], s}, parent_[t]);
  add_triangle({tri[2], tri[0], s}, parent_[t]);
}

// Lawson flips around s: `stack` holds the edges opposite s still to test.
void MeshImprover::Work::delaunay_flips(int32_t s, const Plane& pl, std::vector<uint64_t>& stack) {
  int guard = 0;
  while (!stack.empty() && ++guard < 4096) {
    const uint64_t e = stack.back();
    stack.pop_back();
    auto u = static_cast<int32_t>(e >> 32), w = static_cast<int32_t>(e & 0xffffffffu);
    if (is_locked_edge(u, w)) continue;
    int32_t et[3];
    if (tris_of_edge(u, w, et) != 2) continue;
    int32_t t1 = corner_of(f_[et[0]], s) >= 0 ? et[0] : et[1];
    int32_t t2 = t1 == et[0] ? et[1] : et[0];
    if (corner_of(f_[t1], s) < 0 || corner_of(f_[t2], s) >= 0) continue;
    // t1 runs u -> w -> s.
    if (f_[t1][(corner_of(f_[t1], u) + 1) % 3] != w) std::swap(u, w);
    const int32_t y = f_[t2][(corner_of(f_[t2], u) + 1) % 3];
    if (!in_plane(t2, pl) || !in_plane(t1, pl)) continue;
    bool exists = false;
    for (int32_t f : inc(s)) exists = exists || (alive_[f] && corner_of(f_[f], y) >= 0);
    if (exists) continue;
    const P2 pu = pl.uv(v_[u]), pw = pl.uv(v_[w]), ps = pl.uv(v_[s]), py = pl.uv(v_[y]);
    if (!(orient2(pu, py, ps) > 0 && orient2(py, pw, ps) > 0)) continue;  // convex quad only
    const double scale = std::max({std::abs(pu.x - ps.x), std::abs(pu.y - ps.y), std::abs(pw.x - ps.x),
                                   std::abs(pw.y - ps.y), std::abs(py.x - ps.x), std::abs(py.y - ps.y)});
    if (!(in_circle(pu, pw, ps, py) > 1e-12 * scale * scale * scale * scale)) continue;
    // Corners on the plane to rounding: the flip keeps the surface and costs
    // nothing (its computed volume change is noise, which an empty budget
    // would refuse). Corners only within the plane's tolerance: the volume
    // change goes to the flips' budget (undone with the seed), and the new
    // triangles' normals stay within max_normal_turn_deg of the plane's.
    const Vec3 &qu = v_[u], &qw = v_[w], &qs = v_[s], &qy = v_[y];
    auto off = [&](const Vec3& x) { return std::abs(pl.n.dot(x - pl.o)); };
    if (!(off(qu) <= pl.flat && off(qw) <= pl.flat && off(qs) <= pl.flat && off(qy) <= pl.flat)) {
      // (u, y, s) + (y, w, s) - (u, w, s) - (w, u, y), each a cone from u:
      // the terms with a corner at u vanish, the tetrahedron (u, y, w, s) is left.
      const double dv = vol6(qu, qy, qw, qs) / 6.0;
      if (!(flip_used_ + std::abs(dv) <= flip_budget_)) continue;
      if (!within_turn(pl.n, normal(qu, qy, qs), cos_turn_) || !within_turn(pl.n, normal(qy, qw, qs), cos_turn_)) {
        continue;
      }
      flip_used_ += std::abs(dv);
    }
    // (u, w, s), (w, u, y) -> (u, y, s), (y, w, s).
    touch(t1);
    touch(t2);
    apply_flip(t1, t2, u, w, s, y);
    stack.push_back(edge_key(u, y));
    stack.push_back(edge_key(y, w));
  }
}

// Inserts the off-centre of t (see the top) unless neither long edge of t
// can flip (a chain edge, or out of the plane): the point would only split
// t into two thinner triangles. New triangles under the angle go to `bad`.
bool MeshImprover::Work::insert_in(int32_t t, const Plane& pl, double min_edge, std::vector<int32_t>& bad) {
  const Tri tri = f_[t];
  const auto [k, best] = shortest_edge(v_[tri[0]], v_[tri[1]], v_[tri[2]]);
  if (best < min_edge * min_edge) return false;  // no cascade to ever smaller triangles
  const int32_t p = tri[k], q = tri[(k + 1) % 3], r = tri[(k + 2) % 3];
  auto can_flip = [&](int32_t u, int32_t w) {
    if (is_locked_edge(u, w)) return false;
    int32_t et[3];
    if (tris_of_edge(u, w, et) != 2) return false;
    return in_plane(et[0] == t ? et[1] : et[0], pl);
  };
  if (!can_flip(q, r) && !can_flip(r, p)) return false;
  const Vec3 m = 0.5 * (v_[p] + v_[q]);
  const double base = std::sqrt(best);
  const double height = (v_[q] - v_[p]).cross(v_[r] - v_[p]).norm() / base;
  if (!(height > 0)) return false;
  const double d = 0.5 * base / std::tan(0.5 * kOffCentreAngle);
  const double a = std::min(d / height, 0.5);
  place((1 - a) * m + a * v_[r], t, k, pl, bad);
  return true;
}

// A new vertex at p inside triangle `host` (in the plane): host split in
// three, Lawson flips from the new vertex (host's edges from corner `first`
// on, the last tested first); its triangles under the angle go to `bad`.
void MeshImprover::Work::place(const Vec3& p, int32_t host, int first, const Plane& pl, std::vector<int32_t>& bad) {
  const Tri h = f_[host];
  const int32_t s = add_vertex(p);
  split_triangle(host, s);
  const int32_t a = h[first], b = h[(first + 1) % 3], c = h[(first + 2) % 3];
  std::vector<uint64_t> stack = {edge_key(a, b), edge_key(b, c), edge_key(c, a)};
  delaunay_flips(s, pl, stack);
  const double lim = opt_.refine_angle_deg * kPi / 180;
  for (int32_t f : inc(s)) {
    if (alive_[f] && min_angle(v_[f_[f][0]], v_[f_[f][1]], v_[f_[f][2]]) < lim) bad.push_back(f);
  }
}

// The apex point of t (see the top): false when t's smallest angle is not at
// an end of a chain edge, its third corner is no nearer to that edge than
// the apex, or no triangle in the plane holds the apex. s is the convex
// combination of its triangle's corners (on the surface).
bool MeshImprover::Work::insert_apex(int32_t t, const Plane& pl, std::vector<int32_t>& bad) {
  const Tri tri = f_[t];
  // The smallest angle's corner (by the angles: on a zero-area triangle the
  // shortest edge need not face it).
  int k = 0;
  double worst = kPi;
  for (int j = 0; j < 3; ++j) {
    const Vec3 &a = v_[tri[j]], &b = v_[tri[(j + 1) % 3]], &c = v_[tri[(j + 2) % 3]];
    const double ang = std::atan2((b - a).cross(c - a).norm(), (b - a).dot(c - a));
    if (ang < worst) worst = ang, k = j;
  }
  // The chain edge at that corner (u -> w in t's order), if one.
  int32_t u = -1, w = -1, r = -1;
  const int32_t x = tri[k], y = tri[(k + 1) % 3], z = tri[(k + 2) % 3];
  if (is_locked_edge(x, y)) u = x, w = y, r = z;
  else if (is_locked_edge(z, x)) u = z, w = x, r = y;
  else return false;
  const P2 pu = pl.uv(v_[u]), pw = pl.uv(v_[w]), pr = pl.uv(v_[r]);
  const double ex = pw.x - pu.x, ey = pw.y - pu.y;
  const double len = std::hypot(ex, ey);
  if (!(len > 0)) return false;
  // The left normal of u -> w: t (counter-clockwise) lies to the left.
  const double nx = -ey / len, ny = ex / len;
  const double h = 0.5 * len * std::tan(kApexAngle);
  if ((pr.x - pu.x) * nx + (pr.y - pu.y) * ny >= h) return false;  // r is no nearer than the apex: the off-centre's case
  const P2 ps{0.5 * (pu.x + pw.x) + h * nx, 0.5 * (pu.y + pw.y) + h * ny};
  // The triangle holding ps: a neighbour across (w, r) or (r, u) (not t:
  // all of t lies nearer to e than r, below the apex).
  auto holds = [&](int32_t f, double lam[3]) {
    const Tri& q = f_[f];
    const P2 a = pl.uv(v_[q[0]]), b = pl.uv(v_[q[1]]), c = pl.uv(v_[q[2]]);
    const double area = orient2(a, b, c);
    if (!(area > 0)) return false;
    lam[0] = orient2(b, c, ps) / area, lam[1] = orient2(c, a, ps) / area, lam[2] = orient2(a, b, ps) / area;
    return lam[0] > kApexMargin && lam[1] > kApexMargin && lam[2] > kApexMargin;
  };
  double lam[3];
  int32_t host = -1;
  for (const auto& e : {std::array<int32_t, 2>{w, r}, std::array<int32_t, 2>{r, u}}) {
    if (is_locked_edge(e[0], e[1])) continue;
    int32_t et[3];
    if (tris_of_edge(e[0], e[1], et) != 2) continue;
    const int32_t f = et[0] == t ? et[1] : et[0];
    if (in_plane(f, pl) && holds(f, lam)) {
      host = f;
      break;
    }
  }
  if (host < 0) return false;
  const Tri& q = f_[host];
  place(lam[0] * v_[q[0]] + lam[1] * v_[q[1]] + lam[2] * v_[q[2]], host, 0, pl, bad);
  return true;
}

// Smallest angle under `sine_lim` (its sine), without an arctangent:
// sin(min angle) = 2A / (product of the two longer sides).
bool MeshImprover::Work::is_below(int32_t t, double sine_lim) const {
  const Tri& tri = f_[t];
  const Vec3 &p = v_[tri[0]], &q = v_[tri[1]], &r = v_[tri[2]];
  const double a = (q - p).squaredNorm(), b = (r - q).squaredNorm(), c = (p - r).squaredNorm();
  const double two_area = (q - p).cross(r - p).norm();
  const double lo = std::min({a, b, c});
  const double prod = lo == a ? b * c : lo == b ? a * c : a * b;
  return two_area < sine_lim * std::sqrt(prod);
}

void MeshImprover::Work::refine_pass(bool final) {
  // Seeds: the poor triangles at a curve vertex (the fans), in index order.
  const double sine_lim = std::sin(opt_.refine_angle_deg * kPi / 180);
  auto poor = [&](int32_t t) {
    const Tri& tri = f_[t];
    return alive_[t] && complete(tri[0]) && complete(tri[1]) && complete(tri[2]) && is_below(t, sine_lim);
  };
  std::vector<int32_t> seeds;
  for (int32_t t = 0; t < static_cast<int32_t>(f_.size()); ++t) {
    const Tri& tri = f_[t];
    if ((locked_[tri[0]] || locked_[tri[1]] || locked_[tri[2]]) && poor(t)) seeds.push_back(t);
  }
  // A seed's refinement can leave poor new triangles that no later seed
  // reaches: a second pass over those (the seeds that failed once are not
  // retried: on the default RVE that doubled the cost for 3 triangles).
  for (int pass = 0; pass < kPasses && !seeds.empty(); ++pass) {
    const size_t nf = f_.size();
    const int64_t before = stats_.steiner_vertices;
    refine_seeds(seeds, final ? kFinalPlaneTol : kPlaneTol);
    if (stats_.steiner_vertices == before) break;
    std::vector<int32_t> next;
    for (auto t = static_cast<int32_t>(nf); t < static_cast<int32_t>(f_.size()); ++t) {
      if (poor(t)) next.push_back(t);
    }
    seeds = std::move(next);
  }
}

void MeshImprover::Work::refine_seeds(const std::vector<int32_t>& seeds, double plane_tol) {
  const double lim = opt_.refine_angle_deg * kPi / 180;
  const double sine_lim = std::sin(lim);
  auto poor = [&](int32_t t) {
    const Tri& tri = f_[t];
    return alive_[t] && complete(tri[0]) && complete(tri[1]) && complete(tri[2]) && is_below(t, sine_lim);
  };
  const Tow& src = *in_.input;
  std::vector<int32_t> bad;
  for (int32_t seed : seeds) {
    if (!poor(seed)) continue;
    const Tri& pt = src.triangles[parent_[seed]];
    const Vec3 &a = src.vertices[pt[0]], &b = src.vertices[pt[1]], &c = src.vertices[pt[2]];
    // The input triangle under 5 degrees is counted as the input's (report).
    if (min_angle(a, b, c) < lim) continue;
    Plane pl;
    pl.o = a;
    pl.n = (b - a).cross(c - a).normalized();
    pl.e1 = (b - a).normalized();
    pl.e2 = pl.n.cross(pl.e1);
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    pl.tol = plane_tol * longest;
    pl.flat = kFlatTol * longest;
    if (!in_plane(seed, pl)) continue;
    bad.assign(1, seed);
    const Tri& st = f_[seed];
    const double min_edge = kMinEdge * std::min({(v_[st[1]] - v_[st[0]]).norm(), (v_[st[2]] - v_[st[1]]).norm(),
                                                 (v_[st[0]] - v_[st[2]]).norm()});
    const size_t nf = f_.size(), nv = v_.size();
    const int64_t flips = stats_.flips;
    const double flip_used = flip_used_;
    seed_nf_ = nf;
    touched_.clear();
    is_touched_.resize(nf, 0);
    int budget = kMaxPerSeed;
    for (size_t i = 0; i < bad.size() && budget > 0; ++i) {
      const int32_t t = bad[i];
      if (!poor(t) || !in_plane(t, pl)) continue;
      if (insert_apex(t, pl, bad) || insert_in(t, pl, min_edge, bad)) --budget;
    }
    if (v_.size() == nv) continue;
    // Kept when fewer of the triangles it changed are under the angle and
    // the smallest of them does not drop (or as many, and it rises).
    // The largest aspect ratio must not rise either: a point that lands on
    // (to rounding) the long edge of a needle turns it into a cap, whose
    // smallest angle may be larger while its aspect is far worse (1e7
    // against 1e5 on a generated interlock).
    auto angle = [&](const Tri& x) { return min_angle(v_[x[0]], v_[x[1]], v_[x[2]]); };
    auto aspect_of = [&](const Tri& x) { return triangle_quality(v_[x[0]], v_[x[1]], v_[x[2]]).aspect; };
    double worst_before = kPi, worst_after = kPi, aspect_before = 1, aspect_after = 1;
    int bad_before = 0, bad_after = 0;
    for (const Touched& x : touched_) {
      const double b = angle(x.old);
      worst_before = std::min(worst_before, b);
      bad_before += b < lim;
      aspect_before = std::max(aspect_before, aspect_of(x.old));
    }
    auto after = [&](int32_t f) {
      const double b = angle(f_[f]);
      worst_after = std::min(worst_after, b);
      bad_after += b < lim;
      aspect_after = std::max(aspect_after, aspect_of(f_[f]));
    };
    for (const Touched& x : touched_) after(x.t);
    for (size_t f = nf; f < f_.size(); ++f) after(static_cast<int32_t>(f));
    if (worst_after >= worst_before && aspect_after <= aspect_before &&
        (bad_after < bad_before || worst_after > worst_before + 1e-9)) {
      stats_.steiner_vertices += static_cast<int64_t>(v_.size() - nv);
    } else {
      undo_refinement(nf, nv, flips, flip_used);
    }
    for (const Touched& x : touched_) is_touched_[x.t] = 0;
    touched_.clear();
  }
}

}  // namespace rve
