#include "parallel/detect.h"

#include "core/predicates.h"
#include "core/tri_tri.h"
#include "parallel/depth.h"
#include "parallel/progress.h"
#include "parallel/tow_bvh.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <tuple>

namespace rve::parallel {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Whether triangles fa of a and fb of b can only touch, by their corners at
// the same coordinates (DetectOptions::skip_touching_corners): all three shared,
// or one shared with the rest of either triangle strictly on one side of the
// other's plane (exact signs), so that they meet in that corner alone.
bool only_touch(const Tow& a, int32_t fa, const Tow& b, int32_t fb) {
  const Tri& ta = a.triangles[fa];
  const Tri& tb = b.triangles[fb];
  int same = 0, ia = -1, ib = -1;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (a.vertices[ta[i]] == b.vertices[tb[j]]) {
        ++same, ia = i, ib = j;
        break;
      }
    }
  }
  if (same == 3) return true;
  if (same != 1) return false;
  auto one_side = [](const Vec3& p, const Vec3& q, const Vec3& r, const Vec3& x, const Vec3& y) {
    const int sx = orient3d(p, q, r, x), sy = orient3d(p, q, r, y);
    return sx != 0 && sx == sy;
  };
  const Vec3 &a0 = a.vertices[ta[0]], &a1 = a.vertices[ta[1]], &a2 = a.vertices[ta[2]];
  const Vec3 &b0 = b.vertices[tb[0]], &b1 = b.vertices[tb[1]], &b2 = b.vertices[tb[2]];
  const Vec3& bx = b.vertices[tb[(ib + 1) % 3]];
  const Vec3& by = b.vertices[tb[(ib + 2) % 3]];
  const Vec3& ax = a.vertices[ta[(ia + 1) % 3]];
  const Vec3& ay = a.vertices[ta[(ia + 2) % 3]];
  return one_side(a0, a1, a2, bx, by) || one_side(b0, b1, b2, ax, ay);
}

// Runs the narrow phase over one tow pair's candidates (without those that
// can only touch by shared corners, when asked).
std::vector<PairHit> narrow(const std::vector<Tow>& tows, const TowPairCandidates& c,
                            bool skip_touching_corners = false) {
  std::vector<int32_t> ta, tb;
  ta.reserve(c.pairs.size()), tb.reserve(c.pairs.size());
  for (size_t i = 0; i < c.pairs.size(); ++i) {
    if (skip_touching_corners && c.tow_a != c.tow_b &&
        only_touch(tows[c.tow_a], c.pairs[i].tri_a, tows[c.tow_b], c.pairs[i].tri_b)) {
      continue;
    }
    ta.push_back(c.pairs[i].tri_a), tb.push_back(c.pairs[i].tri_b);
  }
  std::vector<PairHit> hits;
  intersect_candidates(tows[c.tow_a], tows[c.tow_b], ta.data(), tb.data(), ta.size(), hits);
  return hits;
}

