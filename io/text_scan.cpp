#include "io/text_scan.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <string>
#include <type_traits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace rve::io::detail {

FileBytes FileBytes::read(const std::string& path) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer (refused below).
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw Error(std::string("cannot open: ") + std::strerror(errno), {.file = path});
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    throw Error(std::string("cannot stat: ") + std::strerror(errno), {.file = path});
  }
  if (!S_ISREG(st.st_mode)) throw Error("not a regular file (a device, FIFO or socket)", {.file = path});
  FileBytes f;
  f.size_ = static_cast<size_t>(st.st_size);
  // No zero fill: read() writes every byte.
  f.data_ = std::make_unique_for_overwrite<char[]>(f.size_ == 0 ? 1 : f.size_);
  size_t done = 0;
  while (done < f.size_) {
    ssize_t n = ::read(fd, f.data_.get() + done, f.size_ - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw Error(std::string("read failed: ") + std::strerror(errno), {.file = path});
    if (n == 0) {
      throw Error("file shrank while being read (" + std::to_string(done) + " of " +
                      std::to_string(f.size_) + " bytes)",
                  {.file = path});
    }
    done += static_cast<size_t>(n);
  }
  return f;
}

void fail(const Source& src, const std::string& message, ErrorContext where) {
  where.file = src.path;
  if (where.tow.empty()) where.tow = src.tow;
  throw Error(message, std::move(where));
}

void fail_at_line(const Source& src, int64_t line, const std::string& message) {
  fail(src, message, {.line = line});
}

void fail_at_byte(const Source& src, int64_t offset, const std::string& message,
                  const char* element_kind, int64_t element) {
  ErrorContext w;
  w.offset = offset;
  if (element_kind != nullptr && element >= 0) {
    w.element = element;
    w.element_kind = element_kind;
  }
  fail(src, message, std::move(w));
}

namespace {

std::string_view strip_plus(std::string_view tok) {
  // from_chars takes no leading '+'; accept one (but not "+-1" or "+").
  if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-' && tok[1] != '+') tok.remove_prefix(1);
  return tok;
}

template <class T, class... Fmt>
bool parse_all(std::string_view tok, T& out, Fmt... fmt) {
  tok = strip_plus(tok);
  if (tok.empty()) return false;
  auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out, fmt...);
  return ec == std::errc() && end == tok.data() + tok.size();
}

// A real number: as parse_all, except that one too small for the type (e.g.
// 1e-400 for a double, which from_chars calls out of range) is the signed
// zero it rounds to, as strtod and VTK's readers give it; one too large
// stays refused. (The program keeps the "C" locale, so strtod reads the
// decimal point as from_chars does.)
template <class T>
bool parse_real(std::string_view tok, T& out) {
  tok = strip_plus(tok);
  if (tok.empty()) return false;
  auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out, std::chars_format::general);
  if (end != tok.data() + tok.size()) return false;
  if (ec == std::errc()) return true;
  if (ec != std::errc::result_out_of_range) return false;
  // The whole token is a decimal number out of the type's range: strtod
  // (strtof) says which way, +-HUGE_VAL for an overflow.
  // (Refused unless it reads the whole token: under a host program's
  // locale with another decimal point it would stop early.)
  const std::string copy(tok);
  char* stop = nullptr;
  T v;
  if constexpr (std::is_same_v<T, float>) {
    v = std::strtof(copy.c_str(), &stop);
  } else {
    v = std::strtod(copy.c_str(), &stop);
  }
  if (stop != copy.c_str() + copy.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

}  // namespace

bool parse_double(std::string_view tok, double& out) { return parse_real(tok, out); }
bool parse_float(std::string_view tok, float& out) { return parse_real(tok, out); }
bool parse_int64(std::string_view tok, int64_t& out) { return parse_all(tok, out); }
bool parse_uint64(std::string_view tok, uint64_t& out) { return parse_all(tok, out); }

std::string_view trim(std::string_view s) {
  size_t b = 0;
  while (b < s.size() && is_space(s[b])) ++b;
  size_t e = s.size();
  while (e > b && is_space(s[e - 1])) --e;
  return s.substr(b, e - b);
}

std::string quote(std::string_view tok) {
  constexpr size_t kMax = 32;
  std::string s = "'";
  s += tok.size() > kMax ? std::string(tok.substr(0, kMax)) + "..." : std::string(tok);
  s += "'";
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  return s;
}

}  // namespace rve::io::detail
