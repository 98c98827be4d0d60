// Tool model files and forward kinematics.
#include "semsuper/tool/tool_model.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

#include "semsuper/io/error.h"
#include "semsuper/io/json.h"
#include "semsuper/io/yaml.h"

namespace semsuper::tool {

std::vector<int> ToolModel::actuated() const {
  std::vector<int> out;
  for (std::size_t k = 0; k < joints.size(); ++k)
    if (joints[k].type != JointType::fixed && joints[k].mimic < 0)
      out.push_back(static_cast<int>(k));
  return out;
}

std::vector<std::string> ToolModel::actuated_names() const {
  std::vector<std::string> out;
  for (const int k : actuated()) out.push_back(joints[static_cast<std::size_t>(k)].name);
  return out;
}

int ToolModel::find(std::string_view joint_name) const {
  for (std::size_t k = 0; k < joints.size(); ++k)
    if (joints[k].name == joint_name) return static_cast<int>(k);
  return -1;
}

Eigen::Matrix3d rpy_matrix(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d modified_dh(double a, double alpha, double d, double theta) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  t.translate(Eigen::Vector3d(a, 0, 0));
  t.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(0, 0, d));
  return t;
}

namespace {

// Every error of a model file is one line: the file, the line of the offending node, the reason.
struct Reader {
  const std::filesystem::path& file;

