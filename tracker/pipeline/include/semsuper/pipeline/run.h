// The run: a frame source through the tracker (the segmentation stage, the tool stage and the
// exclusion of tool and masked pixels as the caller sets them up), the points followed and
// scored, the timings summarised. Every front end (`semsuper track`, bench, demo, the ROS node,
// Python) runs frames through here.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "semsuper/engine/context.h"
#include "semsuper/eval/metrics.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/frame_source.h"
#include "semsuper/io/tracks.h"
#include "semsuper/pipeline/follower.h"
#include "semsuper/pipeline/frame_tracker.h"
#include "semsuper/tool/tool_run.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::pipeline {

using io::FrameSource;

/// Scores come from the eval library (REFERENCE.md section 6).
using eval::ErrorStats;
using eval::near_boundary_points;
using eval::per_frame_reprojection_error;
using eval::reprojection_error;

/// How a run ended (summary.json "run"."status").
enum class RunEnd {
  complete,     ///< every frame was read (unreadable ones reported) or tracked
  partial,      ///< --strict: stopped at the first unreadable frame
  interrupted,  ///< SIGINT / SIGTERM: stopped after the frame in progress
  failed        ///< an error stopped the run (e.g. the device); the frames done are kept
};
const char* run_end_name(RunEnd end);
/// `track --cycle`: the frames tracked forward, then backward (in reverse order, the same
/// tracker and model) to the first frame; each point's return error is the distance between
/// where the backward pass predicts it at its query frame and where it was given there.
struct CycleReport {
  /// "--points", "the ground truth's first visible positions", "a 10x8 grid at frame 0"
  std::string points_from;
  struct Point {
    std::int64_t point = 0, frame = 0;  ///< its id and query frame
    float x = 0, y = 0;                 ///< where it was given (px)
    /// "returned" (error_px set), "lost" (its surfel gone, none near), "not bound", "no cycle"
    /// (its query frame is the last: the backward pass does not reach it again), "not reached"
    /// (the backward pass stopped before its frame).
    std::string status;
    float return_x = 0, return_y = 0;
    double error_px = 0;
  };
  std::vector<Point> points;
  /// Per frame of both passes: the share of the ICP sample (surfels) that found a correspondence,
  /// and on the backward pass the mean distance between the two passes' predictions (px, over
  /// the points visible in both; NaN: none).
  struct Frame {
    std::int64_t id = 0;
    bool backward = false;
    std::string status;
    double correspondence_share = 0;
    double forward_backward_px = 0;
    std::size_t points = 0;
  };
  std::vector<Frame> frames;
  ErrorStats error;  ///< over the returned points: mean, std, count
  double median_px = 0, worst_px = 0;
  std::int64_t worst_point = -1;
  RunEnd end = RunEnd::complete;  ///< of the backward pass
  std::string end_reason;
};
/// The share of the ICP sample of a frame's model that found a correspondence (FrameResult's
/// correspondences over the strided surfels that gave rows); NaN without surfels.
double correspondence_share(const tracker::FrameResult& result,
                            const tracker::TrackerParams& params);

struct TrackingRun {
  /// Per frame done: the tracker's result (a default one for an unreadable frame).
  std::vector<tracker::FrameResult> frames;
  /// Per frame done: its id, and why it could not be read (empty: it was read).
  std::vector<std::int64_t> frame_ids;
  std::vector<std::string> unreadable;
  std::size_t frames_total = 0;
  RunEnd end = RunEnd::complete;
  std::string end_reason;               ///< partial / failed: the error
  std::optional<io::Tracks> predicted;  ///< on the ground truth's labelled frames
  /// FrameSource::points were followed: `predicted` holds them on every frame tracked, nothing
  /// is scored; the points that could not be bound, with the reason.
  bool user_points = false;
  std::vector<UnboundPoint> unbound;
  std::optional<CycleReport> cycle;  ///< TrackingControl::cycle
  /// FrameTracker::warnings of the run (summary.json "warnings").
  std::vector<std::string> warnings;
  std::optional<io::Tracks> no_motion;  ///< the baseline: every point where it was first seen
  ErrorStats error, no_motion_error;
  /// Over points within kNearBoundaryPx of a ground-truth boundary (count 0: unknown).
  ErrorStats near_boundary_error, near_boundary_no_motion_error;
  /// Mean error per labelled frame (frame id, tracker, no motion), like the paper's Fig. 5.
  struct FrameError {
    std::int64_t frame = 0;
    double tracker = 0, no_motion = 0;
    std::size_t count = 0;
  };
  std::vector<FrameError> per_frame_error;
  /// The field's figures of `predicted` (STIR accuracy, TAP-Vid average Jaccard), as `eval`.
  std::optional<eval::TrackAccuracy> accuracy;
  std::map<std::string, double> median_wall_ms, median_gpu_ms;
  std::map<std::string, double> median_kernel_ms;  ///< with SEMSUPER_PROFILE_KERNELS=1
  double median_frame_ms = 0;
  /// Medians over tracked frames: the frame's wall time less its GPU timestamps (host share),
  /// the timestamps' sum, dispatches, surfels.
  double median_host_ms = 0, median_device_ms = 0, median_dispatches = 0, median_surfels = 0;
  tracker::SurfelArrays final_surfels;
  /// The parameters the tracker used (scene_scale resolved, lengths scaled).
  tracker::TrackerParams params_used;
  /// params_used as a configuration that repeats the run: the lengths as used, scene_scale 1.
  tracker::TrackerParams repeatable() const {
    auto p = params_used;
    p.scene_scale = 1.0f;
    return p;
  }
};

