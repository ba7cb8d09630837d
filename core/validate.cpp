#include "core/validate.h"

#include "core/inside.h"
#include "core/predicates.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <string>

namespace rve {
namespace {

// Compensated (Neumaier) sum: exact to within a couple of ulps of the
// result whatever the order of magnitudes of the terms.
struct Sum {
  double s = 0, c = 0;
  void add(double x) {
    const double t = s + x;
    c += std::fabs(s) >= std::fabs(x) ? (s - t) + x : (x - t) + s;
    s = t;
  }
  double value() const { return s + c; }
};

bool finite(const Vec3& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

std::string count_of(int64_t n, const char* singular, const char* plural) {
  return std::to_string(n) + " " + (n == 1 ? singular : plural);
}

std::string edge_name(const std::array<int32_t, 2>& e) {
  return "edge (" + std::to_string(e[0]) + ", " + std::to_string(e[1]) + ")";
}

// "5, 9, 77" (the triangles of half-edges hs; at most 8, then "...").
std::string face_list(std::span<const int32_t> hs) {
  std::string s;
  for (size_t i = 0; i < hs.size() && i < 8; ++i) {
    if (i) s += ", ";
    s += std::to_string(EdgeMap::face(hs[i]));
  }
  if (hs.size() > 8) s += ", ...";
  return s;
}

// The checks that ValidationOptions can tolerate, in reporting order; each
// leaves its reason line (count and first offender) in its slot.
enum Check {
  kBoundary,
  kNonmanifoldEdge,
  kNonmanifoldVertex,
  kInconsistent,
  kInward,
  kNested,
  kFlat,
  kDuplicate,
  kRepeatedIndex,
  kZeroArea,
  kUnreferenced,
  kShellCount,
  kNumChecks
};
using Details = std::array<std::string, kNumChecks>;

// Union-find with path halving; the smaller index becomes the root, so the
// result does not depend on the order of the unions.
int32_t find_root(std::vector<int32_t>& parent, int32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}
void unite(std::vector<int32_t>& parent, int32_t x, int32_t y) {
  x = find_root(parent, x);
  y = find_root(parent, y);
  if (x != y) parent[std::max(x, y)] = std::min(x, y);
}

// Edge checks: boundary, non-manifold and inconsistent edges.
void check_edges(const Tow& tow, const EdgeMap& em, TowValidation& r, Details& d) {
  int32_t first_boundary = -1, first_nonmanifold = -1, first_inconsistent = -1;
  for (int32_t e = 0; e < em.num_edges(); ++e) {
    const int32_t n = em.valence(e);
    if (n == 1) {
      if (r.boundary_edges++ == 0) first_boundary = e;
    } else if (n > 2) {
      if (r.nonmanifold_edges++ == 0) first_nonmanifold = e;
    } else {
      const auto hs = em.half_edges(e);
      const int32_t from0 = tow.triangles[EdgeMap::face(hs[0])][EdgeMap::corner(hs[0])];
      const int32_t from1 = tow.triangles[EdgeMap::face(hs[1])][EdgeMap::corner(hs[1])];
      if (from0 == from1 && r.inconsistent_edges++ == 0) first_inconsistent = e;
    }
  }
  r.edges = em.num_edges();
  if (first_boundary >= 0) {
    d[kBoundary] = (count_of(r.boundary_edges, "boundary edge", "boundary edges") +
                        "; first: " + edge_name(em.edge(first_boundary)) +
                        " is used by 1 triangle: " + face_list(em.half_edges(first_boundary)));
  }
  if (first_nonmanifold >= 0) {
    d[kNonmanifoldEdge] = (
        count_of(r.nonmanifold_edges, "non-manifold edge", "non-manifold edges") + "; first: " +
        edge_name(em.edge(first_nonmanifold)) + " is used by " +
        std::to_string(em.valence(first_nonmanifold)) +
        " triangles: " + face_list(em.half_edges(first_nonmanifold)));
  }
  if (first_inconsistent >= 0) {
    const auto hs = em.half_edges(first_inconsistent);
    const Tri& t = tow.triangles[EdgeMap::face(hs[0])];
    const int32_t k = EdgeMap::corner(hs[0]);
    d[kInconsistent] = (
        count_of(r.inconsistent_edges, "inconsistently oriented edge",
                 "inconsistently oriented edges") +
        "; first: " + edge_name(em.edge(first_inconsistent)) + " is used in the direction " +
        std::to_string(t[k]) + " -> " + std::to_string(t[(k + 1) % 3]) + " by triangles " +
        std::to_string(EdgeMap::face(hs[0])) + " and " + std::to_string(EdgeMap::face(hs[1])));
  }
}

// Non-manifold vertices: corners (triangle f at vertex tri[f][k], id 3 f + k)
// are joined when their triangles share an edge at that vertex; a vertex whose
// corners form more than one group has more than one fan.
void check_vertex_fans(const Tow& tow, const EdgeMap& em, ValidationWorkspace& ws,
                       TowValidation& r, Details& d) {
  const auto& tris = tow.triangles;
  const int32_t nc = static_cast<int32_t>(3 * tris.size());
  std::vector<int32_t>& parent = ws.ints;
  parent.resize(nc);
  std::iota(parent.begin(), parent.end(), 0);
  for (int32_t e = 0; e < em.num_edges(); ++e) {
    const auto hs = em.half_edges(e);
    const int32_t a = em.edge(e)[0];
    int32_t first_a = -1, first_b = -1;
    for (const int32_t h : hs) {
      const bool starts_at_a = tris[EdgeMap::face(h)][EdgeMap::corner(h)] == a;
      const int32_t at_a = starts_at_a ? h : EdgeMap::next(h);
      const int32_t at_b = starts_at_a ? EdgeMap::next(h) : h;
      if (first_a < 0) {
        first_a = at_a;
        first_b = at_b;
      } else {
        unite(parent, first_a, at_a);
        unite(parent, first_b, at_b);
      }
    }
  }
  // A triangle with a repeated index is one piece at that vertex.
  for (int32_t f = 0; f < static_cast<int32_t>(tris.size()); ++f) {
    const Tri& t = tris[f];
    if (t[0] == t[1]) unite(parent, 3 * f, 3 * f + 1);
    if (t[1] == t[2]) unite(parent, 3 * f + 1, 3 * f + 2);
    if (t[2] == t[0]) unite(parent, 3 * f + 2, 3 * f);
  }
  std::vector<uint8_t>& fans = ws.flags;
  fans.assign(tow.vertices.size(), 0);
  for (int32_t c = 0; c < nc; ++c) {
    if (find_root(parent, c) != c) continue;
    uint8_t& n = fans[tris[c / 3][c % 3]];
    if (n < 255) ++n;
  }
  int32_t first = -1;
  for (size_t v = 0; v < fans.size(); ++v) {
    if (fans[v] > 1 && r.nonmanifold_vertices++ == 0) first = static_cast<int32_t>(v);
  }
  if (first >= 0) {
    d[kNonmanifoldVertex] = (count_of(r.nonmanifold_vertices, "non-manifold vertex",
                                 "non-manifold vertices") +
                        "; first: vertex " + std::to_string(first) + " has " +
                        (fans[first] == 255 ? "at least 255" : std::to_string(fans[first])) +
                        " separate triangle fans");
  }
}

// Proven floating-point filter for "not collinear": Shewchuk's orient2d bound
// on each coordinate projection. It is valid while the products do not
// underflow, hence the floor on their magnitude; otherwise the caller asks
// the exact predicate.
bool surely_not_collinear(const Vec3& a, const Vec3& b, const Vec3& c) {
  constexpr double kEps = 0x1p-53;
  constexpr double kBound = (3.0 + 16.0 * kEps) * kEps;
  constexpr int kI[3] = {0, 1, 2}, kJ[3] = {1, 2, 0};
  for (int p = 0; p < 3; ++p) {
    const int i = kI[p], j = kJ[p];
    const double l = (a[i] - c[i]) * (b[j] - c[j]);
    const double r = (a[j] - c[j]) * (b[i] - c[i]);
    const double sum = std::fabs(l) + std::fabs(r);
    if (std::fabs(l - r) > kBound * sum && sum > 0x1p-960) return true;
  }
  return false;
}

Vec3 box_centre(const Box3& b) { return b.empty() ? Vec3::Zero() : Vec3(0.5 * (b.min + b.max)); }

// Per shell (`volume`) and in total (returned): the signed volumes about
// `centre`, triangles with a bad corner left out. Indices valid.
double shell_volumes(const Tow& tow, const Shells& shells, const std::vector<uint8_t>& bad_vertex,
                     const Vec3& centre, std::vector<double>& volume) {
  std::vector<Sum> sum(shells.count);
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    const Tri& t = tow.triangles[f];
    if (bad_vertex[t[0]] || bad_vertex[t[1]] || bad_vertex[t[2]]) continue;
    const Vec3 p0 = tow.vertices[t[0]] - centre, p1 = tow.vertices[t[1]] - centre, p2 = tow.vertices[t[2]] - centre;
    sum[shells.shell[f]].add(p0.dot(p1.cross(p2)) / 6.0);
  }
  Sum total;
  volume.resize(shells.count);
  for (int32_t s = 0; s < shells.count; ++s) volume[s] = sum[s].value(), total.add(volume[s]);
  return total.value();
}

// Area and zero-area triangles; per shell sums (volumes: shell_volumes).
std::string short_num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

// `centre`: of the box of the corners (the vertices triangles use, finite
// ones), so that an unused stray vertex far away does not take the volumes'
// digits.
void check_geometry(const Tow& tow, const Shells& shells, const std::vector<uint8_t>& bad_vertex,
                    const Vec3& centre, TowValidation& r, Details& d) {
  const auto& tris = tow.triangles;
  const auto& vs = tow.vertices;
  // (The inside test of a cavity needs a closed, manifold, consistently
  // oriented surface with finite coordinates.)
  const bool closed_and_manifold = r.boundary_edges == 0 && r.nonmanifold_edges == 0 &&
                                   r.nonmanifold_vertices == 0 && r.inconsistent_edges == 0 &&
                                   r.nonfinite_vertices == 0 && r.beyond_float_vertices == 0;
  std::vector<Sum> area(shells.count);
  std::vector<double> volume;
  r.volume = shell_volumes(tow, shells, bad_vertex, centre, volume);
  Sum total_area;
  r.shell_stats.assign(shells.count, {});
  // Each shell against the diagonal of its own corners' box (a stray vertex
  // or another shell of the tow does not scale it).
  std::vector<Box3> shell_box(shells.count);
  auto diag_of = [&](int32_t s) { return shell_box[s].empty() ? 0.0 : (shell_box[s].max - shell_box[s].min).norm(); };
  auto flat = [&](int32_t s) {
    const ShellStats& st = r.shell_stats[s];
    const double d = diag_of(s);
    return st.area <= kFlatShell * d * d || std::abs(st.signed_volume) <= kFlatShell * st.area * d;
  };
  int32_t first_zero = -1;
  for (int32_t f = 0; f < static_cast<int32_t>(tris.size()); ++f) {
    const Tri& t = tris[f];
    ShellStats& st = r.shell_stats[shells.shell[f]];
    if (st.first_triangle < 0) st.first_triangle = f;
    ++st.triangles;
    const bool repeated = t[0] == t[1] || t[1] == t[2] || t[2] == t[0];
    if (repeated) ++r.repeated_index_triangles;
    if (bad_vertex[t[0]] || bad_vertex[t[1]] || bad_vertex[t[2]]) continue;
    for (int k = 0; k < 3; ++k) shell_box[shells.shell[f]].extend(vs[t[k]]);
    const Vec3 p0 = vs[t[0]] - centre, p1 = vs[t[1]] - centre, p2 = vs[t[2]] - centre;
    const double a = 0.5 * (p1 - p0).cross(p2 - p0).norm();
    area[shells.shell[f]].add(a);
    total_area.add(a);
    if (repeated || (!surely_not_collinear(vs[t[0]], vs[t[1]], vs[t[2]]) &&
                     collinear3d(vs[t[0]], vs[t[1]], vs[t[2]]))) {
      if (r.zero_area_triangles++ == 0) first_zero = f;
    }
  }
  for (int32_t s = 0; s < shells.count; ++s) {
    ShellStats& st = r.shell_stats[s];
    st.area = area[s].value();
    st.signed_volume = volume[s];
    if (flat(s)) ++r.flat_shells;
  }
  // Shells inside the tow's other shells (odd parity): sound when inward (a
  // cavity), material counted twice when outward.
  std::vector<char> inside(shells.count, 0);
  if (closed_and_manifold && shells.count > 1) {
    std::vector<char> candidate(shells.count, 0);
    for (int32_t s = 0; s < shells.count; ++s) candidate[s] = r.shell_stats[s].signed_volume != 0 && !flat(s);
    inside = inside_other_parts(tow, shells.shell, shells.count, candidate);
  }
  std::vector<char> cavity(shells.count, 0);
  int32_t first_nested = -1;
  for (int32_t s = 0; s < shells.count; ++s) {
    const double v = r.shell_stats[s].signed_volume;
    cavity[s] = inside[s] && v < 0;
    if (cavity[s]) {
      ++r.cavity_shells;
    } else if (v <= 0) {
      ++r.inward_shells;
    } else if (inside[s] && r.nested_shells++ == 0) {
      first_nested = s;
    }
  }
  if (first_nested >= 0) {
    const ShellStats& st = r.shell_stats[first_nested];
    d[kNested] = count_of(r.nested_shells, "outward shell", "outward shells") +
                 " inside the tow's own volume (its material counted twice); first: shell " +
                 std::to_string(first_nested) + " (from triangle " + std::to_string(st.first_triangle) + ", " +
                 count_of(st.triangles, "triangle", "triangles") + ")";
  }
  r.area = total_area.value();
  if (first_zero >= 0) {
    const Tri& t = tris[first_zero];
    const bool repeated = t[0] == t[1] || t[1] == t[2] || t[2] == t[0];
    d[kZeroArea] = (count_of(r.zero_area_triangles, "zero-area triangle",
                                 "zero-area triangles") +
                        "; first: triangle " + std::to_string(first_zero) + " (" +
                        std::to_string(t[0]) + ", " + std::to_string(t[1]) + ", " +
                        std::to_string(t[2]) + ") " +
                        (repeated ? "repeats a vertex" : "has collinear vertices"));
  }
  for (int32_t s = 0; s < shells.count; ++s) {
    const ShellStats& st = r.shell_stats[s];
    if (!flat(s)) continue;
    d[kFlat] = count_of(r.flat_shells, "flat shell", "flat shells") + " (enclosing no volume: every vertex on a " +
               "sheet, line or point); first: shell " + std::to_string(s) + " (from triangle " +
               std::to_string(st.first_triangle) + ", " + count_of(st.triangles, "triangle", "triangles") +
               ") has area " + short_num(st.area) + " and volume " + short_num(st.signed_volume) + " (its box's diagonal " +
               short_num(diag_of(s)) + ")";
    break;
  }
  for (int32_t s = 0; s < shells.count; ++s) {
    const ShellStats& st = r.shell_stats[s];
    if (st.signed_volume > 0 || cavity[s]) continue;
    d[kInward] = (count_of(r.inward_shells, "shell", "shells") +
                        " with signed volume <= 0; first: shell " + std::to_string(s) +
                        " (from triangle " + std::to_string(st.first_triangle) + ", " +
                        count_of(st.triangles, "triangle", "triangles") + ") has signed volume " +
                        std::to_string(st.signed_volume));
    break;
  }
}

}  // namespace

bool is_zero_area_exact(const Vec3& a, const Vec3& b, const Vec3& c) {
  if (a == b || b == c || c == a) return true;
  return !surely_not_collinear(a, b, c) && collinear3d(a, b, c);
}

void find_duplicate_triangles(std::span<const Tri> triangles, const EdgeMap& em,
                              std::vector<std::array<int32_t, 2>>& out) {
  out.clear();
  auto sorted = [](Tri t) {
    std::sort(t.begin(), t.end());
    return t;
  };
  std::vector<std::array<int32_t, 2>> points;  // (vertex, triangle) of (a, a, a) triangles
  for (int32_t f = 0; f < static_cast<int32_t>(triangles.size()); ++f) {
    const Tri& t = triangles[f];
    int k = 0;
    while (k < 3 && t[k] == t[(k + 1) % 3]) ++k;
    if (k == 3) {
      points.push_back({t[0], f});
      continue;
    }
    // Equal vertex sets share every edge, so the candidates are on this one,
    // in ascending triangle order: the first match is the smallest index.
    const Tri key = sorted(t);
    for (const int32_t h : em.half_edges(em.edge_of(3 * f + k))) {
      const int32_t g = EdgeMap::face(h);
      if (g >= f) break;
      if (sorted(triangles[g]) == key) {
        out.push_back({f, g});
        break;
      }
    }
  }
  if (points.empty()) return;
  std::sort(points.begin(), points.end());  // by vertex, then triangle
  for (size_t i = 1; i < points.size(); ++i) {
    size_t j = i;
    while (j > 0 && points[j - 1][0] == points[i][0]) --j;
    if (j < i) out.push_back({points[i][1], points[j][1]});
  }
  // Sorted by `later` for the caller (the two sources interleave).
  std::sort(out.begin(), out.end());
}

TowValidation validate_tow(const Tow& tow, const ValidationOptions& opt,
                           ValidationWorkspace* workspace) {
  ValidationWorkspace local;
  ValidationWorkspace& ws = workspace ? *workspace : local;
  TowValidation r;
  Details d;
  r.name = tow.name;
  r.vertices = static_cast<int64_t>(tow.vertices.size());
  r.triangles = static_cast<int64_t>(tow.triangles.size());
  const auto& tris = tow.triangles;
  const auto nv = static_cast<uint64_t>(tow.vertices.size());

  // Data: coordinates, indices, references.
  int32_t first_invalid = -1, first_nonfinite = -1, first_beyond = -1, first_unreferenced = -1;
  std::vector<uint8_t>& bad_vertex = ws.bad_vertex;  // 1: non-finite coordinate, or beyond the float range
  bad_vertex.assign(nv, 0);
  for (uint64_t v = 0; v < nv; ++v) {
    const Vec3& p = tow.vertices[v];
    if (!finite(p)) {
      bad_vertex[v] = 1;
      if (r.nonfinite_vertices++ == 0) first_nonfinite = static_cast<int32_t>(v);
    } else if (p.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()) {
      bad_vertex[v] = 1;
      if (r.beyond_float_vertices++ == 0) first_beyond = static_cast<int32_t>(v);
    } else {
      r.bounds.extend(p);
    }
  }
  std::vector<uint8_t>& used = ws.flags;
  used.assign(nv, 0);
  for (size_t f = 0; f < tris.size(); ++f) {
    const Tri& t = tris[f];
    bool ok = true;
    for (int k = 0; k < 3; ++k) ok = ok && t[k] >= 0 && static_cast<uint64_t>(t[k]) < nv;
    if (!ok) {
      if (r.invalid_index_triangles++ == 0) first_invalid = static_cast<int32_t>(f);
      continue;
    }
    used[t[0]] = used[t[1]] = used[t[2]] = 1;
  }
  Box3 corners;  // of the used vertices with sound coordinates: the volumes' centre
  for (uint64_t v = 0; v < nv; ++v) {
    if (!used[v]) {
      if (r.unreferenced_vertices++ == 0) first_unreferenced = static_cast<int32_t>(v);
    } else if (!bad_vertex[v]) {
      corners.extend(tow.vertices[v]);
    }
  }
  if (first_unreferenced >= 0) {
    d[kUnreferenced] = count_of(r.unreferenced_vertices, "unreferenced vertex",
                                "unreferenced vertices") +
                       "; first: vertex " + std::to_string(first_unreferenced);
  }
  // Always refused: broken data and empty tows.
  if (first_invalid >= 0) {
    const Tri& t = tris[first_invalid];
    int k = 0;
    while (t[k] >= 0 && static_cast<uint64_t>(t[k]) < nv) ++k;
    r.reasons.push_back(count_of(r.invalid_index_triangles, "triangle", "triangles") +
                        " with an index out of range; first: triangle " +
                        std::to_string(first_invalid) + " has vertex index " +
                        std::to_string(t[k]) + " outside [0, " + std::to_string(nv) + ")");
  }
  if (first_nonfinite >= 0) {
    r.reasons.push_back(count_of(r.nonfinite_vertices, "vertex", "vertices") +
                        " with a non-finite coordinate; first: vertex " +
                        std::to_string(first_nonfinite));
  }
  if (first_beyond >= 0) {
    r.reasons.push_back(count_of(r.beyond_float_vertices, "vertex", "vertices") +
                        " with a coordinate beyond the float range (|x| > 3.4e38, more than the "
                        "detection's float boxes hold); first: vertex " +
                        std::to_string(first_beyond));
  }
  if (tris.empty()) r.reasons.push_back("tow has no triangles");

  // Topology and geometry need valid indices.
  if (r.invalid_index_triangles == 0) {
    r.topology_checked = true;
    ws.edge_map.build(tris, static_cast<int32_t>(nv));
    check_edges(tow, ws.edge_map, r, d);
    check_vertex_fans(tow, ws.edge_map, ws, r, d);
    const Shells shells = compute_shells(tow);
    r.shells = shells.count;
    check_geometry(tow, shells, bad_vertex, box_centre(corners), r, d);
    if (r.repeated_index_triangles > 0) {
      d[kRepeatedIndex] = count_of(r.repeated_index_triangles, "triangle", "triangles") +
                          " with a repeated vertex index";
    }
    find_duplicate_triangles(tris, ws.edge_map, ws.pairs);
    r.duplicate_triangles = static_cast<int64_t>(ws.pairs.size());
    if (!ws.pairs.empty()) {
      d[kDuplicate] = count_of(r.duplicate_triangles, "duplicate triangle",
                               "duplicate triangles") +
                      "; first: triangle " + std::to_string(ws.pairs[0][0]) +
                      " has the vertices of triangle " + std::to_string(ws.pairs[0][1]);
    }
    if (r.shells > opt.max_shells) {
      d[kShellCount] = count_of(r.shells, "shell", "shells") + ", more than the " +
                       std::to_string(opt.max_shells) + " allowed";
    }
  }

  const bool has_faces = !tris.empty() && r.topology_checked;
  r.closed = has_faces && r.boundary_edges == 0;
  r.manifold = has_faces && r.nonmanifold_edges == 0 && r.nonmanifold_vertices == 0;
  r.consistently_oriented = has_faces && r.inconsistent_edges == 0;
  r.outward = has_faces && r.inward_shells == 0;

  // The verdict: a check refuses the tow when its count exceeds its limit.
  const std::array<std::pair<int64_t, int64_t>, kNumChecks> limits = {{
      {r.boundary_edges, opt.max_boundary_edges},
      {r.nonmanifold_edges, opt.max_nonmanifold_edges},
      {r.nonmanifold_vertices, opt.max_nonmanifold_vertices},
      {r.inconsistent_edges, opt.max_inconsistent_edges},
      {r.inward_shells, opt.max_inward_shells},
      {r.nested_shells, opt.max_nested_shells},
      {r.flat_shells, opt.max_flat_shells},
      {r.duplicate_triangles, opt.max_duplicate_triangles},
      {r.repeated_index_triangles, opt.max_repeated_index_triangles},
      {r.zero_area_triangles, opt.max_zero_area_triangles},
      {r.unreferenced_vertices, opt.max_unreferenced_vertices},
      {r.shells, opt.max_shells},
  }};
  r.usable = r.reasons.empty();
  for (int c = 0; c < kNumChecks; ++c) {
    if (limits[c].first <= limits[c].second) continue;
    r.usable = false;
    r.reasons.push_back(std::move(d[c]));
  }
  return r;
}

double tow_volume(const Tow& tow) {
  const auto nv = static_cast<uint64_t>(tow.vertices.size());
  for (const Tri& t : tow.triangles) {
    for (int32_t v : t) {
      if (v < 0 || static_cast<uint64_t>(v) >= nv) return 0;
    }
  }
  std::vector<uint8_t> bad(nv, 0), used(nv, 0);
  for (const Tri& t : tow.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  Box3 corners;  // as validate_tow: the used vertices with sound coordinates
  for (uint64_t v = 0; v < nv; ++v) {
    const Vec3& p = tow.vertices[v];
    if (!finite(p) || p.cwiseAbs().maxCoeff() > std::numeric_limits<float>::max()) {
      bad[v] = 1;
    } else if (used[v]) {
      corners.extend(p);
    }
  }
  std::vector<double> volume;
  return shell_volumes(tow, compute_shells(tow), bad, box_centre(corners), volume);
}

namespace {

// A triangle as its corners' coordinate bits (-0 as +0), turned to the
// lexicographically smallest of its three rotations (orientation kept).
using TriangleBits = std::array<uint64_t, 9>;

bool triangle_bits(const Tow& tow, const Tri& t, TriangleBits& out) {
  const auto nv = static_cast<int32_t>(tow.vertices.size());
  std::array<std::array<uint64_t, 3>, 3> c;
  for (int k = 0; k < 3; ++k) {
    if (t[k] < 0 || t[k] >= nv) return false;
    for (int d = 0; d < 3; ++d) {
      const double x = tow.vertices[t[k]][d] + 0.0;  // -0 + 0 = +0
      std::memcpy(&c[k][d], &x, sizeof x);
    }
  }
  // The smallest of the three rotations as a whole (two corners with the same
  // bits would make "start at the smallest corner" ambiguous).
  for (int r = 0; r < 3; ++r) {
    TriangleBits x;
    for (int k = 0; k < 3; ++k) {
      for (int d = 0; d < 3; ++d) x[3 * k + d] = c[(r + k) % 3][d];
    }
    if (r == 0 || x < out) out = x;
  }
  return true;
}

std::vector<TriangleBits> sorted_triangle_bits(const Tow& tow) {
  std::vector<TriangleBits> out;
  out.reserve(tow.triangles.size());
  TriangleBits b;
  for (const Tri& t : tow.triangles) {
    if (triangle_bits(tow, t, b)) out.push_back(b);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

bool same_surface(const Tow& a, const Tow& b) {
  if (a.triangles.size() != b.triangles.size()) return false;
  return sorted_triangle_bits(a) == sorted_triangle_bits(b);
}

std::vector<char> inside_other_parts(const Tow& tow, const std::vector<int32_t>& label, int32_t parts,
                                     const std::vector<char>& candidate) {
  std::vector<char> out(static_cast<size_t>(parts), 0);
  // (Each candidate looks at every part's box: past this many pairs, a tow of
  // thousands of specks, none is taken as inside another, so none is a
  // cavity or a nested shell, as before 0.4.7.)
  constexpr int64_t kMaxBoxTests = int64_t{1} << 26;
  const auto n_cand = std::count(candidate.begin(), candidate.end(), char(1));
  if (static_cast<int64_t>(n_cand) * parts > kMaxBoxTests) return out;
  std::vector<Box3> box(static_cast<size_t>(parts));
  // The triangles by part (counting sort: each part's in index order).
  std::vector<int32_t> begin(static_cast<size_t>(parts) + 1, 0), by_part(tow.triangles.size());
  for (size_t f = 0; f < tow.triangles.size(); ++f) {
    ++begin[label[f] + 1];
    for (int32_t v : tow.triangles[f]) box[label[f]].extend(tow.vertices[v]);
  }
  for (int32_t s = 0; s < parts; ++s) begin[s + 1] += begin[s];
  {
    std::vector<int32_t> fill(begin.begin(), begin.end() - 1);
    for (size_t f = 0; f < tow.triangles.size(); ++f) by_part[fill[label[f]]++] = static_cast<int32_t>(f);
  }
  // Trees of the enclosing sets met so far (most cavities share their outer shell).
  std::map<std::vector<int32_t>, std::pair<Tow, TriangleTree>> trees;
  std::vector<char> seen(tow.vertices.size(), 0);
  for (int32_t s = 0; s < parts; ++s) {
    if (!candidate[s]) continue;
    // Only parts whose box holds s's can enclose it (parts that do not cross it).
    std::vector<int32_t> around;
    for (int32_t t = 0; t < parts; ++t) {
      if (t != s && box[t].contains(box[s])) around.push_back(t);
    }
    if (around.empty()) continue;
    auto it = trees.find(around);
    if (it == trees.end()) {
      Tow others;
      others.vertices = tow.vertices;
      for (int32_t t : around) {
        for (int32_t k = begin[t]; k < begin[t + 1]; ++k) others.triangles.push_back(tow.triangles[by_part[k]]);
      }
      TriangleTree tree = build_triangle_tree(others);
      it = trees.emplace(around, std::pair(std::move(others), std::move(tree))).first;
    }
    const auto& [others, tree] = it->second;
    // Inside when the first 64 vertices of s off the others' surface all are.
    int decided = 0;
    bool inside = true;
    std::vector<int32_t> touched;
    for (int32_t k = begin[s]; k < begin[s + 1] && inside && decided < 64; ++k) {
      for (int32_t v : tow.triangles[by_part[k]]) {
        if (seen[v] || !inside || decided >= 64) continue;
        seen[v] = 1, touched.push_back(v);
        const PointSide side = classify_point(others, tree, tow.vertices[v]);
        if (side == PointSide::kInside) ++decided;
        if (side == PointSide::kOutside) inside = false;
      }
    }
    for (int32_t v : touched) seen[v] = 0;
    out[s] = inside && decided > 0;
  }
  return out;
}

}  // namespace rve