  [[noreturn]] void fail(const YAML::Node& at, const std::string& why) const {
    throw io::IoError(file, io::yaml_line(at) + why);
  }
  double number(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, "'" + what + "' must be a number");
    double v = 0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, "'" + what + "' must be a number, not '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, "'" + what + "' must be finite");
    return v;
  }
  std::string text(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, "'" + what + "' must be a string");
    return n.Scalar();
  }
  Eigen::Vector3d vec3(const YAML::Node& n, const std::string& what) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, "'" + what + "' must be a list of 3 numbers");
    return {number(n[0], what), number(n[1], what), number(n[2], what)};
  }
  double positive(const YAML::Node& n, const std::string& what) const {
    const double v = number(n, what);
    if (!(v > 0)) fail(n, "'" + what + "' must be positive");
    return v;
  }
  void only_keys(const YAML::Node& map, std::initializer_list<const char*> keys,
                 const std::string& what) const {
    for (const auto& kv : map) {
      const std::string k = kv.first.Scalar();
      bool known = false;
      for (const char* want : keys) known = known || k == want;
      if (!known) fail(kv.first, "unknown key '" + k + "' in " + what);
    }
  }
  Eigen::Isometry3d pose(const YAML::Node& n, const std::string& what) const {
    if (!n.IsMap()) fail(n, "'" + what + "' must be a map with xyz and rpy");
    only_keys(n, {"xyz", "rpy"}, what);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    if (n["xyz"]) t.translation() = vec3(n["xyz"], what + ".xyz");
    if (n["rpy"]) {
      const Eigen::Vector3d r = vec3(n["rpy"], what + ".rpy");
      t.linear() = rpy_matrix(r.x(), r.y(), r.z());
    }
    return t;
  }
  Primitive primitive(const YAML::Node& n) const {
    if (!n.IsMap() || !n["type"]) fail(n, "a geometry entry must be a map with a 'type'");
    const std::string type = text(n["type"], "type");
    Primitive p;
    if (type == "cylinder" || type == "capsule") {
      only_keys(n, {"type", "from", "to", "radius"}, type);
      p.kind = type == "cylinder" ? Primitive::Kind::cylinder : Primitive::Kind::capsule;
      if (!n["from"] || !n["to"] || !n["radius"])
        fail(n, "a " + type + " needs 'from', 'to' and 'radius'");
      p.from = vec3(n["from"], "from");
      p.to = vec3(n["to"], "to");
      p.radius_m = positive(n["radius"], "radius");
      if ((p.to - p.from).norm() <= 0) fail(n, "a " + type + "'s 'from' and 'to' coincide");
    } else if (type == "box") {
      only_keys(n, {"type", "centre", "size", "rpy"}, "box");
      if (!n["size"]) fail(n, "a box needs 'size'");
      p.kind = Primitive::Kind::box;
      if (n["centre"]) p.box_pose.translation() = vec3(n["centre"], "centre");
      if (n["rpy"]) {
        const Eigen::Vector3d r = vec3(n["rpy"], "rpy");
        p.box_pose.linear() = rpy_matrix(r.x(), r.y(), r.z());
      }
      p.box_size_m = vec3(n["size"], "size");
      if (!(p.box_size_m.minCoeff() > 0)) fail(n["size"], "a box's 'size' must be positive");
    } else {
      fail(n["type"], "unknown geometry type '" + type + "' (cylinder, capsule, box)");
    }
    return p;
  }

  ToolModel model(const YAML::Node& root) const {
    if (!root.IsMap()) fail(root, "a tool model must be a map with 'name', 'joints' and 'tip'");
    only_keys(root, {"name", "joints", "tip", "description"}, "the tool model");
    ToolModel m;
    m.name = root["name"] ? text(root["name"], "name") : std::string("tool");
    const YAML::Node joints = root["joints"];
    if (!joints || !joints.IsSequence() || joints.size() == 0)
      fail(joints ? joints : root, "'joints' must be a non-empty list");
    struct Pending {
      YAML::Node node;
      std::string mimic;
    };
    std::vector<Pending> pending;
    for (const auto& jn : joints) {
      if (!jn.IsMap() || !jn["name"]) fail(jn, "a joint must be a map with a 'name'");
      only_keys(jn,
                {"name", "type", "parent", "origin", "dh", "axis", "limits", "multiplier", "offset",
                 "mimic", "geometry"},
                "joint");
      Joint j;
      j.name = text(jn["name"], "name");
      if (m.find(j.name) >= 0) fail(jn["name"], "joint '" + j.name + "' is defined twice");
      const std::string type = jn["type"] ? text(jn["type"], "type") : std::string("fixed");
      if (type == "fixed")
        j.type = JointType::fixed;
      else if (type == "revolute")
        j.type = JointType::revolute;
      else if (type == "prismatic")
        j.type = JointType::prismatic;
      else
        fail(jn["type"],
             "joint '" + j.name + "': unknown type '" + type + "' (fixed, revolute, prismatic)");
      const std::string parent = jn["parent"] ? text(jn["parent"], "parent") : std::string("base");
      if (parent != "base") {
        j.parent = m.find(parent);
        if (j.parent < 0)
          fail(jn["parent"], "joint '" + j.name + "': parent '" + parent +
                                 "' is not an earlier joint (or 'base')");
      }
      if (jn["origin"] && jn["dh"]) fail(jn, "joint '" + j.name + "' has both 'origin' and 'dh'");
      if (jn["origin"]) j.origin = pose(jn["origin"], "origin");
      if (const auto dh = jn["dh"]) {
        if (!dh.IsMap()) fail(dh, "'dh' must be a map of a, alpha, d, theta");
        only_keys(dh, {"a", "alpha", "d", "theta"}, "dh");
        auto get = [&](const char* k) { return dh[k] ? number(dh[k], k) : 0.0; };
        j.origin = modified_dh(get("a"), get("alpha"), get("d"), get("theta"));
        if (jn["axis"]) fail(jn["axis"], "joint '" + j.name + "': a DH joint moves about z");
      }
      if (jn["axis"]) {
        j.axis = vec3(jn["axis"], "axis");
        if (j.axis.norm() < 1e-9) fail(jn["axis"], "joint '" + j.name + "': axis is zero");
        j.axis.normalize();
      }
      if (jn["limits"]) {
        const auto l = jn["limits"];
        if (!l.IsSequence() || l.size() != 2) fail(l, "'limits' must be [lower, upper]");
        j.lower = number(l[0], "limits");
        j.upper = number(l[1], "limits");
        if (!(j.lower <= j.upper)) fail(l, "joint '" + j.name + "': lower limit above upper");
      }
      if (jn["multiplier"]) j.multiplier = number(jn["multiplier"], "multiplier");
      if (jn["offset"]) j.offset = number(jn["offset"], "offset");
      Pending p{jn, {}};
      if (jn["mimic"]) {
        p.mimic = text(jn["mimic"], "mimic");
        if (j.type == JointType::fixed)
          fail(jn["mimic"], "joint '" + j.name + "': a fixed joint cannot mimic");
      }
      if (const auto g = jn["geometry"]) {
        if (!g.IsSequence()) fail(g, "'geometry' must be a list of primitives");
        for (const auto& pn : g) j.geometry.push_back(primitive(pn));
      }
      m.joints.push_back(std::move(j));
      pending.push_back(p);
    }
    for (std::size_t k = 0; k < pending.size(); ++k) {
      if (pending[k].mimic.empty()) continue;
      const int target = m.find(pending[k].mimic);
      const auto& node = pending[k].node["mimic"];
      if (target < 0) fail(node, "mimic joint '" + pending[k].mimic + "' does not exist");
      const auto& t = m.joints[static_cast<std::size_t>(target)];
      if (t.type == JointType::fixed || t.mimic >= 0 ||
          !pending[static_cast<std::size_t>(target)].mimic.empty())
        fail(node, "mimic joint '" + pending[k].mimic + "' must be a moving joint with a reading");
      m.joints[k].mimic = target;
    }
    const YAML::Node tip = root["tip"];
    if (!tip || !tip.IsMap() || !tip["xyz"])
      fail(tip ? tip : root, "'tip' must be a map with 'joint' and 'xyz'");
    only_keys(tip, {"joint", "xyz"}, "tip");
    if (tip["joint"]) {
      const std::string jn = text(tip["joint"], "joint");
      if (jn != "base") {
        m.tip_joint = m.find(jn);
        if (m.tip_joint < 0) fail(tip["joint"], "tip joint '" + jn + "' does not exist");
      }
    }
    m.tip_point = vec3(tip["xyz"], "tip.xyz");
    if (m.actuated().empty()) fail(joints, "the model has no joint with a reading");
    return m;
  }
};

}  // namespace

