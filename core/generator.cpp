// Textile RVE generator. Notation (see core/generator.h):
//   s     spacing;  t, w  warp/weft thickness and width
//   d     warp-weft centre distance at a crossover, (t + t) / 2 (1 - overlap)
//   db    binder-weft centre distance, (t + t_b) / 2 (1 - overlap)
//   u     coordinate along a tow's axis (x for warps and binders, y for wefts)
//   (T, N, B)  path tangent, normal in the bending plane (the "up" side),
//              lateral axis B = N x T (constant per tow); (B, N, T) is
//              right-handed, so rings counter-clockwise in (B, N) swept
//              along T give outward quads (a, b, c), (a, c, d).
#include "core/generator.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

namespace rve {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kMinRadiusFactor = 0.55;  // min curvature radius / thickness
constexpr int kMinArcSections = 4;         // sections per quarter bend of a binder

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Uniform in [-1, 1), a pure function of (seed, i, j).
double jitter_unit(uint64_t seed, int64_t i, int64_t j) {
  const uint64_t key = (static_cast<uint64_t>(i) << 32) ^ static_cast<uint32_t>(j);
  const uint64_t h = splitmix64(seed ^ splitmix64(key));
  return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
}

int64_t pmod(int64_t a, int64_t n) {
  const int64_t r = a % n;
  return r < 0 ? r + n : r;
}

enum class Role { kWarp, kWeft, kBinder };

struct TowId {
  Role role = Role::kWarp;
  int64_t layer = 0;
  int64_t index = 0;  // i for warps and binders, j for wefts
  int64_t local = 0;  // number within its role (the name's number)
};

// Quantities derived from valid parameters.
struct Layout {
  int64_t warp_layers = 1, weft_layers = 1, binders = 0;
  int64_t warps = 0, wefts = 0;  // tows of each role
  int satin_step = 1;
  double d = 0, db = 0, rb = 0;
  bool three_d = false;
};

int auto_satin_step(int n) {
  for (int k = 2; k <= n - 2; ++k) {
    if (std::gcd(k, n) == 1) return k;
  }
  return 1;
}

int weave_repeat(const WeaveParams& p) {
  switch (p.weave) {
    case WeaveKind::kPlain:
      return 2;
    case WeaveKind::kTwill:
      return p.twill_over + p.twill_under;
    case WeaveKind::kSatin:
      return p.satin_harness;
    default:
      return 2;
  }
}

Layout layout(const WeaveParams& p) {
  check_params(p);
  Layout L;
  L.three_d = p.weave == WeaveKind::kOrthogonal || p.weave == WeaveKind::kAngleInterlock;
  if (p.weave == WeaveKind::kOrthogonal) {
    L.warp_layers = p.layers, L.weft_layers = p.layers + 1, L.binders = p.warp_count;
  } else if (p.weave == WeaveKind::kAngleInterlock) {
    L.warp_layers = p.layers, L.weft_layers = p.layers + 2;
  }
  L.warps = L.warp_layers * p.warp_count;
  L.wefts = L.weft_layers * p.weft_count;
  L.satin_step = p.satin_step > 0 ? p.satin_step : auto_satin_step(p.satin_harness);
  L.d = p.thickness * (1 - p.overlap);
  L.db = (p.thickness + p.binder_thickness) / 2 * (1 - p.overlap);
  L.rb = p.binder_radius > 0 ? p.binder_radius : p.binder_thickness;
  return L;
}

TowId tow_id(const WeaveParams& p, const Layout& L, int64_t i) {
  if (i < 0 || i >= L.warps + L.wefts + L.binders) {
    throw Error("tow index " + std::to_string(i) + " out of range [0, " +
                std::to_string(L.warps + L.wefts + L.binders) + ")");
  }
  if (i < L.warps) return {Role::kWarp, i / p.warp_count, i % p.warp_count, i};
  i -= L.warps;
  if (i < L.wefts) return {Role::kWeft, i / p.weft_count, i % p.weft_count, i};
  i -= L.wefts;
  return {Role::kBinder, 0, i, i};
}

std::string tow_name(const TowId& id) {
  const char* prefix = id.role == Role::kWarp ? "warp_" : id.role == Role::kWeft ? "weft_" : "binder_";
  return prefix + std::to_string(id.local);
}

// 2D weaves: is warp i over weft j?
bool warp_over(const WeaveParams& p, const Layout& L, int64_t i, int64_t j) {
  switch (p.weave) {
    case WeaveKind::kPlain:
      return pmod(i + j, 2) == 0;
    case WeaveKind::kTwill:
      return pmod(j - i, p.twill_over + p.twill_under) < p.twill_over;
    case WeaveKind::kSatin:
      return pmod(j - int64_t(L.satin_step) * i, p.satin_harness) != 0;
    default:
      return true;
  }
}

// Vertical shift of the stack at crossover (i, j) (periodic).
double shift(const WeaveParams& p, int64_t i, int64_t j) {
  if (p.jitter == 0) return 0;
  return p.jitter * jitter_unit(p.seed, pmod(i, p.warp_count), pmod(j, p.weft_count));
}

// Centre height of a warp or weft at its k-th crossing along its axis.
double crimp_height(const WeaveParams& p, const Layout& L, const TowId& id, int64_t k) {
  const bool warp = id.role == Role::kWarp;
  const int64_t i = warp ? id.index : k, j = warp ? k : id.index;
  const double dz = shift(p, i, j), d = L.d;
  switch (p.weave) {
    case WeaveKind::kOrthogonal:
      return dz + (warp ? (2 * id.layer + 1) * d : 2 * id.layer * d) - p.layers * d;
    case WeaveKind::kAngleInterlock: {
      const int64_t level = warp ? 2 * (id.layer + pmod(i + j, 2)) + 1 : 2 * id.layer;
      return dz + level * d - (p.layers + 1) * d;
    }
    default: {
      const double half = warp_over(p, L, i, j) ? d / 2 : -d / 2;
      return dz + (warp ? half : -half);
    }
  }
}

// Binder i's plateau height over weft column j.
double binder_height(const WeaveParams& p, const Layout& L, int64_t i, int64_t j) {
  const double dz = (shift(p, i - 1, j) + shift(p, i, j)) / 2;  // the weft's height midway
  const double top = p.layers * L.d + L.db;
  return pmod(i + j, 2) == 0 ? dz + top : dz - top;
}

// A point of a planar path in the (u, z) plane with its unit tangent.
struct Station {
  double u, z, tu, tz;
};

// Crimp path of a warp or weft: stations (or only their number).
int64_t crimp_path(const WeaveParams& p, const Layout& L, const TowId& id, std::vector<Station>* out) {
  const double s = p.spacing, c = p.transition;
  const double len = (id.role == Role::kWarp ? p.weft_count : p.warp_count) * s;
  const double u0 = -p.end_extension, u1 = len + p.end_extension;
  const int64_t m_count = std::max<int64_t>(1, int64_t(std::ceil((u1 - u0) / (s / p.sections_per_spacing) - 1e-9)));
  if (out == nullptr) return m_count + 1;

  const int64_t kmin = int64_t(std::floor(u0 / s - 0.5)), kmax = int64_t(std::floor(u1 / s - 0.5)) + 1;
  std::vector<double> zk(size_t(kmax - kmin + 1));
  for (int64_t k = kmin; k <= kmax; ++k) zk[size_t(k - kmin)] = crimp_height(p, L, id, k);
  const double run = c * s, plateau = (1 - c) * s / 2;
  for (size_t k = 0; k + 1 < zk.size(); ++k) {
    const double dz = std::abs(zk[k + 1] - zk[k]);
    // Curvature of the graph <= |z''| <= dz pi^2 / (2 run^2).
    if (dz > 0 && 2 * run * run / (kPi * kPi * dz) < kMinRadiusFactor * p.thickness) {
      throw Error("crimp bends tighter than the tow allows (radius " +
                      std::to_string(2 * run * run / (kPi * kPi * dz)) + " < " +
                      std::to_string(kMinRadiusFactor * p.thickness) +
                      "): raise spacing or transition, or lower thickness, overlap or jitter",
                  {.tow = tow_name(id)});
    }
  }
  out->resize(size_t(m_count + 1));
  for (int64_t m = 0; m <= m_count; ++m) {
    const double u = m == m_count ? u1 : u0 + (u1 - u0) * double(m) / double(m_count);
    const int64_t k = std::clamp<int64_t>(int64_t(std::floor(u / s - 0.5)), kmin, kmax - 1);
    const double za = zk[size_t(k - kmin)], delta = zk[size_t(k - kmin + 1)] - za;
    const double tau = std::clamp((u - (double(k) + 0.5) * s - plateau) / run, 0.0, 1.0);
    const double z = za + delta * (1 - std::cos(kPi * tau)) / 2;
    const double slope = delta * kPi / (2 * run) * std::sin(kPi * tau);
    const double norm = std::sqrt(1 + slope * slope);
    (*out)[size_t(m)] = {u, z, 1 / norm, slope / norm};
  }
  return m_count + 1;
}

// A straight or circular piece of a binder's path.
struct Segment {
  bool arc = false;
  double u0 = 0, z0 = 0, u1 = 0, z1 = 0;         // line ends
  double cu = 0, cz = 0, r = 0, a0 = 0, a1 = 0;  // arc centre, radius, angles
  double length() const { return arc ? r * std::abs(a1 - a0) : std::hypot(u1 - u0, z1 - z0); }
};

Segment line(double u0, double z0, double u1, double z1) { return {false, u0, z0, u1, z1}; }
Segment arc(double cu, double cz, double r, double a0, double a1) { return {true, 0, 0, 0, 0, cu, cz, r, a0, a1}; }

// The binder's pieces: half a through-thickness run at x = 0, then per weft
// column a plateau and a step (bend, run, bend), ending half-way down the
// run at x = weft_count s.
std::vector<Segment> binder_segments(const WeaveParams& p, const Layout& L, const TowId& id) {
  const double s = p.spacing, r = L.rb;
  const int64_t n = p.weft_count, i = id.index;
  if (r < kMinRadiusFactor * p.binder_thickness || 2 * r > s) {
    throw Error("binder_radius must lie in [" + std::to_string(kMinRadiusFactor * p.binder_thickness) + ", " +
                    std::to_string(s / 2) + "] (0.55 binder_thickness, spacing / 2)",
                {.tow = tow_name(id)});
  }
  // Step from column j to j + 1 at x = (j + 1) s: bend, run, bend.
  auto step = [&](int64_t j) {
    const double za = binder_height(p, L, i, j), zb = binder_height(p, L, i, j + 1), xm = double(j + 1) * s;
    if (!(std::abs(za - zb) > 2 * r * (1 + 1e-9))) {
      throw Error("binder step " + std::to_string(std::abs(za - zb)) + " is shorter than two bends of radius " +
                      std::to_string(r),
                  {.tow = tow_name(id)});
    }
    std::array<Segment, 3> st;
    if (zb < za) {
      st = {arc(xm - r, za - r, r, kPi / 2, 0), line(xm, za - r, xm, zb + r), arc(xm + r, zb + r, r, kPi, 1.5 * kPi)};
    } else {
      st = {arc(xm - r, za + r, r, -kPi / 2, 0), line(xm, za + r, xm, zb - r), arc(xm + r, zb - r, r, kPi, kPi / 2)};
    }
    return st;
  };
  std::vector<Segment> segs;
  const double mid = (binder_height(p, L, i, -1) + binder_height(p, L, i, 0)) / 2;
  const auto first = step(-1);
  segs.push_back(line(0, mid, first[1].u1, first[1].z1));
  segs.push_back(first[2]);
  for (int64_t j = 0; j < n; ++j) {
    const double zj = binder_height(p, L, i, j);
    if (s - 2 * r > 0) segs.push_back(line(double(j) * s + r, zj, double(j + 1) * s - r, zj));
    const auto st = step(j);
    segs.push_back(st[0]);
    if (j + 1 < n) {
      if (st[1].length() > 0) segs.push_back(st[1]);
      segs.push_back(st[2]);
    } else {
      segs.push_back(line(st[1].u0, st[1].z0, double(n) * s, mid));
    }
  }
  return segs;
}

int64_t segment_intervals(const Segment& g, double h) {
  const int64_t n = std::max<int64_t>(1, int64_t(std::ceil(g.length() / h - 1e-9)));
  return g.arc ? std::max<int64_t>(n, kMinArcSections) : n;
}

int64_t binder_path(const WeaveParams& p, const Layout& L, const TowId& id, std::vector<Station>* out) {
  const std::vector<Segment> segs = binder_segments(p, L, id);
  const double h = p.spacing / p.sections_per_spacing;
  int64_t total = 1;
  for (const Segment& g : segs) total += segment_intervals(g, h);
  if (out == nullptr) return total;
  out->clear();
  out->reserve(size_t(total));
  for (size_t gi = 0; gi < segs.size(); ++gi) {
    const Segment& g = segs[gi];
    const int64_t n = segment_intervals(g, h);
    for (int64_t m = gi == 0 ? 0 : 1; m <= n; ++m) {
      const double f = double(m) / double(n);
      if (g.arc) {
        const double a = g.a0 + (g.a1 - g.a0) * f, sg = g.a1 > g.a0 ? 1.0 : -1.0;
        out->push_back({g.cu + g.r * std::cos(a), g.cz + g.r * std::sin(a), -sg * std::sin(a), sg * std::cos(a)});
      } else {
        const double du = g.u1 - g.u0, dz = g.z1 - g.z0, len = std::hypot(du, dz);
        out->push_back({g.u0 + du * f, g.z0 + dz * f, du / len, dz / len});
      }
    }
  }
  return total;
}

int64_t station_count(const WeaveParams& p, const Layout& L, const TowId& id) {
  return id.role == Role::kBinder ? binder_path(p, L, id, nullptr) : crimp_path(p, L, id, nullptr);
}

// Unit section profile: (a_k, b_k), counter-clockwise from the +width end.
void section_profile(const WeaveParams& p, double w, double t, std::vector<double>& a, std::vector<double>& b) {
  const int np = p.points_per_section;
  a.resize(size_t(np));
  b.resize(size_t(np));
  const double rho = (w * w / 4 + t * t / 4) / t;  // lenticular arc radius
  for (int k = 0; k < np; ++k) {
    const double th = 2 * kPi * k / np, c = std::cos(th), sn = std::sin(th);
    const double sg = sn > 0 ? 1.0 : sn < 0 ? -1.0 : 0.0;
    a[size_t(k)] = c;
    switch (p.section) {
      case SectionKind::kEllipse:
        b[size_t(k)] = sn;
        break;
      case SectionKind::kPowerEllipse:
        b[size_t(k)] = sg * std::pow(std::abs(sn), p.power);
        break;
      case SectionKind::kLenticular: {
        const double x = c * w / 2;
        b[size_t(k)] = sg * std::max(0.0, std::sqrt(rho * rho - x * x) - (rho - t / 2)) / (t / 2);
        break;
      }
    }
  }
}

void check_positive(double v, const char* name) {
  if (!(v > 0) || !std::isfinite(v)) throw Error(std::string(name) + " must be positive and finite");
}

}  // namespace

