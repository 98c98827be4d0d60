// Kinematics files (joints.csv, hand_eye.json) and tools.json.
#include "semsuper/tool/kinematics.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"

namespace semsuper::tool {

namespace fs = std::filesystem;

std::ptrdiff_t JointReadings::row(std::int64_t frame_id) const {
  const auto it = std::find(frame_ids.begin(), frame_ids.end(), frame_id);
  return it == frame_ids.end() ? -1 : it - frame_ids.begin();
}

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

bool parse_double(const std::string& s, double& v) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

std::string fmt17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

nlohmann::json matrix_json(const Eigen::Isometry3d& t) {
  nlohmann::json rows = nlohmann::json::array();
  const Eigen::Matrix4d m = t.matrix();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

// A 4x4 rigid transform from JSON rows; `what` names it in errors.
Eigen::Isometry3d matrix_from(const io::JsonValue& v, const fs::path& file,
                              const std::string& what) {
  const auto& rows = v.as_array(what);
  if (rows.size() != 4) throw io::IoError(file, what + " must have 4 rows");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    const auto& row = rows[static_cast<std::size_t>(r)].as_array(what);
    if (row.size() != 4) throw io::IoError(file, what + " rows must have 4 numbers");
    for (int c = 0; c < 4; ++c) {
      m(r, c) = row[static_cast<std::size_t>(c)].as_number(what);
      if (!std::isfinite(m(r, c))) throw io::IoError(file, what + " has a non-finite number");
    }
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-5 || R.determinant() < 0)
    throw io::IoError(file, what + ": the rotation is not orthonormal");
  if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) > 1e-9 ||
      std::abs(m(3, 3) - 1) > 1e-9)
    throw io::IoError(file, what + ": the last row must be 0 0 0 1");
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = R;
  t.translation() = m.topRightCorner<3, 1>();
  return t;
}

}  // namespace

JointReadings read_joint_readings(const fs::path& file, const ToolModel& model) {
  const std::string text = io::read_file(file);
  std::stringstream ss(text);
  std::string line;
  std::size_t line_no = 0;
  JointReadings out;
  out.joint_names = model.actuated_names();
  const auto act = model.actuated();
  std::vector<int> column_of(act.size(), -1);  // model joint k -> csv column
  int frame_column = -1;
  std::size_t columns = 0;
  std::set<std::int64_t> seen;
  auto fail = [&](const std::string& why) -> void {
    throw io::IoError(file, "line " + std::to_string(line_no) + ": " + why);
  };
  while (std::getline(ss, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    const auto cells = split_csv(line);
    if (frame_column < 0) {  // the header
      columns = cells.size();
      for (std::size_t c = 0; c < cells.size(); ++c) {
        if (cells[c] == "frame") {
          frame_column = static_cast<int>(c);
          continue;
        }
        const auto it = std::find(out.joint_names.begin(), out.joint_names.end(), cells[c]);
        if (it == out.joint_names.end())
          fail("column '" + cells[c] + "' is not a joint with a reading of tool '" + model.name +
               "'");
        auto& col = column_of[static_cast<std::size_t>(it - out.joint_names.begin())];
        if (col >= 0) fail("column '" + cells[c] + "' appears twice");
        col = static_cast<int>(c);
      }
      if (frame_column < 0) fail("the header has no 'frame' column");
      for (std::size_t k = 0; k < act.size(); ++k)
        if (column_of[k] < 0) fail("no column for joint '" + out.joint_names[k] + "'");
      continue;
    }
    if (cells.size() != columns)
      fail(std::to_string(cells.size()) + " values, the header has " + std::to_string(columns));
    double id = 0;
    if (!parse_double(cells[static_cast<std::size_t>(frame_column)], id) || id != std::floor(id) ||
        std::abs(id) > 9e15)
      fail("frame '" + cells[static_cast<std::size_t>(frame_column)] + "' is not an integer");
    const auto fid = static_cast<std::int64_t>(id);
    if (!seen.insert(fid).second) fail("frame " + std::to_string(fid) + " appears twice");
    std::vector<double> q(act.size());
    for (std::size_t k = 0; k < act.size(); ++k) {
      const auto& cell = cells[static_cast<std::size_t>(column_of[k])];
      if (!parse_double(cell, q[k]))
        fail("joint '" + out.joint_names[k] + "': '" + cell + "' is not a number");
      const auto& j = model.joints[static_cast<std::size_t>(act[k])];
      if (q[k] < j.lower - 1e-9 || q[k] > j.upper + 1e-9)
        fail("joint '" + out.joint_names[k] + "': " + cell + " is outside its limits [" +
             fmt17(j.lower) + ", " + fmt17(j.upper) + "]");
    }
    out.frame_ids.push_back(fid);
    out.values.push_back(std::move(q));
  }
  if (frame_column < 0) throw io::IoError(file, "empty: no header line");
  if (out.frame_ids.empty()) throw io::IoError(file, "no readings after the header");
  return out;
}

void write_joint_readings(const fs::path& file, const JointReadings& r) {
  std::string s = "frame";
  for (const auto& n : r.joint_names) s += "," + n;
  s += "\n";
  for (std::size_t f = 0; f < r.frame_ids.size(); ++f) {
    s += std::to_string(r.frame_ids[f]);
    for (const double v : r.values[f]) s += "," + fmt17(v);
    s += "\n";
  }
  io::write_text_file(file, s);
}

Eigen::Isometry3d read_hand_eye(const fs::path& file) {
  const io::JsonValue j = io::read_json(file);
  try {
    const auto* t = j.find("T_camera_base");
    if (!t) throw io::IoError(file, "no 'T_camera_base' (4x4 rows, robot base -> camera)");
    const Eigen::Isometry3d T = matrix_from(*t, file, "T_camera_base");
    // The camera sits within a metre of the robot's base: a hand-eye in millimetres tracks the
    // tool a thousand times too far away, and nothing else says so.
    if (const double d = T.translation().norm(); d > 1.0) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "%s: the hand-eye translation is %.4g m (T_camera_base), over 1 m: given in "
                    "millimetres? (lengths are metres)",
                    file.c_str(), d);
      io::warn_once(file.string() + ":hand-eye-distance", line);
    }
    return T;
  } catch (const io::IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw io::IoError(file, e.what());
  }
}

