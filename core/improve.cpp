// MeshImprover: a small editable copy of the ring around the curves (vertex
// to triangle incidence for the vertices within two edges of a curve vertex),
// then snap, flip and smooth passes over it, each in a fixed order (sorted
// candidate lists, FIFO edge queue seeded in sorted order), so the result
// does not depend on anything but the input.
//
// Notation: V the vertices, F the triangles (alive or dead), inc[slot[v]] the
// triangles at v (kept for "complete" vertices only: those within two edges
// of a locked vertex). A vertex is "editable" when it is free, not frozen and
// within one edge of a locked vertex: then every neighbour is complete, so
// every triangle an operation at it touches is registered.
#include "core/improve.h"
#include "core/improve_work.h"

#include "core/error.h"
#include "core/inside.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <tuple>

namespace rve {

using namespace improve_detail;  // this file's helpers (core/improve_work.h)


using namespace improve_detail;

MeshImprover::Work::Work(const ImproveInput& in, const ImproveOptions& opt)
    : in_(in), opt_(opt), cos_turn_(std::cos(opt.max_normal_turn_deg * kPi / 180.0)) {
  const Tow& m = *in.mesh;
  const size_t nv = m.vertices.size(), nf = m.triangles.size();
  const ErrorContext ctx{.tow = m.name};
  if (in.locked.size() != nv) throw Error("improve: locked flags do not match the vertices", ctx);
  if (!in.frozen.empty() && in.frozen.size() != nv) throw Error("improve: frozen flags do not match the vertices", ctx);
  if (!in.no_outward.empty() && in.no_outward.size() != nv) {
    throw Error("improve: no_outward flags do not match the vertices", ctx);
  }
  if (!in.parent_triangle || in.parent_triangle->size() != nf) throw Error("improve: parent_triangle does not match the triangles", ctx);
  if (!in.input) throw Error("improve: no input tow", ctx);
  if (nv > static_cast<size_t>(std::numeric_limits<int32_t>::max() / 2)) throw Error("improve: too many vertices", ctx);
  given_vertices_ = static_cast<int32_t>(nv);
  given_triangles_ = static_cast<int32_t>(nf);
  // The ring, on the given mesh: v1 within one edge of a locked vertex,
  // complete (v2) within two; the copy holds the triangles with a complete
  // corner and their corners (every triangle and vertex an operation can
  // reach, inc() being kept for complete vertices only), and every locked
  // vertex (the coarsening asks for their positions), numbered in the given
  // order: every pass visits them, and sorts them, as it would the whole
  // mesh, so the result is the same.
  std::vector<char> mark(nv, 0);  // 1: v1, 2: complete, 4: in the copy
  for (size_t f = 0; f < nf; ++f) {
    const Tri& t = m.triangles[f];
    for (int32_t k : t) {
      if (k < 0 || static_cast<size_t>(k) >= nv) throw Error("improve: vertex index out of range", ErrorContext{.tow = m.name, .element = static_cast<int64_t>(f), .element_kind = "triangle"});
    }
    const int32_t p = (*in.parent_triangle)[f];
    if (p < 0 || static_cast<size_t>(p) >= in.input->triangles.size()) throw Error("improve: parent triangle out of range", ErrorContext{.tow = m.name, .element = static_cast<int64_t>(f), .element_kind = "triangle"});
    if (in.locked[t[0]] || in.locked[t[1]] || in.locked[t[2]]) mark[t[0]] |= 1, mark[t[1]] |= 1, mark[t[2]] |= 1;
  }
  for (const Tri& t : m.triangles) {
    if ((mark[t[0]] | mark[t[1]] | mark[t[2]]) & 1) mark[t[0]] |= 2, mark[t[1]] |= 2, mark[t[2]] |= 2;
  }
  for (size_t f = 0; f < nf; ++f) {
    const Tri& t = m.triangles[f];
    if (!((mark[t[0]] | mark[t[1]] | mark[t[2]]) & 2)) continue;
    tri_of_.push_back(static_cast<int32_t>(f));
    mark[t[0]] |= 4, mark[t[1]] |= 4, mark[t[2]] |= 4;
  }
  local_.assign(nv, -1);
  for (size_t v = 0; v < nv; ++v) {
    if (!(mark[v] & 4) && !in.locked[v]) continue;
    local_[v] = static_cast<int32_t>(vertex_of_.size());
    vertex_of_.push_back(static_cast<int32_t>(v));
  }
  const size_t lv = vertex_of_.size(), lf = tri_of_.size();
  v_.resize(lv);
  locked_.resize(lv);
  frozen_.assign(lv, 0);
  no_outward_.assign(lv, 0);
  v1_.resize(lv);
  slot_.assign(lv, -1);
  int32_t n2 = 0;
  for (size_t l = 0; l < lv; ++l) {
    const int32_t g = vertex_of_[l];
    v_[l] = m.vertices[g];
    locked_[l] = in.locked[g];
    if (!in.frozen.empty()) frozen_[l] = in.frozen[g];
    if (!in.no_outward.empty()) no_outward_[l] = in.no_outward[g];
    v1_[l] = (mark[g] & 1) ? 1 : 0;
    if (mark[g] & 2) slot_[l] = n2++;
  }
  f_.resize(lf);
  parent_.resize(lf);
  for (size_t l = 0; l < lf; ++l) {
    const Tri& t = m.triangles[tri_of_[l]];
    f_[l] = {local_[t[0]], local_[t[1]], local_[t[2]]};
    parent_[l] = (*in.parent_triangle)[tri_of_[l]];
  }
  alive_.assign(lf, 1);
  changed_.assign(lf, 0);
  moved_.assign(lv, 0);
  shifted_out_.assign(lv, 0);
  merged_into_.assign(lv, -1);
  // (A locked edge's or ear's vertices are locked, hence in the copy.)
  auto here = [&](int32_t g, const char* what) {
    if (g < 0 || static_cast<size_t>(g) >= nv) throw Error(std::string("improve: ") + what + " out of range", ctx);
    return local_[g];
  };
  for (const auto& e : in.locked_edges) {
    const int32_t a = here(e[0], "locked edge"), b = here(e[1], "locked edge");
    // (is_locked_edge looks an edge up only when both ends are locked)
    if (!in.locked[e[0]] || !in.locked[e[1]]) throw Error("improve: a locked edge has an end that is not locked", ctx);
    locked_edges_.insert(edge_key(a, b));
  }
  for (const auto& e : in.ear_edges) {
    const int32_t a = here(e[0], "ear edge"), b = here(e[1], "ear edge");
    if (a >= 0 && b >= 0) ear_edges_.insert(edge_key(a, b));  // (else no operation meets it)
  }
  for (const auto& t : in.partner_ears) {
    const std::array<int32_t, 3> l = {here(t[0], "partner ear"), here(t[1], "partner ear"), here(t[2], "partner ear")};
    if (l[0] < 0 || l[1] < 0 || l[2] < 0) continue;  // (an ear on vertices no operation reaches)
    const auto id = static_cast<int32_t>(partner_ears_.size());
    partner_ears_.push_back(l);
    for (int32_t k : l) ears_at_[k].push_back(id);
  }
  std::vector<int32_t> counts(n2, 0);
  for (const Tri& t : f_) {
    for (int32_t k : t) {
      if (slot_[k] >= 0) ++counts[slot_[k]];
    }
  }
  inc_.reset(counts);
  for (size_t f = 0; f < lf; ++f) {
    for (int32_t k : f_[f]) {
      if (slot_[k] >= 0) inc_.push(slot_[k], static_cast<int32_t>(f));
    }
  }
  stats_.volume_before = signed_volume(m);
  vol_budget_ = opt.max_volume_change * std::abs(stats_.volume_before);
  if (const Box3 box = m.bounds(); !box.empty()) diagonal_ = (box.max - box.min).norm();
  move_budget_ = opt.max_smooth_volume_change * std::abs(stats_.volume_before);
  flip_budget_ = opt.max_flip_volume_change * std::abs(stats_.volume_before);
}

int MeshImprover::Work::tris_of_edge(int32_t u, int32_t w, int32_t out[3]) {
  int n = 0;
  for (int32_t t : inc(u)) {
    if (alive_[t] && corner_of(f_[t], w) >= 0) {
      if (n < 3) out[n] = t;
      ++n;
    }
  }
  return n;
}

bool MeshImprover::Work::neighbours(int32_t v, std::vector<int32_t>& nb) {
  nb.clear();
  int32_t ntri = 0;
  for (int32_t t : inc(v)) {
    if (!alive_[t]) continue;
    ++ntri;
    const int k = corner_of(f_[t], v);
    nb.push_back(f_[t][(k + 1) % 3]);
    nb.push_back(f_[t][(k + 2) % 3]);
  }
  std::sort(nb.begin(), nb.end());
  // A disk: each neighbour appears exactly twice, and as many neighbours as triangles.
  for (size_t i = 0; i < nb.size(); i += 2) {
    if (i + 1 >= nb.size() || nb[i] != nb[i + 1] || (i + 2 < nb.size() && nb[i + 2] == nb[i])) return false;
  }
  nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  return static_cast<int32_t>(nb.size()) == ntri && ntri >= 3;
}

double MeshImprover::Work::mean_other_edge(int32_t v, int32_t c, const std::vector<int32_t>& nb) const {
  double s = 0;
  int n = 0;
  for (int32_t r : nb) {
    if (r == c) continue;
    s += (v_[r] - v_[v]).norm();
    ++n;
  }
  return n ? s / n : 0;
}

bool MeshImprover::Work::evaluate_collapse(int32_t v, int32_t c, CollapseEval& e, bool ignore_frozen) {
  e = CollapseEval();
  if (merged_into_[v] >= 0 || merged_into_[c] >= 0) return false;
  // Frozen: in no role. kNoSnap: neither end of a snap (v free), nothing else.
  const bool snap = !locked_[v];
  auto stops = [&](int32_t k, bool end) {
    return !ignore_frozen && (frozen_[k] == kFrozen || (frozen_[k] == kNoSnap && end && snap));
  };
  if (stops(v, true) || stops(c, true)) return false;
  if (!complete(v) || !complete(c)) return false;
  if (!neighbours(v, nb_) || !neighbours(c, nb2_)) return false;
  if (!std::binary_search(nb_.begin(), nb_.end(), c)) return false;
  for (int32_t r : nb_) {
    if (!complete(r) || stops(r, false)) return false;
  }
  // A curve vertex may only move along its curve: into a chain neighbour,
  // and only when it has at most one other chain edge.
  if (locked_[v]) {
    if (!is_locked_edge(v, c)) return false;
    int chain_edges = 0;
    for (int32_t r : nb_) chain_edges += is_locked_edge(v, r) ? 1 : 0;
    if (chain_edges > 2) return false;
  }
  // Link condition: the common neighbours are the two apexes of edge (v, c).
  int32_t et[3];
  if (tris_of_edge(v, c, et) != 2) return false;
  int common = 0;
  for (int32_t r : nb_) common += std::binary_search(nb2_.begin(), nb2_.end(), r) ? 1 : 0;
  if (common != 2) return false;
  // Geometry, quality and volume of the new star. A move at rounding
  // distance (v within kRoundingDistance of c: two points that coincide but for
  // their last bits) changes no triangle's direction that matters: it need
  // only keep each triangle's own orientation (the turn test would judge the
  // needles it removes, whose normals point anywhere).
  const double len = mean_other_edge(v, c, nb_);
  const bool rounding = len > 0 && (v_[v] - v_[c]).norm() <= kRoundingDistance * len;
  double old_worst = kPi, new_worst = kPi, dv = 0;
  const Vec3 o = v_[c];
  for (int32_t t : inc(v)) {
    if (!alive_[t]) continue;
    const Tri& tri = f_[t];
    Vec3 p[3] = {v_[tri[0]], v_[tri[1]], v_[tri[2]]};
    const double a_old = min_angle(p[0], p[1], p[2]);
    old_worst = std::min(old_worst, a_old);
    e.old_deficit += deficit(a_old);
    e.old_poor += a_old < kPoorAngleRad;
    dv -= vol6(o, p[0], p[1], p[2]);
    if (corner_of(tri, c) >= 0) continue;
    // ImproveOptions::keep_crossings: no ear of a chain from a snap, but
    // along ear edges (snap_ear).
    if (opt_.keep_crossings && !locked_[v]) {
      Tri ids = tri;
      ids[corner_of(tri, v)] = c;
      if (snap_ear(ids[0], ids[1], ids[2])) return false;
    }
    const Vec3 n_old = normal(p[0], p[1], p[2]);
    p[corner_of(tri, v)] = v_[c];
    const Vec3 n_new = normal(p[0], p[1], p[2]);
    const double a_new = min_angle(p[0], p[1], p[2]);
    // Against the input triangle's normal (a sliver's own normal means
    // little); a new sliver's normal is ill-conditioned too, so it need only
    // keep the orientation (it still has to lower the deficit).
    const Vec3 n_parent = parent_normal(t);
    if (rounding) {
      if (!(n_old.dot(n_new) > 0)) return false;
    } else if (a_new >= kConditionedAngle ? !within_turn(n_parent, n_new, cos_turn_) : !(n_parent.dot(n_new) > 0)) {
      return false;
    }
    new_worst = std::min(new_worst, a_new);
    e.new_deficit += deficit(a_new);
    e.new_poor += a_new < kPoorAngleRad;
    dv += vol6(o, p[0], p[1], p[2]);
  }
  e.ok = true;
  e.rounding = rounding;
  e.old_worst = old_worst;
  e.new_worst = new_worst;
  e.dvolume = dv / 6.0;
  return true;
}

void MeshImprover::Work::apply_collapse(int32_t v, int32_t c, double dvolume) {
  if (locked_[v]) {
    // The chain edge (v, c) disappears; the other chain edge (v, w) becomes (c, w).
    neighbours(v, nb_);
    locked_edges_.erase(edge_key(v, c));
    for (int32_t w : nb_) {
      if (w != c && locked_edges_.erase(edge_key(v, w))) locked_edges_.insert(edge_key(c, w));
    }
    if (!ear_edges_.empty()) {
      ear_edges_.erase(edge_key(v, c));
      for (int32_t w : nb_) {
        if (w != c && ear_edges_.erase(edge_key(v, w))) ear_edges_.insert(edge_key(c, w));
      }
    }
    if (const auto at = ears_at_.find(v); at != ears_at_.end()) {
      const std::vector<int32_t> ids = std::move(at->second);
      ears_at_.erase(at);
      std::vector<int32_t>& to = ears_at_[c];
      for (int32_t id : ids) {
        for (int32_t& k : partner_ears_[id]) k = k == v ? c : k;
        to.push_back(id);
      }
    }
  }
  const std::vector<int32_t> star(inc(v).begin(), inc(v).end());
  for (int32_t t : star) {
    if (!alive_[t]) continue;
    Tri& tri = f_[t];
    if (corner_of(tri, c) >= 0) {
      alive_[t] = 0;
      for (int32_t k : tri) {
        if (k != v) remove_inc(k, t);
      }
      continue;
    }
    tri[corner_of(tri, v)] = c;
    push_inc(c, t);
    changed_[t] = 1;
  }
  inc_.clear(slot_[v]);
  merged_into_[v] = c;
  vol_used_ += std::abs(dvolume);
  stats_.max_displacement = std::max(stats_.max_displacement, (given_position(v) - v_[c]).norm());
}

bool MeshImprover::Work::try_collapse(int32_t v, int32_t c) {
  CollapseEval e;
  if (!evaluate_collapse(v, c, e)) return false;
  const double len = mean_other_edge(v, c, nb_);
  if (!(len > 0) || (v_[v] - v_[c]).norm() > opt_.snap_tolerance * len) return false;
  if (!e.improves() || !within_budget(e.dvolume)) return false;
  apply_collapse(v, c, e.dvolume);
  ++stats_.collapses;
  return true;
}

bool MeshImprover::Work::curve_collapse(int32_t v, int32_t c, bool ignore_frozen) {
  CollapseEval e;
  if (!locked_[v] || !evaluate_collapse(v, c, e, ignore_frozen) || !within_budget(e.dvolume)) return false;
  apply_collapse(v, c, e.dvolume);
  ++stats_.curve_collapses;
  return true;
}

double MeshImprover::Work::mean_free_edge(int32_t v) {
  // Its own scratch (not nb_): callers may ask from several threads at once.
  thread_local std::vector<int32_t> nb;
  if (merged_into_[v] >= 0 || !complete(v) || !neighbours(v, nb)) return 0;
  double s = 0;
  int n = 0;
  for (int32_t r : nb) {
    if (is_locked_edge(v, r)) continue;
    s += (v_[r] - v_[v]).norm();
    ++n;
  }
  return n ? s / n : 0;
}

// Two curve vertices of one chain at the same coordinates (two curve points
// that coincide, one vertex on the other tow) leave zero-area triangles
// between them: merging them changes no geometry, and the constraints'
// rows then coincide (parallel/improve.cpp removes the repeat).
void MeshImprover::Work::merge_coincident() {
  const int32_t nv = static_cast<int32_t>(v_.size());
  for (int32_t v = 0; v < nv; ++v) {
    if (!locked_[v] || merged_into_[v] >= 0 || frozen_[v] == kFrozen || !complete(v) || !neighbours(v, nb_)) continue;
    int32_t twin = -1;
    for (int32_t c : nb_) {
      if (c > v && v_[c] == v_[v] && is_locked_edge(v, c)) twin = c;
    }
    if (twin < 0) continue;
    CollapseEval e;
    if (!evaluate_collapse(twin, v, e) || !(e.new_worst >= e.old_worst)) continue;
    apply_collapse(twin, v, e.dvolume);
    ++stats_.curve_collapses;
  }
}

void MeshImprover::Work::snap_pass() {
  const int32_t pass = snap_passes_++;
  if (in_.snaps) {  // a replay (ImproveInput::snaps)
    for (const auto& [gv, gc, p] : *in_.snaps) {
      const int32_t v = to_local(gv), c = to_local(gc);
      if (p != pass || v < 0 || c < 0 || !editable(v) || !locked_[c]) continue;
      if (try_collapse(v, c)) snaps_.push_back({gv, gc, pass});  // (try_collapse checks the rest)
    }
    return;
  }
  struct Cand {
    double ratio;
    int32_t v, c;
  };
  std::vector<Cand> cands;
  const int32_t nv = static_cast<int32_t>(v_.size());
  for (int32_t v = 0; v < nv; ++v) {
    if (!editable(v) || !neighbours(v, nb_)) continue;
    for (int32_t c : nb_) {
      if (!locked_[c]) continue;
      const double len = mean_other_edge(v, c, nb_);
      if (!(len > 0)) continue;
      const double ratio = (v_[v] - v_[c]).norm() / len;
      if (ratio <= opt_.snap_tolerance) cands.push_back({ratio, v, c});
    }
  }
  // Sorted by (ratio, v, c): the order of collapses does not depend on anything else.
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) {
    return std::tie(a.ratio, a.v, a.c) < std::tie(b.ratio, b.v, b.c);
  });
  for (const Cand& k : cands) {
    if (merged_into_[k.v] >= 0 || merged_into_[k.c] >= 0) continue;
    if (try_collapse(k.v, k.c)) snaps_.push_back({to_given(k.v), to_given(k.c), pass});
  }
}

