// repair(): gather -> embed -> constraints -> quality, each a TBB loop whose
// tasks write their own slot (see parallel/repair.h).
//
// Notation: "side" 0 is a pair's tow_a, 1 its tow_b. For pair k and side s,
// local[k].point[s][i] is the index of the pair's point i among the points
// given to embed_curves for that side's tow, local[k].segment[s][j] that of
// the first piece of segment j (-1 when both its points became one point of
// that tow) and local[k].pieces[s][j] its number of pieces: a segment through
// a triple point (core/triple_points.h) is given to embed_curves as the two
// pieces on either side of it, consecutive, from its p to its q.
#include "parallel/repair.h"

#include "core/error.h"
#include "core/quality.h"
#include "core/triple_points.h"
#include "parallel/improve.h"
#include "parallel/progress.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstring>
#include <numeric>
#include <span>
#include <tuple>

namespace rve::parallel {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct PairLocal {
  std::array<std::vector<int32_t>, 2> point, segment, pieces;
  // Per side: the tow's point index of each of the pair's triple points, in
  // the order of Triples::of_pair.
  std::array<std::vector<int32_t>, 2> triple_point;
};

// The accepted triple points, indexed by tow and by pair.
struct Triples {
  TriplePointSet set;
  std::vector<std::vector<std::array<int32_t, 2>>> of_tow;   // per tow: (triple, j: its place in tow[])
  std::vector<std::vector<std::array<int32_t, 2>>> of_pair;  // per pair: (segment, triple), sorted

};

// One side of a usable pair, as seen from its tow.
struct TowSide {
  int32_t pair;
  int32_t side;
};

// A pair's point on one tow, with the bits that identify it there.
struct PointKey {
  Simplex where;
  std::array<uint64_t, 3> bits;
  int32_t ref;  // index into the tow's flat list of (pair, side, point)
};

std::array<uint64_t, 3> bits_of(const Vec3& p) {
  return {std::bit_cast<uint64_t>(p.x()), std::bit_cast<uint64_t>(p.y()),
          std::bit_cast<uint64_t>(p.z())};
}

std::string tow_label(const std::vector<Tow>& tows, int32_t t) {
  return tows[t].name.empty() ? "#" + std::to_string(t) : tows[t].name;
}

// The embed input of tow t from its pair sides (in pair order) and its triple
// points.
EmbedInput gather_tow(const std::vector<PairCurves>& pairs, const std::vector<TowSide>& sides,
                      const Triples& triples, int32_t t, std::vector<PairLocal>& local) {
  EmbedInput in;
  std::vector<PointKey> keys;
  std::vector<std::pair<int32_t, int32_t>> refs;  // (side entry, point index), or (-1, q) for the
                                                  // tow's triple point of_tow[t][q]
  for (int32_t e = 0; e < static_cast<int32_t>(sides.size()); ++e) {
    const PairCurves& pc = pairs[sides[e].pair];
    const bool on_b = sides[e].side == 1;
    for (int32_t i = 0; i < static_cast<int32_t>(pc.points.size()); ++i) {
      keys.push_back({on_b ? pc.points[i].on_b : pc.points[i].on_a, bits_of(pc.positions[i]),
                      static_cast<int32_t>(refs.size())});
      refs.emplace_back(e, i);
    }
  }
  const auto& mine = triples.of_tow[t];
  for (int32_t q = 0; q < static_cast<int32_t>(mine.size()); ++q) {
    const TriplePoint& tp = triples.set.points[mine[q][0]];
    keys.push_back({Simplex::face(tp.tri[mine[q][1]]), bits_of(tp.position), static_cast<int32_t>(refs.size())});
    refs.emplace_back(-1, q);
  }
  std::vector<int32_t> triple_local(mine.size(), -1);
  // Sorted by (simplex, bits) for determinism: the numbering of the tow's
  // points must not depend on the pair order beyond what the key says.
  std::sort(keys.begin(), keys.end(), [](const PointKey& x, const PointKey& y) {
    return std::tie(x.where, x.bits, x.ref) < std::tie(y.where, y.bits, y.ref);
  });
  for (const TowSide& s : sides) {
    local[s.pair].point[s.side].assign(pairs[s.pair].points.size(), -1);
  }
  for (size_t k = 0; k < keys.size(); ++k) {
    const auto [e, i] = refs[keys[k].ref];
    if (k == 0 || keys[k].where != keys[k - 1].where || keys[k].bits != keys[k - 1].bits) {
      const Vec3& x = e < 0 ? triples.set.points[mine[i][0]].position : pairs[sides[e].pair].positions[i];
      in.points.push_back({keys[k].where, x});
    }
    const int32_t here = static_cast<int32_t>(in.points.size()) - 1;
    if (e < 0) {
      triple_local[i] = here;
    } else {
      local[sides[e].pair].point[sides[e].side][i] = here;
    }
  }
  // Each triple point's place on this tow, for the constraints of its pairs.
  for (const TowSide& s : sides) {
    const auto& tp = triples.of_pair[s.pair];
    std::vector<int32_t>& out = local[s.pair].triple_point[s.side];
    out.assign(tp.size(), -1);
    for (size_t u = 0; u < tp.size(); ++u) {
      // mine is sorted by triple (find_triples adds them in triple order).
      auto it = std::lower_bound(mine.begin(), mine.end(), std::array<int32_t, 2>{tp[u][1], -1});
      if (it != mine.end() && (*it)[0] == tp[u][1]) out[u] = triple_local[it - mine.begin()];
    }
  }
  for (const TowSide& s : sides) {
    const PairCurves& pc = pairs[s.pair];
    const std::vector<int32_t>& pt = local[s.pair].point[s.side];
    std::vector<int32_t>& seg = local[s.pair].segment[s.side];
    std::vector<int32_t>& pieces = local[s.pair].pieces[s.side];
    const std::vector<int32_t>& tpl = local[s.pair].triple_point[s.side];
    const auto& tp = triples.of_pair[s.pair];
    seg.assign(pc.segments.size(), -1);
    pieces.assign(pc.segments.size(), 0);
    size_t u = 0;  // tp is sorted by segment
    for (size_t j = 0; j < pc.segments.size(); ++j) {
      const CurveSegment& cs = pc.segments[j];
      const int32_t p = pt[cs.p], q = pt[cs.q];
      while (u < tp.size() && tp[u][0] < static_cast<int32_t>(j)) ++u;
      const int32_t x = u < tp.size() && tp[u][0] == static_cast<int32_t>(j) ? tpl[u] : -1;
      if (p == q) continue;
      const int32_t face = s.side == 1 ? cs.tri_b : cs.tri_a;
      seg[j] = static_cast<int32_t>(in.segments.size());
      if (x >= 0 && x != p && x != q) {
        in.segments.push_back({p, x, face});
        in.segments.push_back({x, q, face});
        pieces[j] = 2;
      } else {
        in.segments.push_back({p, q, face});
        pieces[j] = 1;
      }
    }
  }
  return in;
}

// Appends the chain of curve `c` of `pc` on one side to `chain`.
void append_curve_chain(const PairCurves& pc, const Curve& c, const std::vector<int32_t>& pt,
                        const std::vector<int32_t>& seg, const std::vector<int32_t>& pieces, const EmbedResult& r,
                        std::vector<int32_t>& chain, const std::string& where) {
  const size_t n = c.points.size();
  if (n == 0) return;
  const size_t begin = chain.size();
  chain.push_back(r.point_vertex[pt[c.points[0]]]);
  for (size_t k = 0; k < c.segments.size(); ++k) {
    const int32_t from = c.points[k], to = c.points[(k + 1) % n];
    const CurveSegment& cs = pc.segments[c.segments[k]];
    const bool forward = cs.p == from && cs.q == to;
    if (!forward && !(cs.q == from && cs.p == to)) {
      throw Error("curve segment " + std::to_string(c.segments[k]) +
                  " does not join its curve's points " + std::to_string(from) + " and " +
                  std::to_string(to) + " (" + where + ")");
    }
    const int32_t first_piece = seg[c.segments[k]];
    if (first_piece < 0) continue;  // both points are one vertex of this tow
    const int32_t np = pieces[c.segments[k]];
    for (int32_t u = 0; u < np; ++u) {
      const int32_t ls = forward ? first_piece + u : first_piece + np - 1 - u;
      const int32_t* b = r.segment_chain_vertices.data() + r.segment_chain_offsets[ls];
      const int32_t* e = r.segment_chain_vertices.data() + r.segment_chain_offsets[ls + 1];
      std::span<const int32_t> sc(b, e);
      const int32_t first = forward ? sc.front() : sc.back();
      if (first != chain.back()) {
        throw Error("segment chain " + std::to_string(ls) + " does not start at the end of the "
                    "chain so far (" + where + ")");
      }
      if (forward) {
        chain.insert(chain.end(), sc.begin() + 1, sc.end());
      } else {
        chain.insert(chain.end(), sc.rbegin() + 1, sc.rend());
      }
    }
  }
  if (c.closed && chain.size() - begin > 1) {
    if (chain.back() != chain[begin]) {
      throw Error("closed curve's chain does not return to its start (" + where + ")");
    }
    chain.pop_back();
  }
}

PairConstraints build_constraints(const PairCurves& pc, const PairLocal& loc, const Triples& triples,
                                  int32_t k, const EmbedResult& ra, const EmbedResult& rb, const Tow& ma,
                                  const Tow& mb, const std::string& where) {
  PairConstraints out;
  out.tow_a = pc.tow_a;
  out.tow_b = pc.tow_b;
  out.vertex_pairs.reserve(pc.points.size());
  for (size_t i = 0; i < pc.points.size(); ++i) {
    const int32_t va = ra.point_vertex[loc.point[0][i]];
    const int32_t vb = rb.point_vertex[loc.point[1][i]];
    if (std::memcmp(ma.vertices[va].data(), mb.vertices[vb].data(), sizeof(Vec3)) != 0) {
      throw Error("constraint vertices " + std::to_string(va) + " and " + std::to_string(vb) +
                      " of curve point " + std::to_string(i) + " differ in their bits (" + where +
                      ")",
                  {.element = static_cast<int64_t>(i), .element_kind = "curve point"});
    }
    out.vertex_pairs.push_back({va, vb});
  }
  // The triple points on the pair's curves: shared by construction.
  for (size_t u = 0; u < triples.of_pair[k].size(); ++u) {
    const int32_t va = ra.point_vertex[loc.triple_point[0][u]];
    const int32_t vb = rb.point_vertex[loc.triple_point[1][u]];
    if (std::memcmp(ma.vertices[va].data(), mb.vertices[vb].data(), sizeof(Vec3)) != 0) {
      throw Error("constraint vertices " + std::to_string(va) + " and " + std::to_string(vb) +
                      " of triple point " + std::to_string(triples.of_pair[k][u][1]) +
                      " differ in their bits (" + where + ")",
                  {.element = triples.of_pair[k][u][1], .element_kind = "triple point"});
    }
    out.vertex_pairs.push_back({va, vb});
  }
  // Sorted for a canonical order (and duplicates removed: two points of the
  // pair can meet in one vertex on both sides only if they are the same point).
  std::sort(out.vertex_pairs.begin(), out.vertex_pairs.end());
  out.vertex_pairs.erase(std::unique(out.vertex_pairs.begin(), out.vertex_pairs.end()),
                         out.vertex_pairs.end());
  for (const Curve& c : pc.curves) {
    append_curve_chain(pc, c, loc.point[0], loc.segment[0], loc.pieces[0], ra, out.chain_a, where + ", side a");
    append_curve_chain(pc, c, loc.point[1], loc.segment[1], loc.pieces[1], rb, out.chain_b, where + ", side b");
    out.chain_offsets_a.push_back(static_cast<int64_t>(out.chain_a.size()));
    out.chain_offsets_b.push_back(static_cast<int64_t>(out.chain_b.size()));
    out.chain_closed.push_back(c.closed ? 1 : 0);
  }
  std::vector<int32_t> shared_a, shared_b;
  for (const auto& [a, b] : out.vertex_pairs) shared_a.push_back(a), shared_b.push_back(b);
  std::sort(shared_a.begin(), shared_a.end());
  std::sort(shared_b.begin(), shared_b.end());
  for (int32_t v : out.chain_a) out.unshared_a += !std::binary_search(shared_a.begin(), shared_a.end(), v);
  for (int32_t v : out.chain_b) out.unshared_b += !std::binary_search(shared_b.begin(), shared_b.end(), v);
  return out;
}

void copy_unchanged(const Tow& in, TowRepair& out) {
  out.mesh = in;
  out.parent_triangle.resize(in.triangles.size());
  std::iota(out.parent_triangle.begin(), out.parent_triangle.end(), 0);
}

// What repair() decides from `det` alone before any work: refused tows, the
// usable pairs and the pair sides of each tow, the pairs skipped so far.
struct Plan {
  std::vector<bool> refused;
  std::vector<std::string> refused_message;  // #tows
  std::vector<std::vector<TowSide>> sides;   // #tows
  std::vector<int32_t> usable;
  std::vector<SkippedRepairPair> skipped_pairs;
  int64_t contact_pairs = 0;
};

Plan make_plan(const std::vector<Tow>& tows, const DetectResult& det) {
  const int32_t nt = static_cast<int32_t>(tows.size());
  const int32_t np = static_cast<int32_t>(det.pairs.size());
  Plan plan;
  plan.refused.assign(nt, false);
  plan.refused_message.resize(nt);
  plan.sides.resize(nt);
  std::vector<std::string> skip_why(nt);  // why a refused tow's pairs are skipped
  for (const SelfIntersection& s : det.self_intersections) {
    if (s.tow < 0 || s.tow >= nt) throw Error("self-intersection of tow " + std::to_string(s.tow) + " out of range");
    plan.refused[s.tow] = true;
    plan.refused_message[s.tow] = std::to_string(s.triangle_pairs) + " self-intersecting triangle pairs";
    skip_why[s.tow] = " intersects itself";
  }
  for (const RefusedTow& r : det.refused_tows) {  // (the caller's refusals: DetectOptions::refuse)
    if (r.tow < 0 || r.tow >= nt) throw Error("refused tow " + std::to_string(r.tow) + " out of range");
    plan.refused[r.tow] = true;
    plan.refused_message[r.tow] = r.reason;
    skip_why[r.tow] = " was refused: " + r.reason;
  }
  for (int32_t k = 0; k < np; ++k) {
    const PairCurves& pc = det.pairs[k];
    if (pc.tow_a < 0 || pc.tow_b >= nt || pc.tow_a >= pc.tow_b) {
      throw Error("detection pair " + std::to_string(k) + " names tows " + std::to_string(pc.tow_a) +
                  ", " + std::to_string(pc.tow_b) + " (the RVE has " + std::to_string(nt) + ")");
    }
    if (plan.refused[pc.tow_a] || plan.refused[pc.tow_b]) {
      const int32_t t = plan.refused[pc.tow_a] ? pc.tow_a : pc.tow_b;
      plan.skipped_pairs.push_back({k, "tow " + tow_label(tows, t) + skip_why[t]});
      continue;
    }
    if (pc.status == PairStatus::kContact) {
      plan.skipped_pairs.push_back({k, "contact only (no crossing curve)"});
      ++plan.contact_pairs;
      continue;
    }
    if (pc.status != PairStatus::kIntersecting) continue;
    plan.usable.push_back(k);
    plan.sides[pc.tow_a].push_back({k, 0});
    plan.sides[pc.tow_b].push_back({k, 1});
  }
  return plan;
}

// The embed stage of one tow: tr starts as the plan left it (status and
// message of a refused tow).
void embed_tow(const Tow& tow, const EmbedInput& in, const EmbedOptions& opt, EmbedWorkspace& ws,
               TowRepair& tr, EmbedResult& res) {
  tr.points = static_cast<int64_t>(in.points.size());
  tr.segments = static_cast<int64_t>(in.segments.size());
  if (in.points.empty()) {
    copy_unchanged(tow, tr);
    return;
  }
  embed_curves(tow, in, opt, ws, res);
  if (res.status != EmbedStatus::kOk) {
    tr.status = TowRepairStatus::kFailed;
    tr.message = res.message.empty() ? std::string("embedding failed") : res.message;
    copy_unchanged(tow, tr);
    return;
  }
  tr.status = TowRepairStatus::kRepaired;
  tr.mesh = std::move(res.mesh);
  tr.mesh.name = tow.name;
  tr.parent_triangle = std::move(res.parent_triangle);
  tr.inserted_vertices = res.inserted_vertices;
  tr.crossing_vertices = res.crossing_vertices;
  tr.retriangulated_triangles = res.retriangulated_triangles;
}

void measure_quality(TowRepair& tr) {
  if (tr.mesh.triangles.empty()) return;
  const std::array<double, 2> e = quality_extremes(tr.mesh);
  tr.min_angle_deg = e[0];
  tr.max_aspect_ratio = e[1];
}

// The triple points of the usable pairs, indexed. Depends on `tows` and
// `det` alone (every process of a distributed run finds the same).
Triples find_triples(const std::vector<Tow>& tows, const DetectResult& det, const Plan& plan) {
  Triples t;
  t.set = find_triple_points(tows, det.pairs, plan.usable);
  t.of_tow.resize(tows.size());
  t.of_pair.resize(det.pairs.size());
  for (int32_t i = 0; i < static_cast<int32_t>(t.set.points.size()); ++i) {
    const TriplePoint& tp = t.set.points[i];
    for (int32_t j = 0; j < static_cast<int32_t>(tp.tow.size()); ++j) t.of_tow[tp.tow[j]].push_back({i, j});
    for (const auto& [k, seg] : tp.seg) t.of_pair[k].push_back({seg, i});
  }
  // Sorted by segment: gather walks them along the pair's segments.
  for (auto& v : t.of_pair) std::sort(v.begin(), v.end());
  return t;
}

// Gathers the embed inputs of the tows with want[t] (and fills `local` for
// their pair sides).
std::vector<EmbedInput> gather_tows(const DetectResult& det, const Plan& plan, const Triples& triples,
                                    const std::vector<char>& want, std::vector<PairLocal>& local) {
  const int32_t nt = static_cast<int32_t>(plan.sides.size());
  std::vector<EmbedInput> inputs(nt);
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t t = r.begin(); t != r.end(); ++t) {
      if (want[t] && !plan.sides[t].empty()) inputs[t] = gather_tow(det.pairs, plan.sides[t], triples, t, local);
    }
  });
  return inputs;
}

