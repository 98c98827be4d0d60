// Renders of the surfel map as files people open: image sequences (PNG for eyes, EXR for
// numbers), the per-frame panel of the paper's Fig. 1, track overlays, and MP4 videos.
// Used by `semsuper render` (a saved model) and `semsuper track --render` (every frame).
#pragma once
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semsuper/engine/context.h"
#include "semsuper/io/camera_file.h"
#include "semsuper/io/image_io.h"
#include "semsuper/tracker/splat_renderer.h"
#include "tracking.h"

namespace semsuper::tools {

/// The render's channels as files in `dir` with names `<stem>-<channel>.<ext>`: colour.png,
/// semantic.png, normal.png ((n + 1) / 2), label.png (class id, 255 = none), depth.exr (m,
/// 0 = none), confidence.exr, index.exr (surfel index + 1, 0 = none; exact below 2^24).
void write_render_channels(const std::filesystem::path& dir, const std::string& stem,
                           const tracker::SplatImages& images);

io::ImageF colour_of(const tracker::SplatImages& images);
io::ImageF semantic_of(const tracker::SplatImages& images);

/// An MP4 written frame by frame through OpenCV (mp4v) under `.<stem>.partial.mp4`. Opens on
/// the first frame; when OpenCV cannot write MP4 here it says so once on stderr and the run goes
/// on without video. Only close() gives the video its name; destroyed unclosed (a run that did
/// not complete), it keeps the partial name.
class VideoSink {
 public:
  VideoSink(std::filesystem::path file, double fps);
  ~VideoSink();
  void add(const io::ImageF& rgb);
  /// Closes the file and renames it into place; true when a video was written. Throws
  /// io::IoError (the partial file removed) when it does not read back with every frame added:
  /// OpenCV's writer reports no failed write (a full disk).
  bool close();
  /// Closes the file under its partial name (returned; empty when none was written).
  std::filesystem::path abandon();
  const std::filesystem::path& file() const { return file_; }

 private:
  struct Impl;
  std::filesystem::path file_;
  double fps_;
  std::unique_ptr<Impl> impl_;
  bool failed_ = false;
};

struct RunRenderOptions {
  std::filesystem::path dir;    ///< output folder
  std::uint32_t every = 1;      ///< render every N-th frame
  float orbit_yaw_deg = 35.0f;  ///< the panel's virtual view
  float orbit_pitch_deg = 20.0f;
  bool video = true;
  bool views = false;     ///< also model/, semantic/, orbit/ PNG sequences
  bool channels = false;  ///< also every channel of the tracking view per frame
};

/// --render, --render-every, --render-video, --render-channels, --orbit-yaw, --orbit-pitch.
std::vector<cli::Option> render_options();
RunRenderOptions render_options_from(const cli::Args& args, const std::filesystem::path& dir);

/// The per-frame panel of the paper's Fig. 1 in memory: input + tracks | depth | segmentation /
/// model | semantic | virtual view (the tracked tool drawn in the last three), six captioned
/// tiles of the camera's size (3 W x 2 H), 8-bit BGR. What `track --render` writes
/// (RunRenderer) and `semsuper ros` publishes (~panel).
class PanelRenderer {
 public:
  PanelRenderer(engine::Context& context, const io::CameraInfo& camera,
                const io::ClassTable& classes, float orbit_yaw_deg = 35.0f,
                float orbit_pitch_deg = 20.0f);
  ~PanelRenderer();
  struct Images {
    cv::Mat panel;    ///< 3 W x 2 H, CV_8UC3 BGR
    cv::Mat overlay;  ///< the input with ground-truth and predicted tracks, W x H BGR
    tracker::SplatImages model, orbit;  ///< the tracking view and the virtual view
    bool semantic = false;              ///< the frame has semantics (else the views show colour)
  };
  /// Renders frame `data`; `extra` (the tracked tool, ToolRun::surfels) is drawn with the
  /// model's surfels in the model, semantic and virtual views.
  Images render(const FrameHookData& data, const tracker::SurfelArrays* extra = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// `track --render`: per rendered frame, panel/<id>.png (input + tracks | depth | segmentation /
/// model | semantic | virtual view, the tracked tool drawn in the last three), overlay/<id>.png
/// (input with ground-truth and predicted tracks), with `views` model/, semantic/ and orbit/
/// (semantic, virtual camera), and panel.mp4 + overlay.mp4.
class RunRenderer {
 public:
  RunRenderer(engine::Context& context, const io::CameraInfo& camera, const io::ClassTable& classes,
              RunRenderOptions options);
  ~RunRenderer();
  /// Renders frame `data`; `extra` (the tracked tool, ToolRun::surfels) is drawn with the
  /// model's surfels in the model, semantic and virtual views.
  void frame(const FrameHookData& data, const tracker::SurfelArrays* extra = nullptr);
  /// Closes the videos, named as final only when `complete`; returns one line saying what was
  /// written.
  std::string finish(bool complete = true);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace semsuper::tools
