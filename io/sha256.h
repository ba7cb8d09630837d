// SHA-256 (FIPS 180-4) of bytes and files, as lowercase hex; used to record
// the inputs of a run in its provenance.
//
// Thread-safety: a Sha256 object is used by one thread at a time; the free
// functions are reentrant.
#pragma once

#include "core/rve.h"

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace rve::io {

// Incremental hasher: update() any number of times, then hex_digest() once.
class Sha256 {
 public:
  Sha256();
  void update(std::string_view bytes);
  // Finishes the hash; the object must not be updated afterwards.
  std::array<uint8_t, 32> digest();
  std::string hex_digest();  // 64 lowercase hex characters

 private:
  void block(const uint8_t* p);

  std::array<uint32_t, 8> h_;
  std::array<uint8_t, 64> buf_{};
  size_t buf_len_ = 0;
  uint64_t total_ = 0;  // bytes hashed
  bool finished_ = false;
};

std::string sha256_hex(std::string_view bytes);

// Hex digest of the file's bytes, read in 1 MiB chunks. Throws rve::Error
// naming the file when it cannot be opened or read.
std::string sha256_file(const std::string& path);

// {path, sha256, size} of an input file, for Provenance::inputs.
InputFile describe_input_file(const std::string& path);

}  // namespace rve::io
