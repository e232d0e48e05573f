// Atomic file writes: write to a temporary file beside the target, flush, then rename.
#ifndef STRIDE_ENGINE_ATOMIC_FILE_H_
#define STRIDE_ENGINE_ATOMIC_FILE_H_

#include <string>

namespace stride {

// Writes `bytes` to `path` so that readers see either the old file or the whole new one.
// Returns false and sets *error (naming the file and the reason) on failure; no partial file is
// left behind.
bool WriteFileAtomic(const std::string& path, const std::string& bytes, std::string* error);

// Reads a whole file. Returns false and sets *error when it cannot be read.
bool ReadFile(const std::string& path, std::string* bytes, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_ATOMIC_FILE_H_