// Stage 3 of repair(): the constraints of every usable pair whose two tows
// were repaired; `results` holds each repaired tow's point_vertex and chains.
void constraints_stage(const std::vector<Tow>& tows, const DetectResult& det, Plan& plan,
                       const std::vector<PairLocal>& local, const Triples& triples,
                       const std::vector<EmbedResult>& results,
                       RepairResult& out) {
  std::vector<int32_t> done_pairs;
  for (int32_t k : plan.usable) {
    const PairCurves& pc = det.pairs[k];
    const TowRepair& a = out.tows[pc.tow_a];
    const TowRepair& b = out.tows[pc.tow_b];
    if (a.status == TowRepairStatus::kRepaired && b.status == TowRepairStatus::kRepaired) {
      done_pairs.push_back(k);
    } else {
      const int32_t t = a.status != TowRepairStatus::kRepaired ? pc.tow_a : pc.tow_b;
      out.skipped_pairs.push_back({k, "repair of tow " + tow_label(tows, t) + " failed"});
    }
  }
  std::sort(out.skipped_pairs.begin(), out.skipped_pairs.end(),
            [](const SkippedRepairPair& x, const SkippedRepairPair& y) { return x.pair < y.pair; });
  out.constraints.resize(done_pairs.size());
  out.constraint_pair = done_pairs;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, done_pairs.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const PairCurves& pc = det.pairs[done_pairs[i]];
      const std::string where = "tows " + tow_label(tows, pc.tow_a) + " and " + tow_label(tows, pc.tow_b);
      out.constraints[i] = build_constraints(pc, local[done_pairs[i]], triples, done_pairs[i], results[pc.tow_a], results[pc.tow_b],
                                             out.tows[pc.tow_a].mesh, out.tows[pc.tow_b].mesh, where);
    }
  });
}

}  // namespace