// Splits one tow's self-pair hits into crossings and contacts. An on-edge
// hit (an edge of one triangle lying in the other's plane) crosses when the
// two triangles at that edge lie on opposite sides of that plane: the hits
// are keyed by (edge, triangle the edge lies on) and crossing when both side
// signs occur, which is how build_curves decides it between tows.
void classify_self_hits(const std::vector<PairHit>& hits, SelfIntersection& s) {
  struct OnEdge {
    Simplex edge;
    int32_t face;
    int32_t pair;  // index into hits
    int8_t side;
    auto key() const { return std::make_tuple(edge, face); }
  };
  std::vector<OnEdge> on_edge;
  std::vector<char> crossing(hits.size(), 0);
  for (size_t i = 0; i < hits.size(); ++i) {
    const PairHit& h = hits[i];
    const TriTriResult& r = h.result;
    if (r.kind == TriTriKind::kCrossing) {
      crossing[i] = 1;
    } else if (r.kind == TriTriKind::kOnEdgeA || r.kind == TriTriKind::kOnEdgeB) {
      // The edge lying in the other plane: an endpoint inside it names it;
      // a segment covering the whole edge has its two vertices as endpoints.
      const bool a = r.kind == TriTriKind::kOnEdgeA;
      const Simplex& e1 = a ? r.p.on_a : r.p.on_b;
      const Simplex& e2 = a ? r.q.on_a : r.q.on_b;
      const Simplex edge = e1.dim == 1 ? e1 : e2.dim == 1 ? e2 : Simplex::edge(e1.a, e2.a);
      on_edge.push_back({edge, a ? h.tri_b : h.tri_a, static_cast<int32_t>(i), r.side});
    }
  }
  std::sort(on_edge.begin(), on_edge.end(), [](const OnEdge& x, const OnEdge& y) {
    return std::make_tuple(x.edge, x.face, x.pair) < std::make_tuple(y.edge, y.face, y.pair);
  });
  for (size_t i = 0; i < on_edge.size();) {
    size_t j = i;
    bool pos = false, neg = false;
    for (; j < on_edge.size() && on_edge[j].key() == on_edge[i].key(); ++j) {
      pos |= on_edge[j].side > 0;
      neg |= on_edge[j].side < 0;
    }
    if (pos && neg) {
      for (size_t k = i; k < j; ++k) crossing[on_edge[k].pair] = 1;
    }
    i = j;
  }
  for (size_t i = 0; i < hits.size(); ++i) {
    if (crossing[i]) {
      ++s.triangle_pairs;
      if (s.examples.size() < 10) s.examples.emplace_back(hits[i].tri_a, hits[i].tri_b);
    } else {
      ++s.contact_pairs;
    }
  }
}

// Self-intersections (tows that cross themselves) and, in `contacts` when
// given, the tows that only touch themselves; both sorted by tow. `found`:
// one entry per self pair, classified.
std::vector<SelfIntersection> split_self(std::vector<SelfIntersection>& found,
                                         std::vector<SelfIntersection>* contacts) {
  std::vector<SelfIntersection> out;
  for (SelfIntersection& s : found) {
    if (s.triangle_pairs > 0) {
      out.push_back(std::move(s));
    } else if (s.contact_pairs > 0 && contacts) {
      contacts->push_back(std::move(s));
    }
  }
  return out;
}

std::vector<SelfIntersection> self_intersections_from(
    const std::vector<Tow>& tows, const std::vector<const TowPairCandidates*>& self,
    std::vector<SelfIntersection>* contacts = nullptr) {
  std::vector<SelfIntersection> found(self.size());
  tbb::parallel_for(size_t(0), self.size(), [&](size_t k) {
    std::vector<PairHit> hits = narrow(tows, *self[k]);  // only pairs that meet
    SelfIntersection& s = found[k];
    s.tow = self[k]->tow_a;
    classify_self_hits(hits, s);  // hits are in candidate order: examples sorted
  });
  return split_self(found, contacts);
}

}  // namespace

namespace detail {

std::vector<char> refused_flags(const std::vector<Tow>& tows, const DetectOptions& opt) {
  if (opt.refuse.empty()) return {};
  if (opt.refuse.size() != tows.size()) throw Error("detect: the refusals do not match the tows");
  std::vector<char> f(tows.size(), 0);
  bool any = false;
  for (size_t t = 0; t < tows.size(); ++t) f[t] = !opt.refuse[t].empty(), any = any || f[t];
  if (!any) return {};
  return f;
}

std::vector<RefusedTow> refused_tows(const DetectOptions& opt) {
  std::vector<RefusedTow> out;
  for (size_t t = 0; t < opt.refuse.size(); ++t) {
    if (!opt.refuse[t].empty()) out.push_back({static_cast<int32_t>(t), opt.refuse[t]});
  }
  return out;
}

std::vector<SelfIntersection> self_intersections_from_hits(const std::vector<SelfHits>& self,
                                                           std::vector<SelfIntersection>* contacts) {
  std::vector<SelfIntersection> found(self.size());
  tbb::parallel_for(size_t(0), self.size(), [&](size_t k) {
    found[k].tow = self[k].tow;
    classify_self_hits(self[k].hits, found[k]);  // hits sorted by (tri_a, tri_b): examples sorted
  });
  return split_self(found, contacts);
}

std::vector<char> nested_candidates(size_t num_tows, const DetectOptions& opt, const std::vector<bool>& refused) {
  std::vector<char> usable(num_tows, 0);
  for (size_t t = 0; t < num_tows; ++t) {
    usable[t] = !refused[t] && (opt.tow_closed.empty() || opt.tow_closed[t]);
  }
  return usable;
}

}  // namespace detail

