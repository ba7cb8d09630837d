// SHA-256 against the FIPS 180-4 / NIST example vectors, Python hashlib
// digests at the padding boundaries, and sha256sum of TexGen files.
#include "io/sha256.h"

#include "core/error.h"
#include "io_test_util.h"
#include "test_common.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

namespace rve::io {
namespace {

TEST(Sha256, NistVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopq"
                       "klmnopqrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

std::string pattern(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 7 + 3) % 256);
  return s;
}

// Lengths around the 55/56/64-byte padding cases (digests from Python's hashlib).
TEST(Sha256, PaddingBoundaries) {
  const std::vector<std::pair<size_t, const char*>> expected = {
      {55, "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b"},
      {56, "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27"},
      {57, "35df609437dcfea3279283ab79fd554e2bf78f8f7ae2de532d8ee300b09e8f73"},
      {63, "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055"},
      {64, "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241"},
      {65, "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e"},
      {119, "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e"},
      {120, "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5"},
      {127, "a8d23e75d936f303d248888d9b165ee543f4cbafcad3c9dd2a79bd84faa11d07"},
      {128, "d2742f1f4ac6bb7ca2b239ee18402ba8b3f9f8e652d2a72973c2b9ba11c08cf6"},
      {129, "307f8fc2c1622b92762e818d39a185d4d667ad49a4b07ceae1f4afa008a93ec4"},
  };
  for (const auto& [n, hex] : expected) EXPECT_EQ(sha256_hex(pattern(n)), hex) << n << " bytes";
}

// Feeding the bytes in two pieces, split anywhere, gives the one-shot digest.
TEST(Sha256, IncrementalUpdatesAgree) {
  const std::string s = pattern(200);
  const std::string whole = sha256_hex(s);
  for (size_t cut = 0; cut <= s.size(); ++cut) {
    Sha256 h;
    h.update(std::string_view(s).substr(0, cut));
    h.update(std::string_view(s).substr(cut));
    EXPECT_EQ(h.hex_digest(), whole) << "cut at " << cut;
  }
}

TEST(Sha256, DigestIsIdempotent) {
  Sha256 h;
  h.update("abc");
  const std::string first = h.hex_digest();
  EXPECT_EQ(h.hex_digest(), first);
}

// Digests from `sha256sum` of the committed data files.
TEST(Sha256, FilesMatchSha256sum) {
  EXPECT_EQ(sha256_file(test::data_path("texgen/plain_weave_2x2/yarn_0.stl")),
            "49fae3502e76d36dc802dbe8509cbbc74317607a71bf5ef81f8e26bbd689283d");
  const InputFile f = describe_input_file(test::data_path("texgen/twill_2_2_4x4/clipped/yarn_3.stl"));
  EXPECT_EQ(f.sha256, "999c701c71fef45bfcdd3be9ebc1599b71f92a5b77a059e8e45ae3e57d4dd060");
  EXPECT_EQ(f.bytes, 84u + 50u * 3568u);
  EXPECT_EQ(f.path, test::data_path("texgen/twill_2_2_4x4/clipped/yarn_3.stl"));
}

// A file larger than the 1 MiB read chunk hashes like the bytes in memory.
TEST(Sha256, LargeFileSpansChunks) {
  test::TempDir dir("sha256");
  const std::string bytes = pattern(3 * (1 << 20) + 17);
  const std::string path = dir.write("big.bin", bytes);
  EXPECT_EQ(sha256_file(path), sha256_hex(bytes));
}

TEST(Sha256, MissingFileNamesIt) {
  try {
    sha256_file("/nonexistent/rve/file.stl");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.where().file, "/nonexistent/rve/file.stl");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace rve::io
