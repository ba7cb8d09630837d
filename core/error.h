// The project's error type for run-time conditions (bad input, I/O, refused
// data). Debug-only invariants use assert(); everything a user can cause
// throws rve::Error with as much location as is known.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace rve {

// Where an error happened. Every field is optional; what() prints those set.
struct ErrorContext {
  std::string file;                // input or output path
  std::string tow;                 // tow name or "#index"
  std::optional<int64_t> element;  // triangle (or vertex) index, 0-based
  std::string element_kind;        // "triangle", "vertex", "face", ...
  std::optional<int64_t> line;     // 1-based text line
  std::optional<int64_t> offset;   // byte offset in the file
};

class Error : public std::runtime_error {
 public:
  Error(const std::string& message, ErrorContext where = {});
  const ErrorContext& where() const { return where_; }
  const std::string& message() const { return message_; }

 private:
  std::string message_;
  ErrorContext where_;
};

// Formats "file:line: tow 'x': triangle 12: message".
std::string format_error(const std::string& message, const ErrorContext& where);

}  // namespace rve
