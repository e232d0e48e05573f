#include "stride/engine/message_text.h"

namespace stride {

std::string Quoted(std::string_view t) {
  static constexpr char kHex[] = "0123456789abcdef";
  constexpr size_t kMax = 40;
  std::string q = "'";
  for (const char ch : t) {
    if (q.size() > kMax) {
      q += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      q += ch;
    } else {
      q += "\\x";
      q += kHex[c >> 4];
      q += kHex[c & 15];
    }
  }
  return q + "'";
}

}  // namespace stride
