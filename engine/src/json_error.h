// The one way engine's JSON readers (model and path files) report what nlohmann::json throws:
// "FILE:LINE: not valid JSON (...)" for a syntax error, "FILE:LINE: expected numbers a double can
// hold (...)" for a number out of range (1e400, which json throws as out_of_range, not as a
// parse error), the line being that of the number the message quotes.
#ifndef STRIDE_ENGINE_SRC_JSON_ERROR_H_
#define STRIDE_ENGINE_SRC_JSON_ERROR_H_

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

namespace stride::internal {

// Line (1-based) of a byte offset (0-based) in text.
inline int LineOf(const std::string& text, size_t offset) {
  offset = std::min(offset, text.size());
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + offset, '\n'));
}

inline std::string JsonError(const std::string& source, const std::string& text,
                             const nlohmann::json::exception& e) {
  if (const auto* pe = dynamic_cast<const nlohmann::json::parse_error*>(&e)) {
    // byte: 1-based position of the character that failed.
    return source + ":" + std::to_string(LineOf(text, pe->byte > 0 ? pe->byte - 1 : 0)) +
           ": not valid JSON (" + e.what() + ")";
  }
  const std::string what = e.what();
  const size_t q0 = what.find('\''), q1 = what.rfind('\'');
  size_t at = std::string::npos;
  if (q0 != std::string::npos && q1 > q0) at = text.find(what.substr(q0 + 1, q1 - q0 - 1));
  return source + (at != std::string::npos ? ":" + std::to_string(LineOf(text, at)) : "") +
         ": expected numbers a double can hold (" + what + ")";
}

}  // namespace stride::internal

#endif  // STRIDE_ENGINE_SRC_JSON_ERROR_H_
