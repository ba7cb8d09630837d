#include "io/sha256.h"

#include "core/error.h"

#include <cerrno>
#include <cstring>
#include <memory>

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/stat.h>
#include <unistd.h>

namespace rve::io {

struct Sha256::Ctx {
  EVP_MD_CTX* md = nullptr;
  std::array<uint8_t, 32> out{};  // the digest, once finished
  ~Ctx() { EVP_MD_CTX_free(md); }
};

namespace {

[[noreturn]] void openssl_failed(const char* what) {
  throw Error(std::string("SHA-256: OpenSSL ") + what + " failed");
}

}  // namespace

Sha256::Sha256() : ctx_(std::make_unique<Ctx>()) {
  ctx_->md = EVP_MD_CTX_new();
  if (ctx_->md == nullptr) openssl_failed("EVP_MD_CTX_new");
  if (EVP_DigestInit_ex(ctx_->md, EVP_sha256(), nullptr) != 1) openssl_failed("EVP_DigestInit_ex");
}

Sha256::~Sha256() = default;

void Sha256::update(std::string_view bytes) {
  if (finished_) throw Error("Sha256::update after digest()");
  if (bytes.empty()) return;
  if (EVP_DigestUpdate(ctx_->md, bytes.data(), bytes.size()) != 1) openssl_failed("EVP_DigestUpdate");
}

std::array<uint8_t, 32> Sha256::digest() {
  if (!finished_) {
    unsigned int n = 0;
    if (EVP_DigestFinal_ex(ctx_->md, ctx_->out.data(), &n) != 1 || n != ctx_->out.size()) {
      openssl_failed("EVP_DigestFinal_ex");
    }
    finished_ = true;
  }
  return ctx_->out;
}

std::string Sha256::hex_digest() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (uint8_t b : digest()) {
    s += kHex[b >> 4];
    s += kHex[b & 15];
  }
  return s;
}

std::string sha256_hex(std::string_view bytes) {
  Sha256 h;
  h.update(bytes);
  return h.hex_digest();
}

namespace {

std::string hash_file(const std::string& path, uint64_t& size) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused
  // below, as a device is: /dev/zero would be hashed forever).
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw Error(std::string("cannot open: ") + std::strerror(errno), {.file = path});
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw Error(std::string("cannot stat: ") + std::strerror(errno), {.file = path});
  if (!S_ISREG(st.st_mode)) throw Error("not a regular file (a device, FIFO or socket)", {.file = path});
  constexpr size_t kChunk = size_t{1} << 20;
  auto buf = std::make_unique_for_overwrite<char[]>(kChunk);
  Sha256 h;
  size = 0;
  while (true) {
    ssize_t n = ::read(fd, buf.get(), kChunk);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(std::string("read failed: ") + std::strerror(errno), {.file = path});
    if (n == 0) break;
    h.update(std::string_view(buf.get(), static_cast<size_t>(n)));
    size += static_cast<uint64_t>(n);
  }
  return h.hex_digest();
}

}  // namespace

std::string sha256_file(const std::string& path) {
  uint64_t size = 0;
  return hash_file(path, size);
}

InputFile describe_input_file(const std::string& path) {
  InputFile f;
  f.path = path;
  f.sha256 = hash_file(path, f.bytes);
  return f;
}

}  // namespace rve::io