std::vector<SelfIntersection> find_self_intersections(const std::vector<Tow>& tows,
                                                      const BroadPhaseOptions& opt) {
  std::vector<TowPair> list;
  for (int32_t i = 0; i < static_cast<int32_t>(tows.size()); ++i) list.push_back({i, i});
  // The input checks of the broad phase, then the self-check (parallel/self_check.h).
  std::vector<detail::SelfHits> self_hits;
  detail::broad_phase_self_narrow(tows, &list, opt, self_hits);
  return detail::self_intersections_from_hits(self_hits, nullptr);
}

int64_t DetectResult::intersecting_pairs() const {
  return std::count_if(pairs.begin(), pairs.end(),
                       [](const PairCurves& p) { return p.status == PairStatus::kIntersecting; });
}
int64_t DetectResult::contact_pairs() const {
  return std::count_if(pairs.begin(), pairs.end(),
                       [](const PairCurves& p) { return p.status == PairStatus::kContact; });
}
int64_t DetectResult::curves() const {
  int64_t n = 0;
  for (const PairCurves& p : pairs) n += static_cast<int64_t>(p.curves.size());
  return n;
}
int64_t DetectResult::closed_curves() const {
  int64_t n = 0;
  for (const PairCurves& p : pairs) n += p.closed_curves();
  return n;
}
double DetectResult::curve_length() const {
  double s = 0;  // fixed order: deterministic
  for (const PairCurves& p : pairs) s += p.length();
  return s;
}

double DetectResult::max_depth() const {
  double d = 0;
  for (const PairCurves& p : pairs) d = std::max(d, p.max_depth);
  for (const NestedPair& p : nested) d = std::max(d, p.depth.max_depth);
  return d;
}

