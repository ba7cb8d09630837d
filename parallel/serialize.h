// Byte serialization of the per-pair and per-tow results that MPI ranks
// exchange (parallel/distributed.h): PairCurves, SelfIntersection,
// TowEmbedding, ImproveResult (parallel/improve.h), and rve::Error (message and context), so an error on one
// rank can be raised on all of them.
//
// The format is private to one run of one binary (every rank runs the same
// executable on the same machine type): fixed-width native-endian fields,
// vectors as a uint64 count then the elements. Doubles are copied bit for
// bit, so a value read back is identical to the one written. Nothing is
// versioned, nothing is meant to be stored.
//
// Thread-safety: a ByteWriter or ByteReader is used by one thread at a time.
#pragma once

#include "core/curves.h"
#include "core/error.h"
#include "core/improve.h"
#include "parallel/detect.h"
#include "parallel/repair.h"

#include <cstdint>
#include <cstring>
#include <exception>
#include <string>
#include <type_traits>
#include <vector>

namespace rve::parallel {

class ByteWriter {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    append(&v, sizeof(T));
  }
  // A vector of trivially copyable elements without padding (checked by the
  // caller's static_assert on the element's size where it matters).
  template <class T>
  void pods(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    pod(static_cast<uint64_t>(v.size()));
    append(v.data(), v.size() * sizeof(T));
  }
  void str(const std::string& s);
  void vec3s(const std::vector<Vec3>& v);

  // Room for n more bytes (one allocation for a message whose size is known:
  // growing a large buffer by doubling copies it and faults in twice the memory).
  void reserve_more(size_t n) { bytes_.reserve(bytes_.size() + n); }
  const std::vector<char>& bytes() const { return bytes_; }
  std::vector<char> take() { return std::move(bytes_); }

 private:
  void append(const void* p, size_t n);
  std::vector<char> bytes_;
};

// Reads what a ByteWriter wrote. Throws rve::Error ("truncated ...") when the
// bytes run out or a count is larger than what is left.
class ByteReader {
 public:
  ByteReader(const char* data, size_t size) : p_(data), end_(data + size) {}
  explicit ByteReader(const std::vector<char>& b) : ByteReader(b.data(), b.size()) {}

  template <class T>
  T pod() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    take(&v, sizeof(T));
    return v;
  }
  template <class T>
  void pods(std::vector<T>& v) {
    v.clear();
    append_pods(v);
  }
  // As pods(), appended to what `v` holds.
  template <class T>
  void append_pods(std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const uint64_t n = count(sizeof(T));
    const size_t at = v.size();
    v.resize(at + n);
    take(v.data() + at, n * sizeof(T));
  }
  std::string str();
  void vec3s(std::vector<Vec3>& v);
  bool at_end() const { return p_ == end_; }
  // A uint64 count of elements of at least `element_size` bytes each, checked
  // against what is left (so a corrupt count cannot ask for a huge vector).
  uint64_t count(size_t element_size);

 private:
  void take(void* out, size_t n);
  const char* p_;
  const char* end_;
};

void write_pair_curves(ByteWriter& w, const PairCurves& p);
PairCurves read_pair_curves(ByteReader& r);

void write_self_intersection(ByteWriter& w, const SelfIntersection& s);
SelfIntersection read_self_intersection(ByteReader& r);

void write_tow(ByteWriter& w, const Tow& t);
Tow read_tow(ByteReader& r);

void write_tow_embedding(ByteWriter& w, const TowEmbedding& e);
TowEmbedding read_tow_embedding(ByteReader& r);

// The same, relative to the input tow `input` (which the reader has too): a
// mesh equal to the input (parents 0, 1, ...) travels as nothing; a repaired
// mesh whose first vertices are the input's (same bits) and whose first
// triangles are the input's untouched ones in order (core/embed.h) travels as
// its new vertices, the replaced input triangles and the sub-triangles with
// their parents. Any other mesh travels whole. The sender checks which form
// applies, so the reader rebuilds the same mesh bit for bit.
void write_tow_embedding_delta(ByteWriter& w, const TowEmbedding& e, const Tow& input);
// `tows`: the input tows, indexed by the embedding's tow.
TowEmbedding read_tow_embedding_delta(ByteReader& r, const std::vector<Tow>& tows);

// One tow's quality-stage result, whole.
void write_improve_result(ByteWriter& w, const ImproveResult& x);
ImproveResult read_improve_result(ByteReader& r);

// An exception caught on one rank, to raise again elsewhere: kind says which
// type (rve::Error with its context, std::bad_alloc, or any other exception
// as an internal error).
enum class ErrorKind : int8_t { kError = 0, kBadAlloc = 1, kInternal = 2 };

// The current exception of a catch block (or `e`), as bytes.
std::vector<char> serialize_exception(std::exception_ptr e);

// Throws the exception the bytes describe: rve::Error (same message and
// context, so the same what()), std::bad_alloc, or std::runtime_error.
[[noreturn]] void throw_serialized_exception(const std::vector<char>& bytes);

}  // namespace rve::parallel
