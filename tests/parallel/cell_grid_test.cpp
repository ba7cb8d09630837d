// The hashed cell grid of the quality and split checks (parallel/cell_grid.h):
// cell ranges and counts stay defined however far a box lies from the origin
// in cell units.
#include "parallel/cell_grid.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace rve::parallel::detail {
namespace {

TriBox box(double x0, double x1, double y0, double y1, double z0, double z1) { return {{x0, y0, z0}, {x1, y1, z1}}; }

TEST(CellGrid, CountsAndRangesOfOrdinaryBoxes) {
  const CellGrid g(Vec3(0, 0, 0), 0.5);
  const CellGrid::Cells c = g.cells(box(0.1, 1.2, -0.6, -0.1, 2.0, 2.0));
  EXPECT_EQ(c.lo[0], 0);
  EXPECT_EQ(c.hi[0], 2);
  EXPECT_EQ(c.lo[1], -2);
  EXPECT_EQ(c.hi[1], -1);
  EXPECT_EQ(c.lo[2], 4);
  EXPECT_EQ(c.hi[2], 4);
  EXPECT_EQ(c.n, 3 * 2 * 1);
  // At the limit of cells (4 x 4 x 4 = kMaxCells), and just over it: large,
  // the count saturated.
  EXPECT_EQ(g.cells(box(0, 1.9, 0, 1.9, 0, 1.9)).n, CellGrid::kMaxCells);
  EXPECT_EQ(g.cells(box(0, 2.4, 0, 2.4, 0, 1.4)).n, CellGrid::kMaxCells + 1);
}

// A vertex at 9.9e35 (within float range: the inputs accept it) with cells
// of 0.01: the cell index is 1e38, beyond int64. The conversion and the
// spans' product overflowed (undefined behaviour, found by the sanitizer
// build on a fuzzed STL); now the index is clamped to +-2^40, monotone, and
// the count saturates at kMaxCells + 1.
TEST(CellGrid, FarBoxesAreLargeAndKeepTheirOrder) {
  const CellGrid g(Vec3(0, 0, 0), 0.01);
  const CellGrid::Cells far = g.cells(box(-9.9e35, 9.9e35, 0, 0.001, 0, 0.001));
  EXPECT_EQ(far.lo[0], -(int64_t{1} << 40));
  EXPECT_EQ(far.hi[0], int64_t{1} << 40);
  EXPECT_EQ(far.n, CellGrid::kMaxCells + 1);
  const CellGrid::Cells all = g.cells(box(-1e300, 1e300, -1e300, 1e300, -1e300, 1e300));
  EXPECT_EQ(all.n, CellGrid::kMaxCells + 1);
  // Two boxes that overlap far out keep overlapping ranges (a small box
  // there lands in the clamped cell, counted once).
  const CellGrid::Cells a = g.cells(box(1e30, 2e30, 0, 0, 0, 0)), b = g.cells(box(1.5e30, 1.5e30, 0, 0, 0, 0));
  EXPECT_LE(a.lo[0], b.hi[0]);
  EXPECT_LE(b.lo[0], a.hi[0]);
  EXPECT_EQ(b.n, 1);
  // Ordinary boxes near the origin are unaffected.
  EXPECT_EQ(g.cells(box(0.005, 0.025, 0, 0, 0, 0)).n, 3);
}

}  // namespace
}  // namespace rve::parallel::detail