DetectResult detect(const std::vector<Tow>& tows, const DetectOptions& opt,
                    const ProgressFn& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  DetectResult out;

  // 1. Broad phase (self pairs too when checking for self-intersections; the
  // self-check runs inside it, and its time is reported as timings.self, not
  // timings.broad).
  BroadPhaseOptions bo = opt.broad;
  bo.self_pairs = opt.check_self;
  const std::vector<char> excluded = detail::refused_flags(tows, opt);
  if (!excluded.empty()) bo.exclude = excluded;
  std::vector<detail::SelfHits> self_hits;
  // (Its stages, "broad phase" per tow and "broad phase: tow pairs" per pair.)
  BroadPhaseResult bp = detail::broad_phase_self_narrow(tows, nullptr, bo, self_hits, progress);
  out.timings.bvh = bp.bvh_seconds;
  out.timings.broad = bp.collide_seconds - bp.self_seconds;
  out.candidate_tow_pairs = bp.candidate_tow_pairs;
  out.refused_tows = detail::refused_tows(opt);
  // The pairs of refused tows join the list, without candidates.
  if (!bp.excluded_pairs.empty()) {
    for (const TowPair& p : bp.excluded_pairs) bp.pairs.push_back({p.tow_a, p.tow_b, {}});
    std::sort(bp.pairs.begin(), bp.pairs.end(), [](const TowPairCandidates& x, const TowPairCandidates& y) {
      return std::tie(x.tow_a, x.tow_b) < std::tie(y.tow_a, y.tow_b);
    });
  }

  std::vector<const TowPairCandidates*> cross;
  for (const TowPairCandidates& c : bp.pairs) {
    cross.push_back(&c);
    out.candidate_triangle_pairs += static_cast<int64_t>(c.pairs.size());
  }

  // 2. Self-intersections: any non-adjacent pair of triangles of one tow that meet.
  auto t0 = std::chrono::steady_clock::now();
  out.self_intersections = detail::self_intersections_from_hits(self_hits, &out.self_contacts);
  std::vector<bool> refused(tows.size(), false);
  for (const SelfIntersection& s : out.self_intersections) refused[s.tow] = true;
  for (const RefusedTow& r : out.refused_tows) refused[r.tow] = true;
  out.timings.self = bp.self_seconds + seconds_since(t0);

  // 3. Narrow phase per tow pair, then curves per tow pair: TBB tasks, one
  // slot per pair, so results do not depend on scheduling.
  const size_t np = cross.size();
  out.pairs.resize(np);
  std::vector<std::vector<PairHit>> hits(np);
  t0 = std::chrono::steady_clock::now();
  {
    StageProgress narrowing(progress, "narrow phase", static_cast<int64_t>(np));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k, narrowing.add()) {
        if (refused[cross[k]->tow_a] || refused[cross[k]->tow_b]) continue;
        hits[k] = narrow(tows, *cross[k], opt.skip_touching_corners);
      }
    });
    narrowing.finish();
  }
  out.timings.narrow = seconds_since(t0);

  t0 = std::chrono::steady_clock::now();
  StageProgress chaining(progress, "curves", static_cast<int64_t>(np));
  tbb::parallel_for(tbb::blocked_range<size_t>(0, np, 1), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t k = r.begin(); k != r.end(); ++k, chaining.add()) {
      const int32_t a = cross[k]->tow_a, b = cross[k]->tow_b;
      CurveOptions co;
      if (!opt.tow_closed.empty())
        co.tow_a_closed = opt.tow_closed[a], co.tow_b_closed = opt.tow_closed[b];
      out.pairs[k] = build_curves(a, b, tows[a], tows[b], std::move(hits[k]), co);
    }
  });
  for (size_t k = 0; k < np; ++k) {
    if (refused[cross[k]->tow_a] || refused[cross[k]->tow_b]) {
      out.skipped_pairs.push_back(static_cast<int32_t>(k));
    }
  }
  out.junctions = find_junctions(out.pairs);
  out.timings.curves = seconds_since(t0);
  chaining.finish();

  // 4. Penetration depth of the crossing pairs (parallel/depth.h). Inside
  // tests need closed tows: pairs with an open tow are left at 0. With it,
  // the pairs that overlap with no curve (tows nested in others).
  std::vector<char> want(np, 0);
  for (size_t k = 0; k < np; ++k) {
    const PairCurves& p = out.pairs[k];
    const bool closed = opt.tow_closed.empty() || (opt.tow_closed[p.tow_a] && opt.tow_closed[p.tow_b]);
    want[k] = p.status == PairStatus::kIntersecting && closed;
  }
  // (Per pair whose depth is computed; its start is the stage's for --verbose.)
  StageProgress depths(progress, "depth", std::count(want.begin(), want.end(), char(1)));
  t0 = std::chrono::steady_clock::now();
  // The overlaps with no curve first (tows nested in others, parallel/depth.h:
  // it reads the trees that the depths then consume).
  NestedOptions no;
  no.shells = opt.tow_shells;
  no.trees = &bp.depth_trees;
  out.nested = find_nested(tows, out.pairs, detail::nested_candidates(tows.size(), opt, refused), no);
  compute_depths(tows, out.pairs, want, &bp.depth_trees, [&] { depths.add(); });
  out.timings.depth = seconds_since(t0);
  depths.finish();
  out.timings.total = seconds_since(t_start);
  return out;
}

// Per-pair stages (detect.h): the same steps detect() takes, one pair at a
// time. Keep them in step with detect() (tests/parallel/distributed_test.cpp
// compares the two).
std::vector<PairHit> narrow_phase(const std::vector<Tow>& tows, const TowPairCandidates& c) {
  return narrow(tows, c);
}

std::vector<SelfIntersection> self_intersections_of(const std::vector<Tow>& tows,
                                                    const std::vector<const TowPairCandidates*>& self,
                                                    std::vector<SelfIntersection>* contacts) {
  return self_intersections_from(tows, self, contacts);
}

PairCurves pair_curves(const std::vector<Tow>& tows, int32_t a, int32_t b, std::vector<PairHit> hits,
                       const DetectOptions& opt) {
  CurveOptions co;
  if (!opt.tow_closed.empty()) co.tow_a_closed = opt.tow_closed[a], co.tow_b_closed = opt.tow_closed[b];
  return build_curves(a, b, tows[a], tows[b], std::move(hits), co);
}

bool wants_depth(const PairCurves& p, const DetectOptions& opt) {
  const bool closed = opt.tow_closed.empty() || (opt.tow_closed[p.tow_a] && opt.tow_closed[p.tow_b]);
  return p.status == PairStatus::kIntersecting && closed;
}

}  // namespace rve::parallel
