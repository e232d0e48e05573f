// libFuzzer target for the BVH reader and the joint mapping.
#include <cstddef>
#include <cstdint>
#include <string>

#include "stride/ident/bvh_import.h"
#include "stride/ident/clip.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  stride::RawBvh bvh;
  std::string err;
  if (stride::ParseBvh(text, "fuzz.bvh", &bvh, &err)) {
    if (!bvh.Validate()) __builtin_trap();
    stride::Clip clip;
    stride::ClipFromBvh(bvh, stride::JointMap::Cmu(), 0.056444, "fuzz.bvh", &clip, &err);
  } else if (err.empty()) {
    __builtin_trap();
  }
  return 0;
}
