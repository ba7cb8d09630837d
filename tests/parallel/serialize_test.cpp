// Byte serialization of the results MPI ranks exchange (parallel/serialize.h):
// every field survives the round trip bit for bit (pairs of real detections,
// self-intersections, embeddings of repaired, untouched and refused tows),
// errors come back with the same type, message and context, and truncated or
// corrupt bytes give rve::Error instead of a crash or a huge allocation.
#include "parallel/serialize.h"

#include "parallel/distributed.h"
#include "result_compare.h"
#include "test_common.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <limits>
#include <new>
#include <numeric>
#include <stdexcept>

namespace rve::parallel {
namespace {

using test_compare::equal;

// A cube crossed by three boxes (two cross each other on its top face), and
// a far cube: curves, junctions, untouched tows.
std::vector<Tow> three_crossing() {
  return {test::make_cube(Vec3(0, 0, 0), 1.0, "a"),
          test::make_box(Vec3(0.21, 0.17, 0.8), Vec3(0.63, 0.58, 1.3), "b"),
          test::make_box(Vec3(0.41, 0.29, 0.85), Vec3(0.83, 0.71, 1.25), "c"),
          test::make_box(Vec3(-0.3, 0.4, 0.27), Vec3(0.35, 0.6, 0.52), "d"),
          test::make_cube(Vec3(5, 5, 5), 1.0, "far")};
}

// Two overlapping cubes in one tow (self-intersecting) and a bar through it.
std::vector<Tow> with_twin() {
  Tow twin = test::make_cube(Vec3(0, 0, 0), 1.0, "twin");
  const Tow second = test::make_cube(Vec3(0.37, 0.29, 0.43), 1.0);
  const auto off = static_cast<int32_t>(twin.vertices.size());
  twin.vertices.insert(twin.vertices.end(), second.vertices.begin(), second.vertices.end());
  for (Tri f : second.triangles) twin.triangles.push_back({f[0] + off, f[1] + off, f[2] + off});
  return {twin, test::make_box(Vec3(-0.5, 0.11, 0.13), Vec3(0.5, 0.23, 0.19), "bar"),
          test::make_sphere(Vec3(0.5, 0.5, 1.0), 0.3, 8, 12, "ball")};
}

TEST(Serialize, PairCurvesRoundTripBitForBit) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  ASSERT_GE(det.intersecting_pairs(), 3);
  ASSERT_GT(det.pairs[0].max_depth, 0.0);  // depth is part of what travels
  ByteWriter w;
  for (const PairCurves& p : det.pairs) write_pair_curves(w, p);
  ByteReader r(w.bytes());
  for (size_t k = 0; k < det.pairs.size(); ++k) {
    EXPECT_TRUE(equal(det.pairs[k], read_pair_curves(r), "pair " + std::to_string(k)));
  }
  EXPECT_TRUE(r.at_end());
}

TEST(Serialize, OpenCurveReasonAndNegativeZeroSurvive) {
  PairCurves p;
  p.tow_a = 3, p.tow_b = 9;
  p.points = {{Simplex::edge(4, 2), Simplex::face(7)}, {Simplex::vertex(1), Simplex::edge(8, 9)}};
  p.positions = {Vec3(-0.0, 1e-300, std::numeric_limits<double>::denorm_min()), Vec3(1, 2, 3)};
  p.segments = {{0, 1, 5, 7}};
  Curve c;
  c.points = {0, 1};
  c.segments = {0};
  c.closed = false;
  c.open_reason = "leaves through the RVE face x = 0 at triangle 5";
  c.length = 0.1 + 0.2;
  c.box.extend(p.positions[0]);
  c.box.extend(p.positions[1]);
  c.crossed_a = {5};
  c.crossed_b = {7};
  p.curves = {c, Curve{}};  // an empty curve keeps its empty box (+inf / -inf)
  p.contacts = 2, p.point_contacts = 1, p.degenerate = 1, p.touching_edge_segments = 4;
  p.status = PairStatus::kContact;
  p.crossed_a = {5}, p.crossed_b = {7};
  p.max_depth = -0.0;
  ByteWriter w;
  write_pair_curves(w, p);
  ByteReader r(w.bytes());
  EXPECT_TRUE(equal(p, read_pair_curves(r), "constructed"));
  EXPECT_TRUE(r.at_end());
}

TEST(Serialize, SelfIntersectionRoundTrip) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const DetectResult det = detect(with_twin());
  ASSERT_EQ(det.self_intersections.size(), 1u);
  ASSERT_FALSE(det.self_intersections[0].examples.empty());
  ByteWriter w;
  write_self_intersection(w, det.self_intersections[0]);
  ByteReader r(w.bytes());
  EXPECT_TRUE(equal(det.self_intersections[0], read_self_intersection(r), "self"));
  EXPECT_TRUE(r.at_end());
}

