#include "stride/ident/bvh_import.h"

#include <charconv>
#include <cmath>
#include <cstring>

#include "stride/engine/atomic_file.h"
#include "stride/engine/message_text.h"

namespace stride {

namespace {

// Splits text into whitespace-separated tokens while tracking line numbers. Handles CRLF, tabs.
class Lexer {
 public:
  explicit Lexer(const std::string& text) : text_(text) {}

  // Next token on any line; empty at the end of the text.
  std::string_view Next() {
    SkipSpace(true);
    return Token();
  }
  // Next token on the current line only; empty at the end of the line.
  std::string_view NextOnLine() {
    SkipSpace(false);
    return Token();
  }
  bool AtLineEnd() {
    SkipSpace(false);
    return pos_ >= text_.size() || text_[pos_] == '\n';
  }
  // Moves past the end of the current line.
  void SkipLine() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
  }
  bool AtEnd() {
    SkipSpace(true);
    return pos_ >= text_.size();
  }
  int line() const { return line_; }

 private:
  void SkipSpace(bool newlines) {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        if (!newlines) return;
        ++line_;
      } else if (c != ' ' && c != '\t' && c != '\r' && c != '\f' && c != '\v') {
        return;
      }
      ++pos_;
    }
  }
  std::string_view Token() {
    const size_t start = pos_;
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v') break;
      ++pos_;
    }
    return std::string_view(text_).substr(start, pos_ - start);
  }

  const std::string& text_;
  size_t pos_ = 0;
  int line_ = 1;
};

// Parses a finite double; false for anything else (including nan and inf).
bool ParseNumber(std::string_view s, double* v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, *v);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(*v);
}

