#include "semsuper/io/camera_file.h"

#include <cmath>
#include <optional>

#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/yaml.h"

namespace semsuper::io {

namespace {

double number_of(const std::filesystem::path& file, const std::string& key, const std::string& v) {
  try {
    std::size_t used = 0;
    const double d = std::stod(v, &used);
    if (used != v.size() || !std::isfinite(d)) throw std::invalid_argument("");
    return d;
  } catch (const std::exception&) {
    throw IoError(file, "'" + key + "' is not a number: '" + v + "'");
  }
}

void validate(const std::filesystem::path& file, const CameraInfo& c) {
  auto bad = [&](const std::string& why) { throw IoError(file, why); };
  if (!(c.fx > 0 && c.fy > 0)) bad("fx and fy must be positive");
  if (c.width == 0 || c.height == 0 || c.width > 16384 || c.height > 16384)
    bad("width and height must be in 1..16384");
  if (!(c.depth_scale_m > 0)) bad("depth_scale_m must be positive");
  if (c.baseline_m && !(*c.baseline_m > 0)) bad("baseline_m must be positive");
}

}  // namespace

CameraInfo read_camera_file(const std::filesystem::path& file) {
  std::map<std::string, std::string> text;  // key -> textual value (YAML) or number
  const std::string ext = file.extension().string();
  CameraInfo c;
  auto unit_scale = [&](const std::string& unit) {
    if (unit == "m") return 1.0;
    if (unit == "mm") return 0.001;
    if (unit == "um") return 1e-6;
    throw IoError(file, "depth_unit must be m, mm or um (got '" + unit + "')");
  };
  if (ext == ".json") {
    const JsonValue j = read_json(file);
    if (!j.is_object()) throw IoError(file, "must hold a JSON object");
    try {
      for (const char* key : {"fx", "fy", "cx", "cy", "width", "height"})
        if (!j.find(key)) throw IoError(file, std::string("missing key '") + key + "'");
      c.fx = j.at("fx").as_number("fx");
      c.fy = j.at("fy").as_number("fy");
      c.cx = j.at("cx").as_number("cx");
      c.cy = j.at("cy").as_number("cy");
      c.width = static_cast<std::uint32_t>(j.at("width").as_int("width", 1, 16384));
      c.height = static_cast<std::uint32_t>(j.at("height").as_int("height", 1, 16384));
      if (const auto* v = j.find("depth_scale_m")) c.depth_scale_m = v->as_number("depth_scale_m");
      if (const auto* v = j.find("depth_unit"))
        c.depth_scale_m = unit_scale(v->as_string("depth_unit"));
      if (const auto* v = j.find("baseline_m")) c.baseline_m = v->as_number("baseline_m");
    } catch (const IoError&) {
      throw;
    } catch (const std::exception& e) {
      throw IoError(file, e.what());
    }
  } else if (ext == ".yaml" || ext == ".yml") {
    const YAML::Node root = read_yaml(file);
    if (!root.IsMap()) throw IoError(file, "must hold a YAML mapping of keys to values");
    // The scalar text of `key`, or nullopt when it is absent.
    const auto text_of = [&](const char* key) -> std::optional<std::string> {
      const YAML::Node n = root[key];
      if (!n.IsDefined()) return std::nullopt;
      if (!n.IsScalar()) throw IoError(file, yaml_line(n) + "'" + key + "' must be a single value");
      return n.Scalar();
    };
    auto get = [&](const char* key) -> double {
      const auto t = text_of(key);
      if (!t) throw IoError(file, std::string("missing key '") + key + "'");
      return number_of(file, key, *t);
    };
    c.fx = get("fx");
    c.fy = get("fy");
    c.cx = get("cx");
    c.cy = get("cy");
    const double w = get("width"), h = get("height");
    if (w != std::floor(w) || h != std::floor(h) || w < 1 || h < 1 || w > 16384 || h > 16384)
      throw IoError(file, "width and height must be integers in 1..16384");
    c.width = static_cast<std::uint32_t>(w);
    c.height = static_cast<std::uint32_t>(h);
    if (text_of("depth_scale_m")) c.depth_scale_m = get("depth_scale_m");
    if (const auto unit = text_of("depth_unit")) c.depth_scale_m = unit_scale(*unit);
    if (text_of("baseline_m")) c.baseline_m = get("baseline_m");
  } else {
    throw IoError(file, "camera files are .json, .yaml or .yml");
  }
  validate(file, c);
  return c;
}

void write_camera_json(const std::filesystem::path& file, const CameraInfo& c) {
  JsonWriter j;
  j.begin_object();
  j.key("fx").value(c.fx).key("fy").value(c.fy).key("cx").value(c.cx).key("cy").value(c.cy);
  j.key("width").value(c.width).key("height").value(c.height);
  j.key("depth_scale_m").value(c.depth_scale_m);
  if (c.baseline_m) j.key("baseline_m").value(*c.baseline_m);
  j.end_object();
  write_text_file(file, j.str() + "\n");
}

CameraInfo camera_preset(const std::string& name) {
  if (name == "super-v2" || name == "super") {
    CameraInfo c;
    c.fx = c.fy = 768.98551924;
    c.cx = 292.8861567;
    c.cy = 291.61479526;
    c.width = 640;
    c.height = 480;
    return c;
  }
  throw std::invalid_argument("unknown intrinsics preset '" + name + "' (known: super-v2)");
}

std::vector<std::string> camera_preset_names() {
  return {"super-v2"};
}

const char* role_name(ClassRole role) {
  switch (role) {
    case ClassRole::background:
      return "background";
    case ClassRole::tissue:
      return "tissue";
    case ClassRole::tool:
      return "tool";
  }
  return "?";
}

int ClassTable::find(const std::string& name) const {
  for (std::size_t i = 0; i < classes.size(); ++i)
    if (classes[i].name == name) return static_cast<int>(i);
  return -1;
}

ClassTable read_class_table(const std::filesystem::path& file) {
  const JsonValue j = read_json(file);
  ClassTable table;
  try {
    const auto& list =
        j.is_object() ? j.at("classes").as_array("classes") : j.as_array("class table");
    if (list.empty() || list.size() > 255) throw std::runtime_error("needs 1..255 classes");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const auto& e = list[i];
      const std::string where = "class " + std::to_string(i);
      ClassInfo c;
      c.id = static_cast<std::uint32_t>(e.at("id").as_int(where + " id", 0, 254));
      if (c.id != i)
        throw std::runtime_error(where + ": ids must be 0.." + std::to_string(list.size() - 1) +
                                 " in order");
      c.name = e.at("name").as_string(where + " name");
      if (const auto* col = e.find("color")) {
        const auto& rgb = col->as_array(where + " color");
        if (rgb.size() != 3) throw std::runtime_error(where + " color must be [r, g, b]");
        for (int k = 0; k < 3; ++k)
          c.color[k] = static_cast<std::uint8_t>(rgb[k].as_int(where + " color", 0, 255));
      }
      const std::string role = e.find("role") ? e.at("role").as_string(where + " role") : "tissue";
      if (role == "background")
        c.role = ClassRole::background;
      else if (role == "tissue")
        c.role = ClassRole::tissue;
      else if (role == "tool")
        c.role = ClassRole::tool;
      else
        throw std::runtime_error(where + " role must be background, tissue or tool");
      table.classes.push_back(c);
    }
  } catch (const IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError(file, e.what());
  }
  return table;
}

void write_class_table(const std::filesystem::path& file, const ClassTable& table) {
  JsonWriter j;
  j.begin_object().key("classes").begin_array();
  for (const auto& c : table.classes) {
    j.begin_object();
    j.key("id").value(c.id).key("name").value(c.name);
    j.key("color").begin_array().value(c.color[0]).value(c.color[1]).value(c.color[2]).end_array();
    j.key("role").value(role_name(c.role));
    j.end_object();
  }
  j.end_array().end_object();
  write_text_file(file, j.str() + "\n");
}

ClassTable python_super_classes() {
  return {{{0, "beef", {170, 40, 40}, ClassRole::tissue},
           {1, "chicken", {240, 200, 170}, ClassRole::tissue},
           {2, "tool", {90, 90, 220}, ClassRole::tool}}};
}

}  // namespace semsuper::io
