// A surgical tool as a kinematic tree described in a file (tool.yaml / tool.json): joints with
// link transforms or modified DH parameters, joint limits, mimic joints, and the links' geometry
// as simple primitives (cylinders, capsules, boxes). Forward kinematics gives every link's pose
// in the robot's base frame; lengths in metres, angles in radians. File layout: docs/formats.md.
#pragma once
#include <Eigen/Geometry>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace semsuper::tool {

enum class JointType { fixed, revolute, prismatic };

/// One primitive of a link's geometry, in the frame of the joint that carries it.
struct Primitive {
  enum class Kind { cylinder, capsule, box };
  Kind kind = Kind::cylinder;
  Eigen::Vector3d from = Eigen::Vector3d::Zero();  ///< cylinder / capsule axis start (m)
  Eigen::Vector3d to = Eigen::Vector3d::Zero();    ///< cylinder / capsule axis end (m)
  double radius_m = 0;                             ///< cylinder / capsule
  Eigen::Isometry3d box_pose = Eigen::Isometry3d::Identity();  ///< box centre and axes
  Eigen::Vector3d box_size_m = Eigen::Vector3d::Zero();        ///< box edge lengths
};

struct Joint {
  std::string name;
  JointType type = JointType::fixed;
  /// Index of the parent joint (its child frame), or -1 for the base frame.
  int parent = -1;
  /// Parent frame -> this joint's frame at value 0 (from `origin` or from `dh`).
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, in this joint's frame
  /// The motion is multiplier * value + offset (rad or m); value is the joint's own reading or,
  /// for a mimic joint, the mimicked joint's value.
  double multiplier = 1, offset = 0;
  int mimic = -1;                    ///< index of the joint whose value this one takes, or -1
  double lower = -1e9, upper = 1e9;  ///< limits of the value (reading)
  std::vector<Primitive> geometry;   ///< the link this joint moves
};

struct ToolModel {
  std::string name;
  std::vector<Joint> joints;  ///< parents before children
  int tip_joint = -1;         ///< the tool tip is a point in this joint's frame (-1: base)
  Eigen::Vector3d tip_point = Eigen::Vector3d::Zero();

  /// Joints that have readings (not fixed, not mimic), in file order.
  std::vector<int> actuated() const;
  std::vector<std::string> actuated_names() const;
  int find(std::string_view joint_name) const;  ///< -1 when absent
};

/// Reads tool.yaml or tool.json (YAML 1.2 reads both). Throws io::IoError naming the file, the
/// line and the problem.
ToolModel read_tool_model(const std::filesystem::path& file);
/// Parses model text; `source` names it in errors.
ToolModel parse_tool_model(const std::string& text, const std::filesystem::path& source);

/// Poses of every joint frame (index as ToolModel::joints) in the base frame, for readings of
/// the actuated joints (order of ToolModel::actuated()). Throws std::invalid_argument when the
/// count differs.
std::vector<Eigen::Isometry3d> forward_kinematics(const ToolModel& model,
                                                  const std::vector<double>& readings);
/// The tool tip in the base frame, from the poses of forward_kinematics.
Eigen::Vector3d tip_position(const ToolModel& model, const std::vector<Eigen::Isometry3d>& poses);

/// Rotation from roll, pitch, yaw (URDF: R = Rz(yaw) Ry(pitch) Rx(roll)).
Eigen::Matrix3d rpy_matrix(double roll, double pitch, double yaw);
/// Modified DH (Craig): Rx(alpha) Tx(a) Rz(theta) Tz(d).
Eigen::Isometry3d modified_dh(double a, double alpha, double d, double theta);

}  // namespace semsuper::tool
