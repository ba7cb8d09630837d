// Internal to core/improve.cpp and core/refine.cpp: the editable mesh of
// MeshImprover (MeshImprover::Work) and the small geometric helpers both
// files use. Not part of the core interface; include core/improve.h instead.
#pragma once

#include "core/improve.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <numbers>
#include <span>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace rve::improve_detail {

inline constexpr double kPi = std::numbers::pi;

// Smallest interior angle (radians); 0 for a zero-area triangle.
// The angle opposite the shortest side, one arctangent.
inline double min_angle(const Vec3& p, const Vec3& q, const Vec3& r) {
  const Vec3 a = q - p, b = r - q, c = p - r;
  const double cr = a.cross(-c).norm();
  if (!(cr > 0)) return 0;
  const double la = a.squaredNorm(), lb = b.squaredNorm(), lc = c.squaredNorm();
  // Side a = pq is opposite r, b = qr opposite p, c = rp opposite q.
  if (la <= lb && la <= lc) return std::atan2(cr, -b.dot(c));
  if (lb <= lc) return std::atan2(cr, -a.dot(c));
  return std::atan2(cr, -a.dot(b));
}

inline Vec3 normal(const Vec3& p, const Vec3& q, const Vec3& r) { return (q - p).cross(r - p); }

// How far a triangle's smallest angle falls short of 30 degrees (radians):
// summed over a star, the measure a collapse must lower.
inline constexpr double kDeficitAngle = kPi / 6;
inline double deficit(double angle) { return angle < kDeficitAngle ? kDeficitAngle - angle : 0.0; }

// Below this smallest angle a triangle's normal direction is not trusted.
inline constexpr double kConditionedAngle = kPi / 36;  // 5 degrees


// Flips and moves are only tried where a triangle has a smallest angle under
// 25 degrees: elsewhere they rarely pay, and most of the ring is like that.
// Tested without an arctangent: sin(min angle) = 2A / (product of the two
// longer sides).
inline constexpr double kWorkSine = 0.42261826174069944;  // sin(25 degrees)
inline bool is_poor(const Vec3& p, const Vec3& q, const Vec3& r) {
  const double a = (q - p).norm(), b = (r - q).norm(), c = (p - r).norm();
  const double two_area = (q - p).cross(r - p).norm();
  const double lo = std::min({a, b, c});
  const double prod = lo == a ? b * c : lo == b ? a * c : a * b;
  return two_area < kWorkSine * prod;
}

// The cosine of the angle between n and m (-1 when either is zero).
inline double cos_between(const Vec3& n, const Vec3& m) {
  const double nn = n.norm(), mm = m.norm();
  return nn > 0 && mm > 0 ? n.dot(m) / (nn * mm) : -1.0;
}

// n' within `cos_turn` of n (both non-zero).
inline bool within_turn(const Vec3& n, const Vec3& m, double cos_turn) {
  const double nn = n.norm(), mm = m.norm();
  return nn > 0 && mm > 0 && n.dot(m) > cos_turn * nn * mm;
}

inline uint64_t edge_key(int32_t u, int32_t w) {
  if (u > w) std::swap(u, w);
  return (static_cast<uint64_t>(static_cast<uint32_t>(u)) << 32) | static_cast<uint32_t>(w);
}

// A set of edge keys (edge_key: two non-negative indices, so never the two
// reserved values below): open addressing with linear probing, tombstones
// for erased keys, grown to keep at most half the slots used. Only
// membership is asked (no iteration), so its layout cannot reach any result.
// The chain edges are looked up by nearly every operation of the stage:
// std::unordered_set's node lookups were 2.5 % of the default pipeline.
class EdgeSet {
 public:
  bool contains(uint64_t k) const {
    if (slots_.empty()) return false;
    for (size_t i = mix(k) & mask_;; i = (i + 1) & mask_) {
      if (slots_[i] == k) return true;
      if (slots_[i] == kEmpty) return false;
    }
  }
  // Whether k was new.
  bool insert(uint64_t k) {
    if (2 * (used_ + 1) > slots_.size()) grow();
    size_t tomb = SIZE_MAX;
    for (size_t i = mix(k) & mask_;; i = (i + 1) & mask_) {
      if (slots_[i] == k) return false;
      if (slots_[i] == kTomb && tomb == SIZE_MAX) tomb = i;
      if (slots_[i] == kEmpty) {
        if (tomb != SIZE_MAX) {
          slots_[tomb] = k;  // (a tombstone reused: `used_` counts it already)
        } else {
          slots_[i] = k;
          ++used_;
        }
        ++size_;
        return true;
      }
    }
  }
  // Whether k was there.
  bool erase(uint64_t k) {
    if (slots_.empty()) return false;
    for (size_t i = mix(k) & mask_;; i = (i + 1) & mask_) {
      if (slots_[i] == k) {
        slots_[i] = kTomb;
        --size_;
        return true;
      }
      if (slots_[i] == kEmpty) return false;
    }
  }
  bool empty() const { return size_ == 0; }
  size_t size() const { return size_; }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0}, kTomb = ~uint64_t{0} - 1;
  static size_t mix(uint64_t k) { return static_cast<size_t>(fmix64(k)); }
  void grow() {
    std::vector<uint64_t> old;
    old.swap(slots_);
    // Room for twice the live keys (at least 16 slots); tombstones go.
    size_t n = 16;
    while (n < 4 * (size_ + 1)) n *= 2;
    slots_.assign(n, kEmpty);
    mask_ = n - 1;
    used_ = size_ = 0;
    for (uint64_t k : old) {
      if (k != kEmpty && k != kTomb) insert(k);
    }
  }
  std::vector<uint64_t> slots_;
  size_t mask_ = 0;
  size_t used_ = 0;  // slots holding a key or a tombstone
  size_t size_ = 0;  // keys
};

