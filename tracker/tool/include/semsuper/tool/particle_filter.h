// Tool tracking: the robot's kinematics corrected by a particle filter against the tool class of
// the segmentation (Richter et al. 2021's lumped-error formulation; docs/tools.md).
//
// State: a 6-DoF correction of the reported base-to-camera transform, as a rotation vector
// omega (rad) about a fixed pivot c (the raw tool tip in the first frame) and a translation t (m)
// in the camera frame: p -> R(omega) (p - c) + c + t applied to every point the kinematics place.
// Motion model: a random walk. Observation: the tool's projected silhouette (the convex hull of
// each primitive's projection; contour points hidden inside another primitive dropped) against
// the signed distance to the segmentation's tool boundary, and the depth of the tool's front
// surface against the depth map at tool pixels. Everything runs on the host and is deterministic
// for a seed (systematic resampling from one seeded generator).
#pragma once
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/tool/kinematics.h"
#include "semsuper/tool/tool_model.h"

namespace semsuper::tool {

struct ToolFilterParams {
  int particles = 300;
  std::uint64_t seed = 1;
  /// Initial spread (std per axis) of the correction: what the hand-eye may be wrong by.
  double init_rotation_deg = 2.0;
  double init_translation_mm = 4.0;
  /// Prior on the correction (std per axis): how far the kinematics can be wrong at most.
  double prior_rotation_deg = 6.0;
  double prior_translation_mm = 12.0;
  /// Random walk per frame (std per axis).
  double walk_rotation_deg = 0.1;
  double walk_translation_mm = 0.2;
  /// Annealing layers (weight, resample, diffuse with a shrinking spread) on the first observed
  /// frame and when the fit is lost; and on every other observed frame.
  int init_layers = 10;
  int layers = 2;
  /// Likelihood: log w = -(mean |signed boundary distance| / sigma_px + mean |depth
  /// residual| / sigma_mm); both truncated.
  double silhouette_sigma_px = 1.0;
  double truncation_px = 20.0;
  double depth_sigma_mm = 1.0;
  double depth_truncation_mm = 5.0;
  bool use_depth = true;
  double contour_step_px = 3.0;
  /// Fewer tool pixels than this, or no particle placing the tool in the image: the frame is
  /// not observed (the prediction is kept).
  std::int64_t min_tool_pixels = 30;
  /// Best particle's mean boundary distance above this after the layers: the fit is lost and
  /// the spread re-opened to the initial one.
  double relock_px = 5.0;
  /// Joint biases in the state (the "biases of the last joints"): these revolute
  /// joints (actuated, by name) get an estimated constant offset each, added to their readings
  /// before the forward kinematics; Gaussian initial spread, random walk and prior (std, deg).
  /// Empty: no biases (the state is the 6-DoF correction alone).
  std::vector<std::string> bias_joints;
  double bias_init_deg = 1.0;
  double bias_walk_deg = 0.05;
  double bias_prior_deg = 3.0;