bool ChannelFromName(std::string_view s, BvhChannel* c) {
  static const struct {
    const char* name;
    BvhChannel channel;
  } kTable[] = {{"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
                {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
                {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
  for (const auto& e : kTable) {
    if (s == e.name) {
      *c = e.channel;
      return true;
    }
  }
  return false;
}

class Parser {
 public:
  Parser(const std::string& text, const std::string& source) : lex_(text), source_(source) {}

  bool Run(RawBvh* out) {
    if (!Expect("HIERARCHY")) return false;
    const std::string_view root = lex_.Next();
    if (root != "ROOT") return Fail("expected ROOT, found " + Quoted(root));
    if (!ParseJoint(-1, out)) return false;
    if (!Expect("MOTION")) return false;
    return ParseMotion(out);
  }

  const std::string& error() const { return error_; }

 private:
  bool Fail(const std::string& what) {
    error_ = source_ + ":" + std::to_string(lex_.line()) + ": " + what;
    return false;
  }
  bool Expect(std::string_view word) {
    const std::string_view t = lex_.Next();
    if (t != word) {
      return Fail("expected '" + std::string(word) + "', found " +
                  (t.empty() ? std::string("end of file") : Quoted(t)));
    }
    return true;
  }
  bool ReadVector(Eigen::Vector3d* v) {
    for (int i = 0; i < 3; ++i) {
      const std::string_view t = lex_.Next();
      if (!ParseNumber(t, &(*v)[i])) {
        return Fail("expected a finite number in OFFSET, found " + Quoted(t));
      }
    }
    return true;
  }

  // JOINT/ROOT name { OFFSET x y z CHANNELS n ... (JOINT ...)* (End Site { OFFSET ... })? }
  bool ParseJoint(int parent, RawBvh* out) {
    if (++depth_ > 256) return Fail("hierarchy nested deeper than 256 joints");
    const std::string_view name = lex_.NextOnLine();
    if (name.empty() || name == "{") return Fail("expected a joint name");
    RawBvhJoint joint;
    joint.name = std::string(name);
    joint.parent = parent;
    if (out->Find(joint.name) >= 0) return Fail("joint '" + joint.name + "' appears twice");
    if (!Expect("{") || !Expect("OFFSET") || !ReadVector(&joint.offset) || !Expect("CHANNELS")) {
      return false;
    }
    const std::string_view count_token = lex_.Next();
    double count = 0.0;
    if (!ParseNumber(count_token, &count) || (count != 3.0 && count != 6.0)) {
      return Fail("expected a channel count of 3 or 6, found " + Quoted(count_token));
    }
    int rotations = 0;
    for (int i = 0; i < static_cast<int>(count); ++i) {
      const std::string_view t = lex_.Next();
      BvhChannel c;
      if (!ChannelFromName(t, &c)) {
        return Fail("expected a channel name (Xposition ... Zrotation), found " + Quoted(t));
      }
      for (BvhChannel prev : joint.channels) {
        if (prev == c) return Fail("channel '" + std::string(t) + "' listed twice");
      }
      if (c >= BvhChannel::kXrotation) ++rotations;
      joint.channels.push_back(c);
    }
    if (rotations != 3) return Fail("expected three rotation channels for joint " + joint.name);
    joint.first_channel = channels_;
    channels_ += static_cast<int>(count);
    const int index = static_cast<int>(out->joints.size());
    out->joints.push_back(joint);
    // Children until the closing brace.
    for (;;) {
      const std::string_view t = lex_.Next();
      if (t == "}") break;
      if (t == "JOINT") {
        if (!ParseJoint(index, out)) return false;
      } else if (t == "End") {
        if (!Expect("Site") || !Expect("{") || !Expect("OFFSET")) return false;
        Eigen::Vector3d end;
        if (!ReadVector(&end) || !Expect("}")) return false;
        out->joints[index].has_end_site = true;
        out->joints[index].end_offset = end;
      } else {
        return Fail("expected JOINT, End Site or '}' in joint " + joint.name + ", found " +
                    (t.empty() ? std::string("end of file") : Quoted(t)));
      }
    }
    --depth_;
    return true;
  }

  bool ParseMotion(RawBvh* out) {
    if (!Expect("Frames:")) return false;
    double frames = 0.0;
    const std::string_view ft = lex_.Next();
    if (!ParseNumber(ft, &frames) || frames < 1.0 || frames != std::floor(frames) || frames > 1e7) {
      return Fail("expected a positive whole number of frames, found " + Quoted(ft));
    }
    if (!Expect("Frame") || !Expect("Time:")) return false;
    const std::string_view tt = lex_.Next();
    if (!ParseNumber(tt, &out->frame_time) || out->frame_time <= 0.0) {
      return Fail("expected a positive frame time in seconds, found " + Quoted(tt));
    }
    lex_.SkipLine();
    const int n = static_cast<int>(frames);
    // Grow row by row, so that a file lying about its frame count cannot reserve gigabytes.
    std::vector<double> values;
    values.reserve(static_cast<size_t>(std::min(n, 100000)) * channels_);
    for (int f = 0; f < n; ++f) {
      // Skip blank lines between frames.
      while (!lex_.AtEnd() && lex_.AtLineEnd()) lex_.SkipLine();
      if (lex_.AtEnd()) {
        return Fail("motion is truncated: expected " + std::to_string(n) + " frames, found " +
                    std::to_string(f));
      }
      for (int c = 0; c < channels_; ++c) {
        const std::string_view t = lex_.NextOnLine();
        double v = 0.0;
        if (t.empty()) {
          return Fail("frame " + std::to_string(f) + ": expected " + std::to_string(channels_) +
                      " values, found " + std::to_string(c));
        }
        if (!ParseNumber(t, &v)) {
          return Fail("frame " + std::to_string(f) + ": expected a finite number, found " +
                      Quoted(t));
        }
        values.push_back(v);
      }
      if (!lex_.AtLineEnd()) {
        return Fail("frame " + std::to_string(f) + ": expected " + std::to_string(channels_) +
                    " values, found more");
      }
      lex_.SkipLine();
    }
    if (!lex_.AtEnd()) {
      return Fail("expected " + std::to_string(n) + " frames, found more motion lines");
    }
    out->motion =
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            values.data(), n, channels_);
    return true;
  }

  Lexer lex_;
  std::string source_;
  std::string error_;
  int channels_ = 0;
  int depth_ = 0;
};

}  // namespace

int RawBvh::Find(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool RawBvh::Validate() const {
  int column = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const RawBvhJoint& j = joints[i];
    if (j.parent >= static_cast<int>(i) || (i > 0 && j.parent < 0)) return false;
    if (j.first_channel != column) return false;
    column += static_cast<int>(j.channels.size());
  }
  return !joints.empty() && column == motion.cols() && motion.rows() > 0 && frame_time > 0.0 &&
         motion.allFinite();
}

bool ParseBvh(const std::string& text, const std::string& source, RawBvh* out, std::string* error) {
  Parser parser(text, source);
  RawBvh bvh;
  if (!parser.Run(&bvh)) {
    if (error) *error = parser.error();
    return false;
  }
  *out = std::move(bvh);
  return true;
}

bool LoadBvh(const std::string& path, RawBvh* out, std::string* error) {
  std::string text;
  if (!ReadFile(path, &text, error)) return false;
  return ParseBvh(text, path, out, error);
}

}  // namespace stride