inline int corner_of(const Tri& t, int32_t v) { return t[0] == v ? 0 : t[1] == v ? 1 : t[2] == v ? 2 : -1; }

// Vertex-to-triangle lists in one arena: each list has room for a few more
// entries than it starts with and moves to the end of the arena, with twice
// the room, when it fills up (one allocation instead of one per vertex; the
// order of entries is kept, so results do not change).
class IncidenceLists {
 public:
  void reset(const std::vector<int32_t>& counts) {
    const size_t n = counts.size();
    begin_.resize(n);
    size_.assign(n, 0);
    cap_.resize(n);
    size_t total = 0;
    for (size_t i = 0; i < n; ++i) {
      begin_[i] = total;
      cap_[i] = counts[i] + kSlack;
      total += cap_[i];
    }
    data_.assign(total, -1);
  }
  std::span<int32_t> operator[](int32_t i) { return {data_.data() + begin_[i], static_cast<size_t>(size_[i])}; }
  void push(int32_t i, int32_t t) {
    if (size_[i] == cap_[i]) {
      const size_t at = data_.size();
      data_.resize(at + 2 * static_cast<size_t>(cap_[i]), -1);
      std::copy_n(data_.begin() + static_cast<std::ptrdiff_t>(begin_[i]), size_[i], data_.begin() + static_cast<std::ptrdiff_t>(at));
      begin_[i] = at;
      cap_[i] *= 2;
    }
    data_[begin_[i] + size_[i]++] = t;
  }
  void remove(int32_t i, int32_t t) {
    int32_t* b = data_.data() + begin_[i];
    int32_t* e = b + size_[i];
    int32_t* p = std::find(b, e, t);
    if (p == e) return;
    std::copy(p + 1, e, p);
    --size_[i];
  }
  void clear(int32_t i) { size_[i] = 0; }
  // A new, empty list at the end of the arena; returns its index.
  int32_t add_list() {
    begin_.push_back(data_.size());
    size_.push_back(0);
    cap_.push_back(2 * kSlack);
    data_.resize(data_.size() + 2 * kSlack, -1);
    return static_cast<int32_t>(begin_.size()) - 1;
  }

 private:
  static constexpr int32_t kSlack = 6;
  std::vector<int32_t> data_;
  std::vector<size_t> begin_;
  std::vector<int32_t> size_, cap_;
};

}  // namespace rve::improve_detail

namespace rve {

class MeshImprover::Work {

 public:
  Work(const ImproveInput& in, const ImproveOptions& opt);