std::vector<char> tows_in_contact(const DetectResult& det, size_t num_tows) {
  std::vector<char> in(num_tows, 0);
  for (const PairCurves& c : det.pairs) {
    if (c.contacts == 0) continue;
    const char level = c.contacts > c.point_contacts ? 2 : 1;
    for (int32_t t : {c.tow_a, c.tow_b}) {
      if (t >= 0 && static_cast<size_t>(t) < num_tows) in[t] = std::max(in[t], level);
    }
  }
  return in;
}

void set_quality_mode(std::string_view mode, RepairOptions& o) {
  if (std::find(kQualityModes.begin(), kQualityModes.end(), mode) == kQualityModes.end()) {
    throw Error("unknown quality mode '" + std::string(mode) + "' (none, coarsen, snap, improve or all)");
  }
  ImproveOptions& im = o.quality.improve;
  o.improve = mode != "none";
  im.coarsen = o.improve;
  im.snap = mode == "snap" || mode == "all";
  im.flip = im.smooth = im.refine = mode == "improve" || mode == "all";
}

const char* tow_repair_status_name(TowRepairStatus s) {
  switch (s) {
    case TowRepairStatus::kUntouched: return "untouched";
    case TowRepairStatus::kRepaired: return "repaired";
    case TowRepairStatus::kRefused: return "refused";
    case TowRepairStatus::kFailed: return "failed";
  }
  return "unknown";
}

