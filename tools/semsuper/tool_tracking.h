// The tool half in the command line: the particle filter over a dataset's kinematics, frame by
// frame (inside `semsuper track`, or alone: `semsuper tools`), and tools.json.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli.h"
#include "semsuper/io/dataset.h"
#include "semsuper/tool/kinematics.h"
#include "semsuper/tool/particle_filter.h"

namespace semsuper::tools {

class ToolRun {
 public:
  ToolRun(tool::Kinematics kinematics, const io::CameraInfo& camera, const io::ClassTable& classes,
          const tool::ToolFilterParams& params);

  /// Filters one frame: its readings (by frame id), its tool-class pixels (the argmax labels of
  /// the segmentation) and depth. A frame without readings is reported and skipped.
  void frame(const io::Frame& frame);
  /// Adds the readings of frame `id` (in kinematics().readings.joint_names order) as they
  /// arrive (the live node); frame() then filters it.
  void add_readings(std::int64_t id, std::vector<double> values);
  const tool::ToolTrack& track() const { return track_; }
  /// Frames filtered, observed, and the median filter time (ms).
  std::string summary() const;
  const tool::Kinematics& kinematics() const { return kinematics_; }

 private:
  tool::Kinematics kinematics_;
  tool::ToolParticleFilter filter_;
  std::vector<bool> tool_class_;
  tool::ToolTrack track_;
  std::size_t skipped_ = 0;
};

/// A ToolRun when the dataset has kinematics (kinematics/joints.csv), else nothing; a dataset
/// whose kinematics files are wrong throws io::IoError naming the file.
std::optional<ToolRun> tool_run_for(const io::Dataset& dataset,
                                    const tool::ToolFilterParams& params);

/// --tool-particles, --tool-seed, --tool-depth.
std::vector<cli::Option> tool_options();
tool::ToolFilterParams tool_params_from(const cli::Args& args);

}  // namespace semsuper::tools
