// Small helpers shared by the stride subcommands.
#ifndef STRIDE_IDENT_TOOLS_CLI_UTIL_H_
#define STRIDE_IDENT_TOOLS_CLI_UTIL_H_

#include <algorithm>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_options.h"
#include "stride/ident/clip.h"

namespace stride_cli {

// A failure of the work itself (a file that does not read or write, a fit that cannot be done):
// the message on stderr, exit code 1. A bad command line exits 2 (see stride_main.cc).
inline int Fail(const std::string& msg) {
  std::cerr << "stride: " << msg << "\n";
  return 1;
}

// A bad command line: what is wrong, where to look, exit code 2 (as CLI11's own errors).
inline int Usage(const std::string& command, const std::string& msg) {
  std::cerr << "stride " << command << ": " << msg << " (stride " << command
            << " --help lists the options)\n";
  return 2;
}

// Expands folders into their .bvh files (sorted).
inline std::vector<std::string> ExpandClips(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const std::string& a : args) {
    std::error_code ec;
    if (std::filesystem::is_directory(a, ec)) {
      std::vector<std::string> files;
      for (const auto& e : std::filesystem::directory_iterator(a)) {
        if (e.path().extension() == ".bvh" || e.path().extension() == ".BVH")
          files.push_back(e.path().string());
      }
      std::sort(files.begin(), files.end());
      out.insert(out.end(), files.begin(), files.end());
    } else {
      out.push_back(a);
    }
  }
  return out;
}

inline bool LoadClips(const std::vector<std::string>& paths, const stride::JointMap& map,
                      double scale, std::vector<stride::Clip>* clips, std::string* error) {
  for (const std::string& p : paths) {
    stride::Clip c;
    if (!stride::LoadClip(p, map, scale, &c, error)) return false;
    if (c.report.tpose_frames + c.report.zero_frames > 0) {
      std::cerr << "  " << c.name << ": " << c.report.Describe() << "\n";
    }
    clips->push_back(std::move(c));
  }
  return true;
}

inline std::string Num(double v, int prec = 1) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

// A progress line on stderr, drawn only when stderr is a terminal (logs and pipes get no \r noise).
// A message printed while the bar is drawn starts on a new line: call Break() first (the
// destructor does it too).
class ProgressBar {
 public:
  explicit ProgressBar(bool on) : on_(on && ::isatty(2)) {}
  ~ProgressBar() { Break(); }
  void operator()(double f, const std::string& what) {
    if (!on_) return;
    const int width = 30, filled = static_cast<int>(std::round(f * width));
    std::fprintf(stderr, "\r[%s%s] %3d%% %-40.40s", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), static_cast<int>(std::round(100 * f)),
                 what.c_str());
    open_ = f < 1.0;
    if (!open_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }
  // Ends a drawn, unfinished bar's line.
  void Break() {
    if (!open_) return;
    std::fprintf(stderr, "\n");
    open_ = false;
  }

 private:
  bool on_;
  bool open_ = false;
};

}  // namespace stride_cli

#endif  // STRIDE_IDENT_TOOLS_CLI_UTIL_H_