int64_t RepairResult::inserted_vertices() const {
  int64_t n = 0;
  for (const TowRepair& t : tows) n += t.inserted_vertices;
  return n;
}
int64_t RepairResult::retriangulated_triangles() const {
  int64_t n = 0;
  for (const TowRepair& t : tows) n += t.retriangulated_triangles;
  return n;
}
int64_t RepairResult::failed_tows() const {
  return std::count_if(tows.begin(), tows.end(),
                       [](const TowRepair& t) { return t.status == TowRepairStatus::kFailed; });
}
double RepairResult::min_angle_deg() const {
  double m = tows.empty() ? 0 : 180;
  for (const TowRepair& t : tows) m = std::min(m, t.min_angle_deg);
  return m;
}
double RepairResult::max_aspect_ratio() const {
  double m = 0;
  for (const TowRepair& t : tows) m = std::max(m, t.max_aspect_ratio);
  return m;
}

RepairResult repair(const std::vector<Tow>& tows, const DetectResult& det,
                    const RepairOptions& opt, const ProgressFn& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  auto report = [&](const char* stage, int64_t done, int64_t total) {
    if (progress) progress(stage, done, total);
  };
  const int32_t nt = static_cast<int32_t>(tows.size());
  const int32_t np = static_cast<int32_t>(det.pairs.size());
  RepairResult out;
  out.tows.resize(nt);

  // Which pairs are usable, which tows are refused.
  Plan plan = make_plan(tows, det);
  for (int32_t t = 0; t < nt; ++t) {
    if (!plan.refused[t]) continue;
    out.tows[t].status = TowRepairStatus::kRefused;
    out.tows[t].message = plan.refused_message[t];
  }
  out.skipped_pairs = std::move(plan.skipped_pairs);
  out.contact_pairs = plan.contact_pairs;

  // 1. Gather.
  report("repair: gather", 0, nt);
  auto t0 = std::chrono::steady_clock::now();
  std::vector<PairLocal> local(np);
  const Triples triples = find_triples(tows, det, plan);
  std::vector<EmbedInput> inputs = gather_tows(det, plan, triples, std::vector<char>(nt, 1), local);
  out.timings.gather = seconds_since(t0);
  report("repair: gather", nt, nt);

  // 2. Embed, largest tows first (scheduling only: every tow has its slot).
  StageProgress embedding(progress, "repair: sub-meshing", nt);
  t0 = std::chrono::steady_clock::now();
  std::vector<int32_t> order(nt);
  std::iota(order.begin(), order.end(), 0);
  auto cost = [&](int32_t t) {
    return static_cast<int64_t>(tows[t].triangles.size() + inputs[t].points.size());
  };
  std::sort(order.begin(), order.end(), [&](int32_t x, int32_t y) {
    const bool ex = !inputs[x].points.empty(), ey = !inputs[y].points.empty();
    if (ex != ey) return ex;
    if (cost(x) != cost(y)) return cost(x) > cost(y);
    return x < y;
  });
  std::vector<EmbedResult> results(nt);
  tbb::enumerable_thread_specific<EmbedWorkspace> workspaces;
  tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
    for (int32_t i = r.begin(); i != r.end(); ++i) {
      const int32_t t = order[i];
      embed_tow(tows[t], inputs[t], opt.embed, workspaces.local(), out.tows[t], results[t]);
      embedding.add();
    }
  });
  inputs.clear();
  inputs.shrink_to_fit();
  out.timings.embed = seconds_since(t0);
  embedding.finish();

  // 3. Constraints of every usable pair whose two tows were repaired.
  report("repair: constraints", 0, static_cast<int64_t>(plan.usable.size()));
  t0 = std::chrono::steady_clock::now();
  constraints_stage(tows, det, plan, local, triples, results, out);
  out.timings.constraints = seconds_since(t0);
  report("repair: constraints", static_cast<int64_t>(plan.usable.size()), static_cast<int64_t>(plan.usable.size()));
  results.clear();

  // 4. Local improvement around the curves (issue 5), checked against new crossings.
  if (opt.improve) {
    t0 = std::chrono::steady_clock::now();
    ImproveStageOptions q = opt.quality;
    q.measure = false;  // (step 5 measures every tow, when asked)
    q.contact_tows = tows_in_contact(det, tows.size());
    out.improvement = improve_repaired(tows, out, q, nullptr, progress);
    out.timings.improve = seconds_since(t0);
  }

  // 5. Quality of the output.
  if (opt.compute_quality) {
    report("repair: quality", 0, nt);
    t0 = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<int32_t>(0, nt, 1), [&](const tbb::blocked_range<int32_t>& r) {
      for (int32_t t = r.begin(); t != r.end(); ++t) measure_quality(out.tows[t]);
    });
    out.timings.quality = seconds_since(t0);
    report("repair: quality", nt, nt);
  }
  out.timings.total = seconds_since(t_start);
  return out;
}

