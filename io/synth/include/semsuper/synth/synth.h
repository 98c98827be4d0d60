// Synthetic deforming surgical-like scenes with exact ground truth (`semsuper synth`).
//
// The scene: a table (background), a lower tissue sheet ("beef") pushed up and down from below,
// a thinner upper tissue band ("chicken") lying across it, and a grasper (tool) that grasps the
// upper band and tugs it. Rendered by its own CPU rasteriser, independent of the tracker's
// shaders. Ground truth: clean depth and labels per frame, and tracks of surface points (2-D,
// visibility, 3-D) with each point's distance to the nearest semantic boundary.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/tracks.h"

namespace semsuper::synth {

/// Class ids of the synthetic scenes.
enum SceneClass : std::uint8_t { kBackground = 0, kUpperTissue = 1, kLowerTissue = 2, kTool = 3 };
io::ClassTable scene_classes();

struct SegmentationNoise {
  bool enabled = false;
  float boundary_jitter_px = 3.0f;  ///< amplitude of the smooth boundary displacement
  int blobs_per_frame = 6;          ///< small misclassified blobs inside regions
  float blob_radius_px = 6.0f;      ///< at 640x480; scaled with the image width
  float flicker = 0.5f;             ///< 0: noise fixed over time, 1: new every frame
};

/// What the robot's reported kinematics get wrong (docs/tools.md): the hand-eye transform by a
/// constant rotation and translation, two wrist joints by a constant bias, and the stage's
/// readings by a drift growing linearly to `drift_mm` at the last frame. Absolute lengths (not
/// scaled by `world_scale`).
struct KinematicsError {
  float hand_eye_translation_mm = 5.0f;
  float hand_eye_rotation_deg = 3.0f;
  float joint_bias_deg = 1.0f;
  float drift_mm = 1.0f;
};

struct SynthParams {
  std::string preset = "tiny";
  std::uint32_t width = 160, height = 120, frames = 20;
  std::uint32_t seed = 1;
  float push_amplitude_m = 0.004f;  ///< lower sheet pushed towards the camera, peak
  float tug_amplitude_m = 0.004f;   ///< grasper's pull on the upper band, peak
  float period_frames = 20.0f;      ///< one push / tug cycle
  /// > 0: the upper band also slides along its length (tangential motion, invisible to depth),
  /// peak, before `world_scale`: `slide_jerk` of it between frames 10 and 11 (a grasper
  /// yanking), the rest by frame 35, back to rest by the end.
  float slide_amplitude_m = 0.0f;
  float slide_jerk = 0.6f;  ///< 0: a smooth slide from frame 10 to 35
  /// Every length of the scene (geometry, motion, depth noise and its thresholds) multiplied:
  /// 1 is the endoscopic scene (tissue at 12 cm), 10 a room-scale one (1.2 m).
  float world_scale = 1.0f;
  /// The upper band's texture: false, pale fibres (periodic along its length, like muscle);
  /// true, a printed cloth (contrasting multi-scale blotches, no period).
  bool cloth_texture = false;
  /// Focal length in pixels at 640 px width (scaled with the width); 0: the endoscope's 769.
  float focal_px_at_640 = 0.0f;
  bool camera_motion = false;     ///< slow camera drift (a few mm, a degree)
  float depth_noise_m = 0.0003f;  ///< std of depth noise at 10 cm, grows with depth squared
  float hole_fraction = 0.01f;    ///< missing depth (specular highlights)
  bool flying_pixels = true;      ///< mixed depths at depth edges
  SegmentationNoise segmentation;
  std::uint32_t track_count = 60;
  /// The grasper lets go and leaves the view (40-48 % of the frames), stays out, and returns
  /// (56-66 %) to its grasp; off: it holds the band throughout (the images of every preset).
  bool tool_leaves = false;
  KinematicsError kinematics_error;
  /// > 0: also render a rectified right view this far to the right (right/ in datasets,
  /// baseline_m in camera.json), for stereo depth.
  float stereo_baseline_m = 0.0f;

  /// Empty when valid, else what is wrong.
  std::string validate() const;
};

/// Presets: "tiny" (160x120, 20 frames), "lab" (640x480, 150 frames), "large-deformation"
/// (640x480, 100 frames, faster and larger push and tug), "room" (640x480, 60 frames, the scene
/// 10x larger at 0.9-1.4 m, fx 517 like a Kinect, the band sliding up to ~100 px, 60 px in one
/// frame). `noisy` switches on segmentation noise.
SynthParams preset(const std::string& name, bool noisy_segmentation = false);
std::vector<std::string> preset_names();

/// One generated frame, in memory.
struct SynthFrame {
  io::ImageF rgb;                            ///< shaded, 3 channels
  std::vector<float> depth_m;                ///< noisy, 0 = missing
  std::vector<float> clean_depth_m;          ///< exact (background included)
  std::vector<std::uint8_t> labels;          ///< ground-truth classes
  std::vector<float> probabilities;          ///< 4 planes of width*height (C x H x W)
  std::vector<io::TrackPoint> track_points;  ///< ground truth of this frame, one per track
  io::ImageF right;                          ///< right view (stereo_baseline_m > 0), else empty
};

class SceneGenerator {
 public:
  explicit SceneGenerator(const SynthParams& params);
  const SynthParams& params() const { return params_; }
  io::CameraInfo camera() const;
  SynthFrame render(std::uint32_t frame) const;
  /// Ground-truth tracks for frames 0..frames-1 (every frame is labelled); renders every frame.
  io::Tracks tracks() const;
  /// Per-track distance (pixels) to the nearest ground-truth boundary in frame 0.
  const std::vector<float>& boundary_distances_px() const;

  /// The grasper as a kinematic chain (tool.yaml text, io/kinematics/models/synth_grasper.yaml at
  /// world_scale 1): a Cartesian stage (x, y, z) carrying the shaft, roll, wrist, jaw and a
  /// mimic jaw; lengths as the camera sees them (scaled by world_scale).
  std::string tool_model_yaml() const;
  /// The grasper's true joint readings in `frame` (x, y, z in m; roll, wrist, jaw in rad): its
  /// forward kinematics place the rendered grasper.
  std::vector<double> tool_joints(std::uint32_t frame) const;
  /// Robot base -> camera (4x4, row-major), true. Constant: with camera_motion the camera moves
  /// and the dataset gets no kinematics.
  std::array<double, 16> T_camera_base() const;
  /// The rendered grasper's tip (between the jaw tips) in the camera frame, m.
  std::array<double, 3> tool_tip_camera(std::uint32_t frame) const;

  struct Impl;

 private:
  SynthParams params_;
  std::shared_ptr<const Impl> impl_;
};

/// Writes a native dataset (camera.json, classes.json, rgb/, depth/, semantics/ as per-class
/// probabilities in EXR, ground_truth/{depth,labels}/, tracks.json, synth.json, and right/ with
/// a stereo baseline) into `out`. Without camera motion also the grasper's kinematics
/// (kinematics/: tool.yaml, joints.csv and hand_eye.json as the robot reports them, corrupted by
/// `kinematics_error`; ground_truth/kinematics/ the true ones) and its true poses
/// (ground_truth/tools.json).
/// `progress(done, total)` is called after each frame.
void write_dataset(const SynthParams& params, const std::filesystem::path& out,
                   const std::function<void(std::uint32_t, std::uint32_t)>& progress = {});

}  // namespace semsuper::synth
