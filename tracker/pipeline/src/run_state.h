// The run's state between frames (Run, run.cpp and cycle.cpp).
#pragma once
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/pipeline/run.h"

namespace semsuper::pipeline {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct Run::State {
  TrackingRun run;
  std::optional<io::Tracks> gt;  // filled frame by frame for a synthetic source
  // The points followed: the user's (on every frame, FrameSource::points), else the ground
  // truth's (on its labelled frames).
  bool user = false;
  const io::Tracks* followed = nullptr;
  std::optional<TrackFollower> follower;
  // --cycle follows the user's points, or its own: the ground truth's first visible positions,
  // else a grid at the first frame.
  std::optional<io::Tracks> cycle_points;
  std::optional<TrackFollower> cycle_own;
  std::string cycle_from = "--points";
  TrackFollower* cycler = nullptr;
  const io::Tracks* cycle_tracks = nullptr;
  bool told_no_segmentation = false;
  std::size_t told_unbound = 0;
  FrameHookData report;
};

}  // namespace semsuper::pipeline
