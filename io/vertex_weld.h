// Internal: welding of triangle-soup corners (STL) by exact coordinate
// equality, with a flat open-addressing hash table on the coordinate bits:
// float32 corners (binary STL) or double ones (ASCII STL, io/stl.cpp).
//
// -0 and +0 weld (their bits are normalised first); every other pair of
// distinct bit patterns stays apart. Callers reject NaN and Inf before
// inserting. Vertices are numbered in order of first appearance, so the result
// is deterministic. Not thread-safe; one welder per reader.
#pragma once

#include "core/types.h"  // fmix64

#include <array>
#include <bit>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace rve::io::detail {

// Scalar: float or double.
template <class Scalar>
class VertexWelder {
 public:
  using Bits = std::conditional_t<sizeof(Scalar) == 4, uint32_t, uint64_t>;
  static_assert(sizeof(Bits) == sizeof(Scalar));
  using Key = std::array<Bits, 3>;  // bits of x, y, z

  // `expected_vertices` sizes the table once (it grows if exceeded).
  explicit VertexWelder(size_t expected_vertices) {
    size_t cap = 64;
    while (cap < 2 * expected_vertices) cap *= 2;
    slots_.assign(cap, -1);
    mask_ = cap - 1;
    keys_.reserve(expected_vertices);
  }

  // Index of the vertex with these coordinate bits, added if new.
  int32_t insert(Key k) {
    for (Bits& b : k) {
      if (b == kNegativeZero) b = 0;  // -0 welds with +0
    }
    size_t i = hash(k) & mask_;
    while (true) {
      int32_t s = slots_[i];
      if (s < 0) break;
      if (keys_[static_cast<size_t>(s)] == k) return s;
      i = (i + 1) & mask_;
    }
    int32_t id = static_cast<int32_t>(keys_.size());
    slots_[i] = id;
    keys_.push_back(k);
    if (2 * keys_.size() > slots_.size()) grow();
    return id;
  }

  size_t size() const { return keys_.size(); }
  const std::vector<Key>& keys() const { return keys_; }

  static Scalar value(Bits bits) { return std::bit_cast<Scalar>(bits); }

 private:
  static constexpr Bits kNegativeZero = Bits{1} << (8 * sizeof(Bits) - 1);
  static uint64_t hash(const Key& k) {
    if constexpr (sizeof(Bits) == 4) {
      // fmix64 of the packed bits.
      return fmix64((static_cast<uint64_t>(k[0]) << 32 | k[1]) ^ (static_cast<uint64_t>(k[2]) * 0x9E3779B97F4A7C15ull));
    } else {
      return fmix64(k[0] ^ fmix64(k[1] ^ fmix64(k[2])));
    }
  }

  void grow() {
    std::vector<int32_t> old;
    old.swap(slots_);
    slots_.assign(old.size() * 2, -1);
    mask_ = slots_.size() - 1;
    for (size_t id = 0; id < keys_.size(); ++id) {
      size_t i = hash(keys_[id]) & mask_;
      while (slots_[i] >= 0) i = (i + 1) & mask_;
      slots_[i] = static_cast<int32_t>(id);
    }
  }

  std::vector<int32_t> slots_;  // -1 empty, else index into keys_
  std::vector<Key> keys_;
  size_t mask_ = 0;
};

using FloatVertexWelder = VertexWelder<float>;
using DoubleVertexWelder = VertexWelder<double>;

}  // namespace rve::io::detail