TEST(Serialize, TowEmbeddingsOfEveryStatusRoundTrip) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (const std::vector<Tow>& tows : {three_crossing(), with_twin()}) {
    const DetectResult det = detect(tows);
    std::vector<int32_t> all(tows.size());
    std::iota(all.begin(), all.end(), 0);
    const std::vector<TowEmbedding> e = repair_tows(tows, det, all);
    ByteWriter w;
    for (const TowEmbedding& x : e) write_tow_embedding(w, x);
    ByteReader r(w.bytes());
    for (const TowEmbedding& x : e) {
      const TowEmbedding y = read_tow_embedding(r);
      EXPECT_EQ(x.tow, y.tow);
      EXPECT_TRUE(equal(x.repair, y.repair, "tow " + std::to_string(x.tow)));
      EXPECT_EQ(x.point_vertex, y.point_vertex);
      EXPECT_EQ(x.segment_chain_offsets, y.segment_chain_offsets);
      EXPECT_EQ(x.segment_chain_vertices, y.segment_chain_vertices);
    }
    EXPECT_TRUE(r.at_end());
  }
}

void expect_same_embedding(const TowEmbedding& x, const TowEmbedding& y) {
  EXPECT_EQ(x.tow, y.tow);
  EXPECT_TRUE(equal(x.repair, y.repair, "tow " + std::to_string(x.tow)));
  EXPECT_EQ(x.point_vertex, y.point_vertex);
  EXPECT_EQ(x.segment_chain_offsets, y.segment_chain_offsets);
  EXPECT_EQ(x.segment_chain_vertices, y.segment_chain_vertices);
}

// Relative to the input tows: unchanged tows travel without their mesh,
// repaired ones as a delta much smaller than the mesh; both rebuild exactly.
TEST(Serialize, TowEmbeddingDeltaRebuildsEveryStatusExactly) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (const std::vector<Tow>& tows : {three_crossing(), with_twin()}) {
    const DetectResult det = detect(tows);
    std::vector<int32_t> all(tows.size());
    std::iota(all.begin(), all.end(), 0);
    for (const TowEmbedding& x : repair_tows(tows, det, all)) {
      ByteWriter whole, delta;
      write_tow_embedding(whole, x);
      write_tow_embedding_delta(delta, x, tows[x.tow]);
      ByteReader r(delta.bytes());
      expect_same_embedding(x, read_tow_embedding_delta(r, tows));
      EXPECT_TRUE(r.at_end());
      if (x.repair.status != TowRepairStatus::kRepaired) {
        EXPECT_LT(delta.bytes().size(), 200u) << "an unchanged tow travels without its mesh";
      } else {
        EXPECT_LT(delta.bytes().size(), whole.bytes().size());
      }
    }
  }
}

// A mesh without the form of core/embed.h (first vertex changed, triangles
// reordered) travels whole, and still comes back exactly.
TEST(Serialize, TowEmbeddingDeltaFallsBackToTheWholeMesh) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const std::vector<Tow> tows = three_crossing();
  const DetectResult det = detect(tows);
  std::vector<TowEmbedding> e = repair_tows(tows, det, {0, 4});
  ASSERT_EQ(e[0].repair.status, TowRepairStatus::kRepaired);
  ASSERT_EQ(e[1].repair.status, TowRepairStatus::kUntouched);
  e[0].repair.mesh.vertices[0].x() = -0.0;  // was 0.0: differs in its bits only
  std::swap(e[1].repair.mesh.triangles[0], e[1].repair.mesh.triangles[1]);
  for (const TowEmbedding& x : e) {
    ByteWriter whole, delta;
    write_tow_embedding(whole, x);
    write_tow_embedding_delta(delta, x, tows[x.tow]);
    EXPECT_EQ(delta.bytes().size(), whole.bytes().size() + 1);  // the form byte
    ByteReader r(delta.bytes());
    expect_same_embedding(x, read_tow_embedding_delta(r, tows));
  }
}