bool MeshImprover::Work::snap_ear(int32_t a, int32_t b, int32_t c) const {
  int chain = 0, ear = 0;
  for (const auto& [u, w] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
    if (!is_locked_edge(u, w)) continue;
    ++chain;
    ear += ear_edges_.contains(edge_key(u, w)) ? 1 : 0;
  }
  if (chain < 2) return false;
  if (ear < chain) return true;  // a curve edge another tow may also close an ear on
  // An ear along ear edges: only the partner's own triangles are out.
  std::array<int32_t, 3> t{a, b, c};
  std::sort(t.begin(), t.end());
  if (const auto at = ears_at_.find(a); at != ears_at_.end()) {
    for (int32_t id : at->second) {
      std::array<int32_t, 3> e = partner_ears_[id];
      std::sort(e.begin(), e.end());
      if (e == t) return true;
    }
  }
  return false;
}

bool MeshImprover::Work::try_flip(int32_t u, int32_t w, std::deque<uint64_t>& queue) {
  if (!complete(u) || !complete(w) || is_locked_edge(u, w)) return false;
  if (!(v1_[u] || v1_[w]) || frozen_[u] == kFrozen || frozen_[w] == kFrozen) return false;
  int32_t et[3];
  if (tris_of_edge(u, w, et) != 2) return false;
  int32_t t1 = et[0], t2 = et[1];
  // t1 runs u -> w, t2 runs w -> u.
  auto runs = [&](int32_t t, int32_t a, int32_t b) {
    const int k = corner_of(f_[t], a);
    return f_[t][(k + 1) % 3] == b;
  };
  if (!runs(t1, u, w)) std::swap(t1, t2);
  if (!runs(t1, u, w) || !runs(t2, w, u)) return false;
  if (!is_poor(v_[f_[t1][0]], v_[f_[t1][1]], v_[f_[t1][2]]) && !is_poor(v_[f_[t2][0]], v_[f_[t2][1]], v_[f_[t2][2]])) {
    return false;
  }
  const int32_t x = f_[t1][(corner_of(f_[t1], w) + 1) % 3];
  const int32_t y = f_[t2][(corner_of(f_[t2], u) + 1) % 3];
  if (x == y || !complete(x) || !complete(y) || frozen_[x] == kFrozen || frozen_[y] == kFrozen) return false;
  for (int32_t t : inc(x)) {
    if (alive_[t] && corner_of(f_[t], y) >= 0) return false;  // edge (x, y) exists
  }
  if (opt_.keep_crossings && (curve_ear(u, y, x) || curve_ear(y, w, x))) return false;
  const Vec3 &pu = v_[u], &pw = v_[w], &px = v_[x], &py = v_[y];
  const Vec3 n1 = normal(pu, pw, px), n2 = normal(pw, pu, py);
  const Vec3 m1 = normal(pu, py, px), m2 = normal(py, pw, px);
  // A sliver's normal means little (a cap whose apex lies on its long edge
  // to rounding points anywhere): the other triangle, or the input
  // triangles, stand for it. A new sliver need only keep the orientation,
  // as in evaluate_collapse (the flip must still raise the min angle).
  // (Each triangle's smallest angle is computed once: the arctangents were
  // 4 % of the default pipeline's samples, half of them here.)
  const double a1 = min_angle(pu, pw, px), a2 = min_angle(pw, pu, py);
  const bool c1 = a1 >= kConditionedAngle, c2 = a2 >= kConditionedAngle;
  const Vec3 r1 = c1 ? n1 : c2 ? n2 : parent_normal(t1);
  const Vec3 r2 = c2 ? n2 : c1 ? n1 : parent_normal(t2);
  auto keeps = [&](const Vec3& m, double angle) {
    if (angle >= kConditionedAngle) return within_turn(r1, m, cos_turn_) && within_turn(r2, m, cos_turn_);
    return r1.dot(m) > 0 && r2.dot(m) > 0;
  };
  const double b1 = min_angle(pu, py, px);
  if (!keeps(m1, b1)) return false;
  const double b2 = min_angle(py, pw, px);
  if (!keeps(m2, b2)) return false;
  const Vec3 d1 = pw - pu, d2 = py - px;
  const Vec3 cr = d1.cross(d2);
  const double crn = cr.norm();
  if (!(crn > 0)) return false;
  const double dev = std::abs((px - pu).dot(cr)) / crn;
  if (dev > opt_.flip_deviation * std::max(d1.norm(), d2.norm())) return false;
  const double old_q = std::min(a1, a2);
  const double new_q = std::min(b1, b2);
  if (!(new_q > old_q + 1e-9)) return false;  // strictly better, by more than rounding
  const double dv = (vol6(pu, pu, py, px) + vol6(pu, py, pw, px) - vol6(pu, pu, pw, px) - vol6(pu, pw, pu, py)) / 6.0;
  if (!(flip_used_ + std::abs(dv) <= flip_budget_)) return false;
  flip_used_ += std::abs(dv);
  apply_flip(t1, t2, u, w, x, y);
  for (uint64_t e : {edge_key(u, y), edge_key(y, w), edge_key(w, x), edge_key(x, u)}) queue.push_back(e);
  return true;
}

