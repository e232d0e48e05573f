// `stride synth`: its command-line arguments and what runs them.
#ifndef STRIDE_IDENT_TOOLS_SYNTH_COMMAND_H_
#define STRIDE_IDENT_TOOLS_SYNTH_COMMAND_H_

#include <CLI/CLI.hpp>
#include <string>

#include "stride/engine/synthesizer.h"

struct SynthArgs {
  std::string model_file, path_arg, out, mocap, joints_file, character, bone_map;
  double fps = 30.0, hour = 3600.0;
  stride::SynthOptions opts;
  bool quiet = false, report = false, in_place = false;
  int cycle = 0;
};

// Adds the `synth` subcommand to `app`, filling `args` when parsed.
CLI::App* AddSynth(CLI::App* app, SynthArgs* args);
// Runs it: 0 done, 1 the work failed (a message on stderr), 2 a bad combination of options.
int RunSynth(const SynthArgs& args);

#endif  // STRIDE_IDENT_TOOLS_SYNTH_COMMAND_H_
