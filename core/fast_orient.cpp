#include "core/fast_orient.h"

#include <cmath>

// Expansion arithmetic after Shewchuk, "Adaptive Precision Floating-Point
// Arithmetic and Fast Robust Geometric Predicates" (1997): a number is held
// exactly as a sum of doubles whose magnitudes increase and do not overlap;
// its sign is the sign of the largest (last) one. Round to nearest assumed
// (the default; nothing here changes it).
namespace rve {
namespace fast_orient_detail {
namespace {

// Factors whose magnitude lies outside [kTiny, kHuge] (zero aside) go to the
// multi-precision fallback, so no product below underflows or overflows.
constexpr double kTiny = 1e-50;
constexpr double kHuge = 1e50;

bool in_range(double x) {
  const double a = std::abs(x);
  return a == 0.0 || (a >= kTiny && a <= kHuge);
}

// x + y = a + b exactly (x = fl(a + b)).
inline void two_sum(double a, double b, double& x, double& y) {
  x = a + b;
  const double bv = x - a, av = x - bv, br = b - bv, ar = a - av;
  y = ar + br;
}

// x + y = a * b exactly (x = fl(a * b)).
inline void two_product(double a, double b, double& x, double& y) {
  x = a * b;
#if defined(__FMA__) || defined(__FP_FAST_FMA)
  y = std::fma(a, b, -x);
#else
  // Dekker's split; without an FMA instruction set nothing can be contracted.
  constexpr double kSplitter = 134217729.0;  // 2^27 + 1
  auto split = [](double v, double& hi, double& lo) {
    const double c = kSplitter * v, big = c - v;
    hi = c - big;
    lo = v - hi;
  };
  double ahi, alo, bhi, blo;
  split(a, ahi, alo);
  split(b, bhi, blo);
  const double e1 = x - ahi * bhi, e2 = e1 - alo * bhi, e3 = e2 - ahi * blo;
  y = alo * blo - e3;
#endif
}

// Adds b to the expansion h[0..n) (Shewchuk's grow_expansion_zeroelim).
inline void grow(double* h, int& n, double b) {
  double q = b;
  int m = 0;
  for (int i = 0; i < n; ++i) {
    double s, e;
    two_sum(q, h[i], s, e);
    q = s;
    if (e != 0.0) h[m++] = e;
  }
  if (q != 0.0 || m == 0) h[m++] = q;
  n = m;
}

inline int sign_of(const double* h, int n) {
  const double top = h[n - 1];
  return top > 0 ? 1 : (top < 0 ? -1 : 0);
}

}  // namespace

int det3_sign_exact(const double v[3], const double w[3], const double u[3]) {
  for (int k = 0; k < 3; ++k) {
    if (!in_range(v[k]) || !in_range(w[k]) || !in_range(u[k])) return 2;
  }
  // det = sum over permutations s of sgn(s) v[s0] w[s1] u[s2]; each triple
  // product is four doubles exactly.
  static constexpr int kPerm[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
  double h[32];
  int n = 0;
  for (int p = 0; p < 6; ++p) {
    const double x = v[kPerm[p][0]], y = w[kPerm[p][1]], z = u[kPerm[p][2]];
    if (x == 0.0 || y == 0.0 || z == 0.0) continue;
    const double sgn = p < 3 ? 1.0 : -1.0;
    double ph, pl, a1, a0, b1, b0;
    two_product(x, y, ph, pl);
    two_product(ph, z, a1, a0);
    grow(h, n, sgn * a1);
    grow(h, n, sgn * a0);
    if (pl != 0.0) {
      two_product(pl, z, b1, b0);
      grow(h, n, sgn * b1);
      grow(h, n, sgn * b0);
    }
  }
  return n == 0 ? 0 : sign_of(h, n);
}

int det2_sign_exact(double v0, double v1, double w0, double w1) {
  if (!in_range(v0) || !in_range(v1) || !in_range(w0) || !in_range(w1)) return 2;
  double h[8];
  int n = 0;
  double x, y;
  two_product(v0, w1, x, y);
  grow(h, n, y);
  grow(h, n, x);
  two_product(v1, w0, x, y);
  grow(h, n, -y);
  grow(h, n, -x);
  return n == 0 ? 0 : sign_of(h, n);
}

int orient2d_slow(const Vec3& a, const Vec3& b, const Vec3& c, int axis, int i, int j) {
  // Two of the projected points the same: zero, exactly (as in slow_side).
  if ((c[i] == a[i] && c[j] == a[j]) || (c[i] == b[i] && c[j] == b[j]) || (a[i] == b[i] && a[j] == b[j])) return 0;
  const double v0 = b[i] - a[i], v1 = b[j] - a[j], w0 = c[i] - a[i], w1 = c[j] - a[j];
  if (exact_diff(b[i], a[i], v0) && exact_diff(b[j], a[j], v1) && exact_diff(c[i], a[i], w0) &&
      exact_diff(c[j], a[j], w1)) {
    const int s = det2_sign_exact(v0, v1, w0, w1);
    if (s != 2) return s;
  }
  return orient2d_drop(a, b, c, axis);
}

}  // namespace fast_orient_detail

int OrientPlane::slow_side(const Vec3& d, const double u[3]) const {
  // Two of the four points the same: zero, exactly (a corner of the plane's
  // own triangle lies on it; two equal corners span no plane). The filter
  // fails there, and the exact sum would build a full expansion to find the
  // zero. Triangles of two tows that share corners by their coordinates (a
  // resolved RVE's interfaces) ask this for every shared corner, and the
  // interval comparisons of tri_tri.cpp for tetrahedra on two shared
  // points: 47 % of the resolution's verification before this test.
  if (d == *a_ || d == *b_ || d == *c_ || *a_ == *b_ || *a_ == *c_ || *b_ == *c_) return 0;
  bool exact = true;
  for (int k = 0; k < 3 && exact; ++k) {
    exact = fast_orient_detail::exact_diff((*b_)[k], (*a_)[k], v_[k]) &&
            fast_orient_detail::exact_diff((*c_)[k], (*a_)[k], w_[k]) &&
            fast_orient_detail::exact_diff(d[k], (*a_)[k], u[k]);
  }
  if (exact) {
    const int s = fast_orient_detail::det3_sign_exact(v_, w_, u);
    if (s != 2) return s;
  }
  return orient3d(*a_, *b_, *c_, d);
}

}  // namespace rve
