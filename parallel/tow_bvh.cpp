#include "parallel/tow_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <numeric>

namespace rve::parallel::detail {
namespace {

// A tow pair costs rtcCollide roughly in proportion to its triangles; pairs are
// batched into tasks of at least this many triangles (a few tenths of a
// millisecond), so task overhead stays small next to the work.
constexpr int64_t kMinTaskTriangles = int64_t{1} << 15;

// Triangles of one tow above which its boxes are computed in parallel.
constexpr size_t kParallelBoxTriangles = size_t{1} << 16;

// Fills boxes[6 f .. 6 f + 5] with triangle f's box rounded outward to float.
void fill_boxes(const Tow& tow, std::vector<float>& boxes) {
  const size_t n = tow.triangles.size();
  boxes.resize(6 * n);
  auto fill = [&](size_t begin, size_t end) {
    for (size_t f = begin; f != end; ++f) {
      const TriBox b = tri_box(tow.vertices.data(), tow.triangles[f]);
      float* o = &boxes[6 * f];
      for (int k = 0; k < 3; ++k) {
        o[k] = round_down(b.lo[k]);
        o[3 + k] = round_up(b.hi[k]);
      }
    }
  };
  if (n < kParallelBoxTriangles) {
    fill(0, n);
  } else {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096),
                      [&](const tbb::blocked_range<size_t>& r) { fill(r.begin(), r.end()); });
  }
}

void tow_bounds(const RTCBoundsFunctionArguments* args) noexcept {
  const auto* g = static_cast<const TowGeometry*>(args->geometryUserPtr);
  const float* b = g->boxes + 6 * size_t{args->primID};
  RTCBounds* o = args->bounds_o;
  o->lower_x = b[0];
  o->lower_y = b[1];
  o->lower_z = b[2];
  o->upper_x = b[3];
  o->upper_y = b[4];
  o->upper_z = b[5];
  o->align0 = 0.0f;
  o->align1 = 0.0f;
}

RTCBuildQuality to_embree(BvhQuality q) {
  switch (q) {
    case BvhQuality::kLow:
      return RTC_BUILD_QUALITY_LOW;
    case BvhQuality::kMedium:
      return RTC_BUILD_QUALITY_MEDIUM;
    case BvhQuality::kHigh:
      return RTC_BUILD_QUALITY_HIGH;
  }
  return RTC_BUILD_QUALITY_LOW;
}

// One user geometry of `count` triangle boxes in its own scene. Only the
// bounds callback is set: rtcCollide uses the BVH alone, never intersect or
// occluded callbacks. Scene flags stay NONE (COMPACT and ROBUST do not change
// what rtcCollide reports; DYNAMIC would only favour refits).
embree::SceneHandle build_scene(RTCDevice device, const TowGeometry* geometry, uint32_t count,
                                RTCBuildQuality quality, const ErrorContext& where) {
  embree::SceneHandle scene = embree::new_scene(device, where);
  rtcSetSceneBuildQuality(scene.get(), quality);
  embree::GeometryHandle geom = embree::new_geometry(device, RTC_GEOMETRY_TYPE_USER, where);
  rtcSetGeometryUserPrimitiveCount(geom.get(), count);
  rtcSetGeometryUserData(geom.get(), const_cast<TowGeometry*>(geometry));
  rtcSetGeometryBoundsFunction(geom.get(), tow_bounds, nullptr);
  rtcSetGeometryBuildQuality(geom.get(), quality);
  rtcCommitGeometry(geom.get());
  rtcAttachGeometry(scene.get(), geom.get());
  embree::check(device, "user geometry setup", where);
  rtcCommitScene(scene.get());
  embree::check(device, "rtcCommitScene", where);
  return scene;
}

}  // namespace