std::vector<TowEmbedding> repair_tows(const std::vector<Tow>& tows, const DetectResult& det,
                                      const std::vector<int32_t>& which, const RepairOptions& opt) {
  const int32_t nt = static_cast<int32_t>(tows.size());
  Plan plan = make_plan(tows, det);
  std::vector<char> want(nt, 0);
  for (int32_t t : which) {
    if (t < 0 || t >= nt) throw Error("tow " + std::to_string(t) + " out of range (the RVE has " + std::to_string(nt) + ")");
    if (want[t]) throw Error("tow " + std::to_string(t) + " listed twice");
    want[t] = 1;
  }
  std::vector<PairLocal> local(det.pairs.size());
  const Triples triples = find_triples(tows, det, plan);
  std::vector<EmbedInput> inputs = gather_tows(det, plan, triples, want, local);
  std::vector<TowEmbedding> out(which.size());
  // Largest first, as in repair() (scheduling only).
  std::vector<size_t> order(which.size());
  std::iota(order.begin(), order.end(), size_t(0));
  auto cost = [&](size_t i) {
    return static_cast<int64_t>(tows[which[i]].triangles.size() + inputs[which[i]].points.size());
  };
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    return cost(x) != cost(y) ? cost(x) > cost(y) : x < y;
  });
  tbb::enumerable_thread_specific<EmbedWorkspace> workspaces;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, order.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      TowEmbedding& e = out[order[i]];
      e.tow = which[order[i]];
      if (plan.refused[e.tow]) {
        e.repair.status = TowRepairStatus::kRefused;
        e.repair.message = plan.refused_message[e.tow];
      }
      EmbedResult res;
      embed_tow(tows[e.tow], inputs[e.tow], opt.embed, workspaces.local(), e.repair, res);
      inputs[e.tow] = EmbedInput();  // free early
      if (e.repair.status == TowRepairStatus::kRepaired) {
        e.point_vertex = std::move(res.point_vertex);
        e.segment_chain_offsets = std::move(res.segment_chain_offsets);
        e.segment_chain_vertices = std::move(res.segment_chain_vertices);
      }
      // (A tow the quality stage will take is measured there, after it.)
      const bool improved_later = opt.improve && e.repair.status == TowRepairStatus::kRepaired;
      if (opt.compute_quality && !improved_later) measure_quality(e.repair);
    }
  });
  return out;
}

