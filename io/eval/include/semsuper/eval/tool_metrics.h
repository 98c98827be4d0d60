// Tool tracking scores (`semsuper eval --tools`): the tool tip's 3-D error (mm) and 2-D
// reprojection error (px) per frame of one estimate in a tools.json against the ground truth's.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "semsuper/eval/metrics.h"
#include "semsuper/tool/kinematics.h"

namespace semsuper::eval {

struct ToolTipError {
  std::int64_t frame = 0;
  bool visible = false;  ///< the ground truth has tool pixels in this frame
  double mm = 0, px = 0;
};

struct ToolTipScore {
  std::string estimate;
  std::vector<ToolTipError> frames;  ///< every ground-truth frame the prediction has
  ErrorStats mm, px;                 ///< over the frames where the tool is visible
  /// Over the first `after_return_frames` visible frames after the tool was out of view (count
  /// 0: it never left).
  ErrorStats mm_after_return, px_after_return;
  std::size_t missing = 0;  ///< ground-truth frames the prediction lacks
};

/// Scores `pred`'s estimate `estimate` ("filtered", "raw") against `gt`'s "truth" (else its
/// first estimate). Throws std::runtime_error naming the estimate when the prediction lacks it.
ToolTipScore score_tool_tips(const tool::ToolTrack& gt, const tool::ToolTrack& pred,
                             const std::string& estimate, std::size_t after_return_frames = 10);

}  // namespace semsuper::eval
