// improve_repaired: improve -> check -> freeze rounds (see parallel/improve.h).
#include "parallel/improve.h"

#include "core/error.h"
#include "core/fast_orient.h"
#include "core/quality.h"
#include "core/shared_contact.h"
#include "parallel/tow_bvh.h"
#include "parallel/cell_grid.h"
#include "parallel/progress.h"
#include "parallel/coarsen.h"
#include "parallel/mpi_context.h"
#include "parallel/serialize.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>
#include <span>
#include <tuple>
#include <unordered_map>
#include <unordered_set>
#include <type_traits>
#include <vector>

namespace rve::parallel {
namespace {

// Passes per round that drop single merges failing to replay before their
// pairs are banned (improve_repaired).
constexpr int kDropPasses = 4;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Curve vertices and chain edges of one repaired tow: every vertex appended
// by the embedding, every vertex of a chain, every chain edge.
struct TowLocks {
  std::vector<char> locked;
  std::vector<std::array<int32_t, 2>> edges;
  std::vector<std::array<int32_t, 2>> ear_edges;      // ImproveInput::ear_edges
  std::vector<std::array<int32_t, 2>> second_edges;   // chain edges of the pairs where the tow comes second
  std::vector<std::array<int32_t, 3>> partner_ears;   // ImproveInput::partner_ears
};

// An edge's key, either order.
uint64_t undirected_key(int32_t u, int32_t w) {
  const auto lo = static_cast<uint32_t>(std::min(u, w)), hi = static_cast<uint32_t>(std::max(u, w));
  return (uint64_t{lo} << 32) | hi;
}

void add_chain(const std::vector<int64_t>& offsets, const std::vector<int32_t>& chain,
               const std::vector<int8_t>& closed, TowLocks& l) {
  for (size_t c = 0; c + 1 < offsets.size(); ++c) {
    const int64_t b = offsets[c], e = offsets[c + 1];
    for (int64_t i = b; i < e; ++i) {
      l.locked[chain[i]] = 1;
      if (i + 1 < e) l.edges.push_back({chain[i], chain[i + 1]});
    }
    if (closed[c] && e - b > 2) l.edges.push_back({chain[e - 1], chain[b]});
  }
}

// A triangle pair found meeting beyond its shared corners: triangle fa of the
// current mesh of tow i and triangle fb (changed) of tow j; a_changed: fa is
// a changed triangle too; src_a, src_b: the embedded-mesh vertices of their
// corners (what freezing starts from; src_a only when a_changed). The last
// fields follow from the first four, so the order is that of (i, fa, j, fb).
struct Violation {
  int32_t i, fa, j, fb;
  int32_t a_changed;
  std::array<int32_t, 3> src_a, src_b;
  friend auto operator<=>(const Violation&, const Violation&) = default;
};

// A changed triangle as the check needs it: its tow and index in the tow's
// current mesh, its corners, and the embedded-mesh vertices they came from.
struct ChangedTri {
  int32_t tow, tri;
  std::array<std::array<double, 3>, 3> p;  // (plain doubles: the struct travels as bytes)
  std::array<int32_t, 3> source;
  Vec3 corner(int k) const { return {p[k][0], p[k][1], p[k][2]}; }
};

// The changed triangles of an improved tow, in triangle order.
std::vector<ChangedTri> changed_triangles(int32_t t, const Tow& mesh, const std::vector<char>& changed,
                                          const std::vector<int32_t>& source) {
  std::vector<ChangedTri> out;
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    if (!changed[f]) continue;
    const Tri& x = mesh.triangles[f];
    ChangedTri ct{t, static_cast<int32_t>(f), {}, {source[x[0]], source[x[1]], source[x[2]]}};
    for (int k = 0; k < 3; ++k) {
      const Vec3& q = mesh.vertices[x[k]];
      ct.p[k] = {q[0], q[1], q[2]};
    }
    out.push_back(ct);
  }
  return out;
}
std::vector<ChangedTri> changed_triangles(int32_t t, const ImproveResult& r) {
  return changed_triangles(t, r.mesh, r.changed, r.source_vertex);
}

// The changed triangles of every tow against every triangle of every other
// tow, for the tow pairs with a tow in `redo`, scanning the triangles of the
// tows in `scan` only (a distributed run splits them over the ranks, and the
// scans of all ranks together must cover every tow with changed triangles: a
// pair of two changed triangles is tested from the lower tow's scan only,
// see `test` below). Sorted violations. The
// changed triangles go into a hashed uniform grid (cell: twice their mean
// box extent; a triangle over more than 64 cells is tested by its box
// alone), and every triangle of every tow near one looks up its cells: one
// pass over the meshes and no BVH (an Embree BVH of every tow took more time
// and memory than the rest of the stage).
//
// Not checked: a tow against itself. Every operation keeps its vertices on
// the tow's input surface (a snap moves a vertex to a curve vertex, which lies
// on it; smoothing projects onto it, and a volume-keeping move then leaves
// it by at most a tenth of the move, ImproveOptions::keep_star_volume)
// and changes only a star, whose normals stay within max_normal_turn_deg of
// the input's, so a new self-crossing would need another sheet of the same
// tow within that star's chord deviation or that shift; a self-check of every changed triangle cost more than all the
// rest of the stage (measured on the default RVE).

//
// meshes[t]: the current mesh of every scanned tow (null for the others);
// changed[t]: #triangles flags of a scanned improved tow (null otherwise);
// has[t]: tow t is improved; boxes[t]: the bounds of every tow's current
// mesh; tris[t]: the changed triangles of every improved tow.
std::vector<Violation> check(const std::vector<const Tow*>& meshes,
                             const std::vector<const std::vector<char>*>& changed, const std::vector<char>& has,
                             const std::vector<Box3>& boxes, const std::vector<std::span<const ChangedTri>>& tris,
                             const std::vector<char>& redo, const std::vector<char>& scan,
                             const std::vector<const std::vector<int32_t>*>& source,
                             StageProgress* progress = nullptr) {
  const auto nt = static_cast<int32_t>(meshes.size());
  // The changed triangles, and a cell size from their mean box extent.
  struct Ref {
    const ChangedTri* tri;
    detail::TriBox box;
  };
  // (Filled per tow in parallel, summed in order: the serial fill was 0.17 s
  // of the 5 M-triangle RVE's first check, on every rank of a split run.)
  std::vector<size_t> first(static_cast<size_t>(nt) + 1, 0);
  for (int32_t t = 0; t < nt; ++t) first[t + 1] = first[t] + (has[t] ? tris[t].size() : 0);
  // (Not value-initialised: the tasks touch their pages first.)
  const std::unique_ptr<Ref[]> ref_store(new Ref[first[nt]]);
  const std::span<Ref> refs(ref_store.get(), first[nt]);
  // The refs of tow t are exactly [first[t], first[t + 1]), which the scan
  // below relies on: changed_triangles names the tow it is given, and
  // share_digests refuses a received triangle of another tow.
  tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
    if (!has[t]) return;
    Ref* out = refs.data() + first[t];
    for (const ChangedTri& x : tris[t]) {
      detail::TriBox& b = out->box;
      for (int k = 0; k < 3; ++k) {
        b.lo[k] = std::min({x.p[0][k], x.p[1][k], x.p[2][k]});
        b.hi[k] = std::max({x.p[0][k], x.p[1][k], x.p[2][k]});
      }
      (out++)->tri = &x;
    }
  });
  double extent = 0;
  for (const Ref& r : refs) {
    const detail::TriBox& b = r.box;
    extent += std::max({b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], b.hi[2] - b.lo[2]});
  }
  if (refs.empty()) return {};
  const double h = std::max(2.0 * extent / static_cast<double>(refs.size()), 1e-300);
  Box3 domain;
  for (const Box3& b : boxes) domain.extend(b);
  // Two grids: every changed triangle (scanned by the redone tows) and those
  // of the redone tows (scanned by the others: their pairs were checked
  // before unless one side was redone).
  // When every changed triangle belongs to a redone tow (the first round:
  // every tow is redone) the two are the same grid: it is built once
  // (5 M triangles, 2 threads: the check went 1.2 -> 0.84 s).
  bool all_redo = true;
  for (int32_t t = 0; t < nt; ++t) all_redo = all_redo && (first[t + 1] == first[t] || redo[t]);
  detail::CellGrid every(domain.min, h);
  std::optional<detail::CellGrid> redo_only;
  if (!all_redo) redo_only.emplace(domain.min, h);
  for (int32_t t = 0; t < nt; ++t) {
    for (size_t r = first[t]; r < first[t + 1]; ++r) {
      every.add(static_cast<uint32_t>(r), refs[r].box);
      if (redo_only && redo[t]) redo_only->add(static_cast<uint32_t>(r), refs[r].box);
    }
  }
  tbb::parallel_invoke([&] { every.build(); }, [&] { if (redo_only) redo_only->build(); });
  const detail::CellGrid& of_redo = redo_only ? *redo_only : every;
  tbb::enumerable_thread_specific<std::vector<Violation>> found;
  tbb::parallel_for(int32_t(0), nt, [&](int32_t i) {
    if (!scan[i]) return;
    struct Tick {  // one scanned tow done, however the scan ends
      StageProgress* p;
      ~Tick() {
        if (p) p->add();
      }
    } tick{progress};
    const detail::CellGrid& grid = redo[i] ? every : of_redo;
    if (grid.empty()) return;
    bool near = false;
    for (int32_t t = 0; t < nt && !near; ++t) near = t != i && has[t] && (redo[i] || redo[t]) && boxes[t].overlaps(boxes[i]);
    if (!near) return;
    const Tow& a = *meshes[i];
    auto& out = found.local();
    // A pair of two changed triangles is met from both tows' scans: each is
    // in the other's grid (`every` holds every changed triangle, `of_redo`
    // those of the redone tows, and one of the two tows is redone when the
    // pair is met at all), the `near` test passes for both, and the lookup is
    // symmetric (the cell of the boxes' low corner, or a large triangle's
    // all()/large() lists, with the same boxes on both sides). It is tested
    // from the lower tow's scan only, whose triangle goes first
    // (meet_beyond_shared is symmetric; a violation names both sides).
    // Measured on the default RVE: 88 % of the pairs tested had both
    // triangles changed.
    // This tow's own refs (its changed triangles, in the grid too) are
    // skipped by index, before any ref is read (half of the entries met on
    // the default RVE), and so are, for a changed triangle, the lower tows'
    // (their refs sit before own_first: the refs are filled in tow order).
    const size_t own_first = first[i], own_count = has[i] ? first[i + 1] - first[i] : 0;
    auto skipped = [&](uint32_t r, bool fa_changed) { return r - own_first < own_count || (fa_changed && r < own_first); };
    auto test = [&](int32_t fa, const detail::TriBox& ba, uint32_t r, bool fa_changed) {
      if (skipped(r, fa_changed) || !detail::overlap(ba, refs[r].box)) return;
      const ChangedTri& x = *refs[r].tri;
      const Tri& ta = a.triangles[fa];
      if (meet_beyond_shared(a.vertices[ta[0]], a.vertices[ta[1]], a.vertices[ta[2]], x.corner(0), x.corner(1),
                             x.corner(2))) {
        Violation v{i, fa, x.tow, x.tri, 0, {-1, -1, -1}, x.source};
        if (changed[i] && (*changed[i])[fa]) {
          v.a_changed = 1;
          for (int k = 0; k < 3; ++k) v.src_a[k] = (*source[i])[ta[k]];
        }
        out.push_back(v);
      }
    };
    for (size_t f = 0; f < a.triangles.size(); ++f) {
      const detail::TriBox ba = detail::tri_box(a.vertices.data(), a.triangles[f]);
      const detail::CellGrid::Cells c = grid.cells(ba);
      const auto fa = static_cast<int32_t>(f);
      const bool fa_changed = changed[i] && (*changed[i])[fa];
      if (c.n <= detail::CellGrid::kMaxCells) {
        if (!grid.maybe(c)) {
          for (uint32_t r : grid.large()) test(fa, ba, r, fa_changed);
          continue;
        }
        // A pair is tested in one cell only: the one holding the low corner
        // of the two boxes' intersection.
        grid.for_each(c, [&](uint32_t r, int64_t x, int64_t y, int64_t z) {
          if (skipped(r, fa_changed)) return;
          const detail::TriBox& br = refs[r].box;
          // (test's own rejections first: cheaper than the cell of the corner)
          if (!detail::overlap(ba, br)) return;
          if (grid.cell(std::max(ba.lo[0], br.lo[0]), 0) != x || grid.cell(std::max(ba.lo[1], br.lo[1]), 1) != y ||
              grid.cell(std::max(ba.lo[2], br.lo[2]), 2) != z) {
            return;
          }
          test(fa, ba, r, fa_changed);
        });
      } else {
        for (uint32_t r : grid.all()) test(fa, ba, r, fa_changed);  // a large triangle: by boxes
      }
      for (uint32_t r : grid.large()) test(fa, ba, r, fa_changed);
    }
  });
  std::vector<Violation> v;
  for (auto& l : found) v.insert(v.end(), l.begin(), l.end());
  std::sort(v.begin(), v.end());  // the freezing order must not depend on the threads
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// Renumbers chains through `map`, dropping repeats of a vertex next to
// itself (a merged curve point) and a closed curve's last vertex when it is
// its first.
void remap_chains(const std::vector<int32_t>& map, std::vector<int64_t>& offsets, std::vector<int32_t>& chain) {
  std::vector<int32_t> out;
  std::vector<int64_t> off = {0};
  out.reserve(chain.size());
  for (size_t c = 0; c + 1 < offsets.size(); ++c) {
    const size_t begin = out.size();
    for (int64_t i = offsets[c]; i < offsets[c + 1]; ++i) {
      const int32_t v = map[chain[i]];
      if (out.size() == begin || out.back() != v) out.push_back(v);
    }
    if (out.size() - begin > 1 && out.back() == out[begin]) out.pop_back();
    off.push_back(static_cast<int64_t>(out.size()));
  }
  chain = std::move(out);
  offsets = std::move(off);
}