void MeshImprover::Work::flip_pass() {
  std::vector<uint64_t> seeds;
  for (size_t t = 0; t < f_.size(); ++t) {
    const Tri& tri = f_[t];
    if (!alive_[t] || !(v1_[tri[0]] || v1_[tri[1]] || v1_[tri[2]])) continue;
    for (int k = 0; k < 3; ++k) seeds.push_back(edge_key(tri[k], tri[(k + 1) % 3]));
  }
  // A fixed seed order: ascending keys, (smaller vertex, larger vertex). A
  // counting sort by the smaller vertex, then each vertex's few keys by
  // insertion (std::sort of the keys was 2 % of the default pipeline).
  {
    std::vector<int32_t> start(v_.size() + 1, 0);
    for (const uint64_t e : seeds) ++start[(e >> 32) + 1];
    for (size_t v = 0; v < v_.size(); ++v) start[v + 1] += start[v];
    std::vector<uint64_t> sorted(seeds.size());
    for (const uint64_t e : seeds) sorted[static_cast<size_t>(start[e >> 32]++)] = e;
    // (start[v] is now the end of vertex v's keys.)
    for (size_t v = 0, b = 0; v < v_.size(); b = static_cast<size_t>(start[v++])) {
      const auto end = static_cast<size_t>(start[v]);
      for (size_t i = b + 1; i < end; ++i) {
        const uint64_t x = sorted[i];
        size_t j = i;
        for (; j > b && sorted[j - 1] > x; --j) sorted[j] = sorted[j - 1];
        sorted[j] = x;
      }
    }
    seeds.swap(sorted);
  }
  seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
  std::deque<uint64_t> queue(seeds.begin(), seeds.end());
  // Each flip raises a pair's min angle; the cap only guards against cycles.
  const int64_t cap = 4 * static_cast<int64_t>(seeds.size()) + 16;
  int64_t done = 0;
  while (!queue.empty() && done < cap) {
    const uint64_t e = queue.front();
    queue.pop_front();
    const auto u = static_cast<int32_t>(e >> 32), w = static_cast<int32_t>(e & 0xffffffffu);
    if (merged_into_[u] >= 0 || merged_into_[w] >= 0) continue;
    if (try_flip(u, w, queue)) ++done;
  }
}