/// What a per-frame hook sees after a frame is tracked (e.g. `track --render`).
struct FrameHookData {
  std::size_t index = 0;
  std::int64_t id = 0;
  const io::Frame* frame = nullptr;
  const tracker::Tracker* tracker = nullptr;
  const tracker::FrameResult* result = nullptr;
  /// This frame's ground truth and prediction; empty on frames without ground truth.
  std::vector<io::TrackPoint> truth, predicted;
};
using FrameHook = std::function<void(const FrameHookData&)>;

struct TrackingControl {
  bool strict = false;         ///< stop at the first unreadable frame (default: report, go on)
  std::function<bool()> stop;  ///< polled after every frame: true ends the run (interrupted)
  /// Called with each frame before it is tracked with what the tracker is to exclude besides
  /// the frame's mask and the tool classes (nothing), which it may change (`track --tool-mask`).
  std::function<void(const io::Frame&, Exclusion& exclusion)> before_track;
  /// The tool stage (a recording with kinematics: tool::tool_run_for): every frame is filtered
  /// before the tissue is tracked, and while the parameters exclude the tool its silhouette may
  /// replace or join the tool classes (`tool_mask`, `track --tool-mask`). Runs before
  /// before_track; on the forward pass only.
  tool::ToolRun* tool = nullptr;
  tool::ToolMaskOptions tool_mask;
  /// After the frames, track them again backward to the first and report the return error
  /// (TrackingRun::cycle) of the followed points: the user's, else the ground truth's first
  /// visible positions, else a grid of `cycle_grid` x (as many rows, by the image's aspect) pixels
  /// at the first frame. The outputs (predictions, model, medians) stay the forward pass's.
  bool cycle = false;
  std::uint32_t cycle_grid = 10;
  /// run_tracking reads the next frame (decoding, stereo depth, the segmentation network) on a
  /// second thread while this one is tracked; the frames and the run are the same either way.
  /// Unset: on when the device is a GPU, whose work leaves the host's cores free; off on a CPU
  /// device, where the two contend (lavapipe, 2 cores: 10 SurgT frames 10.6 s -> 13.3 s with
  /// it, docs/performance.md). `bench` turns it off for its timed runs.
  std::optional<bool> prefetch;
};

/// A run, frame by frame: what run_tracking does with a source whose frames it reads, for a
/// front end that has its frames one at a time (the ROS node). Open it on a source (its camera,
/// classes, points and ground truth; count and load only for --cycle), step each frame, finish.
class Run {
 public:
  /// `source` must outlive the run.
  Run(engine::Context& context, const FrameSource& source, const tracker::TrackerParams& params,
      TrackingControl control = {});
  Run(const Run&) = delete;
  Run& operator=(const Run&) = delete;
  ~Run();

  /// The source's next frame through the tool stage, the tracker and the points followed. The
  /// frame's report: its result, and its ground truth and predictions where it has them. Throws
  /// what FrameTracker::track throws, the run as it was before the frame (a frame tracked whose
  /// points' update threw is kept, without its predictions); a caller that stops there finishes
  /// RunEnd::failed, one that goes on (the live node) steps the next frame.
  const FrameHookData& step(const io::Frame& frame);
  /// The source's next frame could not be read, for `reason` (said on stderr unless `quiet`).
  void skip(const std::string& reason, bool quiet = false);
  /// The run's report: the predictions and scores, the medians, the --cycle backward pass (over
  /// the source's frames again, `progress` continuing the forward pass's count).
  TrackingRun finish(RunEnd end = RunEnd::complete, const std::string& reason = {},
                     const std::function<void(std::size_t, std::size_t)>& progress = {});

  FrameTracker& frame_tracker() { return tracker_; }
  const tracker::Tracker& tracker() const { return tracker_.tracker(); }
  /// The points followed (the user's, else the ground truth's); nullptr: none.
  const TrackFollower* follower() const;
  /// Frames stepped or skipped so far.
  std::size_t frames_done() const;
  /// Progress' total for a source of `count` frames: the backward pass of --cycle included.
  std::size_t progress_total(std::size_t count) const;

 private:
  struct State;
  tracker::FrameResult track_one(const io::Frame& f, bool forward);
  void cycle(TrackingRun& run, const std::function<void(std::size_t, std::size_t)>& progress);

  const FrameSource& src_;
  tracker::TrackerParams params_;
  TrackingControl control_;
  FrameTracker tracker_;
  std::unique_ptr<State> state_;
};

/// Runs the tracker over `source` (a Run stepped over its frames); `progress(done, total)` and
/// `hook` after every frame. A frame that cannot be read is reported on stderr and in the
/// result; an error while tracking ends the run as failed with the frames done kept (callers
/// that need every frame: throw_if_failed).
TrackingRun run_tracking(engine::Context& context, const FrameSource& source,
                         const tracker::TrackerParams& params,
                         const std::function<void(std::size_t, std::size_t)>& progress = {},
                         const FrameHook& hook = {}, const TrackingControl& control = {});
/// Throws std::runtime_error with the reason when `run` did not complete.
void throw_if_failed(const TrackingRun& run);

/// The status of frame `i` of a run: the tracker's, "unreadable", or "empty_model" (initialised
/// without a surfel: the next frame initialises again).
std::string frame_status(const TrackingRun& run, std::size_t i);
/// The status a frame's result is reported with: the tracker's, or "empty_model".
std::string frame_status(const tracker::FrameResult& result);
/// Frames that made progress: tracked ones (and a one-frame run's non-empty initialisation).
bool tracked_anything(const TrackingRun& run);

/// Points "near object boundaries" (paper Table I) in summaries: within 10 px.
inline constexpr double kNearBoundaryPx = 10.0;
}  // namespace semsuper::pipeline