// Marks the seeds, and with `ring` every vertex of the embedded mesh within
// one edge of a seed, frozen (kFrozen); with `no_snap` (seeds only) the
// seeds not frozen already kNoSnap instead (core/improve.h).
void freeze_ring(const Tow& embedded, const std::vector<int32_t>& seeds, std::vector<char>& frozen, bool ring = true,
                 bool no_snap = false) {
  if (frozen.empty()) frozen.assign(embedded.vertices.size(), 0);
  if (!ring) {
    for (int32_t s : seeds) frozen[s] = no_snap && frozen[s] != kFrozen ? kNoSnap : kFrozen;
    return;
  }
  std::vector<char> seed(embedded.vertices.size(), 0);
  for (int32_t s : seeds) seed[s] = 1;
  for (const Tri& t : embedded.triangles) {
    if (seed[t[0]] || seed[t[1]] || seed[t[2]]) frozen[t[0]] = frozen[t[1]] = frozen[t[2]] = kFrozen;
  }
}

// {smallest angle, largest aspect} of a mesh (TowRepair's quality fields).
std::array<double, 2> measure(const Tow& mesh) {
  if (mesh.triangles.empty()) return {0.0, 0.0};
  QualityMetrics m;
  m.compute_angles(mesh);
  return m.extremes();
}

// --- The exchanges of a split run (every rank calls them in the same order).

