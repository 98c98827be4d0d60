// The command line's view of the pipeline (tracker/pipeline: the run, the points followed,
// summaries, parameters): its names in semsuper::tools, and the options every tracking command
// takes (method and main parameters), generated from the parameter table.
#pragma once
#include <string>
#include <vector>

#include "cli.h"
#include "semsuper/io/frame_source.h"
#include "semsuper/pipeline/convert.h"
#include "semsuper/pipeline/follower.h"
#include "semsuper/pipeline/params.h"
#include "semsuper/pipeline/run.h"
#include "semsuper/pipeline/summary.h"
#include "semsuper/synth/frame_source.h"
#include "semsuper/tracker/params.h"

namespace semsuper::tools {

using namespace ::semsuper::pipeline;
using io::dataset_source;
using io::FrameSource;
using io::select_frames;
using synth::synth_source;

/// Options every tracking command takes (method and main parameters).
std::vector<cli::Option> tracker_options();
/// The preset of --method (or the config file's "method"), then --config FILE, then --set, then
/// the named options. Throws cli::UsageError / io::IoError naming what is wrong.
tracker::TrackerParams tracker_params_from(const cli::Args& args);
/// `params` with the command line's --set items applied (the ablation's rows), validated.
tracker::TrackerParams with_sets(const tracker::TrackerParams& params, const cli::Args& args);
std::string method_from(const cli::Args& args);
/// The --help-params table: every parameter with its effective value.
std::string params_help(const cli::Args& args);

}  // namespace semsuper::tools
