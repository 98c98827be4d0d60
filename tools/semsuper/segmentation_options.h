// The segmentation stage's options on the command line (the stage: tracker/pipeline,
// segmentation_stage.h).
#pragma once
#include <memory>
#include <vector>

#include "cli.h"
#include "semsuper/pipeline/segmentation_stage.h"

namespace semsuper::tools {

using pipeline::add_segmentation;
using pipeline::SegmentationStage;

/// --segmentation-model, --segmentation-backend.
std::vector<cli::Option> segmentation_options();
/// The stage of --segmentation-model (nullptr without it). Throws cli::UsageError for a bad
/// backend, segmentation::ModelError for a bad model.
std::shared_ptr<SegmentationStage> segmentation_from(const cli::Args& args,
                                                     const io::ClassTable& classes);

}  // namespace semsuper::tools