  // ignore_frozen: a merge at rounding distance (a geometric no-op) may
  // touch frozen vertices.
  bool evaluate_collapse(int32_t v, int32_t c, CollapseEval& e, bool ignore_frozen = false);
  bool curve_collapse(int32_t v, int32_t c, bool ignore_frozen = false);
  double mean_free_edge(int32_t v);
  const Vec3& position(int32_t v) const { return v_[v]; }
  // The copy's numbering (see the constructor): copy vertex l of a given
  // vertex g, or of Steiner point k (numbered after the given vertices,
  // given_vertices_ + k, in ImproveResult and the snaps); -1 for a vertex
  // not in the copy.
  int32_t to_local(int32_t g) const {
    if (g < 0) return -1;
    if (g < given_vertices_) return local_[g];
    const int64_t l = int64_t{g} - given_vertices_ + static_cast<int64_t>(vertex_of_.size());
    return l < static_cast<int64_t>(v_.size()) ? static_cast<int32_t>(l) : -1;
  }
  int32_t to_given(int32_t l) const {
    const auto n = static_cast<int32_t>(vertex_of_.size());
    return l < n ? vertex_of_[l] : given_vertices_ + (l - n);
  }
  int32_t to_given_triangle(int32_t l) const {
    const auto n = static_cast<int32_t>(tri_of_.size());
    return l < n ? tri_of_[l] : given_triangles_ + (l - n);
  }
  // A given vertex's position in the given mesh (copy vertex l, not a Steiner point).
  const Vec3& given_position(int32_t l) const { return in_.mesh->vertices[vertex_of_[l]]; }
  bool is_locked(int32_t v) const { return locked_[v] != 0; }
  double volume_room() const { return vol_budget_ - vol_used_; }
  double diagonal() const { return diagonal_; }
  // Vertices in the given numbering: the given ones, then the Steiner points.
  int32_t num_vertices() const { return given_vertices_ + static_cast<int32_t>(v_.size() - vertex_of_.size()); }
  const Vec3& given_vertex(int32_t g) const { return in_.mesh->vertices[g]; }
  std::vector<int32_t> star(int32_t v) {
    std::vector<int32_t> out;
    if (merged_into_[v] >= 0 || !complete(v)) return out;
    for (int32_t t : inc(v)) {
      if (alive_[t]) out.push_back(t);
    }
    std::sort(out.begin(), out.end());
    return out;
  }
  std::vector<int32_t> closed_neighbourhood(int32_t v) {
    std::vector<int32_t> out;
    if (v < 0 || v >= static_cast<int32_t>(v_.size()) || merged_into_[v] >= 0 || !complete(v)) return out;
    neighbours(v, out);
    out.push_back(v);
    std::sort(out.begin(), out.end());
    return out;
  }
  void snap_pass();
  void merge_coincident();
  void flip_pass();
  void smooth_pass();
  // core/refine.cpp; final: the pass after the flips and moves (its wider
  // plane tolerance, kFinalPlaneTol).
  void refine_pass(bool final = false);
  void refine_seeds(const std::vector<int32_t>& seeds, double plane_tol);
  bool is_below(int32_t t, double sine_lim) const;
  ImproveResult finish();

 private:
  const ImproveInput& in_;
  const ImproveOptions& opt_;
  const double cos_turn_;
  std::vector<Vec3> v_;
  std::vector<Tri> f_;
  std::vector<int32_t> parent_;
  std::vector<char> alive_, changed_, locked_, frozen_, v1_, moved_;
  std::vector<char> no_outward_, shifted_out_;  // #V: ImproveInput::no_outward; moved with an outward shift
  std::vector<int32_t> merged_into_, slot_;
  // The copy of the ring (the constructor): given vertex g is copy vertex
  // local_[g] (-1: not copied), copy vertex l < #vertex_of_ given vertex
  // vertex_of_[l]; copy triangle l < #tri_of_ given triangle tri_of_[l].
  // Both ascending; Steiner points and new triangles come after them.
  std::vector<int32_t> local_, vertex_of_, tri_of_;
  int32_t given_vertices_ = 0, given_triangles_ = 0;
  improve_detail::IncidenceLists inc_;
  improve_detail::EdgeSet locked_edges_;
  improve_detail::EdgeSet ear_edges_;                // ImproveInput::ear_edges, renamed by curve merges
  std::vector<std::array<int32_t, 3>> partner_ears_;  // ImproveInput::partner_ears, likewise
  std::unordered_map<int32_t, std::vector<int32_t>> ears_at_;  // vertex -> partner_ears_ entries
  double vol_budget_ = 0, vol_used_ = 0;    // |volume change| allowed and spent (snaps and merges)
  double move_budget_ = 0, move_used_ = 0;  // the same for the smoothing's moves
  double flip_budget_ = 0, flip_used_ = 0;  // the same for the free-edge flips
  double diagonal_ = 0;  // the given mesh's box diagonal (MeshImprover::diagonal)
  // try_move's star: a triangle, its normal (its input triangle's where it
  // has none) and its input triangle's normal.
  struct StarTri {
    int32_t t;
    Vec3 n_old, n_parent;
  };
  std::vector<StarTri> star_;
  std::vector<std::array<int32_t, 3>> snaps_;  // (v, c, pass) made (ImproveResult::snaps)
  int32_t snap_passes_ = 0;                    // snap passes run so far
  ImproveStats stats_;