// The pairs whose replayed merges failed on any rank's tows of `work`: every
// rank ends with the same lists in `failed`.
void share_failed_replays(const ImproveDistribution& d, const std::vector<int32_t>& work,
                          std::vector<std::vector<detail::FailedDrop>>& failed) {
  ByteWriter w;
  for (int32_t t : work) {
    if (d.owner[t] != d.mpi->rank() || failed[t].empty()) continue;
    w.pod(t);
    w.pods(failed[t]);
  }
  const std::vector<std::vector<char>> all = d.mpi->allgather(w.take());
  for (const std::vector<char>& b : all) {
    ByteReader r(b);
    while (!r.at_end()) {
      const auto t = r.pod<int32_t>();
      if (t < 0 || t >= static_cast<int32_t>(failed.size())) throw Error("improve share: tow out of range");
      r.pods(failed[t]);
    }
  }
}

// What the check needs of the improved tows of `work` (has[t]): each
// owner's changed triangles and mesh bounds, to every rank. The triangles
// travel straight from `tris` and are read where they arrive: view[t] of
// another rank's tow points into a buffer moved to the end of `received`,
// which must outlive the views (a tow's digest of an earlier round stays
// there while its view does). Every such tow of `work` must arrive once.
// (5 M triangles, 2 ranks: 42 MB each way; a copy into one message, the own
// copy, and a copy out of the received one were 0.17 s of the 0.31 s
// exchange, all in fresh pages.)
void share_digests(const ImproveDistribution& d, const std::vector<int32_t>& work, const std::vector<char>& has,
                   const std::vector<std::vector<ChangedTri>>& tris, std::vector<std::span<const ChangedTri>>& view,
                   std::vector<Box3>& boxes, std::vector<std::vector<char>>& received) {
  struct Header {
    int64_t tow;
    double box[6];
    uint64_t count;  // ChangedTri records after the header
  };
  // (ChangedTri: 92 bytes and 4 of padding, sent as they are.)
  static_assert(sizeof(ChangedTri) == 2 * sizeof(int32_t) + 9 * sizeof(double) + 3 * sizeof(int32_t) + 4);
  static_assert(sizeof(Header) == 64 && sizeof(Header) % alignof(ChangedTri) == 0 &&
                std::is_trivially_copyable_v<ChangedTri>);
  std::vector<Header> heads;
  std::vector<char> expected(view.size(), 0);  // another rank's tow whose digest must arrive
  for (int32_t t : work) {
    if (!has[t]) continue;
    if (d.owner[t] != d.mpi->rank()) {
      expected[t] = 1;
      view[t] = {};  // (its last round's view goes: it must be replaced)
      continue;
    }
    const Box3& b = boxes[t];
    heads.push_back({t, {b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]}, tris[t].size()});
  }
  std::vector<std::span<const char>> parts;
  for (const Header& h : heads) {
    parts.emplace_back(reinterpret_cast<const char*>(&h), sizeof(Header));
    const std::vector<ChangedTri>& x = tris[h.tow];
    parts.emplace_back(reinterpret_cast<const char*>(x.data()), x.size() * sizeof(ChangedTri));
  }
  std::vector<std::vector<char>> all = d.mpi->allgather_others(parts);
  for (int r = 0; r < static_cast<int>(all.size()); ++r) {
    if (r == d.mpi->rank()) continue;
    // Kept first, then read: every view points into `received`. (The records
    // are read in place: MPI wrote them into operator new's storage, aligned
    // for them, where the compiler sees no other type's stores.)
    received.push_back(std::move(all[r]));
    const std::vector<char>& buf = received.back();
    if (reinterpret_cast<uintptr_t>(buf.data()) % alignof(ChangedTri) != 0) {
      throw Error("improve share: misaligned buffer");
    }
    for (size_t at = 0; at < buf.size();) {
      Header h;
      if (buf.size() - at < sizeof(Header)) throw Error("improve share: truncated digest");
      std::memcpy(&h, buf.data() + at, sizeof(Header));
      at += sizeof(Header);
      const int64_t t = h.tow;
      if (t < 0 || t >= static_cast<int64_t>(view.size()) || d.owner[t] != r || expected[t] != 1) {
        throw Error("improve share: a digest of a tow not expected from that rank, or twice");
      }
      expected[t] = 2;
      if (h.count > (buf.size() - at) / sizeof(ChangedTri)) throw Error("improve share: truncated digest");
      const auto* first = reinterpret_cast<const ChangedTri*>(buf.data() + at);
      view[t] = std::span<const ChangedTri>(first, h.count);
      for (const ChangedTri& x : view[t]) {
        if (x.tow != t) throw Error("improve share: a changed triangle of another tow");
      }
      at += h.count * sizeof(ChangedTri);
      boxes[t].min = Vec3(h.box[0], h.box[1], h.box[2]);
      boxes[t].max = Vec3(h.box[3], h.box[4], h.box[5]);
    }
  }
  if (std::find(expected.begin(), expected.end(), char(1)) != expected.end()) {
    throw Error("improve share: the digest of a changed tow is missing");
  }
}

// What the report needs of one tow besides its result, from its owner.
struct TowTally {
  int64_t frozen = 0;         // frozen or kNoSnap vertices
  int64_t merged = 0;         // curve points merged (counted on the pair's tow a)
  double deviation = 0;       // the largest curve deviation of those
  int64_t barred = 0;         // 1: barred from outward volume-keeping shifts
};

// The results of every rank's improved tows, with their measured quality and
// tallies (#tows, of its own tows), to the root.
void gather_results(const ImproveDistribution& d, const std::vector<int32_t>& subject, const std::vector<char>& has,
                    std::vector<ImproveResult>& res, std::vector<std::array<double, 2>>& measured,
                    std::vector<TowTally>& tally) {
  ByteWriter w;
  size_t bytes = 0;  // (an upper bound: the headers and the vectors' counts)
  for (int32_t t : subject) {
    if (d.owner[t] != d.mpi->rank() || d.mpi->is_root()) continue;
    bytes += 256 + sizeof(TowTally);
    if (!has[t]) continue;
    const ImproveResult& x = res[t];
    bytes += x.mesh.name.size() + x.mesh.vertices.size() * sizeof(Vec3) + x.mesh.triangles.size() * sizeof(Tri) +
             (x.parent_triangle.size() + x.vertex_map.size() + x.source_vertex.size()) * sizeof(int32_t) +
             x.changed.size() + sizeof(ImproveStats);
  }
  w.reserve_more(bytes);
  for (int32_t t : subject) {
    if (d.owner[t] != d.mpi->rank() || d.mpi->is_root()) continue;
    w.pod(t);
    w.pod(tally[t]);
    w.pod(measured[t]);
    if (!has[t]) continue;
    write_improve_result(w, res[t]);
    res[t] = ImproveResult();
  }
  std::vector<std::vector<char>> all = d.mpi->gather(w.take(), 0);
  for (int r = 0; r < static_cast<int>(all.size()); ++r) {
    if (r == d.mpi->rank()) continue;
    ByteReader rd(all[r]);
    while (!rd.at_end()) {
      const auto t = rd.pod<int32_t>();
      if (t < 0 || t >= static_cast<int32_t>(res.size()) || d.owner[t] != r) throw Error("improve share: bad tow");
      tally[t] = rd.pod<TowTally>();
      measured[t] = rd.pod<std::array<double, 2>>();
      if (!has[t]) continue;
      res[t] = read_improve_result(rd);
    }
    std::vector<char>().swap(all[r]);
  }
}

// Every rank's violations, merged: sorted and unique as check() returns them.
std::vector<Violation> share_violations(const ImproveDistribution& d, std::vector<Violation> mine) {
  static_assert(sizeof(Violation) == 11 * sizeof(int32_t));
  ByteWriter w;
  w.pods(mine);
  mine.clear();
  for (const std::vector<char>& b : d.mpi->allgather(w.take())) {
    ByteReader r(b);
    std::vector<Violation> part;
    r.pods(part);
    mine.insert(mine.end(), part.begin(), part.end());
  }
  std::sort(mine.begin(), mine.end());
  mine.erase(std::unique(mine.begin(), mine.end()), mine.end());
  return mine;
}

}  // namespace