bool MeshImprover::Work::try_move(int32_t v) {
  bool poor = false;
  for (int32_t t : inc(v)) {
    if (alive_[t] && is_poor(v_[f_[t][0]], v_[f_[t][1]], v_[f_[t][2]])) {
      poor = true;
      break;
    }
  }
  if (!poor || !neighbours(v, nb_)) return false;
  // The input triangles the star came from (ascending): every candidate
  // position is projected onto the nearest of them (first nearest wins), so
  // v stays on the input surface (a volume-keeping shift, below, aside).
  nb2_.clear();
  for (int32_t t : inc(v)) {
    if (alive_[t]) nb2_.push_back(parent_[t]);
  }
  std::sort(nb2_.begin(), nb2_.end());
  nb2_.erase(std::unique(nb2_.begin(), nb2_.end()), nb2_.end());
  const Tow& src = *in_.input;
  auto project = [&](const Vec3& target) {
    Vec3 best = v_[v];
    double best_d = std::numeric_limits<double>::infinity();
    for (int32_t p : nb2_) {
      const Tri& t = src.triangles[p];
      const Vec3 q = closest_point_on_triangle(target, src.vertices[t[0]], src.vertices[t[1]], src.vertices[t[2]]);
      const double d = (q - target).squaredNorm();
      if (d < best_d) best_d = d, best = q;
    }
    return best;
  };
  const double min_step = 1e-12 * mean_other_edge(v, -1, nb_);
  // The star once: each triangle's smallest angle, normal (or its input
  // triangle's where it has none) and input normal, shared by the candidates.
  std::vector<StarTri>& star = star_;
  star.clear();
  double old_worst = kPi;
  for (int32_t t : inc(v)) {
    if (!alive_[t]) continue;
    const Tri& tri = f_[t];
    old_worst = std::min(old_worst, min_angle(v_[tri[0]], v_[tri[1]], v_[tri[2]]));
    const Vec3 n = normal(v_[tri[0]], v_[tri[1]], v_[tri[2]]), np = parent_normal(t);
    star.push_back({t, n.norm() > 0 ? n : np, np});
  }
  // The star's smallest angle with v at `to` (-1: refused: a normal turns
  // too far), and the volume change (times 6).
  auto evaluate = [&](const Vec3& to, double& dv) {
    double worst = kPi;
    dv = 0;
    for (const StarTri& st : star) {
      const Tri& tri = f_[st.t];
      Vec3 p[3] = {v_[tri[0]], v_[tri[1]], v_[tri[2]]};
      const Vec3& n_old = st.n_old;
      const Vec3& n_parent = st.n_parent;
      p[corner_of(tri, v)] = to;
      const Vec3 n_new = normal(p[0], p[1], p[2]);
      if (!within_turn(n_old, n_new, cos_turn_)) return -1.0;
      // Beyond max_normal_turn_deg of its input triangle's normal only where
      // it already was, and no further: a triangle whose corners lie on two
      // input triangles across a crease (a prism's edge, 22.5 degrees on
      // the generated interlock's 16-gon wefts) may already be turned more
      // than that from its parent's, and a move of one corner in its own
      // plane was refused for it (measured below, smooth_pass).
      if (n_parent.norm() > 0) {
        const double c = cos_between(n_parent, n_new);
        if (!(c > cos_turn_ || c >= cos_between(n_parent, n_old) - 1e-12)) return -1.0;
      }
      worst = std::min(worst, min_angle(p[0], p[1], p[2]));
      dv += vol6(v_[v], p[0], p[1], p[2]) - vol6(v_[v], v_[tri[0]], v_[tri[1]], v_[tri[2]]);
    }
    return worst;
  };
  // Candidates in a fixed order: the mean of the neighbours first (the
  // smoothing proper), then, for a star the mean does not lift out of the
  // poor range, steps towards each neighbour (a vertex at the tip of a
  // needle moves closer to the short edge it faces, one at its wide corner
  // away along its other edges). The one that lifts the worst angle most is
  // taken (ties: the first).
  Vec3 mean = Vec3::Zero();
  for (int32_t r : nb_) mean += v_[r];
  mean /= static_cast<double>(nb_.size());
  Vec3 best_at = v_[v];
  double best_worst = old_worst + 1e-9, best_dv = 0;
  bool found = false;
  // Volume-keeping moves (ImproveOptions::keep_star_volume): the star's
  // volume (times 6, about v's position) is linear in v's position x,
  // g . (x - v) with g the sum of (a - v) x (b - v) over its triangles
  // (v, a, b). A projected position has that component along g removed, so
  // the star's volume stays what it was (to rounding): inward for a move
  // that would add volume (g . (x - v) of the sign of the tow's volume),
  // outward for one that would remove some where keep_star_volume_outward
  // allows it. Only on a smooth patch (every input triangle of the star
  // within max_normal_turn_deg of g), so no ridge is cut into, and only
  // where the shift is at most kMaxVolumeShift of the projected move (no
  // farther off the surface than a slope of ~6 degrees); the stage's exact check still sees
  // every moved triangle.
  // Measured, new triangles under 5 degrees, against no shift (2026-12-24),
  // --resolve split (the CLI's default) / none:
  // - inward only: generated 4x4x2 interlock 301 -> 246 / 592 -> 405,
  //   `generate --weave interlock` 2,969 -> 1,811 / 3,531 -> 2,912, TexGen
  //   twill 14 -> 11 / 18 -> 15, clipped plain weave 992 -> 980 (both),
  //   clipped twill 805 -> 783 / 870 -> 836, a finer 64-tow interlock
  //   310 -> 314 / 539 -> 542; the rest the same. Caps of 1 and 0.25 instead
  //   of 0.1 gave the same but 32 on the default RVE (none) with a cap of 1.
  // - both ways (a tow barred from outward shifts as parallel/improve.cpp
  //   decides): interlock 32 / 86, `generate --weave interlock` 202 / 181,
  //   the finer interlock 0 / 0, TexGen twill 0 / 0, default RVE 4 / 31
  //   (7 / 33), clipped plain weave 976 / 976, clipped twill 750 / 794,
  //   generated orthogonal weave 0 / 0 (0 / 29); the TexGen plain weave
  //   (12), the 5 M RVE (4) and the other generated weaves (0) the same.
  //   --resolve priority: interlock 689 -> 32, TexGen twill 16 -> 0.
  constexpr double kMaxVolumeShift = 0.1;
  Vec3 g = Vec3::Zero();
  for (const StarTri& st : star) {
    const Tri& tri = f_[st.t];
    const int c = corner_of(tri, v);
    g += (v_[tri[(c + 1) % 3]] - v_[v]).cross(v_[tri[(c + 2) % 3]] - v_[v]);
  }
  const double g2 = g.squaredNorm();
  bool keep_volume = opt_.keep_star_volume && g2 > 0;
  for (const StarTri& st : star) keep_volume = keep_volume && within_turn(g, st.n_parent, cos_turn_);
  const bool outward_ok = opt_.keep_star_volume_outward && !no_outward_[v];
  bool best_outward = false;
  auto consider = [&](const Vec3& target) {
    Vec3 to = project(target);
    bool outward = false;
    if (keep_volume) {
      // (Signed: an inward-oriented tow too.) The shift, gain / |g|, at most
      // kMaxVolumeShift of the move.
      const double gain = g.dot(to - v_[v]);
      const bool adds = gain * stats_.volume_before > 0;
      if ((adds || outward_ok) && std::abs(gain) <= kMaxVolumeShift * std::sqrt(g2) * (to - v_[v]).norm()) {
        to -= g * (gain / g2);
        outward = !adds && gain != 0;
      }
    }
    if (!((to - v_[v]).norm() > min_step)) return;
    double dv = 0;
    const double w = evaluate(to, dv);
    if (w > best_worst && move_used_ + std::abs(dv / 6.0) <= move_budget_) {
      best_worst = w, best_at = to, best_dv = dv, found = true, best_outward = outward;
    }
  };
  consider(mean);
  if (!(best_worst >= kPoorAngleRad)) {
    for (int32_t r : nb_) {
      for (double a : {0.1, 0.2, 0.35, 0.5}) consider(v_[v] + a * (v_[r] - v_[v]));
    }
  }
  if (!found) return false;
  move_used_ += std::abs(best_dv / 6.0);
  v_[v] = best_at;
  for (int32_t t : inc(v)) {
    if (alive_[t]) changed_[t] = 1;
  }
  moved_[v] = 1;
  if (best_outward) shifted_out_[v] = 1;
  return true;
}

