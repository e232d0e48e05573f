// A BVH reader: any hierarchy, 3 or 6 channels per joint in any order, End Sites, CRLF and tabs,
// any frame time. It fills an editable RawBvh or returns an error naming file, line and what was
// expected; it never throws and never returns a half-built object.
#ifndef STRIDE_IDENT_BVH_IMPORT_H_
#define STRIDE_IDENT_BVH_IMPORT_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace stride {

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct RawBvhJoint {
  std::string name;
  int parent = -1;                                   // index into RawBvh::joints, -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // file units
  std::vector<BvhChannel> channels;                  // as listed in the file
  int first_channel = 0;                             // column of channels[0] in a motion row
  bool has_end_site = false;
  Eigen::Vector3d end_offset = Eigen::Vector3d::Zero();
};

struct RawBvh {
  std::vector<RawBvhJoint> joints;  // depth-first, as in the file
  double frame_time = 0.0;          // seconds
  Eigen::MatrixXd motion;           // frames x channels, file units and degrees
  int channel_count() const { return static_cast<int>(motion.cols()); }
  int frame_count() const { return static_cast<int>(motion.rows()); }
  // Index of the joint called `name`, or -1.
  int Find(const std::string& name) const;
  // Consistency of joints, channel columns and motion (true for anything ParseBvh returns).
  bool Validate() const;
};

// Parses BVH text. `source` names the file in error messages ("walk.bvh:12: expected ...").
bool ParseBvh(const std::string& text, const std::string& source, RawBvh* out, std::string* error);

// Reads and parses a BVH file.
bool LoadBvh(const std::string& path, RawBvh* out, std::string* error);

}  // namespace stride

#endif  // STRIDE_IDENT_BVH_IMPORT_H_