void check_params(const WeaveParams& p) {
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw Error("weave parameters: " + what);
  };
  need(p.warp_count >= 1 && p.weft_count >= 1, "warp_count and weft_count must be >= 1");
  need(p.twill_over >= 1 && p.twill_under >= 1, "twill_over and twill_under must be >= 1");
  need(p.satin_harness >= 3, "satin_harness must be >= 3");
  need(p.satin_step >= 0 && p.satin_step < p.satin_harness &&
           (p.satin_step == 0 || std::gcd(p.satin_step, p.satin_harness) == 1),
       "satin_step must be 0 (auto) or coprime to satin_harness and below it");
  const int rep = weave_repeat(p);
  need(p.warp_count % rep == 0 && p.weft_count % rep == 0,
       "warp_count and weft_count must be multiples of the weave's repeat (" + std::to_string(rep) + ")");
  need(p.layers >= 1 && p.layers <= 1000, "layers must be in [1, 1000]");
  check_positive(p.spacing, "spacing");
  check_positive(p.width, "width");
  check_positive(p.thickness, "thickness");
  if (p.weave == WeaveKind::kOrthogonal) {
    check_positive(p.binder_width, "binder_width");
    check_positive(p.binder_thickness, "binder_thickness");
  }
  need(p.binder_radius >= 0 && std::isfinite(p.binder_radius), "binder_radius must be >= 0");
  need(p.power > 0 && p.power <= 2, "power must be in (0, 2]");
  need(p.section != SectionKind::kLenticular ||
           (p.width >= p.thickness && (p.weave != WeaveKind::kOrthogonal || p.binder_width >= p.binder_thickness)),
       "a lenticular section needs width >= thickness");
  need(p.transition > 0 && p.transition <= 1, "transition must be in (0, 1]");
  need(p.points_per_section >= 6 && p.points_per_section <= 100000, "points_per_section must be in [6, 100000]");
  need(p.sections_per_spacing >= 1 && p.sections_per_spacing <= 100000, "sections_per_spacing must be in [1, 100000]");
  need(p.overlap > -1 && p.overlap < 1, "overlap must be in (-1, 1)");
  need(p.jitter >= 0 && std::isfinite(p.jitter), "jitter must be >= 0");
  need(p.end_extension >= 0 && std::isfinite(p.end_extension), "end_extension must be >= 0");
  need(p.periodic_copies == 0 || p.periodic_copies == 1, "periodic_copies must be 0 or 1");
}

