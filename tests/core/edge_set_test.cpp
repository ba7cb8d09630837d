// improve_detail::EdgeSet (core/improve_work.h), the quality stage's set of
// chain edges, against std::unordered_set under the stage's pattern of use:
// inserts, then merges that erase keys and insert renamed ones, with
// lookups of present and absent keys throughout.
#include "core/improve_work.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <unordered_set>
#include <vector>

namespace rve {
namespace {

using improve_detail::EdgeSet;
using improve_detail::edge_key;

TEST(EdgeSet, EmptyAndSingle) {
  EdgeSet s;
  EXPECT_TRUE(s.empty());
  EXPECT_FALSE(s.contains(edge_key(0, 1)));
  EXPECT_FALSE(s.erase(edge_key(0, 1)));
  EXPECT_TRUE(s.insert(edge_key(1, 0)));
  EXPECT_FALSE(s.insert(edge_key(0, 1)));  // the same edge, the other way
  EXPECT_TRUE(s.contains(edge_key(0, 1)));
  EXPECT_EQ(s.size(), 1u);
  EXPECT_TRUE(s.erase(edge_key(0, 1)));
  EXPECT_FALSE(s.contains(edge_key(0, 1)));
  EXPECT_TRUE(s.empty());
  // The largest indices make keys next to the reserved slot values.
  const uint64_t big = edge_key(INT32_MAX - 1, INT32_MAX);
  EXPECT_TRUE(s.insert(big));
  EXPECT_TRUE(s.contains(big));
  EXPECT_FALSE(s.contains(edge_key(INT32_MAX, INT32_MAX)));
}

TEST(EdgeSet, MatchesUnorderedSetUnderRandomUse) {
  std::mt19937_64 rng(7);
  for (int run = 0; run < 20; ++run) {
    EdgeSet s;
    std::unordered_set<uint64_t> want;
    const int32_t range = run % 2 == 0 ? 64 : 100000;  // dense (many tombstones) and sparse
    std::uniform_int_distribution<int32_t> v(0, range);
    for (int op = 0; op < 20000; ++op) {
      const uint64_t k = edge_key(v(rng), v(rng));
      switch (rng() % 4) {
        case 0:
        case 1: EXPECT_EQ(s.insert(k), want.insert(k).second); break;
        case 2: EXPECT_EQ(s.erase(k), want.erase(k) > 0); break;
        default:
          // A merge: an edge (u, w) renamed (c, w) when it was there.
          if (s.erase(k)) {
            ASSERT_EQ(want.erase(k), 1u);
            const uint64_t r = edge_key(v(rng), v(rng));
            EXPECT_EQ(s.insert(r), want.insert(r).second);
          } else {
            EXPECT_EQ(want.count(k), 0u);
          }
      }
      EXPECT_EQ(s.size(), want.size());
      const uint64_t q = edge_key(v(rng), v(rng));
      ASSERT_EQ(s.contains(q), want.count(q) > 0) << "run " << run << " op " << op;
    }
    for (uint64_t k : want) ASSERT_TRUE(s.contains(k));
  }
}

}  // namespace
}  // namespace rve