  bool complete(int32_t v) const { return slot_[v] >= 0; }
  // Triangle (a, b, c) has two or three curve edges (ImproveOptions::keep_crossings).
  bool curve_ear(int32_t a, int32_t b, int32_t c) const {
    return (is_locked_edge(a, b) ? 1 : 0) + (is_locked_edge(b, c) ? 1 : 0) + (is_locked_edge(c, a) ? 1 : 0) >= 2;
  }
  // The same for a snap: an ear counts unless all its curve edges are ear
  // edges (ImproveInput::ear_edges) and it is no partner ear.
  bool snap_ear(int32_t a, int32_t b, int32_t c) const;
  bool editable(int32_t v) const {
    return v1_[v] && !locked_[v] && frozen_[v] != kFrozen && merged_into_[v] < 0;
  }
  std::span<int32_t> inc(int32_t v) { return inc_[slot_[v]]; }
  void push_inc(int32_t v, int32_t t) { inc_.push(slot_[v], t); }
  void remove_inc(int32_t v, int32_t t) { inc_.remove(slot_[v], t); }
  // Flips edge (u, w) of triangles t1 = (u, w, x), t2 = (w, u, y) into
  // t1 = (u, y, x), t2 = (y, w, x): triangles, incidences, changed flags and
  // the flip count (the callers check the flip first).
  void apply_flip(int32_t t1, int32_t t2, int32_t u, int32_t w, int32_t x, int32_t y) {
    f_[t1] = {u, y, x};
    f_[t2] = {y, w, x};
    remove_inc(w, t1);
    push_inc(y, t1);
    remove_inc(u, t2);
    push_inc(x, t2);
    changed_[t1] = changed_[t2] = 1;
    ++stats_.flips;
  }
  Vec3 parent_normal(int32_t t) const {
    const Tow& src = *in_.input;
    const Tri& p = src.triangles[parent_[t]];
    return improve_detail::normal(src.vertices[p[0]], src.vertices[p[1]], src.vertices[p[2]]);
  }
  // Both ends of a locked edge are locked (checked on construction, kept by
  // the curve collapses): most questions end before the hash lookup.
  bool is_locked_edge(int32_t u, int32_t w) const {
    return locked_[u] && locked_[w] && locked_edges_.contains(improve_detail::edge_key(u, w));
  }
  // Signed volume of triangle (p, q, r) about `o` (times 6).
  static double vol6(const Vec3& o, const Vec3& p, const Vec3& q, const Vec3& r) {
    return (p - o).dot((q - o).cross(r - o));
  }
  bool within_budget(double dv) const { return vol_used_ + std::abs(dv) <= vol_budget_; }
  // The alive triangles at edge (u, w); u complete.
  int tris_of_edge(int32_t u, int32_t w, int32_t out[3]);
  // Neighbours of v from its star, sorted, and whether the star is a disk
  // (every edge at v in exactly two triangles).
  bool neighbours(int32_t v, std::vector<int32_t>& nb);
  double mean_other_edge(int32_t v, int32_t c, const std::vector<int32_t>& nb) const;
  bool try_collapse(int32_t v, int32_t c);
  void apply_collapse(int32_t v, int32_t c, double dvolume);
  bool try_flip(int32_t u, int32_t w, std::deque<uint64_t>& queue);
  bool try_move(int32_t v);
  // Refinement (core/refine.cpp): see there.
  struct Plane;
  int32_t add_vertex(const Vec3& p);
  int32_t add_triangle(const Tri& t, int32_t parent);
  bool in_plane(int32_t t, const Plane& pl) const;
  bool insert_in(int32_t t, const Plane& pl, double min_edge, std::vector<int32_t>& bad);
  bool insert_apex(int32_t t, const Plane& pl, std::vector<int32_t>& bad);
  void place(const Vec3& p, int32_t host, int first, const Plane& pl, std::vector<int32_t>& bad);
  void split_triangle(int32_t t, int32_t s);
  void delaunay_flips(int32_t s, const Plane& pl, std::vector<uint64_t>& stack);
  // The refinement of one seed is tentative: the given triangles it changed
  // (index, old corners, old changed flag) are kept, and it is undone unless
  // it pays.
  struct Touched {
    int32_t t;
    Tri old;
    char changed;
  };
  std::vector<Touched> touched_;
  std::vector<char> is_touched_;  // #F at the start of the seed
  size_t seed_nf_ = 0;            // triangles before the seed's refinement
  void touch(int32_t t);
  void undo_refinement(size_t nf, size_t nv, int64_t flips, double flip_used);
  std::vector<int32_t> nb_, nb2_;
};

}  // namespace rve
