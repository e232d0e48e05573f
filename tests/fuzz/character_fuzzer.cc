// libFuzzer target for the character reader; the promises it checks are in fuzz_checks.h.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (!stride::fuzz::CheckCharacter(std::string(reinterpret_cast<const char*>(data), size)))
    __builtin_trap();
  return 0;
}