TEST(Serialize, DetectShareRoundTripAndTrailingBytesRefused) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const std::vector<Tow> tows = with_twin();
  const DetectPlan plan = plan_detect(tows, {}, 1);
  const DetectShare s = detect_share(tows, {}, plan, 0);
  ASSERT_EQ(s.self.size(), 1u);
  std::vector<char> bytes = serialize_share(s);
  const DetectShare t = deserialize_share(bytes);
  ASSERT_EQ(s.pairs.size(), t.pairs.size());
  for (size_t k = 0; k < s.pairs.size(); ++k) EXPECT_TRUE(equal(s.pairs[k], t.pairs[k], "share pair"));
  EXPECT_TRUE(equal(s.self[0], t.self[0], "share self"));
  EXPECT_EQ(s.candidate_tow_pairs, t.candidate_tow_pairs);
  EXPECT_EQ(s.candidate_triangle_pairs, t.candidate_triangle_pairs);
  EXPECT_EQ(s.timings.total, t.timings.total);
  bytes.push_back(0);
  EXPECT_THROW(deserialize_share(bytes), Error);
}

TEST(Serialize, EveryTruncationThrowsError) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const DetectResult det = detect(three_crossing());
  ByteWriter w;
  write_pair_curves(w, det.pairs[0]);
  const std::vector<char>& full = w.bytes();
  ASSERT_GT(full.size(), 100u);
  const size_t step = std::max<size_t>(1, full.size() / 300);
  for (size_t n = 0; n < full.size(); n += step) {
    ByteReader r(full.data(), n);
    EXPECT_THROW(read_pair_curves(r), Error) << "prefix of " << n << " bytes";
  }
}

TEST(Serialize, HugeCountRefusedBeforeAllocating) {
  ByteWriter w;
  w.pod(int32_t{0});
  w.pod(int32_t{1});
  w.pod(uint64_t{1} << 60);  // points: far more than the bytes left
  ByteReader r(w.bytes());
  EXPECT_THROW(read_pair_curves(r), Error);
}

TEST(Serialize, ErrorComesBackWithTypeMessageAndContext) {
  const Error original("vertex index 9 out of range [0, 8)",
                       {.file = "in.obj", .tow = "warp_3", .element = 12, .element_kind = "triangle",
                        .line = 40, .offset = 1234});
  const std::vector<char> bytes = serialize_exception(std::make_exception_ptr(original));
  try {
    throw_serialized_exception(bytes);
    FAIL() << "did not throw";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), original.what());
    EXPECT_EQ(e.message(), original.message());
    EXPECT_EQ(e.where().file, "in.obj");
    EXPECT_EQ(e.where().tow, "warp_3");
    EXPECT_EQ(e.where().element, 12);
    EXPECT_EQ(e.where().element_kind, "triangle");
    EXPECT_EQ(e.where().line, 40);
    EXPECT_EQ(e.where().offset, 1234);
  }
  // An Error without context keeps its optional fields empty.
  try {
    throw_serialized_exception(serialize_exception(std::make_exception_ptr(Error("plain"))));
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "plain");
    EXPECT_FALSE(e.where().element.has_value());
    EXPECT_FALSE(e.where().line.has_value());
  }
}

TEST(Serialize, BadAllocAndOtherExceptionsKeepTheirKind) {
  EXPECT_THROW(throw_serialized_exception(serialize_exception(std::make_exception_ptr(std::bad_alloc()))),
               std::bad_alloc);
  try {
    throw_serialized_exception(serialize_exception(std::make_exception_ptr(std::logic_error("bug here"))));
    FAIL() << "did not throw";
  } catch (const Error&) {
    FAIL() << "an internal error must not become an input error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "bug here");
  }
}

}  // namespace
}  // namespace rve::parallel