void MeshImprover::Work::smooth_pass() {
  const int32_t nv = static_cast<int32_t>(v_.size());
  // Slivers first: the moves share one volume budget (max_smooth_volume_
  // change), which on a coarse tow the moves of merely poor stars (under 25
  // degrees) can spend before, in index order, a vertex at a sliver (under
  // 5 degrees) comes; so one sweep over those goes first. Measured with the
  // rule above (a triangle may stay turned beyond the limit where it
  // already was), new triangles under 5 degrees, --resolve split / none:
  // `generate --weave interlock` 202 -> 100 / 181 -> 153 with the rule,
  // -> 24 / 110 with the sweep too (its wefts' needles between a crease
  // vertex and a curve point 0.0067 away: the move that fixes one had the
  // budget spent, 1.96e-4 of 1.96e-4); jittered 4x4x2 interlock 32 -> 24 /
  // 80 -> 58; clipped TexGen plain weave 886 -> 874; clipped twill
  // 348 / 339 -> 348 / 341; the default RVE at 100 k triangles 0 / 26 ->
  // 0 / 27; the rest the same (README, "Element quality").
  const double sliver_sine = std::sin(kPoorAngleRad);
  for (int32_t v = 0; v < nv; ++v) {
    if (!editable(v)) continue;
    for (int32_t t : inc(v)) {
      if (alive_[t] && is_below(t, sliver_sine)) {
        try_move(v);
        break;
      }
    }
  }
  for (int it = 0; it < opt_.smooth_iterations; ++it) {
    for (int32_t v = 0; v < nv; ++v) {
      if (editable(v)) try_move(v);
    }
  }
}

