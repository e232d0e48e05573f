// libFuzzer target for the model-file loader.
#include <cstddef>
#include <cstdint>
#include <string>

#include "stride/engine/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  stride::WalkModel model;
  std::string err;
  if (stride::WalkModelFromJson(text, "fuzz.json", &model, &err)) {
    std::string why;
    if (!stride::ValidateWalkModel(model, &why)) __builtin_trap();
  } else if (err.empty()) {
    __builtin_trap();
  }
  return 0;
}
