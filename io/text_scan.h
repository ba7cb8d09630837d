// Internal helpers of the mesh readers: whole-file reads, number parsing with
// std::from_chars, a whitespace tokenizer that tracks line numbers, and the
// error builder that names the file, the tow and the position.
//
// Not part of the public API (include io/mesh_formats.h instead).
// Thread-safety: all functions are reentrant; a TextScanner is used by one
// thread at a time.
#pragma once

#include "core/error.h"

#include <charconv>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

namespace rve::io::detail {

// A file's bytes, read in one go. Throws rve::Error when it cannot be read.
class FileBytes {
 public:
  static FileBytes read(const std::string& path);
  std::string_view view() const { return {data_.get(), size_}; }

 private:
  std::unique_ptr<char[]> data_;
  size_t size_ = 0;
};

// Where a reader is working, for error messages.
struct Source {
  const std::string& path;  // file name as given by the caller ("" for a buffer)
  const std::string& tow;   // the tow the file becomes (its stem)
};

// Throws rve::Error with the file and tow of `src` plus the given position.
[[noreturn]] void fail(const Source& src, const std::string& message, ErrorContext where = {});
[[noreturn]] void fail_at_line(const Source& src, int64_t line, const std::string& message);
[[noreturn]] void fail_at_byte(const Source& src, int64_t offset, const std::string& message,
                               const char* element_kind = nullptr, int64_t element = -1);

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// Parses the whole of `tok` as a number. Returns false on a malformed token
// or one too large for the type (an integer: out of its range); a real too
// small for it is the signed zero it rounds to, as strtod gives it. A
// leading '+' is accepted (from_chars refuses it); "nan" and "inf" parse
// and must be checked by the caller.
bool parse_double(std::string_view tok, double& out);
bool parse_float(std::string_view tok, float& out);
bool parse_int64(std::string_view tok, int64_t& out);
bool parse_uint64(std::string_view tok, uint64_t& out);

// Next whitespace-separated token of `s` (spaces and tabs, not newlines),
// advancing `s` past it; empty at the end.
inline std::string_view next_token(std::string_view& s) {
  size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  std::string_view tok = s.substr(i, j - i);
  s.remove_prefix(j);
  return tok;
}

// `s` without leading and trailing whitespace.
std::string_view trim(std::string_view s);

// Iterates the lines of a text, 1-based line numbers; '\r' before '\n' is
// dropped, and so is everything from `comment` (when not '\0') to the end of
// the line.
class LineReader {
 public:
  explicit LineReader(std::string_view text, char comment = '\0')
      : text_(text), comment_(comment) {}
  // Advances to the next line; false at the end of the text.
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const char* begin = text_.data() + pos_;
    const void* nl = std::memchr(begin, '\n', text_.size() - pos_);
    size_t len = nl ? static_cast<size_t>(static_cast<const char*>(nl) - begin) : text_.size() - pos_;
    pos_ += len + (nl ? 1 : 0);
    ++line_;
    line = std::string_view(begin, len);
    if (comment_ != '\0') {
      if (const void* c = std::memchr(begin, comment_, len)) {
        line = line.substr(0, static_cast<size_t>(static_cast<const char*>(c) - begin));
      }
    }
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }
  int64_t line_number() const { return line_; }
  size_t offset() const { return pos_; }  // byte offset of the next line

 private:
  std::string_view text_;
  char comment_;
  size_t pos_ = 0;
  int64_t line_ = 0;
};

// Whitespace tokenizer over a whole text (newlines included) that knows the
// line of the last token; for formats whose records may span lines.
class TokenStream {
 public:
  explicit TokenStream(std::string_view text, int64_t first_line = 1)
      : text_(text), line_(first_line) {}
  // Next token; empty at the end of the text.
  std::string_view next() {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (c == '\n') {
        // A final newline starts no line: an error at the end names the last one.
        if (pos_ + 1 < text_.size()) ++line_;
      } else if (!is_space(c)) {
        break;
      }
      ++pos_;
    }
    size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '\n') ++pos_;
    return text_.substr(start, pos_ - start);
  }
  // The rest of the current line (trimmed), consuming it.
  std::string_view rest_of_line() {
    size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    return trim(text_.substr(start, pos_ - start));
  }
  int64_t line() const { return line_; }
  size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int64_t line_;
};

// "'tok'" shortened to at most 32 characters, for messages.
std::string quote(std::string_view tok);

}  // namespace rve::io::detail