RepairResult repair_from_embeddings(const std::vector<Tow>& tows, const DetectResult& det,
                                    std::vector<TowEmbedding> embeddings, const ProgressFn& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  const int32_t nt = static_cast<int32_t>(tows.size());
  RepairResult out;
  out.tows.resize(nt);
  Plan plan = make_plan(tows, det);
  out.skipped_pairs = std::move(plan.skipped_pairs);
  out.contact_pairs = plan.contact_pairs;
  std::vector<char> seen(nt, 0);
  std::vector<EmbedResult> results(nt);
  for (TowEmbedding& e : embeddings) {
    if (e.tow < 0 || e.tow >= nt || seen[e.tow]) {
      throw Error("embedding of tow " + std::to_string(e.tow) + " out of range or given twice");
    }
    seen[e.tow] = 1;
    out.tows[e.tow] = std::move(e.repair);
    results[e.tow].point_vertex = std::move(e.point_vertex);
    results[e.tow].segment_chain_offsets = std::move(e.segment_chain_offsets);
    results[e.tow].segment_chain_vertices = std::move(e.segment_chain_vertices);
  }
  if (std::count(seen.begin(), seen.end(), 0) > 0) throw Error("an embedding is missing for some tow");
  embeddings.clear();

  // The pair-local point numbering of every usable pair (the gather of
  // repair(), whose embed inputs are dropped here).
  auto t0 = std::chrono::steady_clock::now();
  std::vector<PairLocal> local(det.pairs.size());
  const Triples triples = find_triples(tows, det, plan);
  gather_tows(det, plan, triples, std::vector<char>(nt, 1), local);
  out.timings.gather = seconds_since(t0);

  const auto nu = static_cast<int64_t>(plan.usable.size());
  if (progress) progress("repair: constraints", 0, nu);
  t0 = std::chrono::steady_clock::now();
  constraints_stage(tows, det, plan, local, triples, results, out);
  out.timings.constraints = seconds_since(t0);
  if (progress) progress("repair: constraints", nu, nu);
  out.timings.total = seconds_since(t_start);
  return out;
}

}  // namespace rve::parallel