ImproveStageReport improve_repaired(const std::vector<Tow>& tows, RepairResult& out,
                                    const ImproveStageOptions& opt, const ImproveDistribution* dist,
                                    const ProgressFn& progress) {
  const auto nt = static_cast<int32_t>(out.tows.size());
  if (static_cast<int32_t>(tows.size()) != nt) throw Error("improve: the repair result does not match the tows");
  const bool split = dist != nullptr && dist->mpi != nullptr && dist->mpi->distributed();
  if (split && static_cast<int32_t>(dist->owner.size()) != nt) throw Error("improve: the tow owners do not match the tows");
  // This process improves tow t (all of them unless split).
  auto mine = [&](int32_t t) { return !split || dist->owner[t] == dist->mpi->rank(); };
  // Tows the check leaves out (ImproveStageOptions::unchecked).
  auto unchecked = [&](int32_t t) { return static_cast<size_t>(t) < opt.unchecked.size() && opt.unchecked[t]; };
  // Split runs check every local step on every rank, so that an error on one
  // rank is raised on all of them before the next exchange (no rank is left
  // waiting in a collective).
  const MpiContext* cs = split ? dist->mpi : nullptr;
  ImproveStageReport rep;
  std::vector<int32_t> subject;
  for (int32_t t = 0; t < nt; ++t) {
    if (out.tows[t].status == TowRepairStatus::kRepaired) subject.push_back(t);
  }
  // Locks per subject tow.
  std::vector<TowLocks> locks(nt);
  std::vector<std::vector<std::array<int32_t, 3>>> pair_ears(out.constraints.size());
  tbb::parallel_for(size_t(0), subject.size(), [&](size_t k) {
    const int32_t t = subject[k];
    TowLocks& l = locks[t];
    l.locked.assign(out.tows[t].mesh.vertices.size(), 0);
    for (size_t v = tows[t].vertices.size(); v < l.locked.size(); ++v) l.locked[v] = 1;
  });
  for (const PairConstraints& pc : out.constraints) {
    if (out.tows[pc.tow_a].status == TowRepairStatus::kRepaired) {
      TowLocks& l = locks[pc.tow_a];
      const size_t first = l.edges.size();
      add_chain(pc.chain_offsets_a, pc.chain_a, pc.chain_closed, l);
      if (opt.improve.keep_crossings) l.ear_edges.insert(l.ear_edges.end(), l.edges.begin() + first, l.edges.end());
    }
    if (out.tows[pc.tow_b].status == TowRepairStatus::kRepaired) {
      TowLocks& l = locks[pc.tow_b];
      const size_t first = l.edges.size();
      add_chain(pc.chain_offsets_b, pc.chain_b, pc.chain_closed, l);
      if (opt.improve.keep_crossings) l.second_edges.insert(l.second_edges.end(), l.edges.begin() + first, l.edges.end());
    }
  }
  // With keep_crossings (the resolution follows), a snap may leave an ear of
  // a chain (two curve edges: the curve turns there) on the first tow of a
  // pair, never on the second, so the two cannot both get the same one and
  // coincide there: the second's snaps and flips leave no ear, and the
  // triangles it has on vertices it shares with the first (from the
  // embedding; its curve and twins merges, done alike on both tows, rename
  // them) are out for the first's snaps (partner_ears). An edge on the
  // chains of a pair where the tow comes second is no ear edge. Measured (`--resolve split`, new triangles
  // under 5 degrees, no ear from any snap -> this): default RVE 121 -> 12
  // (largest aspect 2.3e4 -> 160), TexGen twill 16 -> 14, interlock 4x4x2
  // 302 -> 301, clipped TexGen twill 871 -> 872, the others the same, every
  // tow resolved as before. Letting the flips of the first tow leave ears too
  // made 2 tows of the interlock fail to resolve.
  if (opt.improve.keep_crossings) {
    tbb::parallel_for(size_t(0), out.constraints.size(), [&](size_t k) {
      const PairConstraints& pc = out.constraints[k];
      if (out.tows[pc.tow_a].status != TowRepairStatus::kRepaired ||
          out.tows[pc.tow_b].status != TowRepairStatus::kRepaired) {
        return;
      }
      // The second tow's triangles on three vertices it shares with the
      // first, in the first's vertices (every twin: a vertex may pair with
      // two coinciding ones).
      if (pc.vertex_pairs.empty()) return;
      const std::vector<char>& curve_b = locks[pc.tow_b].locked;  // a shared vertex is a curve vertex
      std::unordered_map<int32_t, std::vector<int32_t>> twins;
      for (const auto& vp : pc.vertex_pairs) twins[vp[1]].push_back(vp[0]);
      std::vector<std::array<int32_t, 3>>& ears = pair_ears[k];
      for (const Tri& t : out.tows[pc.tow_b].mesh.triangles) {
        if (!curve_b[t[0]] || !curve_b[t[1]] || !curve_b[t[2]]) continue;
        const auto x = twins.find(t[0]), y = twins.find(t[1]), z = twins.find(t[2]);
        if (x == twins.end() || y == twins.end() || z == twins.end()) continue;
        for (int32_t p : x->second) {
          for (int32_t q : y->second) {
            for (int32_t r : z->second) ears.push_back({p, q, r});
          }
        }
      }
    });
    for (size_t k = 0; k < out.constraints.size(); ++k) {
      std::vector<std::array<int32_t, 3>>& to = locks[out.constraints[k].tow_a].partner_ears;
      to.insert(to.end(), pair_ears[k].begin(), pair_ears[k].end());
    }
    // No ear edge that is also a chain edge of a pair where the tow comes second.
    tbb::parallel_for(size_t(0), subject.size(), [&](size_t k) {
      TowLocks& l = locks[subject[k]];
      if (l.second_edges.empty() || l.ear_edges.empty()) return;
      std::unordered_set<uint64_t> second;
      for (const auto& e : l.second_edges) second.insert(undirected_key(e[0], e[1]));
      std::erase_if(l.ear_edges, [&](const std::array<int32_t, 2>& e) { return second.count(undirected_key(e[0], e[1])) > 0; });
      std::vector<std::array<int32_t, 2>>().swap(l.second_edges);
    });
  }

  std::vector<std::vector<char>> frozen(nt);
  std::vector<ImproveResult> res(nt);
  // reverted: 1 keeps only the merges at rounding distance (CurveDrop::rounding:
  // needles removed, nothing moved), 2 the embedded mesh as it is.
  std::vector<char> has(nt, 0), dirty(nt, 0), reverted(nt, 0);
  // Pairs whose curves are not coarsened: 1, but for the merges at rounding
  // distance (CurveDrop::rounding); 2 (when even those fail to replay), none.
  std::vector<char> banned(out.constraints.size(), 0);
  std::vector<std::vector<detail::CurveDrop>> drops(nt);
  std::vector<std::vector<int32_t>> pairs_of(nt);
  for (size_t k = 0; k < out.constraints.size(); ++k) {
    pairs_of[out.constraints[k].tow_a].push_back(static_cast<int32_t>(k));
    pairs_of[out.constraints[k].tow_b].push_back(static_cast<int32_t>(k));
  }
  std::vector<ImproveInput> inputs(nt);
  for (int32_t t : subject) {
    ImproveInput& in = inputs[t];
    in.mesh = &out.tows[t].mesh;
    in.parent_triangle = &out.tows[t].parent_triangle;
    in.input = &tows[t];
    in.locked = std::move(locks[t].locked);
    in.locked_edges = std::move(locks[t].edges);
    in.ear_edges = std::move(locks[t].ear_edges);
    in.partner_ears = std::move(locks[t].partner_ears);
    dirty[t] = 1;
  }
  std::vector<std::unique_ptr<MeshImprover>> imp(nt);
  // Per tow (this process's): 1 once barred from outward volume-keeping
  // shifts (every vertex in ImproveInput::no_outward; see blame below).
  std::vector<char> barred(nt, 0);
  // The snaps of each tow's last improvement (not reverted): a redone tow replays them
  // (ImproveInput::snaps) instead of searching again.
  std::vector<std::vector<std::array<int32_t, 3>>> snap_log(nt);
  std::vector<char> logged(nt, 0);
  // Split runs: the smallest angle and largest aspect of each improved tow,
  // measured by its owner (the root then need not measure them again).
  std::vector<std::array<double, 2>> measured(nt, {0.0, 0.0});
  // The check's view of every tow: the changed triangles of an improved tow
  // and the bounds of its current mesh (this process's, or received).
  std::vector<std::vector<ChangedTri>> tris(nt);       // this process's tows
  std::vector<std::span<const ChangedTri>> tri_view(nt);  // every tow's: tris, or received
  std::vector<std::vector<char>> received;                // what tri_view points into (split runs)
  std::vector<Box3> boxes(nt);
  tbb::parallel_for(int32_t(0), nt, [&](int32_t t) { boxes[t] = out.tows[t].mesh.bounds(); });
  // Builds the improvers of `list` (all of them: the coarsening edits both
  // tows of every pair; or only this process's tows).
  auto build = [&](const std::vector<int32_t>& list, bool all) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, list.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const int32_t t = list[k];
        inputs[t].frozen = frozen[t];
        inputs[t].no_outward.assign(barred[t] ? out.tows[t].mesh.vertices.size() : 0, 1);
        inputs[t].snaps = logged[t] ? &snap_log[t] : nullptr;
        imp[t] = reverted[t] == 2 || !(all || mine(t)) ? nullptr : std::make_unique<MeshImprover>(inputs[t], opt.improve);
      }
    });
  };
  // The snap between the coarsening's two rounds (MeshImprover::prepare; a
  // reverted tow: the replayed rounding merges only).
  auto prepare = [&](const std::vector<int32_t>& list) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, list.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        const int32_t t = list[k];
        if (imp[t] && !reverted[t]) imp[t]->prepare(opt.improve);
      }
    });
  };
  // Bans the coarsening of pair k: both tows are redone without its merges,
  // the first time but for those at rounding distance (CurveDrop::rounding);
  // a second ban, or all, takes those too (a tow reverted to its embedded
  // mesh keeps none, so its partners may not either).
  auto ban = [&](int32_t k, bool all = false) {
    if (banned[k] >= 2) return;
    banned[k] = all ? 2 : banned[k] + 1;
    all = banned[k] == 2;
    for (int32_t t : {out.constraints[k].tow_a, out.constraints[k].tow_b}) {
      dirty[t] = 1;
      auto& d = drops[t];
      d.erase(std::remove_if(d.begin(), d.end(),
                             [&](const detail::CurveDrop& x) { return x.pair == k && (all || !x.rounding); }),
              d.end());
    }
  };
  // Meetings the embedded meshes already have (ImproveStageOptions::
  // contact_tows): the check run on the embedded meshes with every triangle
  // of the contact tows taken as changed. Found when the first round finds
  // violations; the corners of those meetings that lie within two edges of
  // a violating triangle's corners (embedded-mesh vertices) are then frozen
  // and the stage starts again. On the clipped TexGen plain weave (cut faces
  // overlapping in the domain's planes) the rounds otherwise found ~24,000
  // such meetings again and again and reverted 2 of its 4 tows. On the
  // clipped TexGen twill the meetings are cut-face rims lying on a
  // neighbour's cut face (line contacts, not coplanar): a flip or merge on
  // the cut face re-meets them, or tilts it through the neighbour's.
  // Measured (new triangles under 5 degrees, the CLI's defaults / --resolve
  // none), against the earlier rule (coplanar meetings only, of tows with a
  // line or area contact, the ring around every one frozen): clipped twill
  // 750 -> 374 / 794 -> 364, clipped plain weave 976 -> 918 (both); all
  // meetings with the rings frozen: 497 and 1,016; every meeting's corners,
  // near a violation or not: the raw TexGen plain weave 12 -> 68 (its 3
  // violations lie elsewhere; near them, nothing is frozen and it stays at
  // 12). Frozen only on demand: the raw TexGen twill has such meetings and
  // no violation.
  // With flips or smoothing the meetings near the violations, of any tow (an
  // input with no contact may have them too: the embedding of a randomly
  // rotated TexGen plain weave left crossings at rounding level, and without
  // the search the redos reverted 2 to 4 of its tows on 3 of 26 rotations,
  // 1,225 / 792 / 831 new slivers, now 46 / 138 / 52; an embedding with none
  // costs one check near the first round's violations and changes nothing);
  // with merges and snaps alone the coplanar ones of tows
  // in line or area contact, with their rings, as until 0.4.4: measured, new
  // triangles under 5 degrees, --resolve none, the rule of the first kind
  // against the second: --quality snap on the TexGen plain weave 150 / 120
  // (the frozen corners kept rounding-level snaps off its end caps: zero-area
  // triangles), on the clipped twill 667 / 554, --quality coarsen there 880 /
  // 767; --quality improve there 391 / 1,083 and all 364 / 794.
  const bool near_rule = opt.improve.flip || opt.improve.smooth;
  std::vector<char> contact(nt, 0);
  bool any_contact = false;
  for (int32_t t : subject) {
    if (near_rule || (static_cast<size_t>(t) < opt.contact_tows.size() && opt.contact_tows[t] >= 2)) {
      contact[t] = 1, any_contact = true;
    }
  }
  std::vector<std::vector<int32_t>> baseline(nt);  // per tow (this process's): seeds of its pre-existing meetings
  // within[t]: the embedded-mesh vertices of contact tow t within two edges
  // of a corner of a violating changed triangle of `found` (empty: none).
  std::vector<std::vector<char>> within(nt);
  auto near_violations = [&](const std::vector<Violation>& found) {
    std::vector<std::vector<int32_t>> corners(nt);
    for (const Violation& x : found) {
      // (Every process: the violations are merged, the embedded meshes the same everywhere.)
      if (contact[x.j]) corners[x.j].insert(corners[x.j].end(), x.src_b.begin(), x.src_b.end());
      if (x.a_changed && contact[x.i]) corners[x.i].insert(corners[x.i].end(), x.src_a.begin(), x.src_a.end());
    }
    tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
      within[t].clear();
      if (corners[t].empty()) return;
      const Tow& m = out.tows[t].mesh;
      std::vector<char>& w = within[t];
      w.assign(m.vertices.size(), 0);
      for (int32_t q : corners[t]) {
        if (q >= 0 && static_cast<size_t>(q) < w.size()) w[q] = 1;
      }
      std::vector<char> next;
      for (int ring = 0; ring < 2; ++ring) {
        next = w;
        for (const Tri& f : m.triangles) {
          if (w[f[0]] || w[f[1]] || w[f[2]]) next[f[0]] = next[f[1]] = next[f[2]] = 1;
        }
        w.swap(next);
      }
    });
  };
  // The meetings of the embedded meshes that involve a triangle with a
  // corner in `within` (those whose corners the freezing may keep); their
  // corners there go to `baseline`.
  auto find_baseline = [&](const std::vector<Violation>& round_violations) {
    std::vector<Violation> v;
    std::vector<char> near(nt, 0);
    // (Built inside the checked stage: a failure on one rank is raised on
    // every rank before the exchange below.)
    checked_stage(cs, [&] {
      if (near_rule) {
        near_violations(round_violations);
      } else {
        for (int32_t t = 0; t < nt; ++t) within[t].assign(contact[t] ? out.tows[t].mesh.vertices.size() : 0, 1);
      }
      for (int32_t t = 0; t < nt; ++t) near[t] = !within[t].empty();
      std::vector<std::vector<ChangedTri>> all(nt);
      std::vector<std::vector<char>> flagged(nt);
      std::vector<std::vector<int32_t>> identity(nt);
      std::vector<std::span<const ChangedTri>> view(nt);
      tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
        if (!near[t]) return;
        const Tow& m = out.tows[t].mesh;
        const std::vector<char>& w = within[t];
        flagged[t].resize(m.triangles.size());
        for (size_t f = 0; f < m.triangles.size(); ++f) {
          const Tri& x = m.triangles[f];
          flagged[t][f] = w[x[0]] || w[x[1]] || w[x[2]];
        }
        identity[t].resize(m.vertices.size());
        std::iota(identity[t].begin(), identity[t].end(), 0);
        all[t] = changed_triangles(t, m, flagged[t], identity[t]);
        view[t] = all[t];
      });
      std::vector<const Tow*> meshes(nt, nullptr);
      std::vector<const std::vector<char>*> changed(nt, nullptr);
      std::vector<const std::vector<int32_t>*> source(nt, nullptr);
      std::vector<char> scan(nt, 0);
      std::vector<Box3> embedded_boxes(nt);
      for (int32_t t = 0; t < nt; ++t) {
        scan[t] = mine(t) && !unchecked(t);
        embedded_boxes[t] = out.tows[t].mesh.bounds();
        if (scan[t]) meshes[t] = &out.tows[t].mesh;
        if (scan[t] && near[t]) changed[t] = &flagged[t], source[t] = &identity[t];
      }
      v = check(meshes, changed, near, embedded_boxes, view, near, scan, source);
    });
    if (split) v = share_violations(*dist, std::move(v));
    if (!near_rule) {
      // Only meetings in a common plane (both triangles on it: a coplanar
      // contact, such as two cut faces on one face of the domain).
      // (Each way: a zero-area triangle has every point on its "plane".)
      auto coplanar = [&](const Violation& x) {
        const Tow& a = out.tows[x.i].mesh;
        const Tow& b = out.tows[x.j].mesh;
        const Tri& ta = a.triangles[x.fa];
        const Tri& tb = b.triangles[x.fb];
        for (int k = 0; k < 3; ++k) {
          if (fast_orient3d(a.vertices[ta[0]], a.vertices[ta[1]], a.vertices[ta[2]], b.vertices[tb[k]]) != 0) return false;
          if (fast_orient3d(b.vertices[tb[0]], b.vertices[tb[1]], b.vertices[tb[2]], a.vertices[ta[k]]) != 0) return false;
        }
        return true;
      };
      v.erase(std::remove_if(v.begin(), v.end(), [&](const Violation& x) { return !coplanar(x); }), v.end());
    }
    // Counted once per triangle pair (a pair of contact tows finds each
    // meeting from both sides).
    std::vector<std::array<int32_t, 4>> pairs;
    pairs.reserve(v.size());
    for (const Violation& x : v) {
      pairs.push_back(x.i < x.j ? std::array<int32_t, 4>{x.i, x.fa, x.j, x.fb} : std::array<int32_t, 4>{x.j, x.fb, x.i, x.fa});
    }
    std::sort(pairs.begin(), pairs.end());
    rep.pre_existing_contacts = static_cast<int64_t>(std::unique(pairs.begin(), pairs.end()) - pairs.begin());
    auto keep = [&](int32_t t, const std::array<int32_t, 3>& src) {
      if (!mine(t) || within[t].empty()) return;
      for (int32_t q : src) {
        if (q >= 0 && within[t][q]) baseline[t].push_back(q);
      }
    };
    for (const Violation& x : v) {
      keep(x.j, x.src_b);
      if (x.a_changed) keep(x.i, x.src_a);
    }
  };
  bool restarted = false;
  for (int round = 0;; ++round) {
    // The freezing's stage: the round, but one ahead without snaps, where the
    // first round's kNoSnap marks would stop nothing (curve merges, flips,
    // moves and refinement ignore them) and its redo would find the same
    // violations again (measured on the interlock with --quality improve:
    // one check round fewer, the same meshes).
    const int stage = round + (opt.improve.snap ? 0 : 1);
    auto t0 = std::chrono::steady_clock::now();
    std::vector<int32_t> work;
    // Coarsening (planned in round 0, replayed after), until both sides of
    // every pair agree.
    int drop_passes = 0;
    for (;;) {
      work.clear();
      for (int32_t t : subject) {
        if (dirty[t]) work.push_back(t);
      }
      const bool coarsen = round == 0 && opt.improve.coarsen;
      bool again = false;
      if (coarsen) {
        // (Its passes, up to coarsen_passes in each of its two rounds; a
        // round ends early when a pass merges nothing.)
        StageProgress coarsening(progress, "repair: coarsening", 2 * int64_t{opt.improve.coarsen_passes});
        checked_stage(cs, [&] {
          // (Split runs: every process its own tows; coarsen_curves exchanges
          // what the pairs across processes need.)
          build(work, !split);
          std::vector<MeshImprover*> ptrs(nt, nullptr);
          for (int32_t t : work) ptrs[t] = imp[t].get();
          detail::CoarsenSplit spl;
          if (split) {
            spl.mpi = dist->mpi;
            spl.owner = dist->owner;
            spl.improved.assign(nt, 0);
            for (int32_t t : work) spl.improved[t] = reverted[t] != 2;
          }
          // Two rounds: the curves as embedded, then every remaining curve
          // point again once the tows are snapped (the snap takes free
          // vertices next to the curves away, so the lengths L at a point
          // are those that remain). Either round alone leaves
          // more slivers (README, "Element quality"): a merge of two close
          // curve points can need the free vertex that a snap takes, and a
          // short curve edge can become mergeable only once it has.
          detail::CoarsenOutcome co = detail::coarsen_curves(out.constraints, banned, ptrs, opt.improve,
                                                             split ? &spl : nullptr, [&] { prepare(work); },
                                                             [&] { coarsening.add(); });
          drops = std::move(co.drops);
          for (int32_t k : co.mismatched) ban(k);
          again = !co.mismatched.empty();
        });
        coarsening.finish();
      } else {
        std::vector<std::vector<detail::FailedDrop>> failed(nt);
        checked_stage(cs, [&] {
          build(work, false);
          tbb::parallel_for(size_t(0), work.size(), [&](size_t k) {
            const int32_t t = work[k];
            if (!imp[t]) return;
            failed[t] = detail::replay_drops(*imp[t], drops[t], false);
            // (A reverted tow has no second-round drops: those at rounding
            // distance are all the first round's, coarsen.h.)
            if (!reverted[t] && opt.improve.coarsen) imp[t]->prepare(opt.improve);
            const std::vector<detail::FailedDrop> second = detail::replay_drops(*imp[t], drops[t], true);
            failed[t].insert(failed[t].end(), second.begin(), second.end());
          });
        });
        if (split) share_failed_replays(*dist, work, failed);
        std::vector<detail::FailedDrop> fail;
        for (int32_t t : work) fail.insert(fail.end(), failed[t].begin(), failed[t].end());
        std::sort(fail.begin(), fail.end());
        fail.erase(std::unique(fail.begin(), fail.end()), fail.end());
        // In the first two redos (rounds 1 and 2: the second round's
        // violations freeze what the first one's only kept from snapping,
        // below), a merge that fails to replay (the
        // tow's frozen vertices or refused snaps changed its star) is
        // dropped on both tows of its pair and both are redone; the pair
        // keeps its other merges. Banning the whole pair instead lost most
        // merges of the generated weaves (twill at the CLI's defaults: 32 of
        // its 64 pairs banned, 1,996 -> 884 merges). With --resolve none:
        // default RVE 223 -> 72 new slivers, 5 M 37 -> 17, interlock 2,253 ->
        // 993, generated twill 738 -> 419. In later rounds, or after
        // kDropPasses such passes, the pairs still failing are banned as
        // before: dropping single merges in every round kept the clipped
        // TexGen twill's crossings coming back until 2 tows were reverted
        // (1,253).
        std::vector<int32_t> pairs;  // the pairs concerned, sorted (fail is sorted by pair)
        for (const detail::FailedDrop& f : fail) pairs.push_back(f.pair);
        pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
        if (stage >= 3 || ++drop_passes > kDropPasses) {
          // Once per pair (it may fail on both tows): a second ban would also
          // drop its merges at rounding distance.
          for (int32_t k : pairs) ban(k), again = true;
        } else {
          // With the failing merge go the pair's later merges that were
          // planned on a curve without it (deviation and quality judged
          // there): those whose point, target or curve neighbours is the
          // point or target of a merge removed before them (in planning
          // order, which is each tow's list order; on tow a's vertices,
          // known on both tows). The rest keep the chords they were judged on.
          std::vector<int32_t> tows_of;  // both tows of every pair concerned
          for (int32_t k : pairs) tows_of.push_back(out.constraints[k].tow_a), tows_of.push_back(out.constraints[k].tow_b);
          std::sort(tows_of.begin(), tows_of.end());
          tows_of.erase(std::unique(tows_of.begin(), tows_of.end()), tows_of.end());
          for (int32_t t : tows_of) dirty[t] = 1;
          tbb::parallel_for(size_t(0), tows_of.size(), [&](size_t w) {
            const int32_t t = tows_of[w];
            if (!mine(t)) return;
            std::vector<std::vector<int32_t>> gone(pairs.size());  // per pair: tow a's vertices of its removed merges
            auto& d = drops[t];
            size_t kept = 0;
            for (const detail::CurveDrop& x : d) {
              const auto at = std::lower_bound(pairs.begin(), pairs.end(), x.pair);
              bool remove = false;
              if (at != pairs.end() && *at == x.pair) {
                std::vector<int32_t>& seen = gone[static_cast<size_t>(at - pairs.begin())];
                const bool fails = std::binary_search(fail.begin(), fail.end(), detail::FailedDrop{x.pair, 0, x.id});
                bool depends = false;
                for (int32_t u : x.curve_a) depends = depends || (u >= 0 && std::find(seen.begin(), seen.end(), u) != seen.end());
                remove = fails || (depends && !x.rounding);  // (merges at rounding distance stay, as under a ban)
                if (remove) seen.push_back(x.curve_a[0]), seen.push_back(x.curve_a[1]);
              }
              if (!remove) d[kept++] = x;
            }
            d.resize(kept);
          });
          again = true;
        }
      }
      if (!again) break;
    }
    StageProgress improving(progress, "repair: improve", static_cast<int64_t>(work.size()));
    checked_stage(cs, [&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, work.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k, improving.add()) {
        const int32_t t = work[k];
        has[t] = reverted[t] != 2;
        if (!imp[t] || !mine(t)) {
          res[t] = ImproveResult();  // a reverted tow; or another rank's, received below
          imp[t].reset();
          continue;
        }
        if (!reverted[t]) imp[t]->improve(opt.improve);  // (reverted 1: the replayed rounding merges only)
        res[t] = imp[t]->finish();
        imp[t].reset();
        if (!reverted[t]) snap_log[t] = std::move(res[t].snaps), logged[t] = 1;
        if (split) measured[t] = measure(res[t].mesh);
      }
    });
    });
    improving.finish();
    // The check's view of this round's tows: their changed triangles and bounds.
    tbb::parallel_for(size_t(0), work.size(), [&](size_t k) {
      const int32_t t = work[k];
      if (!has[t]) {
        tris[t].clear();
        tri_view[t] = {};
        boxes[t] = out.tows[t].mesh.bounds();
      } else if (mine(t)) {
        tris[t] = changed_triangles(t, res[t]);
        tri_view[t] = tris[t];
        boxes[t] = res[t].mesh.bounds();
      }
    });
    if (split) checked_stage(cs, [&] { share_digests(*dist, work, has, tris, tri_view, boxes, received); });
    std::fill(dirty.begin(), dirty.end(), 0);
    rep.improve_seconds += seconds_since(t0);
    ++rep.rounds;

    // Check the current meshes.
    t0 = std::chrono::steady_clock::now();
    std::vector<const Tow*> meshes(nt, nullptr);
    std::vector<const std::vector<char>*> changed(nt, nullptr);
    std::vector<const std::vector<int32_t>*> source(nt, nullptr);
    std::vector<char> redo(nt, 0), scan(nt, 0);
    for (int32_t t = 0; t < nt; ++t) {
      scan[t] = mine(t) && !unchecked(t);
      if (!scan[t]) continue;
      meshes[t] = has[t] ? &res[t].mesh : &out.tows[t].mesh;
      if (has[t]) changed[t] = &res[t].changed, source[t] = &res[t].source_vertex;
    }
    for (int32_t t : work) redo[t] = 1;
    std::vector<Violation> v;
    {
      StageProgress checking(progress, "repair: check", std::count(scan.begin(), scan.end(), char(1)));
      checked_stage(cs, [&] { v = check(meshes, changed, has, boxes, tri_view, redo, scan, source, &checking); });
      checking.finish();
    }
    if (split) v = share_violations(*dist, std::move(v));
    rep.check_seconds += seconds_since(t0);
    if (v.empty()) break;
    rep.violations += static_cast<int64_t>(v.size());
    if (round == 0 && !restarted && any_contact) {
      // Violations on an input with contacts: freeze the corners of the
      // meetings the embedded meshes already have near them and start
      // again, the coarsening planned anew (replayed merges across the
      // frozen cut faces would meet them again). (Every process takes the
      // same branch: the violations are merged, the decision is shared.)
      restarted = true;
      t0 = std::chrono::steady_clock::now();
      find_baseline(v);
      rep.check_seconds += seconds_since(t0);
      int any_kept = 0;
      for (int32_t t = 0; t < nt && !any_kept; ++t) any_kept = !baseline[t].empty();
      if (split) any_kept = dist->mpi->max(any_kept);  // (every process takes the same branch)
      if (any_kept) {
        tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
          if (!baseline[t].empty()) freeze_ring(out.tows[t].mesh, baseline[t], frozen[t], /*ring=*/!near_rule);
          baseline[t].clear();
        });
        for (int32_t t : subject) dirty[t] = 1;
        for (auto& x : tri_view) x = {};
        received.clear();
        std::fill(banned.begin(), banned.end(), 0);
        std::fill(logged.begin(), logged.end(), 0);
        for (auto& d : drops) d.clear();
        round = -1;
        continue;
      }
    }

    // Freeze at each violation (both sides where both changed), or revert:
    // after the first round the violating triangles' corners take part in
    // no snap (kNoSnap: they may still be merged along their curve, flipped
    // and moved); after the second, the tow's kNoSnap marks become kFrozen
    // and so do the violating triangles' corners; after later rounds their
    // whole ring. On the weaves `generate --weave W` makes by default the
    // first round's crossings all come from snaps: with the corners frozen
    // outright the curve merges and flips at them were lost too. Measured
    // with --resolve none, new triangles under 5 degrees, corners frozen
    // after the first round and their ring after later ones -> the above:
    // generated plain weave 126 -> 0, twill 403 -> 0, satin 499 -> 0,
    // default RVE 58 -> 33, 5 M 17 -> 4, clipped TexGen twill 963 -> 870,
    // the others the same (interlock 4x4x2 592, TexGen sets, generated 4x4
    // plain weave, orthogonal 3D weave; no tow reverted). Without the second
    // round's hardening the redos kept finding crossings (interlock 1,743,
    // default RVE 107); with the ring from the second round the clipped
    // twill gave 754 but the interlock 659 and the default RVE 46.
    // Before, ring from the first round -> corners first:
    // default RVE 305 -> 223 (largest aspect 4.9e3 -> 352), 5 M 87 -> 37,
    // clipped TexGen twill 1,128 -> 1,010, interlock 2,260 -> 2,253, the
    // TexGen sets unchanged, the weaves `generate --weave W` makes by default
    // within 4 % either way (plain 520 -> 528, twill 763 -> 738), no tow
    // reverted; corners only in every round left
    // the clipped plain weave 1,335 (992), corners in the first two rounds
    // the clipped twill 1,291 (1,010; default RVE 206).
    std::vector<std::vector<int32_t>> seeds(nt);
    // (A changed triangle's corners come from src; seeds only matter to the
    // process that improves the tow.)
    std::vector<int32_t> to_revert;
    auto blame = [&](int32_t t, const std::array<int32_t, 3>& src) {
      // A blamed triangle with a corner that a move shifted outward
      // (ImproveOptions::keep_star_volume_outward) and none that a snap
      // merged a vertex into (then the snap is the likelier cause, and the
      // corners it froze deal with it): the tow's moves shift no vertex
      // outward from now on (only inward; the other tows keep their outward
      // shifts). Measured, new triangles under 5 degrees, --resolve split /
      // none: as now 32 / 86 on the generated 4x4x2 interlock, 750 / 794 on
      // the clipped TexGen twill, 0 / 0 on the generated twill; barring
      // whatever the snaps, 32 / 86, 750 / 797, 0 / 109 (the twill's
      // first-round crossings come from snaps, and its redos without
      // outward shifts dropped curve merges); no barring, or only the
      // shifted corners barred, 32 / 5,590 (without a resolution the redos
      // shifted other vertices into the neighbours, round after round),
      // 665 / 1,728; every blamed tow barred: 32 / 300, 775 / 825, default
      // RVE 7 / 33 (now 4 / 31).
      if (mine(t) && has[t] && !barred[t]) {
        const std::vector<int32_t>& shifted = res[t].shifted_outward;
        auto lifted = [&](int32_t s) { return s >= 0 && std::binary_search(shifted.begin(), shifted.end(), s); };
        auto snapped = [&](int32_t s) {
          return s >= 0 && std::any_of(snap_log[t].begin(), snap_log[t].end(),
                                       [&](const std::array<int32_t, 3>& sn) { return sn[1] == s; });
        };
        // (The snaps are looked at only for the rare triangle with a shifted corner.)
        if (std::any_of(src.begin(), src.end(), lifted) && std::none_of(src.begin(), src.end(), snapped)) {
          barred[t] = 1;
        }
      }
      if (stage + 1 >= opt.max_rounds) {
        to_revert.push_back(t);
      } else if (mine(t)) {
        for (int32_t s : src) {
          if (s >= 0) seeds[t].push_back(s);  // not a Steiner point
        }
      }
      dirty[t] = 1;
    };
    for (const Violation& x : v) {
      blame(x.j, x.src_b);
      if (x.a_changed) blame(x.i, x.src_a);
    }
    // Reverts, once per tow and round: first to its rounding merges (its
    // pairs' other merges banned on both sides), then, if it is blamed
    // again, to the embedded mesh (every merge of its pairs banned).
    std::sort(to_revert.begin(), to_revert.end());
    to_revert.erase(std::unique(to_revert.begin(), to_revert.end()), to_revert.end());
    std::vector<int32_t> soft, hard;
    for (int32_t t : to_revert) {
      if (reverted[t] == 2) continue;
      std::vector<int32_t>& list = reverted[t] == 0 ? soft : hard;
      list.insert(list.end(), pairs_of[t].begin(), pairs_of[t].end());
      ++reverted[t];
    }
    std::sort(hard.begin(), hard.end());
    hard.erase(std::unique(hard.begin(), hard.end()), hard.end());
    std::sort(soft.begin(), soft.end());
    soft.erase(std::unique(soft.begin(), soft.end()), soft.end());
    for (int32_t k : hard) ban(k, true);
    for (int32_t k : soft) {
      if (banned[k] == 0) ban(k);
    }
    tbb::parallel_for(int32_t(0), nt, [&](int32_t t) {
      if (seeds[t].empty()) return;
      if (stage > 0) std::replace(frozen[t].begin(), frozen[t].end(), kNoSnap, kFrozen);
      freeze_ring(out.tows[t].mesh, seeds[t], frozen[t], stage > 1, stage == 0);
    });
  }

  // Apply: meshes, numbering, constraints, quality (the root alone when split).
  std::vector<TowTally> tally(nt);
  for (int32_t t : subject) {
    if (!mine(t)) continue;
    TowTally& y = tally[t];
    y.frozen = static_cast<int64_t>(frozen[t].size()) - std::count(frozen[t].begin(), frozen[t].end(), char(0));
    y.barred = barred[t];
    if (split && !has[t]) measured[t] = measure(out.tows[t].mesh);  // (reverted: the embedded mesh)
    for (const detail::CurveDrop& d : drops[t]) {
      if (!has[t] || (banned[d.pair] && !d.rounding) || out.constraints[d.pair].tow_a != t) continue;
      ++y.merged;
      y.deviation = std::max(y.deviation, d.deviation);
    }
  }
  if (split) {
    checked_stage(cs, [&] { gather_results(*dist, subject, has, res, measured, tally); });
    if (!dist->mpi->is_root()) return rep;
  }
  for (int32_t t : subject) {
    rep.frozen_vertices += tally[t].frozen;
    rep.outward_barred_tows += static_cast<int32_t>(tally[t].barred);
    rep.curve_points_merged += tally[t].merged;
    rep.curve_deviation = std::max(rep.curve_deviation, tally[t].deviation);
    if (reverted[t]) ++rep.reverted_tows;
    if (!has[t]) continue;
    const ImproveStats& s = res[t].stats;
    rep.collapses += s.collapses;
    rep.flips += s.flips;
    rep.smoothed_vertices += s.smoothed_vertices;
    rep.steiner_vertices += s.steiner_vertices;
    rep.max_displacement = std::max(rep.max_displacement, s.max_displacement);
    if (s.curve_collapses + s.collapses + s.flips + s.smoothed_vertices > 0) ++rep.improved_tows;
    if (s.volume_before != 0) {
      rep.max_relative_volume_change =
          std::max(rep.max_relative_volume_change, std::abs(s.volume_after - s.volume_before) / std::abs(s.volume_before));
    }
  }
  tbb::parallel_for(size_t(0), out.constraints.size(), [&](size_t k) {
    PairConstraints& pc = out.constraints[k];
    const bool ma = has[pc.tow_a], mb = has[pc.tow_b];
    for (auto& vp : pc.vertex_pairs) {
      if (ma) vp[0] = res[pc.tow_a].vertex_map[vp[0]];
      if (mb) vp[1] = res[pc.tow_b].vertex_map[vp[1]];
    }
    // Merged curve points map onto their neighbour: one row, one chain entry.
    std::sort(pc.vertex_pairs.begin(), pc.vertex_pairs.end());
    pc.vertex_pairs.erase(std::unique(pc.vertex_pairs.begin(), pc.vertex_pairs.end()), pc.vertex_pairs.end());
    if (ma) remap_chains(res[pc.tow_a].vertex_map, pc.chain_offsets_a, pc.chain_a);
    if (mb) remap_chains(res[pc.tow_b].vertex_map, pc.chain_offsets_b, pc.chain_b);
  });
  tbb::parallel_for(size_t(0), subject.size(), [&](size_t k) {
    const int32_t t = subject[k];
    TowRepair& tr = out.tows[t];
    if (has[t]) {
      const size_t nin = tows[t].vertices.size();
      tr.source_vertex.resize(res[t].source_vertex.size());
      for (size_t v = 0; v < tr.source_vertex.size(); ++v) {
        const int32_t s = res[t].source_vertex[v];
        tr.source_vertex[v] = static_cast<size_t>(s) < nin ? s : -1;
      }
      tr.mesh = std::move(res[t].mesh);
      tr.parent_triangle = std::move(res[t].parent_triangle);
      res[t] = ImproveResult();
    }
    // The quality of every subject tow (a reverted one: its embedded mesh),
    // measured by its owner in a split run.
    if (split) {
      tr.min_angle_deg = measured[t][0];
      tr.max_aspect_ratio = measured[t][1];
      return;
    }
    if (!opt.measure || tr.mesh.triangles.empty()) return;
    const std::array<double, 2> e = quality_extremes(tr.mesh);
    tr.min_angle_deg = e[0];
    tr.max_aspect_ratio = e[1];
  });
  return rep;
}

}  // namespace rve::parallel