ImproveResult MeshImprover::Work::finish() {
  ImproveResult r;
  r.snaps = std::move(snaps_);  // (in the given numbering)
  const Tow& m = *in_.mesh;
  const auto given = static_cast<size_t>(given_vertices_);
  const auto copied = static_cast<int32_t>(vertex_of_.size());
  const auto nl = static_cast<int32_t>(v_.size());
  for (int32_t l = 0; l < copied; ++l) {
    if (shifted_out_[l]) r.shifted_outward.push_back(vertex_of_[l]);  // (ascending: the copy keeps the order)
  }
  r.mesh.name = m.name;
  // The given mesh with the copy's changes: its vertices in order but the
  // merged ones, then the Steiner points; its triangles in order, a copied
  // one as the copy has it (or gone), then the new ones. (Sized once: grown
  // by push_back, the five arrays touched about twice their size in fresh
  // pages, ~90 MB on the 5 M RVE.)
  const auto merged = static_cast<size_t>(std::count_if(merged_into_.begin(), merged_into_.end(), [](int32_t c) { return c >= 0; }));
  const auto dead = static_cast<size_t>(std::count(alive_.begin(), alive_.end(), char(0)));
  const size_t kept_v = given + static_cast<size_t>(nl - copied) - merged;
  const size_t kept_f = static_cast<size_t>(given_triangles_) + (f_.size() - tri_of_.size()) - dead;
  r.mesh.vertices.reserve(kept_v);
  r.source_vertex.reserve(kept_v);
  r.mesh.triangles.reserve(kept_f);
  r.parent_triangle.reserve(kept_f);
  r.changed.reserve(kept_f);
  std::vector<int32_t> map(given, -1);  // given vertex -> output vertex
  std::vector<int32_t> out_of(static_cast<size_t>(nl), -1);  // copy vertex -> output vertex
  for (size_t g = 0; g < given; ++g) {
    const int32_t l = local_[g];
    if (l >= 0 && merged_into_[l] >= 0) continue;
    const auto o = static_cast<int32_t>(r.mesh.vertices.size());
    map[g] = o;
    if (l >= 0) {
      out_of[l] = o;
      r.mesh.vertices.push_back(v_[l]);
      if (moved_[l]) {
        ++stats_.smoothed_vertices;
        stats_.max_displacement = std::max(stats_.max_displacement, (v_[l] - m.vertices[g]).norm());
      }
    } else {
      r.mesh.vertices.push_back(m.vertices[g]);
    }
    r.source_vertex.push_back(static_cast<int32_t>(g));
  }
  for (int32_t l = copied; l < nl; ++l) {  // Steiner points come last
    if (merged_into_[l] >= 0) continue;
    out_of[l] = static_cast<int32_t>(r.mesh.vertices.size());
    r.mesh.vertices.push_back(v_[l]);
    r.source_vertex.push_back(-1);
    if (moved_[l]) ++stats_.smoothed_vertices;  // (none: a Steiner point is never moved)
  }
  for (int32_t l = 0; l < nl; ++l) {
    if (merged_into_[l] < 0) continue;
    int32_t c = merged_into_[l];
    while (merged_into_[c] >= 0) c = merged_into_[c];
    out_of[l] = out_of[c];
    if (l < copied) map[vertex_of_[l]] = out_of[c];
  }
  size_t next = 0;  // the next copied triangle, in tri_of_
  auto copy_triangle = [&](size_t l) {
    if (!alive_[l]) return;
    const Tri& tri = f_[l];
    r.mesh.triangles.push_back({out_of[tri[0]], out_of[tri[1]], out_of[tri[2]]});
    r.parent_triangle.push_back(parent_[l]);
    r.changed.push_back(changed_[l]);
  };
  for (size_t t = 0; t < static_cast<size_t>(given_triangles_); ++t) {
    if (next < tri_of_.size() && static_cast<size_t>(tri_of_[next]) == t) {
      copy_triangle(next++);
      continue;
    }
    const Tri& tri = m.triangles[t];
    r.mesh.triangles.push_back({map[tri[0]], map[tri[1]], map[tri[2]]});
    r.parent_triangle.push_back((*in_.parent_triangle)[t]);
    r.changed.push_back(0);
  }
  for (size_t l = tri_of_.size(); l < f_.size(); ++l) copy_triangle(l);
  r.vertex_map = std::move(map);
  stats_.volume_after = signed_volume(r.mesh);
  r.stats = stats_;
  return r;
}

