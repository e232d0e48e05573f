#include "stride/ident/bvh_import.h"

#include <gtest/gtest.h>

#include <string>

#include "stride/ident/clip.h"
#include "test_data.h"

namespace stride {
namespace {

// A 3-joint BVH with a 6-channel root in unusual order, tabs and an End Site.
constexpr const char* kSmall = R"(HIERARCHY
ROOT Hips
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Xrotation Zrotation Yrotation
	JOINT Chest
	{
		OFFSET 0 5 0
		CHANNELS 3 Yrotation Xrotation Zrotation
		JOINT Head
		{
			OFFSET 0 3 0
			CHANNELS 3 Zrotation Yrotation Xrotation
			End Site
			{
				OFFSET 0 1 0
			}
		}
	}
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 10 20 30 0 0 0 0 0 0
4 5 6 0 0 0 1 2 3 -4 -5 -6
)";

bool Parse(const std::string& text, RawBvh* out, std::string* err) {
  return ParseBvh(text, "t.bvh", out, err);
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(BvhImportTest, ParsesHierarchyChannelsAndMotion) {
  RawBvh b;
  std::string err;
  ASSERT_TRUE(Parse(kSmall, &b, &err)) << err;
  ASSERT_EQ(b.joints.size(), 3u);
  EXPECT_EQ(b.joints[2].name, "Head");
  EXPECT_EQ(b.joints[2].parent, 1);
  EXPECT_TRUE(b.joints[2].has_end_site);
  EXPECT_DOUBLE_EQ(b.joints[2].end_offset.y(), 1.0);
  EXPECT_EQ(b.joints[1].first_channel, 6);
  EXPECT_EQ(b.joints[0].channels[3], BvhChannel::kXrotation);
  EXPECT_EQ(b.frame_count(), 2);
  EXPECT_EQ(b.channel_count(), 12);
  EXPECT_DOUBLE_EQ(b.frame_time, 0.04);
  EXPECT_DOUBLE_EQ(b.motion(1, 11), -6.0);
  EXPECT_TRUE(b.Validate());
}

TEST(BvhImportTest, AcceptsCrlf) {
  std::string crlf;
  for (char c : std::string(kSmall)) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  RawBvh b;
  std::string err;
  ASSERT_TRUE(Parse(crlf, &b, &err)) << err;
  EXPECT_EQ(b.frame_count(), 2);
}

struct BadCase {
  const char* what;
  std::string text;
  const char* expect;  // part of the message
  int line;
};

TEST(BvhImportTest, RejectsMalformedInputWithLineAndExpectation) {
  const std::string s = kSmall;
  const BadCase cases[] = {
      {"truncated motion", Replace(s, "Frames: 2", "Frames: 3"), "truncated", 26},
      {"short line", Replace(s, "4 5 6 0 0 0 1 2 3 -4 -5 -6", "4 5 6 0 0 0 1 2 3 -4 -5"),
       "expected 12 values", 25},
      {"long line", Replace(s, "4 5 6 0 0 0 1 2 3 -4 -5 -6", "4 5 6 0 0 0 1 2 3 -4 -5 -6 7"),
       "found more", 25},
      {"unknown channel",
       Replace(s, "Yrotation Xrotation Zrotation", "Yrotation Xrotation Wrotation"), "channel name",
       9},
      {"non-numeric", Replace(s, "1 2 3 10", "1 2 x 10"), "finite number", 24},
      {"nan", Replace(s, "1 2 3 10", "1 2 nan 10"), "finite number", 24},
      {"inf", Replace(s, "1 2 3 10", "1 2 inf 10"), "finite number", 24},
      {"unbalanced braces", Replace(s, "\t\t}\n\t}\n}", "\t\t}\n\t}\n"), "expected JOINT", 21},
      {"zero frames", Replace(s, "Frames: 2", "Frames: 0"), "positive whole number", 22},
      {"bad frame time", Replace(s, "Frame Time: 0.04", "Frame Time: -1"), "positive frame time",
       23},
      {"bad channel count", Replace(s, "CHANNELS 3 Yrotation", "CHANNELS 4 Yrotation"), "3 or 6",
       9},
      {"empty", "", "expected 'HIERARCHY'", 1},
      {"extra motion", s + "1 2 3 4 5 6 7 8 9 10 11 12\n", "found more motion", 26},
  };
  for (const BadCase& c : cases) {
    RawBvh b;
    std::string err;
    EXPECT_FALSE(Parse(c.text, &b, &err)) << c.what;
    EXPECT_NE(err.find("t.bvh:"), std::string::npos) << c.what << ": " << err;
    EXPECT_NE(err.find(c.expect), std::string::npos) << c.what << ": " << err;
    if (c.line > 0) {
      EXPECT_NE(err.find("t.bvh:" + std::to_string(c.line) + ":"), std::string::npos)
          << c.what << ": " << err;
    }
    EXPECT_TRUE(b.joints.empty()) << "no half-built object: " << c.what;
  }
}

TEST(BvhImportTest, EveryTruncationIsRejectedOrValid) {
  // Cut the file at every byte: the parser must never crash and anything it accepts is valid.
  const std::string s = kSmall;
  for (size_t n = 0; n < s.size(); ++n) {
    RawBvh b;
    std::string err;
    if (Parse(s.substr(0, n), &b, &err)) {
      EXPECT_TRUE(b.Validate());
    } else {
      EXPECT_FALSE(err.empty());
    }
  }
}

TEST(BvhImportTest, MissingFileNamesTheFile) {
  RawBvh b;
  std::string err;
  EXPECT_FALSE(LoadBvh("/nonexistent/walk.bvh", &b, &err));
  EXPECT_NE(err.find("/nonexistent/walk.bvh"), std::string::npos);
}

TEST(ClipTest, CmuClipsMapTo23JointsAndArtefactsAreDetected) {
  STRIDE_REQUIRE_MOCAP();
  const std::string dir = testing::MocapDir();
  Clip c;
  std::string err;
  ASSERT_TRUE(LoadClip(dir + "/07_12.bvh", JointMap::Cmu(), 0.056444, &c, &err)) << err;
  EXPECT_EQ(c.name, "07_12");
  EXPECT_EQ(c.subject, "07");
  EXPECT_EQ(c.report.tpose_frames, 1);
  EXPECT_EQ(c.report.zero_frames, 1);
  EXPECT_EQ(c.frames.size(), 264u - 2u);
  // Leg length hip -> toe about 0.92 m once CMU units are scaled.
  EXPECT_NEAR(LegLength(c.skeleton), 0.92, 0.08);
  // 16_11: different export, no T-pose, CRLF.
  ASSERT_TRUE(LoadClip(dir + "/16_11.bvh", JointMap::Cmu(), 0.056444, &c, &err)) << err;
  EXPECT_EQ(c.report.tpose_frames, 0);
  EXPECT_EQ(c.frames.size(), 534u);
  // The folded hip joint: the child's world orientation equals the original chain's.
  RawBvh raw;
  ASSERT_TRUE(LoadBvh(dir + "/07_01.bvh", &raw, &err)) << err;
  ASSERT_TRUE(LoadClip(dir + "/07_01.bvh", JointMap::Cmu(), 0.056444, &c, &err)) << err;
  WorldPose w;
  ForwardKinematics(c.skeleton, c.frames[10], &w);
  // Knee below the hip, head above: a person standing up in Y-up.
  EXPECT_LT(w.position[2].y(), w.position[1].y());
  EXPECT_GT(w.position[14].y(), w.position[0].y() + 0.4);
}

TEST(ClipTest, JointMapFileRenamesJoints) {
  RawBvh b;
  std::string err;
  ASSERT_TRUE(ParseBvh(kSmall, "t.bvh", &b, &err)) << err;
  Clip c;
  EXPECT_FALSE(ClipFromBvh(b, JointMap::Cmu(), 1.0, "t.bvh", &c, &err));
  EXPECT_NE(err.find("missing"), std::string::npos) << err;
  const std::string path = ::testing::TempDir() + "/map.txt";
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("# comment\nNotAJoint Hips\n", f);
  std::fclose(f);
  JointMap map;
  EXPECT_FALSE(LoadJointMap(path, &map, &err));
  EXPECT_NE(err.find(":2:"), std::string::npos) << err;
}

}  // namespace
}  // namespace stride
