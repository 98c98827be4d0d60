// Points followed through a run: the ground truth's (bound on their labelled frames) or the
// user's (`track --points`, on every frame), bound to the model's surfels and predicted.
#pragma once
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "semsuper/io/tracks.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::pipeline {

/// The frame a point is bound in, so that a failed bind can say why (and user points are not
/// bound to tool pixels): row-major width x height maps; empty: unknown.
struct BindFrame {
  std::uint32_t width = 0, height = 0;
  std::span<const float> depth_m;          ///< the depth the tracker was given (0: none)
  std::span<const std::uint8_t> excluded;  ///< non-zero: excluded by the tracker (tool, mask)
  float min_depth_m = 0, max_depth_m = 0;  ///< the tracker's depth range (0, 0: not checked)
};

/// A point that could not be bound to the model at its query frame, and why.
struct UnboundPoint {
  std::size_t index = 0;   ///< in the followed tracks
  std::int64_t point = 0;  ///< its id
  std::int64_t frame = 0;  ///< the frame it was to be bound in
  float x = 0, y = 0;      ///< pixels
  std::string reason;
};

/// Ground-truth points followed through a run, as `track` writes them to tracks.json: on each
/// labelled frame a point first visible there is bound to the model's nearest surfel
/// (Tracker::bind, 1 cm at the scene scale), and every bound point is predicted at its surfel's
/// projection plus the sub-pixel offset it had when bound. When that surfel is deleted the point
/// moves on with the surviving surfel nearest the lost one's last 3-D position (within 3 mm at
/// the scene scale), its prediction continuing from the last pixel; with none that near it
/// keeps its last position, invisible. A point never bound is missing. The no-motion baseline keeps
/// each point where it was first seen.
///
/// `every_frame` (points of the user's choosing, `track --points`; the tracks then hold each
/// point at its query frame only): the same binding and prediction, written on every frame
/// update() is given, labelled or not, with X, Y, Z (the surfel's camera-frame position, m) and
/// visible where the surfel exists and projects inside the image; predicted() has per point the
/// surfel bound and the one followed at the end. A point outside the image or on an excluded
/// (tool, masked) pixel is not bound; a point that does not bind is listed in unbound() with the
/// reason (BindFrame tells no depth from no surfel near).
class TrackFollower {
 public:
  explicit TrackFollower(const io::Tracks& ground_truth, bool every_frame = false);
  /// After frame `id` was tracked by `tracker`, with `ground_truth` (its entries of this frame
  /// filled). Does nothing on a frame the ground truth does not label (unless every_frame).
  /// `frame`: the frame just tracked, for the reasons of failed binds (every_frame).
  void update(const tracker::Tracker& tracker, const io::Tracks& ground_truth, std::int64_t id,
              const BindFrame* frame = nullptr);
  /// The bound points' predictions now, as update() makes them, without binding or recording a
  /// frame (the backward pass of `track --cycle`). Per point; missing where never bound.
  std::vector<io::TrackPoint> follow(const tracker::Tracker& tracker);
  /// Drops a frame left half written by an update that threw.
  void drop_partial_frame();
  const io::Tracks& predicted() const { return pred_; }
  const io::Tracks& no_motion() const { return still_; }
  /// Per point the surfel it follows (-1: not bound yet).
  const std::vector<std::int64_t>& bound() const { return bound_; }
  /// every_frame: the points that did not bind (in the order they failed), with the reason.
  const std::vector<UnboundPoint>& unbound() const { return unbound_; }

 private:
  std::vector<io::TrackPoint> predict(const tracker::Tracker& tracker);
  bool every_frame_ = false;
  std::uint32_t width_ = 0, height_ = 0;  // every_frame: the image, once a BindFrame gave it
  io::Tracks pred_, still_;
  std::vector<std::int64_t> bound_;
  std::vector<glm::vec2> first_seen_, offset_;
  std::vector<bool> seen_;  // the ground truth has shown the point at least once
  std::vector<std::optional<glm::vec3>> last_position_;  // of the bound surfel, last frame
  std::vector<io::TrackPoint> last_;                     // the last prediction recorded
  bool has_last_ = false;
  std::vector<UnboundPoint> unbound_;
};

/// The points of `track --points SPEC` as query tracks (io::query_tracks): SPEC names a file of
/// any form io::read_query_points reads, else is "x,y;x,y" pixels. `frame` (--points-frame): the
/// frame they are at, or for files with frames the one whose points are taken; points without
/// a frame are at `first_frame`. Throws io::IoError for a file, std::invalid_argument for text.
io::Tracks user_points(const std::string& spec, std::optional<std::int64_t> frame,
                       std::int64_t first_frame);

/// A grid of `columns` x (as many rows as the image's aspect gives) pixels at cell centres, at
/// `frame`, as query tracks (`track --cycle` without points to follow).
io::Tracks grid_points(std::uint32_t width, std::uint32_t height, std::uint32_t columns,
                       std::int64_t frame);
}  // namespace semsuper::pipeline
