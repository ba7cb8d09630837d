// SHA-256 (FIPS 180-4) of bytes and files, as lowercase hex; used to record
// the inputs of a run in its provenance. Computed by OpenSSL's libcrypto
// (EVP), which uses the CPU's SHA extensions where present: ~1.5 GB/s here
// against ~0.26 GB/s for the portable code it replaced, whose hashing of the
// inputs was ~0.5 s of every 5 M-triangle run.
//
// Thread-safety: a Sha256 object is used by one thread at a time; the free
// functions are reentrant.
#pragma once

#include "core/rve.h"

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace rve::io {

// Incremental hasher: update() any number of times, then hex_digest() once.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(std::string_view bytes);
  // Finishes the hash (later calls return the same digest); the object must
  // not be updated afterwards (rve::Error).
  std::array<uint8_t, 32> digest();
  std::string hex_digest();  // 64 lowercase hex characters

 private:
  struct Ctx;  // OpenSSL's EVP_MD_CTX, kept out of this header
  std::unique_ptr<Ctx> ctx_;
  bool finished_ = false;
};

std::string sha256_hex(std::string_view bytes);

// Hex digest of the file's bytes, read in 1 MiB chunks. Throws rve::Error
// naming the file when it cannot be opened or read.
std::string sha256_file(const std::string& path);

// {path, sha256, size} of an input file, for Provenance::inputs.
InputFile describe_input_file(const std::string& path);

}  // namespace rve::io
