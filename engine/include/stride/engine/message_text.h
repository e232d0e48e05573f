// Text that goes into an error message: whatever bytes a file holds, a message stays readable and
// valid UTF-8 (a binary file given as a BVH or a CSV must not put raw bytes on the terminal or
// into the viewer's state JSON).
#ifndef STRIDE_ENGINE_MESSAGE_TEXT_H_
#define STRIDE_ENGINE_MESSAGE_TEXT_H_

#include <string>
#include <string_view>

namespace stride {

// `t` in single quotes, printable ASCII kept, every other byte as \xHH, cut to about 40
// characters ("..." after).
std::string Quoted(std::string_view t);

}  // namespace stride

#endif  // STRIDE_ENGINE_MESSAGE_TEXT_H_