ToolModel parse_tool_model(const std::string& text, const std::filesystem::path& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string where;
    if (!e.mark.is_null())
      where = "line " + std::to_string(e.mark.line + 1) + ", column " +
              std::to_string(e.mark.column + 1) + ": ";
    throw io::IoError(source, where + (e.msg.empty() ? std::string("not valid YAML") : e.msg));
  }
  return Reader{source}.model(root);
}

ToolModel read_tool_model(const std::filesystem::path& file) {
  return parse_tool_model(io::read_file(file), file);
}

std::vector<Eigen::Isometry3d> forward_kinematics(const ToolModel& model,
                                                  const std::vector<double>& readings) {
  const auto act = model.actuated();
  if (readings.size() != act.size())
    throw std::invalid_argument("tool '" + model.name + "' has " + std::to_string(act.size()) +
                                " joints with readings, given " + std::to_string(readings.size()));
  std::vector<double> value(model.joints.size(), 0.0);
  for (std::size_t k = 0; k < act.size(); ++k)
    value[static_cast<std::size_t>(act[k])] = readings[k];
  std::vector<Eigen::Isometry3d> pose(model.joints.size());
  for (std::size_t k = 0; k < model.joints.size(); ++k) {
    const Joint& j = model.joints[k];
    const double v = j.mimic >= 0 ? value[static_cast<std::size_t>(j.mimic)] : value[k];
    const double q = j.multiplier * v + j.offset;
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    if (j.type == JointType::revolute)
      motion.linear() = Eigen::AngleAxisd(q, j.axis).toRotationMatrix();
    else if (j.type == JointType::prismatic)
      motion.translation() = q * j.axis;
    const Eigen::Isometry3d parent =
        j.parent < 0 ? Eigen::Isometry3d::Identity() : pose[static_cast<std::size_t>(j.parent)];
    pose[k] = parent * j.origin * motion;
  }
  return pose;
}

Eigen::Vector3d tip_position(const ToolModel& model, const std::vector<Eigen::Isometry3d>& poses) {
  if (model.tip_joint < 0) return model.tip_point;
  return poses.at(static_cast<std::size_t>(model.tip_joint)) * model.tip_point;
}

}  // namespace semsuper::tool