double signed_volume(const Tow& tow) {
  if (tow.vertices.empty()) return 0;
  // About vertex 0, taken through a corner p (vertex 0 itself when a
  // triangle uses it, else triangle 0's first corner):
  //   det(a - o, b - o, c - o) = det(a - p, b - p, c - p) + (p - o) . N,
  // N = (b - a) x (c - a). An unused vertex 0 can lie anywhere: a stray
  // point at the origin of a model at 1e5 took the direct sums' digits (a
  // relative volume change of 3.4 reported for one of 2e-4); the sum of N is
  // zero but for rounding on a closed mesh.
  const bool zero_used = std::any_of(tow.triangles.begin(), tow.triangles.end(),
                                     [](const Tri& t) { return t[0] == 0 || t[1] == 0 || t[2] == 0; });
  const Vec3 o = tow.vertices[0];
  const Vec3 p = zero_used || tow.triangles.empty() ? o : tow.vertices[tow.triangles[0][0]];
  double s = 0;
  Vec3 n = Vec3::Zero();
  for (const Tri& t : tow.triangles) {
    const Vec3 &a = tow.vertices[t[0]], &b = tow.vertices[t[1]], &c = tow.vertices[t[2]];
    s += (a - p).dot((b - p).cross(c - p));
    if (!zero_used) n += (b - a).cross(c - a);
  }
  if (!zero_used) s += (p - o).dot(n);
  return s / 6.0;
}

