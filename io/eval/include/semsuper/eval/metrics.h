// Evaluation (`semsuper eval`, and the tracker's own scores): reprojection error of 2-D tracks
// against ground truth, and segmentation quality (per-class F1 and Hausdorff distances).
//
// Tracks (REFERENCE.md section 6): the error is the pixel distance between prediction and ground
// truth over entries visible in the ground truth, by default from each point's second visible
// labelled frame on (the first is where a tracker is given the point); `ScoreRule` can count the
// first too, as published SuPer figures do. A prediction that is invisible at (0, 0) (the
// (F, P, 2) arrays' "no value") is missing: not scored, but counted. Points pair by id
// (io::Tracks::point_id); a ground-truth point the prediction lacks is missing too.
#pragma once
#include <cstdint>
#include <limits>
#include <vector>

#include "semsuper/io/tracks.h"

namespace semsuper::eval {

struct ErrorStats {
  /// Population std, pixels; NaN (no value, JSON null) when nothing was scored.
  double mean = std::numeric_limits<double>::quiet_NaN();
  double stddev = std::numeric_limits<double>::quiet_NaN();
  std::size_t count = 0;  ///< scored entries
};

/// Which ground-truth entries are scored.
struct ScoreRule {
  /// false: from each point's second visible labelled frame on (semsuper's default); true: every
  /// visible entry, the point's first visible frame too (how Python-SuPer and the C++ SuPer
  /// results are scored, so needed to reproduce published figures).
  bool include_first_frame = false;
  /// One line for reports and JSON.
  const char* describe() const;
};

/// True for a prediction that holds no value (invisible at (0, 0)).
bool is_missing(const io::TrackPoint& prediction);

/// Mean (std) over the scored entries; with `points`, only the points it marks.
ErrorStats reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                              const std::vector<bool>* points = nullptr,
                              const ScoreRule& rule = {});
/// Per labelled frame of `gt`: the mean over its scored entries (0 where none; `counts` says).
std::vector<double> per_frame_reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                                                 std::vector<std::size_t>* counts = nullptr,
                                                 const std::vector<bool>* points = nullptr,
                                                 const ScoreRule& rule = {});
/// Per point of `gt`.
std::vector<ErrorStats> per_point_reprojection_error(const io::Tracks& gt, const io::Tracks& pred,
                                                     const ScoreRule& rule = {});
/// Entries that would be scored but whose prediction is missing (or whose frame or point the
/// prediction lacks).
std::size_t missing_predictions(const io::Tracks& gt, const io::Tracks& pred,
                                const ScoreRule& rule = {});

/// Ids of ground-truth points the prediction has no point for.
std::vector<std::int64_t> unmatched_point_ids(const io::Tracks& gt, const io::Tracks& pred);

/// Points "near object boundaries" (paper Table I): boundary distance below the threshold.
/// Empty when the ground truth has no boundary distances.
std::vector<bool> near_boundary_points(const io::Tracks& gt, double threshold_px);

/// Per-class segmentation scores over a sequence of label maps.
struct ClassScore {
  std::uint32_t class_id = 0;
  std::uint64_t true_positive = 0, false_positive = 0, false_negative = 0;
  double f1 = 0;  ///< 2 TP / (2 TP + FP + FN) over all frames; 1 when the class is never there
  /// Symmetric Hausdorff distance between the class's pixel sets (Euclidean, pixels), mean over
  /// frames where both have the class; the 95th-percentile variant likewise; and the worst frame.
  double hausdorff_mean_px = 0, hausdorff95_mean_px = 0, hausdorff_max_px = 0;
  std::size_t frames_both = 0;      ///< frames where both label maps have the class
  std::size_t frames_one_only = 0;  ///< frames where only one has it (Hausdorff undefined)
};

class SegmentationScorer {
 public:
  explicit SegmentationScorer(std::uint32_t classes) : classes_(classes) {}
  /// One frame: two label maps of width x height (class ids; ids >= classes are ignored).
  void add(const std::vector<std::uint8_t>& gt, const std::vector<std::uint8_t>& pred,
           std::uint32_t width, std::uint32_t height);
  std::vector<ClassScore> scores() const;
  std::size_t frames() const { return frames_; }

 private:
  struct Acc {
    std::uint64_t tp = 0, fp = 0, fn = 0;
    double hd_sum = 0, hd95_sum = 0, hd_max = 0;
    std::size_t both = 0, one = 0;
  };
  std::uint32_t classes_;
  std::vector<Acc> acc_ = std::vector<Acc>(256);
  std::size_t frames_ = 0;
};

/// Directed distances from every pixel of `a` to the nearest pixel of `b` (exact Euclidean),
/// the building block of the Hausdorff distances. Masks are width x height, non-zero = in.
std::vector<float> distances_to(const std::vector<std::uint8_t>& a,
                                const std::vector<std::uint8_t>& b, std::uint32_t width,
                                std::uint32_t height);

}  // namespace semsuper::eval
