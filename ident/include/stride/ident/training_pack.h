// The training pack: the model's training clips resampled to its time base (double precision:
// with periodic inputs, single precision changes the identified model visibly),
// stored next to the model file so that the viewer can re-identify any subsystem at another order
// or alpha without the mocap (the factorisations are rebuilt from it in milliseconds). Written by
// `stride fit --pack FILE`.
#ifndef STRIDE_IDENT_TRAINING_PACK_H_
#define STRIDE_IDENT_TRAINING_PACK_H_

#include <string>

#include "stride/ident/walk_fit.h"

namespace stride {

inline constexpr int kTrainingPackVersion = 2;  // 2: speed and turn rate, double precision

// Writes the signals that PrepareSubsystem and Evaluate read (atomically).
bool SaveTrainingPack(const TrainingData& data, const std::string& filename, std::string* error);
// Reads a pack; on error names the file and what was expected, and leaves `data` untouched.
bool LoadTrainingPack(const std::string& filename, TrainingData* data, std::string* error);
// The same from bytes already read; `filename` names them in errors. Every number must be finite.
bool ParseTrainingPack(const std::string& bytes, const std::string& filename, TrainingData* data,
                       std::string* error);

}  // namespace stride

#endif  // STRIDE_IDENT_TRAINING_PACK_H_
