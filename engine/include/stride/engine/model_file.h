// The versioned JSON model file that ident writes and engine reads.
#ifndef STRIDE_ENGINE_MODEL_FILE_H_
#define STRIDE_ENGINE_MODEL_FILE_H_

#include <string>

#include "stride/engine/walk_model.h"

namespace stride {

// Serialises a model to JSON text (matrices as arrays of rows, full double precision).
std::string WalkModelToJson(const WalkModel& model);

// Parses JSON text. On failure returns false, leaves *model untouched, and sets *error to the
// source name, the JSON line where parsing stopped (for syntax errors) and what was expected.
bool WalkModelFromJson(const std::string& text, const std::string& source, WalkModel* model,
                       std::string* error);

// File wrappers: the write is atomic (temporary file, then rename).
bool SaveWalkModel(const std::string& path, const WalkModel& model, std::string* error);
bool LoadWalkModel(const std::string& path, WalkModel* model, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_MODEL_FILE_H_
