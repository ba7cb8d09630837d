#include "core/resolve.h"

#include "core/edge_map.h"
#include "core/validate.h"

#include <algorithm>
#include <cstring>

namespace rve {

namespace {

// Chain c of one side as a span of vertices.
std::span<const int32_t> chain_of(const PairConstraints& c, int side, size_t k) {
  const auto& off = side == 0 ? c.chain_offsets_a : c.chain_offsets_b;
  const auto& v = side == 0 ? c.chain_a : c.chain_b;
  return {v.data() + off[k], static_cast<size_t>(off[k + 1] - off[k])};
}

bool same_bits(const Vec3& p, const Vec3& q) { return std::memcmp(p.data(), q.data(), sizeof(double) * 3) == 0; }

std::string pair_name(const PairConstraints& c, const Tow& a, const Tow& b) {
  return "pair (" + std::to_string(c.tow_a) + " '" + a.name + "', " + std::to_string(c.tow_b) + " '" +
         b.name + "')";
}

// Checks the structure of c against the two meshes: offsets, indices in range.
std::string check_constraints(const PairConstraints& c, const Tow& a, const Tow& b) {
  const size_t nc = c.num_curves();
  for (int side = 0; side < 2; ++side) {
    const auto& off = side == 0 ? c.chain_offsets_a : c.chain_offsets_b;
    const auto& v = side == 0 ? c.chain_a : c.chain_b;
    const auto nv = static_cast<int64_t>((side == 0 ? a : b).vertices.size());
    if (off.size() != nc + 1 || off.front() != 0 || off.back() != static_cast<int64_t>(v.size())) {
      return "chain offsets of side " + std::to_string(side) + " do not match the chains";
    }
    for (size_t k = 0; k < nc; ++k) {
      if (off[k] > off[k + 1]) return "chain offsets of side " + std::to_string(side) + " decrease";
    }
    for (int32_t x : v) {
      if (x < 0 || x >= nv) return "chain vertex " + std::to_string(x) + " out of range";
    }
  }
  for (const auto& p : c.vertex_pairs) {
    if (p[0] < 0 || p[0] >= static_cast<int64_t>(a.vertices.size()) || p[1] < 0 ||
        p[1] >= static_cast<int64_t>(b.vertices.size())) {
      return "vertex pair out of range";
    }
    if (!same_bits(a.vertices[p[0]], b.vertices[p[1]])) {
      return "vertex pair (" + std::to_string(p[0]) + ", " + std::to_string(p[1]) +
             ") has different coordinates";
    }
  }
  return {};
}

}  // namespace

std::vector<std::array<int32_t, 2>> chain_edges(const PairConstraints& c, int side) {
  std::vector<std::array<int32_t, 2>> e;
  for (size_t k = 0; k < c.num_curves(); ++k) {
    const auto ch = chain_of(c, side, k);
    const size_t n = ch.size();
    if (n < 2) continue;
    const size_t m = c.chain_closed[k] ? n : n - 1;
    for (size_t i = 0; i < m; ++i) {
      const int32_t u = ch[i], v = ch[(i + 1) % n];
      if (u != v) e.push_back({std::min(u, v), std::max(u, v)});
    }
  }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

std::vector<int32_t> chain_vertices(const PairConstraints& c, int side) {
  std::vector<int32_t> v = side == 0 ? c.chain_a : c.chain_b;
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

Patches compute_patches(const Tow& tow, std::span<const std::array<int32_t, 2>> cut_edges) {
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  const EdgeMap em(tow.triangles, static_cast<int32_t>(tow.vertices.size()));
  const auto edges = em.edges();
  std::vector<uint8_t> cut(em.num_edges(), 0);
  Patches p;
  for (const auto& ce : cut_edges) {
    const auto it = std::lower_bound(edges.begin(), edges.end(), ce);
    if (it == edges.end() || *it != ce) {
      ++p.missing_cut_edges;
      continue;
    }
    cut[it - edges.begin()] = 1;
  }
  p.patch.assign(nf, -1);
  std::vector<int32_t> stack;
  for (int32_t seed = 0; seed < nf; ++seed) {
    if (p.patch[seed] >= 0) continue;
    const int32_t id = p.count++;
    p.first_triangle.push_back(seed);
    p.has_cut_edge.push_back(0);
    p.patch[seed] = id;
    stack.push_back(seed);
    while (!stack.empty()) {
      const int32_t f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int32_t e = em.edge_of(3 * f + k);
        if (e < 0) continue;
        if (cut[e]) {
          p.has_cut_edge[id] = 1;
          continue;
        }
        for (int32_t h : em.half_edges(e)) {
          const int32_t g = EdgeMap::face(h);
          if (p.patch[g] < 0) {
            p.patch[g] = id;
            stack.push_back(g);
          }
        }
      }
    }
  }
  return p;
}

const char* patch_side_name(PatchSide s) {
  switch (s) {
    case PatchSide::kOutside: return "outside";
    case PatchSide::kInside: return "inside";
    case PatchSide::kUndecided: return "undecided";
  }
  return "?";
}

PatchClassification classify_patches(const Tow& tow, const Patches& patches,
                                     std::span<const uint8_t> on_curve, const Tow& other,
                                     const TriangleTree& other_tree) {
  PatchClassification r;
  r.side.assign(patches.count, PatchSide::kUndecided);
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  // Triangles of each patch in index order (CSR by a counting sort).
  std::vector<int32_t> off(patches.count + 1, 0), tri(nf);
  for (int32_t f = 0; f < nf; ++f) ++off[patches.patch[f] + 1];
  for (int32_t i = 0; i < patches.count; ++i) off[i + 1] += off[i];
  {
    std::vector<int32_t> at(off.begin(), off.end() - 1);
    for (int32_t f = 0; f < nf; ++f) tri[at[patches.patch[f]]++] = f;
  }
  const Box3 ob = other.bounds();
  std::vector<uint8_t> tried(tow.vertices.size(), 0);
  for (int32_t id = 0; id < patches.count; ++id) {
    Box3 pb;
    for (int32_t i = off[id]; i < off[id + 1]; ++i) {
      for (int32_t v : tow.triangles[tri[i]]) pb.extend(tow.vertices[v]);
    }
    if (!pb.overlaps(ob)) {  // exact: box corners are vertex coordinates
      r.side[id] = PatchSide::kOutside;
      ++r.box_outside;
      continue;
    }
    PatchSide side = PatchSide::kUndecided;
    auto test = [&](const Vec3& q) {
      ++r.ray_tests;
      const PointSide s = classify_point(other, other_tree, q);
      if (s == PointSide::kInside) side = PatchSide::kInside;
      if (s == PointSide::kOutside) side = PatchSide::kOutside;
    };
    // Vertices are marked as tried so each is tested once; patches of one
    // tow share only chain vertices, which are never tried.
    for (int32_t i = off[id]; i < off[id + 1] && side == PatchSide::kUndecided; ++i) {
      for (int32_t v : tow.triangles[tri[i]]) {
        if (on_curve[v] || tried[v]) continue;
        tried[v] = 1;
        test(tow.vertices[v]);
        if (side != PatchSide::kUndecided) break;
      }
    }
    for (int32_t i = off[id]; i < off[id + 1] && side == PatchSide::kUndecided; ++i) {
      const Tri& t = tow.triangles[tri[i]];
      ++r.centroid_tests;
      test((tow.vertices[t[0]] + tow.vertices[t[1]] + tow.vertices[t[2]]) / 3.0);
    }
    r.side[id] = side;
  }
  return r;
}

const char* resolve_status_name(ResolveStatus s) {
  switch (s) {
    case ResolveStatus::kResolved: return "resolved";
    case ResolveStatus::kUnsharedChain: return "unshared_chain";
    case ResolveStatus::kBadConstraints: return "bad_constraints";
    case ResolveStatus::kUndecidedPatch: return "undecided_patch";
    case ResolveStatus::kInvalidResult: return "invalid_result";
  }
  return "?";
}

PriorityResult resolve_priority(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                                int winner_side) {
  PriorityResult r;
  const int ws = winner_side == 0 ? 0 : 1, ls = 1 - ws;
  const Tow& w = ws == 0 ? tow_a : tow_b;
  const Tow& l = ws == 0 ? tow_b : tow_a;
  r.winner = ws == 0 ? c.tow_a : c.tow_b;
  r.loser = ws == 0 ? c.tow_b : c.tow_a;
  const std::string who = pair_name(c, tow_a, tow_b);
  auto fail = [&](ResolveStatus s, const std::string& m) {
    r.status = s;
    r.message = who + ": " + m;
    r.mesh = {};
    r.source_vertex.clear();
    r.source_triangle.clear();
    r.interface_pairs.clear();
    r.volume_after = r.overlap_volume = 0;
    return r;
  };
  for (const Tow* t : {&tow_a, &tow_b}) {
    const auto nv = static_cast<int64_t>(t->vertices.size());
    for (const Tri& f : t->triangles) {
      for (int32_t v : f) {
        if (v < 0 || v >= nv) return fail(ResolveStatus::kBadConstraints, "tow '" + t->name + "' has a triangle index out of range");
      }
    }
  }
  r.volume_before = validate_tow(l).volume;
  if (std::string e = check_constraints(c, tow_a, tow_b); !e.empty()) {
    return fail(ResolveStatus::kBadConstraints, e);
  }
  if (c.unshared_a != 0 || c.unshared_b != 0) {
    return fail(ResolveStatus::kUnsharedChain,
                std::to_string(c.unshared_a) + " chain vertices of tow " + std::to_string(c.tow_a) +
                    " and " + std::to_string(c.unshared_b) + " of tow " + std::to_string(c.tow_b) +
                    " are not shared (curves of other pairs cross this pair's curves on a triangle); "
                    "priority needs every chain vertex shared");
  }
  // Winner vertex -> loser vertex along the chains.
  std::vector<int32_t> w_to_l(w.vertices.size(), -1);
  for (const auto& p : c.vertex_pairs) w_to_l[p[ws]] = p[ls];
  for (int32_t v : chain_vertices(c, ws)) {
    if (w_to_l[v] < 0) {
      return fail(ResolveStatus::kUnsharedChain, "chain vertex " + std::to_string(v) + " of tow " +
                                                     std::to_string(r.winner) + " is in no vertex pair");
    }
  }

  const auto ew = chain_edges(c, ws), el = chain_edges(c, ls);
  const Patches pw = compute_patches(w, ew), pl = compute_patches(l, el);
  if (pw.missing_cut_edges || pl.missing_cut_edges) {
    return fail(ResolveStatus::kBadConstraints,
                std::to_string(pw.missing_cut_edges + pl.missing_cut_edges) + " chain edges are no mesh edges");
  }
  r.patches_winner = pw.count;
  r.patches_loser = pl.count;
  std::vector<uint8_t> on_w(w.vertices.size(), 0), on_l(l.vertices.size(), 0);
  for (int32_t v : ws == 0 ? c.chain_a : c.chain_b) on_w[v] = 1;
  for (int32_t v : ls == 0 ? c.chain_a : c.chain_b) on_l[v] = 1;
  const TriangleTree tw = build_triangle_tree(w), tl = build_triangle_tree(l);
  const PatchClassification cw = classify_patches(w, pw, on_w, l, tl);
  const PatchClassification cl = classify_patches(l, pl, on_l, w, tw);
  r.ray_tests = cw.ray_tests + cl.ray_tests;
  for (const auto* cls : {&cw, &cl}) {
    for (size_t i = 0; i < cls->side.size(); ++i) {
      if (cls->side[i] == PatchSide::kUndecided) {
        const bool is_w = cls == &cw;
        const Patches& pp = is_w ? pw : pl;
        return fail(ResolveStatus::kUndecidedPatch,
                    "the patch of tow " + std::to_string(is_w ? r.winner : r.loser) + " at triangle " +
                        std::to_string(pp.first_triangle[i]) + " could not be classified");
      }
    }
  }
  int64_t cavities = 0;
  for (int32_t i = 0; i < pw.count; ++i) {
    if (cw.side[i] == PatchSide::kInside) ++r.inside_winner, cavities += !pw.has_cut_edge[i];
  }
  for (int32_t i = 0; i < pl.count; ++i) r.inside_loser += cl.side[i] == PatchSide::kInside;

  // Loser vertices: those of kept triangles and the chain partners of
  // borrowed winner vertices, ascending; then the other winner vertices.
  std::vector<uint8_t> keep(l.triangles.size()), borrow(w.triangles.size());
  for (size_t f = 0; f < l.triangles.size(); ++f) keep[f] = cl.side[pl.patch[f]] == PatchSide::kOutside;
  for (size_t f = 0; f < w.triangles.size(); ++f) borrow[f] = cw.side[pw.patch[f]] == PatchSide::kInside;
  std::vector<int32_t> lmap(l.vertices.size(), -1), wmap(w.vertices.size(), -1);
  for (size_t f = 0; f < l.triangles.size(); ++f) {
    if (!keep[f]) continue;
    for (int32_t v : l.triangles[f]) lmap[v] = 0;
  }
  for (size_t f = 0; f < w.triangles.size(); ++f) {
    if (!borrow[f]) continue;
    for (int32_t v : w.triangles[f]) {
      wmap[v] = 0;
      if (w_to_l[v] >= 0) lmap[w_to_l[v]] = 0;
    }
  }
  r.mesh.name = l.name;
  for (size_t v = 0; v < l.vertices.size(); ++v) {
    if (lmap[v] < 0) continue;
    lmap[v] = static_cast<int32_t>(r.mesh.vertices.size());
    r.mesh.vertices.push_back(l.vertices[v]);
    r.source_vertex.push_back(static_cast<int32_t>(v));
  }
  for (size_t v = 0; v < w.vertices.size(); ++v) {
    if (wmap[v] < 0) continue;
    if (w_to_l[v] >= 0) {
      wmap[v] = lmap[w_to_l[v]];
    } else {
      wmap[v] = static_cast<int32_t>(r.mesh.vertices.size());
      r.mesh.vertices.push_back(w.vertices[v]);
      r.source_vertex.push_back(-1 - static_cast<int32_t>(v));
    }
    r.interface_pairs.push_back({static_cast<int32_t>(v), wmap[v]});
  }
  for (size_t f = 0; f < l.triangles.size(); ++f) {
    if (!keep[f]) {
      ++r.removed_triangles;
      continue;
    }
    const Tri& t = l.triangles[f];
    r.mesh.triangles.push_back({lmap[t[0]], lmap[t[1]], lmap[t[2]]});
    r.source_triangle.push_back(static_cast<int32_t>(f));
  }
  for (size_t f = 0; f < w.triangles.size(); ++f) {
    if (!borrow[f]) continue;
    const Tri& t = w.triangles[f];
    r.mesh.triangles.push_back({wmap[t[0]], wmap[t[2]], wmap[t[1]]});
    r.source_triangle.push_back(-1 - static_cast<int32_t>(f));
    ++r.borrowed_triangles;
  }

  ValidationOptions vo;
  vo.max_inward_shells = cavities;
  const TowValidation v = validate_tow(r.mesh, vo);
  if (!v.usable || !v.closed || !v.manifold || !v.consistently_oriented) {
    std::string why = "the new surface of tow " + std::to_string(r.loser) + " is not valid:";
    for (const std::string& s : v.reasons) why += " " + s + ";";
    if (v.reasons.empty()) why += " not closed, manifold and consistently oriented";
    return fail(ResolveStatus::kInvalidResult, why);
  }
  r.volume_after = v.volume;
  r.overlap_volume = r.volume_before - r.volume_after;
  return r;
}

bool remap_constraints(PairConstraints& c, int side, std::span<const int32_t> source_vertex,
                       std::string* why) {
  auto& chain = side == 0 ? c.chain_a : c.chain_b;
  int32_t n_old = 0;
  for (int32_t s : source_vertex) n_old = std::max(n_old, s + 1);
  for (int32_t v : chain) n_old = std::max(n_old, v + 1);
  for (const auto& p : c.vertex_pairs) n_old = std::max(n_old, p[side] + 1);
  std::vector<int32_t> to_new(n_old, -1);
  for (size_t i = 0; i < source_vertex.size(); ++i) {
    if (source_vertex[i] >= 0) to_new[source_vertex[i]] = static_cast<int32_t>(i);
  }
  const int32_t tow = side == 0 ? c.tow_a : c.tow_b;
  for (int32_t v : chain) {
    if (v < 0 || to_new[v] < 0) {
      if (why) {
        *why = "pair (" + std::to_string(c.tow_a) + ", " + std::to_string(c.tow_b) + "): chain vertex " +
               std::to_string(v) + " of tow " + std::to_string(tow) +
               " was removed by an earlier resolution (a region shared by three tows)";
      }
      return false;
    }
  }
  for (const auto& p : c.vertex_pairs) {
    if (p[side] < 0 || to_new[p[side]] < 0) {
      if (why) *why = "vertex pair of tow " + std::to_string(tow) + " was removed";
      return false;
    }
  }
  for (int32_t& v : chain) v = to_new[v];
  for (auto& p : c.vertex_pairs) p[side] = to_new[p[side]];
  std::sort(c.vertex_pairs.begin(), c.vertex_pairs.end());
  return true;
}

}  // namespace rve