  /// Empty when valid, else what is wrong.
  std::string validate() const;
};

/// One frame's evidence, prepared once for all particles.
struct ToolObservation {
  std::uint32_t width = 0, height = 0;
  std::int64_t tool_pixels = 0;
  /// Signed distance (px) to the tool boundary: negative inside the tool class, positive
  /// outside, clamped to +-truncation; the boundary between two pixels is 0.
  std::vector<float> signed_distance_px;
  std::vector<std::uint8_t> tool_mask;  ///< 1 = tool pixel
  std::vector<float> depth_m;           ///< empty, or width * height (0 = missing)
};

/// `tool_mask`: width * height, non-zero = the tool class. `depth_m` may be empty.
ToolObservation prepare_observation(std::uint32_t width, std::uint32_t height,
                                    const std::vector<std::uint8_t>& tool_mask,
                                    const std::vector<float>& depth_m, double truncation_px);

/// The cost terms of one pose of the tool (every joint frame in the camera frame).
struct PoseCost {
  double silhouette_px = 0;  ///< mean truncated |signed distance| at the contour samples
  double depth_mm = 0;       ///< mean truncated |depth residual| at the front-surface samples
  std::size_t contour_samples = 0, depth_samples = 0;
  double log_likelihood(const ToolFilterParams& p) const;
};
PoseCost pose_cost(const ToolModel& model, const std::vector<Eigen::Isometry3d>& T_camera_joint,
                   const io::CameraInfo& camera, const ToolObservation& obs,
                   const ToolFilterParams& params);

/// The tool's silhouette rasterised (1 = tool), the convex hull of each primitive's projection:
/// for tests and for drawing.
std::vector<std::uint8_t> rasterise_silhouette(const ToolModel& model,
                                               const std::vector<Eigen::Isometry3d>& T_camera_joint,
                                               const io::CameraInfo& camera);

/// Correction state: rotation vector (rad) then translation (m).
using Correction = Eigen::Matrix<double, 6, 1>;
/// Applies a correction about `pivot` to a pose in the camera frame.
Eigen::Isometry3d apply_correction(const Correction& x, const Eigen::Vector3d& pivot,
                                   const Eigen::Isometry3d& T_camera_x);

struct ToolFilterUpdate {
  ToolPose filtered, raw;
  bool observed = false;
  bool relocked = false;
  double spread_mm = 0;  ///< std of the tip over the particles (root of the summed variances)
  PoseCost cost;         ///< of the filtered pose (observed frames)
  Correction correction = Correction::Zero();
  /// The estimated joint biases (rad), in ToolFilterParams::bias_joints order; empty without.
  std::vector<double> joint_bias_rad;
  double ms = 0;      ///< wall time of update() including the observation's preparation
  double cpu_ms = 0;  ///< the same as CPU time of the calling thread (the filter is one thread)
};

class ToolParticleFilter {
 public:
  /// Throws std::invalid_argument when params are invalid (a bias joint that is not a revolute
  /// actuated joint of `model` included).
  ToolParticleFilter(ToolModel model, io::CameraInfo camera, ToolFilterParams params);

  /// One frame: predict (random walk), weigh against `obs` when it has enough tool pixels
  /// (else keep the prediction), resample. `readings` in the model's actuated order.
  ToolFilterUpdate update(const std::vector<double>& readings,
                          const Eigen::Isometry3d& T_camera_base, const ToolObservation* obs);
  /// The same, preparing the observation from a tool mask and depth (timed in ms).
  ToolFilterUpdate update(const std::vector<double>& readings,
                          const Eigen::Isometry3d& T_camera_base,
                          const std::vector<std::uint8_t>& tool_mask,
                          const std::vector<float>& depth_m);

  const std::vector<Correction>& particles() const { return particles_; }
  /// Per particle its joint biases (rad, ToolFilterParams::bias_joints order); empty without.
  const std::vector<Eigen::VectorXd>& particle_biases() const { return biases_; }
  const ToolModel& model() const { return model_; }
  const ToolFilterParams& params() const { return params_; }

 private:
  void diffuse(double rotation_rad, double translation_m, double bias_rad);
  void resample(const std::vector<double>& weights);
  struct Weighing {
    std::vector<double> weights;
    double best_silhouette_px = 0;  ///< of the most likely particle
    std::size_t max_samples = 0;    ///< most contour samples in the image over the particles
  };
  Weighing weigh(const std::vector<Eigen::Isometry3d>& raw, const std::vector<double>& readings,
                 const Eigen::Isometry3d& T_camera_base, const ToolObservation& obs);
  /// The joint frames in the camera frame for the readings with `bias` added (no correction).
  std::vector<Eigen::Isometry3d> biased_raw(const std::vector<double>& readings,
                                            const Eigen::Isometry3d& T_camera_base,
                                            const Eigen::VectorXd& bias) const;

  ToolModel model_;
  io::CameraInfo camera_;
  ToolFilterParams params_;
  std::mt19937_64 rng_;
  std::vector<Correction> particles_;
  std::vector<Eigen::VectorXd> biases_;  ///< per particle; empty without bias joints
  std::vector<std::size_t> bias_index_;  ///< per bias joint its index in the readings
  Eigen::VectorXd last_locked_bias_;
  Eigen::Vector3d pivot_ = Eigen::Vector3d::Zero();
  Correction last_locked_ = Correction::Zero();
  bool started_ = false, locked_ = false;
};

}  // namespace semsuper::tool
