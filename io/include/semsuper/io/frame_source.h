// A run's frames, however they are stored: a folder (native, Python-SuPer), a stereo folder, a
// ROS bag, a synthetic scene rendered in memory, arrays handed over from Python. The pipeline
// (tracker/pipeline) reads frames through this and nothing else, so it needs no ROS and no files.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/tracks.h"

namespace semsuper::io {

struct FrameSource {
  CameraInfo camera;
  ClassTable classes;
  std::size_t count = 0;
  std::function<Frame(std::size_t)> load;
  std::function<std::int64_t(std::size_t)> frame_id;
  std::optional<Tracks> ground_truth;
  /// Points of the user's choosing (`track --points`): each visible only at its query frame
  /// (query_tracks). When given they are followed on every frame instead of the ground
  /// truth, which is then not scored.
  std::optional<Tracks> points;
  /// Synthetic sources: per-frame ground truth, filled as frames are rendered.
  std::shared_ptr<std::vector<std::vector<TrackPoint>>> synth_tracks;
};

FrameSource dataset_source(const Dataset& dataset);
/// `track --frames`: keeps the first N frames ("N") or the frames whose ids lie in [A, B]
/// ("A:B", either end may be left out). Throws UsageError for a bad spec or one that keeps
/// no frame (naming the ids the source has).
void select_frames(FrameSource& source, const std::string& spec);

}  // namespace semsuper::io
