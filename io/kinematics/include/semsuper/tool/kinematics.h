// Robot kinematics of a recording and tool poses per frame (docs/formats.md "Tool kinematics").
//
//   kinematics/tool.yaml | tool.json   the tool model (tool_model.h)
//   kinematics/joints.csv              frame,<joint>,<joint>,...  one row per frame, the readings
//                                      of the model's actuated joints (m, rad), by column name
//   kinematics/hand_eye.json           {"T_camera_base": 4x4 rows}: robot base -> camera
//
// Readings and hand-eye are what the robot reports: they may be wrong by a constant and a slow
// drift. tools.json holds per frame the tool's pose estimates (the synthetic ground truth, or a
// run's filtered and raw estimates): every joint frame and the tip in the camera frame.
#pragma once
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/io/camera_file.h"
#include "semsuper/tool/tool_model.h"

namespace semsuper::tool {

struct JointReadings {
  std::vector<std::string> joint_names;  ///< the model's actuated joints, in model order
  std::vector<std::int64_t> frame_ids;
  std::vector<std::vector<double>> values;  ///< per frame, in joint_names order
  /// Row of a frame id, or -1.
  std::ptrdiff_t row(std::int64_t frame_id) const;
};

/// Reads joints.csv against `model`: a 'frame' column and one column per actuated joint (any
/// order; other columns are an error), numbers within the joint limits, frame ids unique.
/// Throws io::IoError naming the file, line and problem.
JointReadings read_joint_readings(const std::filesystem::path& file, const ToolModel& model);
void write_joint_readings(const std::filesystem::path& file, const JointReadings& readings);

/// Reads {"T_camera_base": [[r00, r01, r02, tx], ..., [0, 0, 0, 1]]} (metres); the rotation must
/// be orthonormal. Throws io::IoError.
Eigen::Isometry3d read_hand_eye(const std::filesystem::path& file);
void write_hand_eye(const std::filesystem::path& file, const Eigen::Isometry3d& T_camera_base);

/// A dataset's kinematics: model, readings, hand-eye.
struct Kinematics {
  ToolModel model;
  std::filesystem::path model_file;
  JointReadings readings;
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
};
/// The tool model file of folder `dir` (tool.yaml, tool.yml or tool.json); empty: none.
std::filesystem::path find_tool_model(const std::filesystem::path& dir);
/// A tool set up from folder `dir` (`--kinematics DIR` of a bag or the live node): its model and
/// hand_eye.json, no readings yet (readings.joint_names the model's actuated joints). Throws
/// io::IoError naming the folder or file.
Kinematics read_tool_setup(const std::filesystem::path& dir);
/// The kinematics/ folder of a dataset, when it has kinematics/joints.csv; nothing otherwise.
/// Throws io::IoError for a file that is missing or wrong.
std::optional<Kinematics> read_dataset_kinematics(const std::filesystem::path& dataset_root);

/// One estimate of the tool's pose in one frame (camera frame).
struct ToolPose {
  std::vector<Eigen::Isometry3d> T_camera_joint;  ///< per joint of the model
  Eigen::Vector3d tip_camera_m = Eigen::Vector3d::Zero();
  Eigen::Vector2d tip_px = Eigen::Vector2d::Zero();
};

struct ToolFrame {
  std::int64_t frame = 0;
  std::int64_t tool_pixels = -1;              ///< tool-class pixels seen in this frame (-1 unknown)
  bool observed = false;                      ///< the filter used this frame's segmentation
  double spread_mm = 0;                       ///< filter: std of the tip over the particles
  double filter_ms = 0;                       ///< wall time
  double filter_cpu_ms = 0;                   ///< CPU time (one thread)
  std::map<std::string, ToolPose> estimates;  ///< "truth", or "filtered" and "raw"
  /// The filter's estimated joint biases (rad, added to the readings), by joint; empty without
  /// (ToolFilterParams::bias_joints).
  std::map<std::string, double> joint_bias_rad;
};

struct ToolTrack {
  std::string tool;
  std::vector<std::string> joint_names;  ///< every joint of the model
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::uint32_t width = 0, height = 0;
  std::vector<ToolFrame> frames;
};

/// An empty track of `model` seen by `camera`: the tool's name, its joints, the intrinsics.
ToolTrack tool_track_for(const ToolModel& model, const io::CameraInfo& camera);

void write_tool_track(const std::filesystem::path& file, const ToolTrack& track);
/// Throws io::IoError naming the file and the problem.
ToolTrack read_tool_track(const std::filesystem::path& file);

/// The pose of every joint and the tip for readings and a hand-eye transform; the tip projected
/// with the pinhole (fx, fy, cx, cy).
ToolPose tool_pose(const ToolModel& model, const std::vector<double>& readings,
                   const Eigen::Isometry3d& T_camera_base, double fx, double fy, double cx,
                   double cy);

}  // namespace semsuper::tool