std::vector<embree::SceneHandle> build_tow_scenes(const std::vector<Tow>& tows,
                                                  const std::vector<char>& build,
                                                  std::vector<TowGeometry>& geometry,
                                                  BvhQuality bvh_quality) {
  const RTCBuildQuality quality = to_embree(bvh_quality);
  RTCDevice device = embree::shared_device();
  std::vector<int32_t> order;
  for (size_t i = 0; i < tows.size(); ++i) {
    if (build[i] && !tows[i].triangles.empty()) order.push_back(static_cast<int32_t>(i));
  }
  // Big tows first, so a large build does not start last and run alone.
  std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    return tows[a].triangles.size() > tows[b].triangles.size();
  });
  geometry.assign(tows.size(), {});
  std::vector<embree::SceneHandle> scenes(tows.size());
  FirstError error;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, order.size(), 1),
      [&](const auto& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) {
          const int32_t i = order[k];
          try {
            // Isolated, so that while this thread waits inside Embree's build
            // it does not pick up another tow's build: Embree's error code is
            // per thread, and this keeps each code with its tow (and this
            // thread's box buffer with the tow being built).
            tbb::this_task_arena::isolate([&] {
              thread_local std::vector<float> boxes;  // reused: no fresh pages per tow
              fill_boxes(tows[i], boxes);
              geometry[i] = {tows[i].vertices.data(), tows[i].triangles.data(), boxes.data()};
              scenes[i] =
                  build_scene(device, &geometry[i], static_cast<uint32_t>(tows[i].triangles.size()),
                              quality, tow_context(tow_label(tows, i)));
              geometry[i].boxes = nullptr;  // the buffer moves on to the next tow
            });
          } catch (...) {
            error.record(i, std::current_exception());
          }
        }
      },
      tbb::simple_partitioner());
  error.rethrow_if_any();
  return scenes;
}

namespace {

struct Hit {
  uint32_t pair;  // index into the sorted tow pair list
  int32_t a;
  int32_t b;
};

struct ThreadHits {
  std::vector<Hit> hits;
  int64_t reported = 0;  // pairs Embree handed to this thread
};

struct Collector {
  tbb::enumerable_thread_specific<ThreadHits> threads;
  FirstError error;
  uint64_t id;  // unique per Collector (for the thread-local cache below)
  Collector() {
    static std::atomic<uint64_t> next{1};
    id = next.fetch_add(1, std::memory_order_relaxed);
  }
  // This thread's buffer. The callback is called per overlapping leaf pair
  // (a few primitive pairs each), so the lookup of enumerable_thread_specific
  // (a hash of the thread id) is cached per thread, keyed by the id.
  ThreadHits& local() {
    thread_local uint64_t owner = 0;
    thread_local ThreadHits* cached = nullptr;
    if (owner != id) {
      cached = &threads.local();
      owner = id;
    }
    return *cached;
  }
};

// The callback's view of one rtcCollide call.
struct CollideJob {
  Collector* collector;
  const Vec3* va;
  const Tri* ta;
  const Vec3* vb;
  const Tri* tb;
  uint32_t pair;
  bool self;
};

// Called by Embree from several threads at once, in no fixed order. Nothing
// may escape: an exception is recorded and rethrown after rtcCollide.
void on_collide(void* user, RTCCollision* c, unsigned int n) noexcept {
  const auto& job = *static_cast<const CollideJob*>(user);
  Collector& collector = *job.collector;
  if (collector.error.failed()) return;
  try {
    ThreadHits& local = collector.local();
    local.reported += n;
    for (unsigned int i = 0; i < n; ++i) {
      const auto a = static_cast<int32_t>(c[i].primID0);
      const auto b = static_cast<int32_t>(c[i].primID1);
      // A self collide reports (a, b) and (b, a): keep a < b only.
      if (job.self && (a >= b || share_vertex(job.ta[a], job.ta[b]))) continue;
      if (!overlap(tri_box(job.va, job.ta[a]), tri_box(job.vb, job.tb[b]))) continue;
      local.hits.push_back({job.pair, a, b});
    }
  } catch (...) {
    collector.error.record(job.pair, std::current_exception());
  }
}

// Tasks of consecutive pairs (most triangles first) with >= kMinTaskTriangles
// each; returns the task boundaries into `order`.
std::vector<size_t> plan_tasks(const std::vector<Tow>& tows, const std::vector<TowPair>& pairs,
                               std::vector<uint32_t>& order) {
  std::vector<int64_t> cost(pairs.size());
  for (size_t p = 0; p < pairs.size(); ++p) {
    const auto& [a, b] = pairs[p];
    cost[p] = static_cast<int64_t>(tows[a].triangles.size()) +
              (a == b ? 0 : static_cast<int64_t>(tows[b].triangles.size()));
  }
  order.resize(pairs.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t x, uint32_t y) { return cost[x] > cost[y]; });
  std::vector<size_t> bounds = {0};
  int64_t acc = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    acc += cost[order[k]];
    if (acc >= kMinTaskTriangles || k + 1 == order.size()) {
      bounds.push_back(k + 1);
      acc = 0;
    }
  }
  return bounds;
}

