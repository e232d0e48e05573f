#include "stride/engine/joint_map.h"

#include <sstream>

#include "stride/engine/atomic_file.h"
#include "stride/engine/message_text.h"
#include "stride/engine/skeleton.h"

namespace stride {

JointMap JointMap::Cmu() {
  JointMap m;
  for (const char* name : kJointNames) m.source_of[name] = name;
  return m;
}

bool LoadJointMap(const std::string& path, JointMap* map, std::string* error) {
  std::string text;
  if (!ReadFile(path, &text, error)) return false;
  return ParseJointMap(text, path, map, error);
}

bool ParseJointMap(const std::string& text, const std::string& path, JointMap* map,
                   std::string* error) {
  JointMap m = JointMap::Cmu();
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    std::string stride_name, source_name, extra;
    if (!(ls >> stride_name)) continue;
    if (!(ls >> source_name) || (ls >> extra)) {
      *error = path + ":" + std::to_string(n) + ": expected 'StrideJoint SourceJoint'";
      return false;
    }
    if (JointIndex(stride_name) < 0) {
      *error = path + ":" + std::to_string(n) + ": " + Quoted(stride_name) +
               " is not one of the 23 Stride joints (CMU names, e.g. LeftUpLeg)";
      return false;
    }
    m.source_of[stride_name] = source_name;
  }
  *map = std::move(m);
  return true;
}

}  // namespace stride
