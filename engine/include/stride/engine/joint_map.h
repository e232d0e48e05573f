// Names of Stride's 23 joints in another skeleton: a BVH clip's (`stride fit --joint-map`) or a
// rigged character's bones (`stride synth --bone-map`). The file: one "StrideName SourceName" pair
// per line, '#' starts a comment.
#ifndef STRIDE_ENGINE_JOINT_MAP_H_
#define STRIDE_ENGINE_JOINT_MAP_H_

#include <map>
#include <string>

namespace stride {

// Source name of each of the 23 Stride joints. Default: the CMU names themselves.
struct JointMap {
  std::map<std::string, std::string> source_of;  // stride name -> name in the file
  static JointMap Cmu();
};

// Reads a joint map file; unlisted joints keep their CMU name. Errors name the file and line.
bool LoadJointMap(const std::string& path, JointMap* map, std::string* error);
// The same from text already read; `path` names it in errors.
bool ParseJointMap(const std::string& text, const std::string& path, JointMap* map,
                   std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_JOINT_MAP_H_