// Moves the thread-local hits into one sorted, unique vector per tow pair.
void gather(Collector& collector, const std::vector<TowPair>& pairs, BroadPhaseResult& out) {
  std::vector<int64_t> count(pairs.size(), 0);
  for (const ThreadHits& t : collector.threads) {
    out.embree_pairs += t.reported;
    for (const Hit& h : t.hits) ++count[h.pair];
  }
  std::vector<int64_t> slot(pairs.size(), -1);
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (count[p] == 0) continue;
    slot[p] = static_cast<int64_t>(out.pairs.size());
    TowPairCandidates& c = out.pairs.emplace_back();
    c.tow_a = pairs[p].tow_a;
    c.tow_b = pairs[p].tow_b;
    c.pairs.resize(static_cast<size_t>(count[p]));
  }
  // Scatter in parallel (one task per thread buffer); the order within a pair
  // is arbitrary here and fixed by the sort below.
  std::vector<int64_t> cursor(pairs.size(), 0);
  std::vector<const ThreadHits*> buffers;
  for (const ThreadHits& t : collector.threads) buffers.push_back(&t);
  tbb::parallel_for(size_t{0}, buffers.size(), [&](size_t k) {
    for (const Hit& h : buffers[k]->hits) {
      const int64_t at = std::atomic_ref(cursor[h.pair]).fetch_add(1, std::memory_order_relaxed);
      out.pairs[static_cast<size_t>(slot[h.pair])].pairs[static_cast<size_t>(at)] = {h.a, h.b};
    }
  });
  // Sorted for determinism: nothing downstream sees Embree's callback order.
  tbb::parallel_for(size_t{0}, out.pairs.size(), [&](size_t k) {
    auto& v = out.pairs[k].pairs;
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  });
  for (const TowPairCandidates& c : out.pairs)
    out.triangle_pairs += static_cast<int64_t>(c.pairs.size());
}

inline bool node_overlap(const TowTree::Node& a, const TowTree::Node& b) {
  return a.lo[0] <= b.hi[0] && b.lo[0] <= a.hi[0] && a.lo[1] <= b.hi[1] && b.lo[1] <= a.hi[1] &&
         a.lo[2] <= b.hi[2] && b.lo[2] <= a.hi[2];
}

// The triangle pairs of tows a and b whose double boxes overlap, by one
// traversal of their trees, appended to `out` (in traversal order);
// `reported` counts the pairs of the leaves met (before the double boxes).
void collide_trees(const Tow& ta, const TowTree& a, const Tow& tb, const TowTree& b,
                   std::vector<CandidatePair>& out, int64_t& reported) {
  thread_local std::vector<std::pair<int32_t, int32_t>> stack;
  stack.clear();
  stack.emplace_back(0, 0);
  TriBox box_a[TriangleTree::kLeaf], box_b[TriangleTree::kLeaf];
  while (!stack.empty()) {
    const auto [x, y] = stack.back();
    stack.pop_back();
    const TowTree::Node& nx = a.nodes[x];
    const TowTree::Node& ny = b.nodes[y];
    if (!node_overlap(nx, ny)) continue;
    if (nx.right >= 0 && (ny.right < 0 || nx.end - nx.begin >= ny.end - ny.begin)) {
      stack.emplace_back(x + 1, y);
      stack.emplace_back(nx.right, y);
      continue;
    }
    if (ny.right >= 0) {
      stack.emplace_back(x, y + 1);
      stack.emplace_back(x, ny.right);
      continue;
    }
    const int32_t na = nx.end - nx.begin, nb = ny.end - ny.begin;
    reported += int64_t{na} * nb;
    for (int32_t i = 0; i < na; ++i) box_a[i] = tri_box(ta.vertices.data(), ta.triangles[a.order[nx.begin + i]]);
    for (int32_t j = 0; j < nb; ++j) box_b[j] = tri_box(tb.vertices.data(), tb.triangles[b.order[ny.begin + j]]);
    for (int32_t i = 0; i < na; ++i) {
      for (int32_t j = 0; j < nb; ++j) {
        if (overlap(box_a[i], box_b[j])) out.push_back({a.order[nx.begin + i], b.order[ny.begin + j]});
      }
    }
  }
}

}  // namespace

