#include "core/tri_tri.h"

#include "core/fast_orient.h"
#include "core/predicates.h"

#include <cmath>

namespace rve {
namespace {

// A point of T ^ plane(other) on the line L: the simplex of T it lies on, and
// an oriented edge (x, y) of T through it with (y - x) . n_other < 0, used to
// order it along L against the other triangle's points.
struct Feature {
  Simplex simplex;
  int8_t x, y;  // local corner indices of T
};

// T ^ plane(other) as an interval [lo, hi] along the direction n_T x n_other.
struct Interval {
  Feature lo, hi;
  bool single = false;   // one point (T touches the plane at a vertex)
  bool on_edge = false;  // T has an edge in the plane: the interval is that edge
  int8_t alone_sign = 0;  // sign of the corner alone on its side of the plane
  Simplex interior;      // simplex of T holding the interval's inner points
};

// s[i]: side of corner i w.r.t. the other plane; not all equal and nonzero,
// not all zero.
Interval plane_interval(const TriRef& t, const int s[3]) {
  Interval iv;
  auto edge_or_vertex = [&](int k, int i) {
    return s[i] == 0 ? Simplex::vertex(t.v[i]) : Simplex::edge(t.v[k], t.v[i]);
  };
  // The corner alone on its side: nonzero and the other two zero or opposite.
  int k = -1;
  for (int c = 0; c < 3; ++c) {
    if (s[c] != 0 && s[(c + 1) % 3] != s[c] && s[(c + 2) % 3] != s[c]) {
      k = c;
      break;
    }
  }
  if (k < 0) {
    // (sigma, sigma, 0): T touches the plane at one vertex z.
    int z = s[0] == 0 ? 0 : (s[1] == 0 ? 1 : 2);
    int o = (z + 1) % 3;
    Feature f{Simplex::vertex(t.v[z]), 0, 0};
    f.x = static_cast<int8_t>(s[o] > 0 ? o : z);
    f.y = static_cast<int8_t>(s[o] > 0 ? z : o);
    iv.lo = iv.hi = f;
    iv.single = true;
    iv.interior = f.simplex;
    return iv;
  }
  const int i = (k + 1) % 3, j = (k + 2) % 3;
  const int sigma = s[k];
  auto oriented = [&](int other) {
    Feature f{edge_or_vertex(k, other), 0, 0};
    f.x = static_cast<int8_t>(sigma > 0 ? k : other);
    f.y = static_cast<int8_t>(sigma > 0 ? other : k);
    return f;
  };
  Feature fi = oriented(i), fj = oriented(j);
  // With corner k alone on the positive side and (k, i, j) counter-clockwise
  // about n_T, the point on edge (k, j) comes first along n_T x n_other.
  iv.lo = sigma > 0 ? fj : fi;
  iv.hi = sigma > 0 ? fi : fj;
  iv.alone_sign = static_cast<int8_t>(sigma);
  iv.on_edge = s[i] == 0 && s[j] == 0;
  iv.interior = iv.on_edge ? Simplex::edge(t.v[i], t.v[j]) : Simplex::face(t.f);
  return iv;
}

// Order along d = nA x nB of a point of A ^ L and a point of B ^ L:
// negative when the A point comes first, 0 when they coincide.
int compare(const TriRef& a, const Feature& fa, const TriRef& b, const Feature& fb) {
  return -fast_orient3d(*a.p[fa.x], *a.p[fa.y], *b.p[fb.x], *b.p[fb.y]);
}

// Coplanar triangles: do they share a point? 2D separating-axis test on the
// projection that drops the dominant axis of the normal (exact signs).
bool coplanar_overlap(const TriRef& a, const TriRef& b) {
  Vec3 n = (*a.p[1] - *a.p[0]).cross(*a.p[2] - *a.p[0]);
  if (n.squaredNorm() == 0) n = (*b.p[1] - *b.p[0]).cross(*b.p[2] - *b.p[0]);
  int axis = 0;
  n.cwiseAbs().maxCoeff(&axis);
  auto separated_by = [axis](const TriRef& t, const TriRef& o) {
    int orient = fast_orient2d_drop(*t.p[0], *t.p[1], *t.p[2], axis);
    if (orient == 0) {
      // A zero-area t (a segment): the line through its two farthest corners
      // separates when every corner of o lies strictly on one side of it.
      int e = 0;
      double best = -1;
      for (int c = 0; c < 3; ++c) {
        const double d = (*t.p[c] - *t.p[(c + 1) % 3]).squaredNorm();
        if (d > best) best = d, e = c;
      }
      int side[3];
      for (int c = 0; c < 3; ++c) side[c] = fast_orient2d_drop(*t.p[e], *t.p[(e + 1) % 3], *o.p[c], axis);
      return side[0] != 0 && side[0] == side[1] && side[1] == side[2];
    }
    for (int e = 0; e < 3; ++e) {
      const Vec3& u = *t.p[e];
      const Vec3& w = *t.p[(e + 1) % 3];
      bool all_out = true;
      for (int c = 0; c < 3 && all_out; ++c) {
        all_out = fast_orient2d_drop(u, w, *o.p[c], axis) * orient < 0;
      }
      if (all_out) return true;
    }
    return false;
  };
  return !separated_by(a, b) && !separated_by(b, a);
}

bool is_degenerate(const TriRef& t) { return collinear3d(*t.p[0], *t.p[1], *t.p[2]); }

// A zero-area triangle `z` (a segment) against a proper triangle `t`: when the
// segment pierces t's interior, the crossing is one point reached through two
// of z's edges; it is returned as a zero-length connector between those two
// edge points, so curves passing through z stay closed.
TriTriResult degenerate_crossing(const TriRef& z, const TriRef& t, bool z_is_a) {
  TriTriResult r;
  r.kind = TriTriKind::kDegenerate;
  int s[3];
  const OrientPlane plane_t(*t.p[0], *t.p[1], *t.p[2]);
  for (int c = 0; c < 3; ++c) s[c] = plane_t.side(*z.p[c]);
  if (s[0] == s[1] && s[1] == s[2]) {
    // All coplanar: contact-like, reported as degenerate where they share a point.
    if (s[0] != 0 || !coplanar_overlap(z, t)) r.kind = TriTriKind::kDisjoint;
    return r;
  }
  // The two extreme corners of z's segment (the pair farthest apart).
  int e0 = 0, e1 = 1;
  double best = -1;
  for (int c = 0; c < 3; ++c) {
    double d = (*z.p[c] - *z.p[(c + 1) % 3]).squaredNorm();
    if (d > best) best = d, e0 = c, e1 = (c + 1) % 3;
  }
  const int mid = 3 - e0 - e1;
  if (s[e0] == s[e1] && s[e0] != 0) {
    if (s[mid] == s[e0] || s[mid] == 0) r.kind = TriTriKind::kDisjoint;
    return r;
  }
  // Does the line of z pierce t's interior? Signs of z's line against t's edges.
  int o[3];
  for (int c = 0; c < 3; ++c) o[c] = fast_orient3d(*z.p[e0], *z.p[e1], *t.p[c], *t.p[(c + 1) % 3]);
  if (!((o[0] > 0 && o[1] > 0 && o[2] > 0) || (o[0] < 0 && o[1] < 0 && o[2] < 0))) {
    bool any_pos = o[0] > 0 || o[1] > 0 || o[2] > 0, any_neg = o[0] < 0 || o[1] < 0 || o[2] < 0;
    if (any_pos && any_neg) r.kind = TriTriKind::kDisjoint;
    return r;  // through t's boundary: left to the proper neighbours
  }
  if (s[e0] == 0 || s[e1] == 0 || s[mid] == 0) return r;  // through a vertex of z
  // The plane cuts the long edge (e0, e1) and exactly one short edge.
  const int other = s[mid] != s[e0] ? e0 : e1;
  SymPoint p, q;
  Simplex long_edge = Simplex::edge(z.v[e0], z.v[e1]);
  Simplex short_edge = Simplex::edge(z.v[mid], z.v[other]);
  if (z_is_a) {
    p = {long_edge, Simplex::face(t.f)};
    q = {short_edge, Simplex::face(t.f)};
  } else {
    p = {Simplex::face(t.f), long_edge};
    q = {Simplex::face(t.f), short_edge};
  }
  r.kind = TriTriKind::kCrossing;
  r.p = p;
  r.q = q;
  return r;
}

}  // namespace

TriTriResult intersect_triangles(const TriRef& a, const TriRef& b) {
  TriTriResult r;
  int sa[3], sb[3];
  const OrientPlane plane_b(*b.p[0], *b.p[1], *b.p[2]);
  for (int c = 0; c < 3; ++c) sa[c] = plane_b.side(*a.p[c]);
  if (sa[0] == sa[1] && sa[1] == sa[2] && sa[0] != 0) return r;  // A on one side of plane(B)
  const bool a_in_plane_b = sa[0] == 0 && sa[1] == 0 && sa[2] == 0;
  const bool deg_b = a_in_plane_b && is_degenerate(b);
  if (a_in_plane_b && !deg_b) {
    // A lies in the plane of a proper B: every corner of B is coplanar with
    // A's corners, so sb is all zero. Skipping the three orient3d calls
    // matters: an exact zero is the slow path of a filtered predicate, and
    // flat strips of a tow give many coplanar self-check pairs.
    sb[0] = sb[1] = sb[2] = 0;
  } else {
    const OrientPlane plane_a(*a.p[0], *a.p[1], *a.p[2]);
    for (int c = 0; c < 3; ++c) sb[c] = plane_a.side(*b.p[c]);
    if (sb[0] == sb[1] && sb[1] == sb[2] && sb[0] != 0) return r;  // B on one side of plane(A)
  }

  const bool deg_a = sb[0] == 0 && sb[1] == 0 && sb[2] == 0 && is_degenerate(a);
  if (deg_a || deg_b) {
    if (deg_a && deg_b) {
      r.kind = TriTriKind::kDegenerate;
      return r;
    }
    return deg_a ? degenerate_crossing(a, b, true) : degenerate_crossing(b, a, false);
  }
  if (sa[0] == 0 && sa[1] == 0 && sa[2] == 0) {
    r.kind = coplanar_overlap(a, b) ? TriTriKind::kCoplanar : TriTriKind::kDisjoint;
    return r;
  }

  const Interval ia = plane_interval(a, sa);
  // B's interval is ordered along nB x nA = -d: reverse it to order along d.
  Interval ib = plane_interval(b, sb);
  std::swap(ib.lo, ib.hi);

  // Disjoint or touching at one point?
  const int c_hi_lo = compare(a, ia.hi, b, ib.lo);
  if (c_hi_lo < 0) return r;
  const int c_lo_hi = compare(a, ia.lo, b, ib.hi);
  if (c_lo_hi > 0) return r;
  if (c_hi_lo == 0 || c_lo_hi == 0 || ia.single || ib.single) {
    r.kind = TriTriKind::kTouching;
    return r;
  }
  // The segment: from the later of the two starts to the earlier of the two ends.
  auto endpoint = [&](const Feature& fa, const Feature& fb, int c, bool start) {
    // c = order of fa vs fb; at a start the later one wins, at an end the earlier.
    if (c == 0) return SymPoint{fa.simplex, fb.simplex};
    bool take_a = start ? c > 0 : c < 0;
    return take_a ? SymPoint{fa.simplex, ib.interior} : SymPoint{ia.interior, fb.simplex};
  };
  r.p = endpoint(ia.lo, ib.lo, compare(a, ia.lo, b, ib.lo), true);
  r.q = endpoint(ia.hi, ib.hi, compare(a, ia.hi, b, ib.hi), false);
  if (ia.on_edge && ib.on_edge) {
    r.kind = TriTriKind::kTouching;  // edges of both on one line
  } else if (ia.on_edge) {
    r.kind = TriTriKind::kOnEdgeA;
    r.side = ia.alone_sign;
  } else if (ib.on_edge) {
    r.kind = TriTriKind::kOnEdgeB;
    r.side = ib.alone_sign;
  } else {
    r.kind = TriTriKind::kCrossing;
  }
  return r;
}

namespace {

// Sign of orient2d of projected (u, w, c) on axes (i, j) when the filter
// certifies it, else 0.
inline int filtered_orient2d(const Vec3& u, const Vec3& w, const Vec3& c, int i, int j) {
  const double l = (w[i] - u[i]) * (c[j] - u[j]);
  const double r = (w[j] - u[j]) * (c[i] - u[i]);
  const double det = l - r;
  const double bound = fast_orient_detail::kO2dBound * (std::abs(l) + std::abs(r));
  if (bound < fast_orient_detail::kMinBound) return 0;
  return det > bound ? 1 : (-det > bound ? -1 : 0);
}

// An edge line of t separates the projections of t and o strictly.
bool separated_2d(const TriRef& t, const TriRef& o, int i, int j) {
  for (int e = 0; e < 3; ++e) {
    const Vec3& u = *t.p[e];
    const Vec3& w = *t.p[(e + 1) % 3];
    const int own = filtered_orient2d(u, w, *t.p[(e + 2) % 3], i, j);
    if (own == 0) continue;
    bool all = true;
    for (int c = 0; c < 3 && all; ++c) all = filtered_orient2d(u, w, *o.p[c], i, j) == -own;
    if (all) return true;
  }
  return false;
}

}  // namespace

bool certainly_disjoint(const TriRef& a, const TriRef& b) {
  // Plane of a, with OrientPlane's filter (certified signs only).
  const OrientPlane plane(*a.p[0], *a.p[1], *a.p[2]);
  int first = 0;
  bool one_side = true;
  for (int c = 0; c < 3 && one_side; ++c) {
    double u[3];
    const int s = plane.filtered_side(*b.p[c], u);
    if (s == 0 || (c > 0 && s != first)) one_side = false;
    first = s;
  }
  if (one_side) return true;
  const double* m = plane.normal();
  // Projection dropping the dominant axis of a's (float) normal: any axis is
  // sound, this one keeps nearly coplanar neighbours well separated.
  const double ax = std::abs(m[0]), ay = std::abs(m[1]), az = std::abs(m[2]);
  const int axis = ax >= ay ? (ax >= az ? 0 : 2) : (ay >= az ? 1 : 2);
  const int i = axis == 0 ? 1 : (axis == 1 ? 2 : 0);
  const int j = axis == 0 ? 2 : (axis == 1 ? 0 : 1);
  return separated_2d(a, b, i, j) || separated_2d(b, a, i, j);
}

void intersect_candidates(const Tow& a, const Tow& b, const int32_t* tri_a, const int32_t* tri_b,
                          size_t n, std::vector<PairHit>& out) {
  auto ref = [](const Tow& t, int32_t f) {
    const Tri& tr = t.triangles[f];
    return TriRef{{&t.vertices[tr[0]], &t.vertices[tr[1]], &t.vertices[tr[2]]},
                  {tr[0], tr[1], tr[2]},
                  f};
  };
  for (size_t i = 0; i < n; ++i) {
    TriTriResult r = intersect_triangles(ref(a, tri_a[i]), ref(b, tri_b[i]));
    if (r.kind != TriTriKind::kDisjoint) out.push_back({tri_a[i], tri_b[i], r});
  }
}

namespace {

// Quad precision (GCC's __float128, software) for the ill-conditioned
// cases below: a product of two doubles is exact in it, so the determinants
// keep ~60 more bits than in double. Where the compiler has no __float128
// (AArch64, MSVC), long double: quad on AArch64 Linux, else at least double
// (then the fallback gains little; x86-64 GCC and Clang, the platforms
// built and tested, have __float128).
#if defined(__SIZEOF_FLOAT128__)
using Quad = __float128;
#else
using Quad = long double;
#endif
struct Vec3q {
  Quad x, y, z;
};
Vec3q quad(const Vec3& p) { return {p.x(), p.y(), p.z()}; }
Vec3q sub(const Vec3q& a, const Vec3q& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Quad dot(const Vec3q& a, const Vec3q& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3q cross(const Vec3q& a, const Vec3q& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
Vec3 along(const Vec3& u, const Vec3& v, Quad t) {
  const Vec3q a = quad(u), e = sub(quad(v), a);
  return Vec3(static_cast<double>(a.x + t * e.x), static_cast<double>(a.y + t * e.y),
              static_cast<double>(a.z + t * e.z));
}

// An ill-conditioned parameter: the denominator's size against the terms it
// came from (an edge grazing a plane, two nearly parallel edges). Below this
// the double formula's error, ~2^-52 of the terms over the denominator,
// could pass 2^-36 of the edge: the parameter is taken again in quad
// precision. (On a randomly rotated TexGen plain weave, edges grazing a
// neighbour's once coplanar face put curve points 1e-4 outside their
// triangle, and the tow's embedding failed.)
constexpr double kIllConditioned = 0x1p-16;

// Intersection of line (u, v) with the plane of triangle (p0, p1, p2).
Vec3 line_plane(const Vec3& u, const Vec3& v, const Vec3& p0, const Vec3& p1, const Vec3& p2) {
  const Vec3 n = (p1 - p0).cross(p2 - p0);
  const Vec3 e = v - u;
  const double den = e.dot(n);
  if (den * den < kIllConditioned * kIllConditioned * e.squaredNorm() * n.squaredNorm()) {
    const Vec3q nq = cross(sub(quad(p1), quad(p0)), sub(quad(p2), quad(p0)));
    const Quad dq = dot(sub(quad(v), quad(u)), nq);
    if (dq != 0) return along(u, v, dot(sub(quad(p0), quad(u)), nq) / dq);
  }
  const double t = den != 0 ? (p0 - u).dot(n) / den : 0.5;
  return u + t * e;
}

// Point of line (u, v) closest to line (p, q).
Vec3 line_line(const Vec3& u, const Vec3& v, const Vec3& p, const Vec3& q) {
  const Vec3 e = v - u, f = q - p, w = u - p;
  const double a = e.dot(e), b = e.dot(f), c = f.dot(f), d = e.dot(w), g = f.dot(w);
  const double den = a * c - b * b;
  if (den < kIllConditioned * a * c) {
    const Vec3q eq = sub(quad(v), quad(u)), fq = sub(quad(q), quad(p)), wq = sub(quad(u), quad(p));
    const Quad aq = dot(eq, eq), bq = dot(eq, fq), cq = dot(fq, fq), dq = dot(eq, wq), gq = dot(fq, wq);
    const Quad denq = aq * cq - bq * bq;
    if (denq != 0) return along(u, v, (bq * gq - cq * dq) / denq);
  }
  const double t = den != 0 ? (b * g - c * d) / den : 0.5;
  return u + t * e;
}

}  // namespace

Vec3 construct_point(const SymPoint& sp, const Vec3* va, const Tri* fa, const Vec3* vb,
                     const Tri* fb) {
  const Simplex& x = sp.on_a;
  const Simplex& y = sp.on_b;
  if (x.dim == 0) return va[x.a];
  if (y.dim == 0) return vb[y.a];
  if (x.dim == 1 && y.dim == 2) {
    const Tri& t = fb[y.a];
    return line_plane(va[x.a], va[x.b], vb[t[0]], vb[t[1]], vb[t[2]]);
  }
  if (x.dim == 2 && y.dim == 1) {
    const Tri& t = fa[x.a];
    return line_plane(vb[y.a], vb[y.b], va[t[0]], va[t[1]], va[t[2]]);
  }
  if (x.dim == 1 && y.dim == 1) return line_line(va[x.a], va[x.b], vb[y.a], vb[y.b]);
  // (face, face) names no point; return the first face's centroid as a
  // deterministic fallback (callers never ask for it).
  const Tri& t = fa[x.a];
  return (va[t[0]] + va[t[1]] + va[t[2]]) / 3.0;
}

}  // namespace rve