void write_hand_eye(const fs::path& file, const Eigen::Isometry3d& T_camera_base) {
  nlohmann::json j;
  j["T_camera_base"] = matrix_json(T_camera_base);
  io::write_text_file(file, j.dump(2) + "\n");
}

fs::path find_tool_model(const fs::path& dir) {
  for (const char* name : {"tool.yaml", "tool.yml", "tool.json"})
    if (fs::exists(dir / name)) return dir / name;
  return {};
}

Kinematics read_tool_setup(const fs::path& dir) {
  Kinematics k;
  k.model_file = find_tool_model(dir);
  if (k.model_file.empty()) throw io::IoError(dir, "has no tool model (tool.yaml or tool.json)");
  k.model = read_tool_model(k.model_file);
  k.T_camera_base = read_hand_eye(dir / "hand_eye.json");
  k.readings.joint_names = k.model.actuated_names();
  return k;
}

std::optional<Kinematics> read_dataset_kinematics(const fs::path& root) {
  const fs::path dir = root / "kinematics";
  if (!fs::exists(dir / "joints.csv")) return std::nullopt;
  Kinematics k;
  k.model_file = find_tool_model(dir);
  if (k.model_file.empty())
    throw io::IoError(dir, "has joints.csv but no tool model (tool.yaml or tool.json)");
  if (!fs::exists(dir / "hand_eye.json"))
    throw io::IoError(dir / "hand_eye.json", "missing (the robot base -> camera transform)");
  k.model = read_tool_model(k.model_file);
  k.readings = read_joint_readings(dir / "joints.csv", k.model);
  k.T_camera_base = read_hand_eye(dir / "hand_eye.json");
  return k;
}

ToolPose tool_pose(const ToolModel& model, const std::vector<double>& readings,
                   const Eigen::Isometry3d& T_camera_base, double fx, double fy, double cx,
                   double cy) {
  ToolPose p;
  const auto fk = forward_kinematics(model, readings);
  for (const auto& t : fk) p.T_camera_joint.push_back(T_camera_base * t);
  p.tip_camera_m = T_camera_base * tip_position(model, fk);
  const auto& q = p.tip_camera_m;
  p.tip_px = {fx * q.x() / q.z() + cx, fy * q.y() / q.z() + cy};
  return p;
}

ToolTrack tool_track_for(const ToolModel& model, const io::CameraInfo& camera) {
  ToolTrack t;
  t.tool = model.name;
  for (const auto& j : model.joints) t.joint_names.push_back(j.name);
  t.fx = camera.fx;
  t.fy = camera.fy;
  t.cx = camera.cx;
  t.cy = camera.cy;
  t.width = camera.width;
  t.height = camera.height;
  return t;
}

