// A ROS 1 bag as a run's frames: the recording (bag.h) as an io::FrameSource, the tool's
// kinematics from its joint states, ground truth for its frames, and what its matching dropped.
// The pipeline reads these like a folder's; depth from stereo, where the bag has no depth topic,
// is the caller's stage (tracker/stereo).
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/frame_source.h"
#include "semsuper/io/tracks.h"
#include "semsuper/rosio/bag.h"
#include "semsuper/tool/kinematics.h"

namespace semsuper::rosio {

/// The recording's frames in stamp order: camera, classes, ids (the left images' ranks) and
/// loading; no ground truth. The source keeps `recording` alive.
io::FrameSource bag_frame_source(std::shared_ptr<const BagRecording> recording);

/// The tool's kinematics: the model and hand-eye of folder `dir` (read_tool_setup), the readings
/// of the joint state topics per frame. A frame lacking a joint of the model, or holding a NaN /
/// inf reading, has none (the tool is not tracked there; non-finite readings are said once on
/// stderr). Throws io::IoError: the bag has no joint states, lacks a joint of the model, or a
/// reading lies outside the joint's limits.
tool::Kinematics bag_kinematics(const BagRecording& recording, const std::filesystem::path& dir);

/// Ground truth `file` (any track form) on the bag's frames: labelled frames that the matching
/// dropped (or beyond the bag) go, said on stdout. Throws io::IoError: a visible point outside
/// the image, no labelled frame left.
io::Tracks bag_ground_truth(const BagRecording& recording, const std::filesystem::path& file);

/// What the matching dropped or left partial, one line per kind ("  dropped  3 frame(s) without
/// /stereo/depth within the tolerance: 4,9,12").
std::vector<std::string> match_report_lines(const BagRecording& recording);

}  // namespace semsuper::rosio
