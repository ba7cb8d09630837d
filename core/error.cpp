#include "core/error.h"

namespace rve {

std::string format_error(const std::string& message, const ErrorContext& w) {
  std::string s;
  if (!w.file.empty()) {
    s += w.file;
    if (w.line) s += ":" + std::to_string(*w.line);
    if (w.offset) s += " (byte " + std::to_string(*w.offset) + ")";
    s += ": ";
  } else if (w.line) {
    s += "line " + std::to_string(*w.line) + ": ";
  }
  if (!w.tow.empty()) s += "tow '" + w.tow + "': ";
  if (w.element) {
    s += (w.element_kind.empty() ? std::string("element") : w.element_kind) + " " +
         std::to_string(*w.element) + ": ";
  }
  return s + message;
}

Error::Error(const std::string& message, ErrorContext where)
    : std::runtime_error(format_error(message, where)),
      message_(message),
      where_(std::move(where)) {}

}  // namespace rve