void write_tool_track(const fs::path& file, const ToolTrack& t) {
  nlohmann::ordered_json j;
  j["format"] = "semsuper-tools";
  j["version"] = 1;
  j["tool"] = t.tool;
  j["joints"] = t.joint_names;
  j["camera"] = {{"fx", t.fx}, {"fy", t.fy},       {"cx", t.cx},
                 {"cy", t.cy}, {"width", t.width}, {"height", t.height}};
  auto frames = nlohmann::ordered_json::array();
  for (const auto& f : t.frames) {
    nlohmann::ordered_json fj;
    fj["frame"] = f.frame;
    fj["tool_pixels"] = f.tool_pixels;
    fj["observed"] = f.observed;
    fj["spread_mm"] = f.spread_mm;
    fj["filter_ms"] = f.filter_ms;
    fj["filter_cpu_ms"] = f.filter_cpu_ms;
    if (!f.joint_bias_rad.empty()) {
      nlohmann::ordered_json b;
      for (const auto& [name, v] : f.joint_bias_rad) b[name] = v;
      fj["joint_bias_rad"] = b;
    }
    nlohmann::ordered_json est;
    for (const auto& [name, p] : f.estimates) {
      nlohmann::ordered_json pj;
      pj["tip_camera_m"] = {p.tip_camera_m.x(), p.tip_camera_m.y(), p.tip_camera_m.z()};
      pj["tip_px"] = {p.tip_px.x(), p.tip_px.y()};
      nlohmann::ordered_json links;
      for (std::size_t k = 0; k < p.T_camera_joint.size() && k < t.joint_names.size(); ++k)
        links[t.joint_names[k]] = matrix_json(p.T_camera_joint[k]);
      pj["T_camera_joint"] = links;
      est[name] = pj;
    }
    fj["estimates"] = est;
    frames.push_back(fj);
  }
  // One line per frame: readable with line tools, and a tenth of the size of an indented dump.
  std::string text = j.dump(1);
  text.erase(text.find_last_of('}'));
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  text += ",\n \"frames\": [";
  for (std::size_t k = 0; k < frames.size(); ++k) text += (k ? ",\n  " : "\n  ") + frames[k].dump();
  text += "\n ]\n}\n";
  io::write_text_file(file, text);
}

ToolTrack read_tool_track(const fs::path& file) {
  const io::JsonValue j = io::read_json(file);
  ToolTrack t;
  try {
    if (!j.find("format") || j.at("format").as_string("format") != "semsuper-tools")
      throw io::IoError(file, "not a tools.json ('format' is not \"semsuper-tools\")");
    t.tool = j.find("tool") ? j.at("tool").as_string("tool") : "";
    if (const auto* js = j.find("joints"))
      for (const auto& n : js->as_array("joints")) t.joint_names.push_back(n.as_string("joints"));
    if (const auto* c = j.find("camera")) {
      t.fx = c->at("fx").as_number("camera.fx");
      t.fy = c->at("fy").as_number("camera.fy");
      t.cx = c->at("cx").as_number("camera.cx");
      t.cy = c->at("cy").as_number("camera.cy");
      t.width = static_cast<std::uint32_t>(c->at("width").as_int("camera.width", 0, 1 << 20));
      t.height = static_cast<std::uint32_t>(c->at("height").as_int("camera.height", 0, 1 << 20));
    }
    const auto* frames = j.find("frames");
    if (!frames) throw io::IoError(file, "no 'frames'");
    std::set<std::int64_t> seen;
    for (const auto& fv : frames->as_array("frames")) {
      ToolFrame f;
      f.frame = fv.at("frame").as_int("frame");
      if (!seen.insert(f.frame).second)
        throw io::IoError(file, "frame " + std::to_string(f.frame) + " appears twice");
      if (const auto* v = fv.find("tool_pixels")) f.tool_pixels = v->as_int("tool_pixels");
      if (const auto* v = fv.find("observed")) f.observed = v->as_bool("observed");
      if (const auto* v = fv.find("spread_mm"); v && v->is_number()) f.spread_mm = v->as_number();
      if (const auto* v = fv.find("filter_ms"); v && v->is_number()) f.filter_ms = v->as_number();
      if (const auto* v = fv.find("filter_cpu_ms"); v && v->is_number())
        f.filter_cpu_ms = v->as_number();
      if (const auto* b = fv.find("joint_bias_rad"))
        for (const auto& [name, v] : b->as_object("joint_bias_rad"))
          f.joint_bias_rad[name] = v.as_number("joint_bias_rad." + name);
      for (const auto& [name, pv] : fv.at("estimates").as_object("estimates")) {
        ToolPose p;
        const auto& tip = pv.at("tip_camera_m").as_array("tip_camera_m");
        const auto& px = pv.at("tip_px").as_array("tip_px");
        if (tip.size() != 3 || px.size() != 2)
          throw io::IoError(file, "frame " + std::to_string(f.frame) + ": " + name +
                                      ": tip_camera_m needs 3 numbers, tip_px 2");
        p.tip_camera_m = {tip[0].as_number("tip"), tip[1].as_number("tip"),
                          tip[2].as_number("tip")};
        p.tip_px = {px[0].as_number("tip_px"), px[1].as_number("tip_px")};
        if (!p.tip_camera_m.allFinite() || !p.tip_px.allFinite())
          throw io::IoError(file, "frame " + std::to_string(f.frame) + ": " + name +
                                      ": a tip that is not finite");
        if (const auto* links = pv.find("T_camera_joint"))
          for (const auto& [jn, m] : links->as_object("T_camera_joint"))
            p.T_camera_joint.push_back(matrix_from(m, file, "T_camera_joint." + jn));
        f.estimates[name] = std::move(p);
      }
      t.frames.push_back(std::move(f));
    }
  } catch (const io::IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw io::IoError(file, e.what());
  }
  return t;
}

}  // namespace semsuper::tool
