// Morton (Z-order) codes for the tree build that sorts triangles by their box
// centres (core/inside.cpp TriangleTree, which the self-check builds too).
#pragma once

#include <cstdint>

namespace rve {

// Spreads the low 10 bits of x to every third bit (bit i goes to bit 3i), so
// three spread coordinates OR-ed with shifts 0, 1, 2 interleave into a 30-bit
// Morton code.
inline uint32_t spread3(uint32_t x) {
  x &= 0x3ff;
  x = (x | (x << 16)) & 0x030000ff;
  x = (x | (x << 8)) & 0x0300f00f;
  x = (x | (x << 4)) & 0x030c30c3;
  x = (x | (x << 2)) & 0x09249249;
  return x;
}

}  // namespace rve