namespace {

// Runs each_pair(p) for every pair p, in planned tasks (most triangles first,
// small pairs batched) on the TBB arena; each pair runs whole in one task.
template <class F>
void for_each_pair_planned(const std::vector<Tow>& tows, const std::vector<TowPair>& pairs, F&& each_pair,
                           const std::function<void()>& tick = {}) {
  if (pairs.size() > std::numeric_limits<uint32_t>::max()) {
    throw Error("more than 2^32-1 tow pairs to collide");
  }
  std::vector<uint32_t> order;
  const std::vector<size_t> tasks = plan_tasks(tows, pairs, order);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, tasks.size() - 1, 1),
      [&](const auto& r) {
        for (size_t t = r.begin(); t != r.end(); ++t) {
          for (size_t k = tasks[t]; k != tasks[t + 1]; ++k) {
            each_pair(order[k]);
            if (tick) tick();
          }
        }
      },
      tbb::simple_partitioner());
}

// each_pair(p, a, b, collector) for every pair, then the hits gathered into
// `out` (sorted; independent of the threads).
template <class F>
void collide_planned(const std::vector<Tow>& tows, const std::vector<TowPair>& pairs, BroadPhaseResult& out,
                     F&& each_pair, const std::function<void()>& tick) {
  Collector collector;
  for_each_pair_planned(
      tows, pairs, [&](uint32_t p) { each_pair(p, pairs[p].tow_a, pairs[p].tow_b, collector); }, tick);
  collector.error.rethrow_if_any();
  gather(collector, pairs, out);
}

}  // namespace

void collide_tow_trees(const std::vector<Tow>& tows, const std::vector<TowTree>& trees,
                       const std::vector<TowPair>& pairs, BroadPhaseResult& out, const std::function<void()>& tick) {
  // One task runs a whole pair, so its candidates are sorted there and stored
  // per pair: no pair ids, no scatter (Embree's callbacks, below, need both).
  std::vector<std::vector<CandidatePair>> per(pairs.size());
  std::vector<int64_t> reported(pairs.size(), 0);
  FirstError error;
  for_each_pair_planned(tows, pairs, [&](uint32_t p) {
    thread_local std::vector<CandidatePair> found;
    try {
      const int32_t a = pairs[p].tow_a, b = pairs[p].tow_b;
      found.clear();
      collide_trees(tows[a], trees[a], tows[b], trees[b], found, reported[p]);
      std::sort(found.begin(), found.end());
      found.erase(std::unique(found.begin(), found.end()), found.end());
      per[p].assign(found.begin(), found.end());
    } catch (...) {
      error.record(p, std::current_exception());
    }
  }, tick);
  error.rethrow_if_any();
  for (size_t p = 0; p < pairs.size(); ++p) {
    out.embree_pairs += reported[p];
    if (per[p].empty()) continue;
    TowPairCandidates& c = out.pairs.emplace_back();
    c.tow_a = pairs[p].tow_a;
    c.tow_b = pairs[p].tow_b;
    c.pairs = std::move(per[p]);
    out.triangle_pairs += static_cast<int64_t>(c.pairs.size());
  }
}

void collide_tow_pairs(const std::vector<Tow>& tows, const std::vector<embree::SceneHandle>& scenes,
                       const std::vector<TowPair>& pairs, BroadPhaseResult& out, const std::function<void()>& tick) {
  RTCDevice device = embree::shared_device();
  collide_planned(tows, pairs, out, [&](uint32_t p, int32_t a, int32_t b, Collector& collector) {
    const CollideJob job{&collector, tows[a].vertices.data(), tows[a].triangles.data(),
                         tows[b].vertices.data(), tows[b].triangles.data(), p, a == b};
    try {
      // Isolated for the same reason as the builds (per-thread error codes).
      tbb::this_task_arena::isolate(
          [&] { rtcCollide(scenes[a].get(), scenes[b].get(), on_collide, const_cast<CollideJob*>(&job)); });
      embree::check(device, "rtcCollide", tow_context(tow_label(tows, a) + "' with tow '" + tow_label(tows, b)));
    } catch (...) {
      collector.error.record(p, std::current_exception());
    }
  }, tick);
}

}  // namespace rve::parallel::detail