MeshImprover::MeshImprover(const ImproveInput& in, const ImproveOptions& opt) {
  if (!in.mesh) throw Error("improve: no mesh");
  work_ = std::make_unique<Work>(in, opt);
}
MeshImprover::~MeshImprover() = default;
MeshImprover::MeshImprover(MeshImprover&&) noexcept = default;
MeshImprover& MeshImprover::operator=(MeshImprover&&) noexcept = default;

// (The public members take and give the given mesh's numbering; the copy
// has its own, core/improve_work.h.)
CollapseEval MeshImprover::evaluate_curve_collapse(int32_t v, int32_t c) {
  CollapseEval e;
  const int32_t lv = in_range(v) ? work_->to_local(v) : -1, lc = in_range(c) ? work_->to_local(c) : -1;
  if (lv < 0 || lc < 0 || !work_->is_locked(lv) || !work_->evaluate_collapse(lv, lc, e)) e = CollapseEval();
  return e;
}
bool MeshImprover::curve_collapse(int32_t v, int32_t c, bool rounding) {
  const int32_t lv = in_range(v) ? work_->to_local(v) : -1, lc = in_range(c) ? work_->to_local(c) : -1;
  return lv >= 0 && lc >= 0 && work_->curve_collapse(lv, lc, rounding);
}
std::vector<int32_t> MeshImprover::closed_neighbourhood(int32_t v) {
  const int32_t l = in_range(v) ? work_->to_local(v) : -1;
  if (l < 0) return {};
  std::vector<int32_t> out = work_->closed_neighbourhood(l);
  for (int32_t& x : out) x = work_->to_given(x);  // (still sorted: the numbering keeps the order)
  return out;
}
std::vector<int32_t> MeshImprover::star(int32_t v) {
  const int32_t l = in_range(v) ? work_->to_local(v) : -1;
  if (l < 0) return {};
  std::vector<int32_t> out = work_->star(l);
  for (int32_t& t : out) t = work_->to_given_triangle(t);
  return out;
}
double MeshImprover::mean_free_edge(int32_t v) {
  const int32_t l = in_range(v) ? work_->to_local(v) : -1;
  return l >= 0 ? work_->mean_free_edge(l) : 0;  // (a vertex not copied is not complete: 0 as before)
}
Vec3 MeshImprover::position(int32_t v) const {
  const int32_t l = work_->to_local(v);
  if (l >= 0) return work_->position(l);
  return in_range(v) ? work_->given_vertex(v) : Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
}
double MeshImprover::volume_room() const { return work_->volume_room(); }
double MeshImprover::diagonal() const { return work_->diagonal(); }
bool MeshImprover::in_range(int32_t v) const { return v >= 0 && v < work_->num_vertices(); }

void MeshImprover::prepare(const ImproveOptions& opt) {
  work_->merge_coincident();
  if (opt.snap) work_->snap_pass();
}

void MeshImprover::improve(const ImproveOptions& opt) {
  prepare(opt);
  // Before flips and moves: the input triangles' regions are still flat.
  if (opt.refine) work_->refine_pass();
  if (opt.flip) work_->flip_pass();
  if (opt.smooth) work_->smooth_pass();
  if (opt.flip && opt.smooth) work_->flip_pass();
  if (opt.snap && opt.final_snap && (opt.flip || opt.smooth)) {
    work_->snap_pass();
    if (opt.flip) work_->flip_pass();
  }
  if (opt.refine && opt.final_refine && (opt.flip || opt.smooth)) {
    work_->refine_pass(/*final=*/true);
    if (opt.flip) work_->flip_pass();
  }
}

ImproveResult MeshImprover::finish() { return work_->finish(); }

}  // namespace rve
