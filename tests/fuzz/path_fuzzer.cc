// libFuzzer target for the path-file reader: every input gives a path or an error, never an
// exception; a path it accepts builds, samples and follows without a non-finite number.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "stride/engine/bezier_path.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  stride::BezierPath path;
  std::string err;
  if (!stride::ParsePath(text, "fuzz.json", &path, &err)) {
    if (err.empty()) __builtin_trap();
    return 0;
  }
  stride::ArcLengthPath arc;
  if (!arc.Build(path, &err)) return 0;  // parsed, but not walkable: an error, fine
  stride::FollowedPath followed;
  followed.Build(arc, 0.3);
  for (double s : {0.0, 0.5 * arc.length(), arc.length(), 2.5 * arc.length()}) {
    const stride::PathSample p = followed.Sample(s);
    if (!std::isfinite(p.heading) || !p.position.allFinite()) __builtin_trap();
  }
  return 0;
}
