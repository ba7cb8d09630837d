#include "core/resolve.h"

#include "core/edge_map.h"
#include "core/error.h"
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
  const EdgeMap em(tow.triangles, static_cast<int32_t>(tow.vertices.size()));
  return compute_patches(tow, em, cut_edges);
}

Patches compute_patches(const Tow& tow, const EdgeMap& em, std::span<const std::array<int32_t, 2>> cut_edges,
                        std::span<const uint8_t> far) {
  const auto nf = static_cast<int32_t>(tow.triangles.size());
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
    if (!far.empty() && far[seed]) {
      if (p.far_patch < 0) {
        p.far_patch = p.count++;
        p.first_triangle.push_back(seed);
        p.has_cut_edge.push_back(1);
      }
      p.patch[seed] = p.far_patch;
      continue;
    }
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
          if (p.patch[g] < 0 && (far.empty() || !far[g])) {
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

namespace {

// Relative to a triangle's longest edge, the distance of its centroid from
// the other surface below which it lies on that surface: far above the
// rounding of a centroid (1e-16 of the coordinates, with triangles down to
// 1e-7 of them in float32 input), far below any real overlap's thickness.
constexpr double kOnOther = 1e-6;

// Triangles of each patch in index order (CSR by a counting sort) and the
// patches' boxes (of their vertices: exact). skip_far: the far patch
// (Patches::far_patch: outside the loser by construction, never classified
// by resolve_general) is left empty; it holds most of a winner's triangles.
struct PatchIndex {
  std::vector<int32_t> off, tri;
  std::vector<Box3> box;
};

PatchIndex index_patches(const Tow& tow, const Patches& patches, bool skip_far = false) {
  PatchIndex ix;
  const auto nf = static_cast<int32_t>(tow.triangles.size());
  const int32_t far = skip_far ? patches.far_patch : -1;
  ix.off.assign(patches.count + 1, 0);
  for (int32_t f = 0; f < nf; ++f) {
    if (patches.patch[f] != far) ++ix.off[patches.patch[f] + 1];
  }
  for (int32_t i = 0; i < patches.count; ++i) ix.off[i + 1] += ix.off[i];
  ix.tri.resize(ix.off.back());
  std::vector<int32_t> at(ix.off.begin(), ix.off.end() - 1);
  ix.box.resize(patches.count);
  for (int32_t f = 0; f < nf; ++f) {
    const int32_t id = patches.patch[f];
    if (id == far) continue;
    ix.tri[at[id]++] = f;
    for (int32_t v : tow.triangles[f]) ix.box[id].extend(tow.vertices[v]);
  }
  return ix;
}

// Classifies the patches with want[id] != 0 (all when want is empty); the
// others stay kUndecided. tree() gives other's tree, built on first use.
template <typename TreeFn>
void classify_indexed(const Tow& tow, const PatchIndex& ix, std::span<const uint8_t> on_curve,
                      const Tow& other, const Box3& other_box, TreeFn&& tree,
                      std::span<const uint8_t> want, PatchClassification& r) {
  const auto count = static_cast<int32_t>(ix.box.size());
  r.side.assign(count, PatchSide::kUndecided);
  std::vector<int32_t> tried;  // vertices of the current patch already tested
  for (int32_t id = 0; id < count; ++id) {
    if (!want.empty() && !want[id]) continue;
    if (!ix.box[id].overlaps(other_box)) {
      r.side[id] = PatchSide::kOutside;
      ++r.box_outside;
      continue;
    }
    PatchSide side = PatchSide::kUndecided;
    auto test = [&](const Vec3& q) {
      ++r.ray_tests;
      const PointSide s = classify_point(other, tree(), q);
      if (s == PointSide::kInside) side = PatchSide::kInside;
      if (s == PointSide::kOutside) side = PatchSide::kOutside;
    };
    tried.clear();
    for (int32_t i = ix.off[id]; i < ix.off[id + 1] && side == PatchSide::kUndecided; ++i) {
      for (int32_t v : tow.triangles[ix.tri[i]]) {
        if (on_curve[v] || std::find(tried.begin(), tried.end(), v) != tried.end()) continue;
        tried.push_back(v);
        test(tow.vertices[v]);
        if (side != PatchSide::kUndecided) break;
      }
    }
    // No usable vertex: triangle centroids, the first one off the other
    // surface deciding. A patch whose every centroid lies on the other
    // surface (nearer to it than kOnOther of its triangle's longest edge: a
    // loop of a touching contact broken into a crossing by the input's
    // rounding, each side one triangle on the same three shared vertices)
    // counts as outside, so the two sides agree: the loser keeps its patch
    // and the winner lends none. A ray test there follows the centroid's
    // rounding, and the two sides' tests could disagree, leaving a hole.
    bool on_other = side == PatchSide::kUndecided;
    for (int32_t i = ix.off[id]; i < ix.off[id + 1] && side == PatchSide::kUndecided; ++i) {
      const Tri& t = tow.triangles[ix.tri[i]];
      ++r.centroid_tests;
      const Vec3 &a = tow.vertices[t[0]], &b = tow.vertices[t[1]], &c = tow.vertices[t[2]];
      const Vec3 m = (a + b + c) / 3.0;
      const double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      if (distance_to_surface(other, tree(), m) <= kOnOther * edge) continue;
      on_other = false;
      test(m);
    }
    if (side == PatchSide::kUndecided && on_other) {
      side = PatchSide::kOutside;
      ++r.on_other;
    }
    r.side[id] = side;
  }
}

}  // namespace

PatchClassification classify_patches(const Tow& tow, const Patches& patches,
                                     std::span<const uint8_t> on_curve, const Tow& other,
                                     const TriangleTree& other_tree) {
  PatchClassification r;
  const PatchIndex ix = index_patches(tow, patches);
  classify_indexed(tow, ix, on_curve, other, other.bounds(), [&]() -> const TriangleTree& { return other_tree; },
                   {}, r);
  return r;
}

const char* resolve_status_name(ResolveStatus s) {
  switch (s) {
    case ResolveStatus::kResolved: return "resolved";
    case ResolveStatus::kUnsharedChain: return "unshared_chain";
    case ResolveStatus::kBadConstraints: return "bad_constraints";
    case ResolveStatus::kUndecidedPatch: return "undecided_patch";
    case ResolveStatus::kInvalidResult: return "invalid_result";
    case ResolveStatus::kLeftOut: return "left_out";
  }
  return "?";
}

namespace {

// One tow of a resolution: its index and mesh.
struct Member {
  int32_t tow;
  const Tow* mesh;
  const TriangleTree* tree = nullptr;  // given by the caller, else built on first use
  const EdgeMap* edges = nullptr;      // given by the caller, else built here
};

int32_t find_root(std::vector<int32_t>& parent, int32_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// l minus the union of `winners` (see resolve_priority_tow). pairs: every
// constraint among {l} + winners, each naming two of them. near_only: a
// winner triangle with a vertex strictly outside l's box lies in a patch
// outside l (a patch does not cross l's surface), so such triangles form one
// far patch that is never borrowed, and the flood fill visits only the rest;
// the counts of winner patches then count the near parts.
PriorityResult resolve_general(const Member& l, const std::vector<Member>& winners,
                               const std::vector<const PairConstraints*>& pairs, bool near_only = false) {
  PriorityResult r;
  r.loser = l.tow;
  for (const Member& w : winners) r.winners.push_back(w.tow);
  std::vector<Member> all = {l};
  all.insert(all.end(), winners.begin(), winners.end());
  const auto nm = static_cast<int32_t>(all.size());
  auto slot = [&](int32_t tow) {
    for (int32_t i = 0; i < nm; ++i) {
      if (all[i].tow == tow) return i;
    }
    return -1;
  };
  const std::string who = nm == 2 && pairs.size() == 1
                              ? pair_name(*pairs[0], *all[slot(pairs[0]->tow_a)].mesh, *all[slot(pairs[0]->tow_b)].mesh)
                              : "tow " + std::to_string(l.tow) + " '" + l.mesh->name + "'";
  auto fail = [&](ResolveStatus s, const std::string& m) {
    r.status = s;
    r.message = who + ": " + m;
    r.mesh = {};
    r.source_vertex.clear();
    r.source_triangle.clear();
    r.interface.clear();
    r.removed_inside.clear();
    r.volume_after = r.overlap_volume = 0;
    return r;
  };
  for (const Member& m : all) {
    const auto nv = static_cast<int64_t>(m.mesh->vertices.size());
    for (const Tri& f : m.mesh->triangles) {
      for (int32_t v : f) {
        if (v < 0 || v >= nv) {
          return fail(ResolveStatus::kBadConstraints, "tow '" + m.mesh->name + "' has a triangle index out of range");
        }
      }
    }
  }
  r.volume_before = tow_volume(*l.mesh);
  for (const PairConstraints* c : pairs) {
    const Tow& a = *all[slot(c->tow_a)].mesh;
    const Tow& b = *all[slot(c->tow_b)].mesh;
    if (std::string e = check_constraints(*c, a, b); !e.empty()) {
      return fail(ResolveStatus::kBadConstraints, e + (nm > 2 ? " (" + pair_name(*c, a, b) + ")" : ""));
    }
    // Only the loser's pairs need every chain vertex shared: a chain of two
    // winners matters where it runs inside l, and an unshared vertex there
    // leaves the result open, which validation reports.
    const bool of_loser = c->tow_a == l.tow || c->tow_b == l.tow;
    if (of_loser && (c->unshared_a != 0 || c->unshared_b != 0)) {
      return fail(ResolveStatus::kUnsharedChain,
                  (nm > 2 ? pair_name(*c, a, b) + ": " : std::string()) + std::to_string(c->unshared_a) +
                      " chain vertices of tow " + std::to_string(c->tow_a) + " and " +
                      std::to_string(c->unshared_b) + " of tow " + std::to_string(c->tow_b) +
                      " are not shared (curves of other pairs cross this pair's curves on a triangle); "
                      "priority needs every chain vertex shared");
    }
  }
  // Global vertex ids: base[i] + v; union of every vertex pair.
  std::vector<int32_t> base(nm + 1, 0);
  for (int32_t i = 0; i < nm; ++i) base[i + 1] = base[i] + static_cast<int32_t>(all[i].mesh->vertices.size());
  std::vector<int32_t> parent(base[nm]);
  for (int32_t x = 0; x < base[nm]; ++x) parent[x] = x;
  std::vector<std::vector<uint8_t>> on_curve(nm);
  std::vector<std::vector<std::array<int32_t, 2>>> cuts(nm);
  for (int32_t i = 0; i < nm; ++i) on_curve[i].assign(all[i].mesh->vertices.size(), 0);
  for (const PairConstraints* c : pairs) {
    const int32_t sa = slot(c->tow_a), sb = slot(c->tow_b);
    for (const auto& p : c->vertex_pairs) {
      const int32_t x = find_root(parent, base[sa] + p[0]), y = find_root(parent, base[sb] + p[1]);
      if (x != y) parent[std::max(x, y)] = std::min(x, y);
    }
    for (int side = 0; side < 2; ++side) {
      const int32_t s = side == 0 ? sa : sb;
      for (int32_t v : side == 0 ? c->chain_a : c->chain_b) on_curve[s][v] = 1;
      for (const auto& e : chain_edges(*c, side)) cuts[s].push_back(e);
    }
  }
  for (int32_t i = 0; i < nm; ++i) {
    std::sort(cuts[i].begin(), cuts[i].end());
    cuts[i].erase(std::unique(cuts[i].begin(), cuts[i].end()), cuts[i].end());
  }
  // Every chain vertex of the loser's pairs must have a partner on the other side.
  for (const PairConstraints* c : pairs) {
    if (c->tow_a != l.tow && c->tow_b != l.tow) continue;
    for (int side = 0; side < 2; ++side) {
      std::vector<int32_t> paired;
      for (const auto& p : c->vertex_pairs) paired.push_back(p[side]);
      std::sort(paired.begin(), paired.end());
      for (int32_t v : chain_vertices(*c, side)) {
        if (!std::binary_search(paired.begin(), paired.end(), v)) {
          return fail(ResolveStatus::kUnsharedChain, "chain vertex " + std::to_string(v) + " of tow " +
                                                         std::to_string(side == 0 ? c->tow_a : c->tow_b) +
                                                         " is in no vertex pair");
        }
      }
    }
  }
  std::vector<Patches> patches(nm);
  std::vector<PatchIndex> index(nm);
  std::vector<Box3> bounds(nm);
  std::vector<TriangleTree> trees(nm);  // built on first use
  std::vector<uint8_t> built(nm, 0);
  const Box3 lbox = l.mesh->bounds();
  // near_only: per winner vertex, strictly outside l's box. Such a vertex is
  // in no taken triangle, and every vertex it is merged with has its
  // coordinates (outside too): the output loops skip them.
  std::vector<std::vector<uint8_t>> outside(nm);
  std::vector<uint8_t> far;
  for (int32_t i = 0; i < nm; ++i) {
    const Tow& m = *all[i].mesh;
    far.clear();
    if (near_only && i > 0) {
      std::vector<uint8_t>& out = outside[i];
      out.resize(m.vertices.size());
      for (size_t v = 0; v < m.vertices.size(); ++v) {
        const Vec3& x = m.vertices[v];
        out[v] = (x.array() < lbox.min.array()).any() || (x.array() > lbox.max.array()).any();
      }
      far.resize(m.triangles.size());
      for (size_t f = 0; f < m.triangles.size(); ++f) {
        const Tri& t = m.triangles[f];
        far[f] = out[t[0]] | out[t[1]] | out[t[2]];
      }
    }
    if (all[i].edges) {
      patches[i] = compute_patches(m, *all[i].edges, cuts[i], far);
    } else {
      const EdgeMap em(m.triangles, static_cast<int32_t>(m.vertices.size()));
      patches[i] = compute_patches(m, em, cuts[i], far);
    }
    if (patches[i].missing_cut_edges) {
      return fail(ResolveStatus::kBadConstraints, std::to_string(patches[i].missing_cut_edges) +
                                                      " chain edges of tow " + std::to_string(all[i].tow) +
                                                      " are no mesh edges");
    }
    index[i] = index_patches(*all[i].mesh, patches[i], /*skip_far=*/true);
    bounds[i] = all[i].mesh->bounds();
  }
  // take[i][patch]: loser patches outside every winner; winner patches inside
  // the loser and outside every other winner.
  std::vector<std::vector<uint8_t>> take(nm);
  std::vector<int32_t> inside_of;  // loser patch -> the first winner slot found containing it
  int64_t cavities = 0;
  for (int32_t i = 0; i < nm; ++i) {
    const Patches& p = patches[i];
    take[i].assign(p.count, 1);
    if (p.far_patch >= 0) take[i][p.far_patch] = 0;  // outside l (winners only)
    (i == 0 ? r.patches_loser : r.patches_winners) += p.count;
    if (i == 0) inside_of.assign(p.count, -1);
    // Against the loser first (for winners), then the winners in order;
    // a patch already refused is not tested further.
    std::vector<int32_t> against;
    if (i > 0) against.push_back(0);
    for (int32_t j = 1; j < nm; ++j) {
      if (j != i) against.push_back(j);
    }
    for (int32_t j : against) {
      PatchClassification k;
      auto tree = [&]() -> const TriangleTree& {
        if (all[j].tree) return *all[j].tree;
        if (!built[j]) trees[j] = build_triangle_tree(*all[j].mesh), built[j] = 1;
        return trees[j];
      };
      classify_indexed(*all[i].mesh, index[i], on_curve[i], *all[j].mesh, bounds[j], tree, take[i], k);
      r.ray_tests += k.ray_tests;
      for (int32_t q = 0; q < p.count; ++q) {
        if (!take[i][q]) continue;
        if (k.side[q] == PatchSide::kUndecided) {
          return fail(ResolveStatus::kUndecidedPatch,
                      "the patch of tow " + std::to_string(all[i].tow) + " at triangle " +
                          std::to_string(p.first_triangle[q]) + " could not be classified against tow " +
                          std::to_string(all[j].tow));
        }
        const bool inside = k.side[q] == PatchSide::kInside;
        if (i > 0 && j == 0 ? !inside : inside) take[i][q] = 0;
        if (i == 0 && inside) inside_of[q] = j;
      }
    }
    for (int32_t q = 0; q < p.count; ++q) {
      if (i == 0) r.inside_loser += !take[0][q];
      else if (take[i][q]) ++r.borrowed_patches, cavities += !p.has_cut_edge[q];
    }
  }
  // Output vertices: classes used by taken triangles, numbered by the first
  // member in (loser, winners) x ascending vertex order.
  std::vector<uint8_t> used(base[nm], 0);
  for (int32_t i = 0; i < nm; ++i) {
    const Tow& t = *all[i].mesh;
    for (size_t f = 0; f < t.triangles.size(); ++f) {
      if (!take[i][patches[i].patch[f]]) continue;
      for (int32_t v : t.triangles[f]) used[find_root(parent, base[i] + v)] = 1;
    }
  }
  std::vector<int32_t> out_index(base[nm], -1);
  r.mesh.name = l.mesh->name;
  for (int32_t i = 0; i < nm; ++i) {
    for (int32_t v = 0; v < base[i + 1] - base[i]; ++v) {
      if (!outside[i].empty() && outside[i][v]) continue;
      const int32_t root = find_root(parent, base[i] + v);
      if (!used[root] || out_index[root] >= 0) continue;
      out_index[root] = static_cast<int32_t>(r.mesh.vertices.size());
      r.mesh.vertices.push_back(all[i].mesh->vertices[v]);
      r.source_vertex.push_back({all[i].tow, v});
    }
  }
  for (int32_t i = 0; i < nm; ++i) {
    const Tow& t = *all[i].mesh;
    for (int32_t f = 0; f < static_cast<int32_t>(t.triangles.size()); ++f) {
      const bool taken = take[i][patches[i].patch[f]];
      if (i == 0 && !taken) {
        ++r.removed_triangles;
        r.removed_inside.push_back({f, all[inside_of[patches[i].patch[f]]].tow});
      }
      if (!taken) continue;
      const Tri& tf = t.triangles[f];
      Tri o;
      for (int k = 0; k < 3; ++k) o[k] = out_index[find_root(parent, base[i] + tf[k])];
      if (i > 0) std::swap(o[1], o[2]);
      if (o[0] == o[1] || o[1] == o[2] || o[0] == o[2]) {
        ++r.collapsed_triangles;
        if (i == 0) ++r.removed_triangles;
        continue;
      }
      r.mesh.triangles.push_back(o);
      r.source_triangle.push_back({all[i].tow, f});
      if (i > 0) ++r.borrowed_triangles;
    }
  }
  for (int32_t i = 1; i < nm; ++i) {
    for (int32_t v = 0; v < base[i + 1] - base[i]; ++v) {
      if (!outside[i].empty() && outside[i][v]) continue;  // (out_index -1, see above)
      const int32_t o = out_index[find_root(parent, base[i] + v)];
      if (o >= 0) r.interface.push_back({all[i].tow, v, o});
    }
  }
  std::sort(r.interface.begin(), r.interface.end());
  for (const auto& x : r.interface) {
    const Tow& w = *all[slot(x[0])].mesh;
    if (!same_bits(w.vertices[x[1]], r.mesh.vertices[x[2]])) {
      return fail(ResolveStatus::kBadConstraints, "merged vertices differ in their bits (tow " +
                                                      std::to_string(x[0]) + ", vertex " + std::to_string(x[1]) + ")");
    }
  }

  if (r.mesh.triangles.empty()) {
    // (Every patch inside its winners: a tow nested wholly in the tows that outrank it.)
    return fail(ResolveStatus::kInvalidResult, "tow " + std::to_string(r.loser) +
                                                   " lies wholly inside the tows that outrank it: it would give up "
                                                   "all of itself (written unresolved; --priority-order can rank it first)");
  }
  ValidationOptions vo;
  vo.max_inward_shells = cavities;
  const TowValidation v = validate_tow(r.mesh, vo);
  if (!v.usable || !v.closed || !v.manifold || !v.consistently_oriented) {
    std::string why = "the new surface of tow " + std::to_string(r.loser) + " is not valid: ";
    for (size_t k = 0; k < v.reasons.size(); ++k) why += (k ? "; " : "") + v.reasons[k];
    if (v.reasons.empty()) why += "not closed, manifold and consistently oriented";
    return fail(ResolveStatus::kInvalidResult, why);
  }
  r.volume_after = v.volume;
  r.overlap_volume = r.volume_before - r.volume_after;
  return r;
}

}  // namespace

PriorityResult resolve_priority(const Tow& tow_a, const Tow& tow_b, const PairConstraints& c,
                                int winner_side) {
  const Member a{c.tow_a, &tow_a}, b{c.tow_b, &tow_b};
  return winner_side == 0 ? resolve_general(b, {a}, {&c}) : resolve_general(a, {b}, {&c});
}

PriorityResult resolve_priority_tow(const std::vector<Tow>& tows,
                                    const std::vector<PairConstraints>& constraints,
                                    std::span<const int32_t> rank, int32_t loser,
                                    std::span<const TriangleTree> trees, std::span<const EdgeMap> edge_maps) {
  const auto nt = static_cast<int32_t>(tows.size());
  if (static_cast<int32_t>(rank.size()) != nt || loser < 0 || loser >= nt ||
      (!trees.empty() && static_cast<int32_t>(trees.size()) != nt) ||
      (!edge_maps.empty() && static_cast<int32_t>(edge_maps.size()) != nt)) {
    throw Error("resolve_priority_tow: " + std::to_string(rank.size()) + " ranks and " +
                std::to_string(trees.size()) + " trees for " + std::to_string(nt) + " tows, loser " +
                std::to_string(loser));
  }
  auto tree_of = [&](int32_t t) { return trees.empty() ? nullptr : &trees[t]; };
  // An EdgeMap of another mesh (an empty entry) must not be used.
  auto edges_of = [&](int32_t t) -> const EdgeMap* {
    if (edge_maps.empty()) return nullptr;
    const EdgeMap& m = edge_maps[t];
    return m.num_half_edges() == 3 * static_cast<int32_t>(tows[t].triangles.size()) ? &m : nullptr;
  };
  for (size_t k = 0; k < constraints.size(); ++k) {
    const PairConstraints& c = constraints[k];
    if (c.tow_a < 0 || c.tow_a >= nt || c.tow_b < 0 || c.tow_b >= nt || c.tow_a == c.tow_b) {
      throw Error("resolve_priority_tow: constraints " + std::to_string(k) + " name tows (" +
                  std::to_string(c.tow_a) + ", " + std::to_string(c.tow_b) + ") of " + std::to_string(nt));
    }
  }
  auto outranks = [&](int32_t x, int32_t y) { return rank[x] != rank[y] ? rank[x] < rank[y] : x < y; };
  std::vector<int32_t> win;
  for (const PairConstraints& c : constraints) {
    if (c.tow_a == loser && outranks(c.tow_b, loser)) win.push_back(c.tow_b);
    if (c.tow_b == loser && outranks(c.tow_a, loser)) win.push_back(c.tow_a);
  }
  std::sort(win.begin(), win.end());
  win.erase(std::unique(win.begin(), win.end()), win.end());
  if (win.empty()) {
    PriorityResult r;
    r.loser = loser;
    r.mesh = tows[loser];
    for (int32_t v = 0; v < static_cast<int32_t>(tows[loser].vertices.size()); ++v) r.source_vertex.push_back({loser, v});
    for (int32_t f = 0; f < static_cast<int32_t>(tows[loser].triangles.size()); ++f) r.source_triangle.push_back({loser, f});
    r.volume_before = r.volume_after = tow_volume(tows[loser]);
    return r;
  }
  std::vector<Member> winners;
  for (int32_t w : win) winners.push_back({w, &tows[w], tree_of(w), edges_of(w)});
  auto in_set = [&](int32_t t) { return t == loser || std::binary_search(win.begin(), win.end(), t); };
  std::vector<const PairConstraints*> pairs;
  for (const PairConstraints& c : constraints) {
    if (in_set(c.tow_a) && in_set(c.tow_b)) pairs.push_back(&c);
  }
  return resolve_general({loser, &tows[loser], tree_of(loser), edges_of(loser)}, winners, pairs, true);
}

std::vector<PriorityResult> resolve_priority_all(const std::vector<Tow>& tows,
                                                 const std::vector<PairConstraints>& constraints,
                                                 std::span<const int32_t> rank) {
  // Trees of the tows in some pair, built once (each is used by every tow it
  // outranks or loses to).
  std::vector<uint8_t> paired(tows.size(), 0);
  for (const PairConstraints& c : constraints) {
    for (int32_t t : {c.tow_a, c.tow_b}) {
      if (t >= 0 && t < static_cast<int32_t>(tows.size())) paired[t] = 1;
    }
  }
  std::vector<TriangleTree> trees(tows.size());
  for (size_t t = 0; t < tows.size(); ++t) {
    if (paired[t]) trees[t] = build_triangle_tree(tows[t]);
  }
  std::vector<PriorityResult> out;
  for (int32_t t = 0; t < static_cast<int32_t>(tows.size()); ++t) {
    out.push_back(resolve_priority_tow(tows, constraints, rank, t, trees));
  }
  return out;
}

}  // namespace rve