int64_t tow_count(const WeaveParams& p) {
  const Layout L = layout(p);
  return L.warps + L.wefts + L.binders;
}

int64_t tow_triangle_count(const WeaveParams& p, int64_t i) {
  const Layout L = layout(p);
  const int64_t stations = station_count(p, L, tow_id(p, L, i));
  return 2 * (stations - 1) * p.points_per_section + 2 * p.points_per_section;
}

int64_t triangle_count(const WeaveParams& p) {
  const Layout L = layout(p);
  int64_t total = 0;
  for (int64_t i = 0; i < L.warps + L.wefts + L.binders; ++i) {
    total += 2 * station_count(p, L, tow_id(p, L, i)) * p.points_per_section;
  }
  return total;
}

Tow generate_tow(const WeaveParams& p, int64_t i) {
  const Layout L = layout(p);
  const TowId id = tow_id(p, L, i);
  std::vector<Station> st;
  if (id.role == Role::kBinder) {
    binder_path(p, L, id, &st);
  } else {
    crimp_path(p, L, id, &st);
  }
  const bool binder = id.role == Role::kBinder;
  const double hw = (binder ? p.binder_width : p.width) / 2, ht = (binder ? p.binder_thickness : p.thickness) / 2;
  std::vector<double> a, b;
  section_profile(p, 2 * hw, 2 * ht, a, b);
  const int64_t np = p.points_per_section, ns = int64_t(st.size());
  Tow tow;
  tow.name = tow_name(id);
  if (ns * np + 2 > std::numeric_limits<int32_t>::max()) {
    throw Error("too many vertices for one tow (lower the resolution)", {.tow = tow.name});
  }
  // Axis and lateral coordinate: warps and binders along x, wefts along y.
  const bool along_y = id.role == Role::kWeft;
  const double lateral = binder ? double(id.index) * p.spacing : (double(id.index) + 0.5) * p.spacing;
  const Vec3 bdir = along_y ? Vec3(-1, 0, 0) : Vec3(0, 1, 0);
  auto centre = [&](const Station& q) { return along_y ? Vec3(lateral, q.u, q.z) : Vec3(q.u, lateral, q.z); };
  auto normal = [&](const Station& q) { return along_y ? Vec3(0, -q.tz, q.tu) : Vec3(-q.tz, 0, q.tu); };

  tow.vertices.resize(size_t(ns * np + 2));
  for (int64_t m = 0; m < ns; ++m) {
    const Vec3 c = centre(st[size_t(m)]), n = normal(st[size_t(m)]);
    for (int64_t k = 0; k < np; ++k) {
      tow.vertices[size_t(m * np + k)] = c + (hw * a[size_t(k)]) * bdir + (ht * b[size_t(k)]) * n;
    }
  }
  const int32_t c0 = int32_t(ns * np), c1 = c0 + 1;
  tow.vertices[size_t(c0)] = centre(st.front());
  tow.vertices[size_t(c1)] = centre(st.back());

  tow.triangles.resize(size_t(2 * (ns - 1) * np + 2 * np));
  size_t f = 0;
  for (int64_t m = 0; m + 1 < ns; ++m) {
    for (int64_t k = 0; k < np; ++k) {
      const int64_t k1 = (k + 1) % np;
      const int32_t va = int32_t(m * np + k), vb = int32_t(m * np + k1);
      const int32_t vc = int32_t((m + 1) * np + k1), vd = int32_t((m + 1) * np + k);
      tow.triangles[f++] = {va, vb, vc};
      tow.triangles[f++] = {va, vc, vd};
    }
  }
  const int32_t last = int32_t((ns - 1) * np);
  for (int32_t k = 0; k < int32_t(np); ++k) {
    const int32_t k1 = int32_t((k + 1) % np);
    tow.triangles[f++] = {c0, k1, k};
    tow.triangles[f++] = {c1, last + k, last + k1};
  }
  return tow;
}

Box3 weave_domain(const WeaveParams& p) {
  const Layout L = layout(p);
  double half = 0;
  switch (p.weave) {
    case WeaveKind::kOrthogonal:
      half = std::max(p.layers * L.d + p.thickness / 2, p.layers * L.d + L.db + p.binder_thickness / 2);
      break;
    case WeaveKind::kAngleInterlock:
      half = (p.layers + 1) * L.d + p.thickness / 2;
      break;
    default:
      half = L.d / 2 + p.thickness / 2;
      break;
  }
  half += p.jitter;
  Box3 box;
  box.min = Vec3(0, 0, -half);
  box.max = Vec3(p.weft_count * p.spacing, p.warp_count * p.spacing, half);
  return box;
}

}  // namespace rve
