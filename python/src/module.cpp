// The Python module `semsuper._semsuper` (re-exported by semsuper/__init__.py): the tracker,
// datasets, synthetic scenes, evaluation, rendering and stereo depth of the C++ libraries, with
// numpy arrays in and out. The GIL is released while the device (or a long host step) works.
// Where an array is copied and where not: docs/python.md.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "arrays.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/error.h"
#include "semsuper/eval/metrics.h"
#include "semsuper/io/camera_file.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/error.h"
#include "semsuper/io/frame_source.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/tracks.h"
#include "semsuper/pipeline/convert.h"
#include "semsuper/pipeline/follower.h"
#include "semsuper/pipeline/input.h"
#include "semsuper/pipeline/params.h"
#include "semsuper/pipeline/run.h"
#include "semsuper/pipeline/segmentation_stage.h"
#include "semsuper/pipeline/summary.h"
#include "semsuper/segmentation/segmentation_model.h"
#include "semsuper/stereo/stereo.h"
#include "semsuper/synth/frame_source.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tool/tool_run.h"
#include "semsuper/tracker/params.h"
#include "semsuper/tracker/splat_renderer.h"
#include "semsuper/tracker/tracker.h"

namespace semsuper::python {
namespace {

namespace fs = std::filesystem;
using py::ssize_t;

// --- device ------------------------------------------------------------------------------------

/// A Vulkan device (engine::Context); shared by the trackers and renderers made on it.
struct Device {
  std::unique_ptr<engine::Context> context;
};

std::shared_ptr<Device> open_device(const std::optional<std::string>& name, bool validation) {
  engine::ContextOptions o;
  if (name) o.device = *name;
  o.validation = validation;
  auto d = std::make_shared<Device>();
  py::gil_scoped_release release;
  d->context = std::make_unique<engine::Context>(o);
  return d;
}

/// The device used when none is given: opened once, kept in the module (so it is closed while
/// the interpreter still runs, not by a static destructor).
std::shared_ptr<Device> device_or_default(const std::shared_ptr<Device>& device) {
  if (device) return device;
  auto m = py::module_::import("semsuper._semsuper");
  if (m.attr("_default_device").is_none()) m.attr("_default_device") = open_device({}, false);
  return m.attr("_default_device").cast<std::shared_ptr<Device>>();
}

py::dict device_info(const engine::DeviceInfo& d) {
  const auto& l = d.limits;
  py::dict limits;
  limits["max_storage_buffer_range"] = l.max_storage_buffer_range;
  limits["max_push_constants_size"] = l.max_push_constants_size;
  limits["max_compute_shared_memory_size"] = l.max_compute_shared_memory_size;
  limits["max_compute_workgroup_invocations"] = l.max_compute_workgroup_invocations;
  limits["max_image_dimension_2d"] = l.max_image_dimension_2d;
  limits["subgroup_size"] = l.subgroup_size;
  limits["subgroup_arithmetic_in_compute"] = l.subgroup_arithmetic_in_compute;
  limits["timestamps"] = l.timestamps;
  limits["device_local_is_host_visible"] = l.device_local_is_host_visible;
  py::dict info;
  info["index"] = d.index;
  info["name"] = d.name;
  info["type"] = d.type;
  info["driver_name"] = d.driver_name;
  info["driver_info"] = d.driver_info;
  info["api_version"] = d.api_version;
  info["vendor_id"] = d.vendor_id;
  info["device_id"] = d.device_id;
  info["limits"] = limits;
  return info;
}

// --- cameras, classes, tracks ------------------------------------------------------------------

io::CameraInfo make_camera(double fx, double fy, double cx, double cy, std::uint32_t width,
                           std::uint32_t height, double depth_scale_m,
                           std::optional<double> baseline_m) {
  io::CameraInfo c{fx, fy, cx, cy, width, height, depth_scale_m, baseline_m};
  if (const auto problem = pipeline::intrinsics_of(c).validate(); !problem.empty())
    throw ArgumentError("Camera: " + problem);
  return c;
}

py::list classes_to_py(const io::ClassTable& t) {
  py::list out;
  for (const auto& c : t.classes) {
    py::dict d;
    d["id"] = c.id;
    d["name"] = c.name;
    d["color"] = py::make_tuple(c.color[0], c.color[1], c.color[2]);
    d["role"] = io::role_name(c.role);
    out.append(d);
  }
  return out;
}

io::ClassTable classes_from_py(const py::handle& obj) {
  io::ClassTable t;
  std::uint32_t id = 0;
  for (const auto& item : obj) {
    const auto d = py::reinterpret_borrow<py::dict>(item);
    io::ClassInfo c;
    c.id = id++;
    c.name = d.contains("name") ? d["name"].cast<std::string>() : "class" + std::to_string(c.id);
    if (d.contains("color")) {
      const auto col = d["color"].cast<std::vector<int>>();
      if (col.size() != 3) throw ArgumentError("classes: a color is 3 values 0-255");
      for (int k = 0; k < 3; ++k)
        c.color[k] = static_cast<std::uint8_t>(std::clamp(col[k], 0, 255));
    }
    const std::string role = d.contains("role") ? d["role"].cast<std::string>() : "tissue";
    if (role == "background")
      c.role = io::ClassRole::background;
    else if (role == "tissue")
      c.role = io::ClassRole::tissue;
    else if (role == "tool")
      c.role = io::ClassRole::tool;
    else
      throw ArgumentError("classes: role must be background, tissue or tool, not '" + role + "'");
    t.classes.push_back(c);
  }
  return t;
}

/// Tracks as arrays: frame_ids (F,), point_ids (P,), xy (F, P, 2), visible (F, P), xyz (F, P, 3)
/// NaN where unknown, boundary_distance_px (P,) when known.
py::dict tracks_to_py(const io::Tracks& t) {
  const std::size_t F = t.frame_ids.size(), P = t.point_count;
  std::vector<float> xy(F * P * 2), xyz(F * P * 3, std::numeric_limits<float>::quiet_NaN());
  std::vector<std::uint8_t> visible(F * P);
  for (std::size_t k = 0; k < F * P; ++k) {
    const auto& e = t.entries[k];
    xy[2 * k] = e.x;
    xy[2 * k + 1] = e.y;
    visible[k] = e.visible;
    if (e.has_xyz)
      for (int c = 0; c < 3; ++c) xyz[3 * k + c] = e.xyz[c];
  }
  std::vector<std::int64_t> ids(P);
  for (std::size_t p = 0; p < P; ++p) ids[p] = t.point_id(p);
  py::dict d;
  const auto f = static_cast<ssize_t>(F), p = static_cast<ssize_t>(P);
  d["frame_ids"] = to_numpy(std::vector<std::int64_t>(t.frame_ids), {f});
  d["point_ids"] = to_numpy(std::move(ids), {p});
  d["xy"] = to_numpy(std::move(xy), {f, p, 2});
  d["visible"] = to_numpy(std::move(visible), {f, p}).attr("astype")("bool");
  d["xyz"] = to_numpy(std::move(xyz), {f, p, 3});
  if (t.boundary_distance_px.size() == P)
    d["boundary_distance_px"] = to_numpy(std::vector<float>(t.boundary_distance_px), {p});
  if (t.bound_surfel.size() == P && t.last_surfel.size() == P) {  // followed points
    d["surfel"] = to_numpy(std::vector<std::int64_t>(t.bound_surfel), {p});
    d["last_surfel"] = to_numpy(std::vector<std::int64_t>(t.last_surfel), {p});
  }
  return d;
}

io::Tracks tracks_from_dict(const py::dict& d, const std::string& name) {
  for (const char* key : {"frame_ids", "xy", "visible"})
    if (!d.contains(key)) throw ArgumentError(name + ": a tracks dict needs '" + key + "'");
  const auto ids =
      py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(d["frame_ids"]);
  const auto xy = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(d["xy"]);
  const auto vis =
      py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(d["visible"]);
  if (!ids || ids.ndim() != 1 || !xy || xy.ndim() != 3 || xy.shape(2) != 2 ||
      xy.shape(0) != ids.shape(0) || !vis || vis.ndim() != 2 || vis.shape(0) != xy.shape(0) ||
      vis.shape(1) != xy.shape(1))
    throw ArgumentError(name + ": tracks need frame_ids (F,), xy (F, P, 2) and visible (F, P)");
  io::Tracks t;
  const auto F = static_cast<std::size_t>(xy.shape(0)), P = static_cast<std::size_t>(xy.shape(1));
  t.point_count = P;
  t.frame_ids.assign(ids.data(), ids.data() + F);
  if (!std::is_sorted(t.frame_ids.begin(), t.frame_ids.end()))
    throw ArgumentError(name + ": frame_ids must ascend");
  std::optional<py::array_t<float, py::array::c_style | py::array::forcecast>> xyz;
  if (d.contains("xyz")) {
    xyz = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(d["xyz"]);
    if (!*xyz || xyz->ndim() != 3 || xyz->shape(0) != xy.shape(0) || xyz->shape(1) != xy.shape(1) ||
        xyz->shape(2) != 3)
      throw ArgumentError(name + ": xyz must be (F, P, 3)");
  }
  t.entries.resize(F * P);
  for (std::size_t k = 0; k < F * P; ++k) {
    auto& e = t.entries[k];
    e.x = xy.data()[2 * k];
    e.y = xy.data()[2 * k + 1];
    e.visible = vis.data()[k];
    if (xyz && std::isfinite(xyz->data()[3 * k])) {
      e.has_xyz = true;
      for (int c = 0; c < 3; ++c) e.xyz[c] = xyz->data()[3 * k + c];
    }
  }
  if (d.contains("point_ids")) {
    const auto pids = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(
        d["point_ids"]);
    if (!pids || pids.ndim() != 1 || static_cast<std::size_t>(pids.shape(0)) != P)
      throw ArgumentError(name + ": point_ids must be (P,)");
    t.point_ids.assign(pids.data(), pids.data() + P);
    if (!std::is_sorted(t.point_ids.begin(), t.point_ids.end()))
      throw ArgumentError(name + ": point_ids must ascend");
  }
  for (const auto& [key, to] :
       {std::pair{"surfel", &t.bound_surfel}, std::pair{"last_surfel", &t.last_surfel}})
    if (d.contains(key)) {
      const auto v =
          py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(d[key]);
      if (!v || v.ndim() != 1 || static_cast<std::size_t>(v.shape(0)) != P)
        throw ArgumentError(name + ": " + key + " must be (P,)");
      to->assign(v.data(), v.data() + P);
    }
  if (t.bound_surfel.size() != t.last_surfel.size()) {
    t.bound_surfel.clear();
    t.last_surfel.clear();
  }
  if (d.contains("boundary_distance_px")) {
    const auto b = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(
        d["boundary_distance_px"]);
    if (!b || b.ndim() != 1 || static_cast<std::size_t>(b.shape(0)) != P)
      throw ArgumentError(name + ": boundary_distance_px must be (P,)");
    t.boundary_distance_px.assign(b.data(), b.data() + P);
  }
  return t;
}

/// A path (read by io::read_tracks) or a tracks dict.
io::Tracks tracks_from_py(const py::handle& obj, const std::string& name,
                          const io::TrackReadOptions& options = {}) {
  if (py::isinstance<py::dict>(obj))
    return tracks_from_dict(py::reinterpret_borrow<py::dict>(obj), name);
  if (py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__")) {
    const auto file = obj.cast<fs::path>();
    py::gil_scoped_release release;
    return io::read_tracks(file, options);
  }
  throw ArgumentError(name + ": expected a tracks file or a tracks dict, got " +
                      py::str(py::type::of(obj)).cast<std::string>());
}

// --- frames ------------------------------------------------------------------------------------

/// A frame as a dict of arrays (the vectors are taken over, not copied).
py::dict frame_to_py(io::Frame&& f, const io::CameraInfo& camera) {
  const auto H = static_cast<ssize_t>(camera.height), W = static_cast<ssize_t>(camera.width);
  py::dict d;
  d["id"] = f.id;
  d["index"] = f.index;
  d["rgb"] = to_numpy(std::move(f.rgb.pixels), {H, W, static_cast<ssize_t>(f.rgb.channels)});
  d["depth"] = f.depth_m.empty() ? py::object(py::none()) : to_numpy(std::move(f.depth_m), {H, W});
  if (!f.labels.empty()) d["labels"] = to_numpy(std::move(f.labels), {H, W});
  if (!f.probabilities.empty())
    d["probabilities"] =
        to_numpy(std::move(f.probabilities), {static_cast<ssize_t>(f.class_count), H, W});
  if (!f.mask.empty()) d["mask"] = to_numpy(std::move(f.mask), {H, W});
  if (f.right)
    d["right"] =
        to_numpy(std::move(f.right->pixels), {H, W, static_cast<ssize_t>(f.right->channels)});
  return d;
}

/// Checks an image argument's dtype and shape; `kinds`: e.g. {{'f', 4}} for float32.
py::array checked(const py::handle& obj, const std::string& name,
                  std::initializer_list<std::pair<char, ssize_t>> kinds, std::vector<ssize_t> shape,
                  const std::string& expected) {
  const auto a = to_array(obj, name);
  bool dtype_ok = false;
  for (const auto& [kind, bytes] : kinds) dtype_ok = dtype_ok || has_dtype(a, kind, bytes);
  bool shape_ok = a.ndim() == static_cast<ssize_t>(shape.size());
  for (std::size_t k = 0; shape_ok && k < shape.size(); ++k)
    shape_ok = shape[k] < 0 || a.shape(static_cast<ssize_t>(k)) == shape[k];
  if (!dtype_ok || !shape_ok)
    throw ArgumentError(name + ": expected " + expected + ", got " + describe(a));
  return a;
}

std::string hw(const io::CameraInfo& c) {
  return "(" + std::to_string(c.height) + ", " + std::to_string(c.width);
}

// --- the tracker -------------------------------------------------------------------------------

std::string param_text(const py::handle& v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v))
    return py::repr(v).cast<std::string>();  // the shortest text that reads back exactly
  return py::str(v).cast<std::string>();
}

py::object param_value(const tracker::TrackerParams& p, const tracker::ParamEntry& e) {
  const auto v = tracker::get_param(p, e.key);
  if (e.type == "boolean") return py::bool_(v == "true");
  if (e.type == "integer") return py::int_(std::stoll(v));
  if (e.type == "number") return py::float_(std::stod(v));
  return py::str(v);
}

py::dict params_to_py(const tracker::TrackerParams& p) {
  py::dict d;
  for (const auto& e : tracker::param_entries()) d[py::str(e.key)] = param_value(p, e);
  return d;
}

/// summary.json's per-frame entry of a result, as a Python dict (the same writer).
py::dict result_dict(const tracker::FrameResult& r, std::size_t index, std::int64_t id) {
  io::JsonWriter j;
  j.begin_object();
  j.key("frame").value(static_cast<std::uint64_t>(index)).key("id").value(id);
  j.key("status").value(pipeline::frame_status(r));
  pipeline::write_frame_fields(j, r);
  j.end_object();
  py::dict d = py::module_::import("json").attr("loads")(j.str());
  py::list trace;
  for (const auto& t : r.trace) {
    py::dict e;
    e["iteration"] = t.iteration;
    e["mu"] = t.mu;
    e["cost"] = t.cost;
    e["trial_cost"] = t.trial_cost;
    e["predicted_decrease"] = t.predicted_decrease;
    e["correspondences"] = t.correspondences;
    e["cg_iterations"] = t.cg_iterations;
    e["accepted"] = t.accepted;
    trace.append(e);
  }
  d["trace"] = trace;
  return d;
}

/// Where a Python call's tracker parameters come from (named method= and params= in messages).
pipeline::ParamSources param_sources(const std::string& method,
                                     const std::optional<fs::path>& config,
                                     const std::optional<py::dict>& params) {
  pipeline::ParamSources sources;
  sources.method = method;
  sources.config = config;
  sources.method_name = "method";
  sources.set_name = "params";
  if (params)
    for (const auto& [k, v] : *params) {
      const std::string key = py::str(k).cast<std::string>();
      if (key.find('=') != std::string::npos || key.find(',') != std::string::npos)
        throw ArgumentError("params: '" + key + "' is not a parameter name");
      sources.sets.push_back(key + "=" + param_text(v));
    }
  return sources;
}

/// One tracked frame's result: summary.json's per-frame fields as attributes.
struct FrameResult {
  py::dict fields;
};

class Tracker {
 public:
  /// One thread at a time (docs/python.md): every method holds this while it runs, so a second
  /// thread's call, which would race the first on the tracker's state and device buffers while
  /// the GIL is released, raises RuntimeError naming the method in progress.
  class InUse {
   public:
    InUse(const Tracker& t, const char* what) : t_(t) {
      const char* holder = nullptr;
      if (!t.in_use_.compare_exchange_strong(holder, what))
        throw std::runtime_error(std::string(what) +
                                 ": this Tracker is in use by another thread (in " + holder +
                                 "); a Tracker serves one thread at a time: use one Tracker per "
                                 "thread, or a lock around its calls");
    }
    ~InUse() { t_.in_use_.store(nullptr); }
    InUse(const InUse&) = delete;
    InUse& operator=(const InUse&) = delete;

   private:
    const Tracker& t_;
  };
  InUse use(const char* what) const { return InUse(*this, what); }

  Tracker(const io::CameraInfo& camera, const std::string& method,
          const std::optional<fs::path>& config, const std::optional<py::dict>& params,
          std::shared_ptr<Device> device, const std::optional<py::list>& classes)
      : camera_(camera),
        classes_(classes ? classes_from_py(*classes) : io::default_classes()),
        device_(device_or_default(device)) {
    const auto sources = param_sources(method, config, params);
    method_ = pipeline::method_of(sources);
    const auto p = pipeline::tracker_params(sources);
    if (classes_.size() > tracker::kMaxClasses)
      throw ArgumentError("classes: at most " + std::to_string(tracker::kMaxClasses));
    py::gil_scoped_release release;  // builds the pipelines
    frames_ = std::make_unique<pipeline::FrameTracker>(*device_->context, camera_, classes_, p);
    tracker_ = &frames_->tracker();
  }

  FrameResult track(const py::object& depth_obj, const py::object& rgb_obj,
                    const py::object& labels_obj, const py::object& probabilities_obj,
                    const py::object& mask_obj, const std::optional<std::int64_t>& frame_id) {
    const InUse busy(*this, "Tracker.track");
    const auto H = static_cast<ssize_t>(camera_.height), W = static_cast<ssize_t>(camera_.width);
    const std::size_t n = camera_.width * std::size_t{camera_.height};
    const auto depth = contiguous<float>(checked(depth_obj, "depth", {{'f', 4}}, {H, W},
                                                 "a float32 array " + hw(camera_) + ") in metres"));
    // NaN / inf are refused as the dataset reader refuses them, with its message: a NaN cost
    // would reject every step and report the model standing still as tracked.
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(depth.data()[i]) || depth.data()[i] < 0)
        throw ArgumentError("depth: pixel " + std::to_string(i) + " has depth " +
                            std::to_string(depth.data()[i]) +
                            " (depth must be finite and >= 0; use 0 for missing)");
    const auto rgb_in = checked(rgb_obj, "rgb", {{'u', 1}, {'f', 4}}, {H, W, 3},
                                "a uint8 or float32 array " + hw(camera_) + ", 3)");
    py::array_t<float, py::array::c_style> rgb;
    std::vector<float> rgb_converted;
    std::span<const float> rgb_span;
    if (has_dtype(rgb_in, 'f', 4)) {
      rgb = contiguous<float>(rgb_in);
      rgb_span = {rgb.data(), 3 * n};
    } else {  // 8-bit: 0-255 -> 0-1 (a copy)
      const auto u8 = contiguous<std::uint8_t>(rgb_in);
      rgb_converted.resize(3 * n);
      for (std::size_t k = 0; k < 3 * n; ++k) rgb_converted[k] = u8.data()[k] / 255.0f;
      rgb_span = rgb_converted;
    }
    std::uint32_t class_count = static_cast<std::uint32_t>(classes_.size());
    py::array_t<float, py::array::c_style> probabilities;
    // The scores the tracker reads: empty without probabilities. Not `probabilities ? ...`: a
    // default py::array_t is a 0-length array, not a null handle, so it is true and its data()
    // is no class_count * n floats (labels-only frames read garbage as scores).
    std::span<const float> probs;
    if (!probabilities_obj.is_none()) {
      probabilities = contiguous<float>(
          checked(probabilities_obj, "probabilities", {{'f', 4}}, {-1, H, W},
                  "a float32 array (C, " + hw(camera_).substr(1) + ") of per-class probabilities"));
      class_count = static_cast<std::uint32_t>(probabilities.shape(0));
      if (class_count < 1 || class_count > tracker::kMaxClasses)
        throw ArgumentError("probabilities: " + std::to_string(class_count) + " classes; 1 to " +
                            std::to_string(tracker::kMaxClasses) + " are supported");
      const float* p = probabilities.data();
      if (!std::all_of(p, p + std::size_t{class_count} * n,
                       [](float v) { return std::isfinite(v); }))
        throw ArgumentError("probabilities: holds a non-finite score");
      probs = {p, std::size_t{class_count} * n};
    }
    py::array_t<std::uint8_t, py::array::c_style> labels_u8;
    std::vector<std::uint8_t> labels_converted;
    std::span<const std::uint8_t> labels;
    if (!labels_obj.is_none()) {
      const auto a = checked(labels_obj, "labels", {{'u', 1}, {'u', 2}}, {H, W},
                             "a uint8 or uint16 array " + hw(camera_) + ") of class ids");
      std::uint32_t max = 0;
      if (has_dtype(a, 'u', 1)) {
        labels_u8 = contiguous<std::uint8_t>(a);
        labels = {labels_u8.data(), n};
        max = *std::max_element(labels.begin(), labels.end());
      } else {  // uint16: checked as given (300 is class 300, not 44), then copied to uint8
        const auto u16 = contiguous<std::uint16_t>(a);
        max = *std::max_element(u16.data(), u16.data() + n);
        if (max < class_count) labels_converted.assign(u16.data(), u16.data() + n);
        labels = labels_converted;
      }
      if (max >= class_count)
        throw ArgumentError("labels: class " + std::to_string(max) + " does not exist (" +
                            std::to_string(class_count) +
                            (probabilities_obj.is_none()
                                 ? " classes in the class table; Tracker(classes=...))"
                                 : " classes in probabilities)"));
    } else if (!probabilities_obj.is_none()) {  // labels are the argmax (a new array)
      labels_converted = io::argmax_labels(probs, class_count, n);
      labels = labels_converted;
    }
    py::array_t<std::uint8_t, py::array::c_style> mask_u8;
    std::span<const std::uint8_t> mask;
    if (!mask_obj.is_none()) {
      const auto a = checked(mask_obj, "mask", {{'b', 1}, {'u', 1}}, {H, W},
                             "a bool or uint8 array " + hw(camera_) + "), true = excluded");
      mask_u8 = py::array_t<std::uint8_t, py::array::c_style>::ensure(
          a.attr("view")("uint8"));  // bool is one byte 0 / 1: the same memory
      mask = {mask_u8.data(), n};
    }
    const std::size_t index = tracker_->frame_count();
    tracker::FrameResult result;
    {
      py::gil_scoped_release release;
      // The same frame path as `semsuper track` (the mask and tool classes excluded there).
      result = frames_->track({{depth.data(), n}, rgb_span, labels, probs, mask, class_count});
    }
    class_count_ = class_count;
    return {result_dict(result, index, frame_id.value_or(static_cast<std::int64_t>(index)))};
  }

  py::dict surfels() const {
    const InUse busy(*this, "Tracker.surfels");
    tracker::SurfelArrays s;
    std::vector<std::int64_t> ids;
    {
      py::gil_scoped_release release;
      s = tracker_->snapshot();
      ids = tracker_->surfel_ids();
    }
    return surfels_to_py(s, std::move(ids), class_count_);
  }

  static py::dict surfels_to_py(const tracker::SurfelArrays& s, std::vector<std::int64_t> ids,
                                std::uint32_t class_count) {
    const std::size_t N = s.size();
    const std::uint32_t G = s.class_groups;
    const std::uint32_t C = std::min(class_count ? class_count : 4 * G, 4 * G);
    std::vector<float> pos(3 * N), nor(3 * N), col(3 * N), radius(N), conf(N), seen(N),
        weights(4 * N), scores(N * C);
    std::vector<std::uint32_t> nodes(4 * N);
    std::vector<std::uint8_t> labels(N, 255);
    for (std::size_t i = 0; i < N; ++i) {
      for (int c = 0; c < 3; ++c) {
        pos[3 * i + c] = s.positions[i][c];
        nor[3 * i + c] = s.normals[i][c];
        col[3 * i + c] = s.colours[i][c];
      }
      radius[i] = s.positions[i].w;
      conf[i] = s.normals[i].w;
      seen[i] = s.colours[i].w;
      for (int c = 0; c < 4; ++c) {
        nodes[4 * i + c] = s.node_ids[i][c];
        weights[4 * i + c] = s.weights[i][c];
      }
      float best = -1;
      for (std::uint32_t k = 0; k < C; ++k) {
        const float v = s.scores[i * G + k / 4][static_cast<int>(k % 4)];
        scores[i * C + k] = v;
        if (v > best) {
          best = v;
          labels[i] = static_cast<std::uint8_t>(k);
        }
      }
    }
    const auto n = static_cast<ssize_t>(N);
    py::dict d;
    d["positions"] = to_numpy(std::move(pos), {n, 3});
    d["normals"] = to_numpy(std::move(nor), {n, 3});
    d["colours"] = to_numpy(std::move(col), {n, 3});
    d["radii"] = to_numpy(std::move(radius), {n});
    d["confidence"] = to_numpy(std::move(conf), {n});
    d["labels"] = to_numpy(std::move(labels), {n});
    d["scores"] = to_numpy(std::move(scores), {n, static_cast<ssize_t>(C)});
    d["last_seen"] = to_numpy(std::move(seen), {n});
    d["node_ids"] = to_numpy(std::move(nodes), {n, 4});
    d["weights"] = to_numpy(std::move(weights), {n, 4});
    if (ids.size() == N) d["ids"] = to_numpy(std::move(ids), {n});
    return d;
  }

  py::dict graph() const {
    const InUse busy(*this, "Tracker.graph");
    const tracker::EdGraph& g = tracker_->graph();
    const auto N = static_cast<ssize_t>(g.size()), E = static_cast<ssize_t>(g.edges.size()),
               T = static_cast<ssize_t>(g.triangles.size());
    std::vector<float> pos(3 * g.size());
    for (std::size_t i = 0; i < g.size(); ++i)
      for (int c = 0; c < 3; ++c) pos[3 * i + c] = g.positions[i][c];
    std::vector<std::uint32_t> edges(2 * g.edges.size()), tris(3 * g.triangles.size());
    for (std::size_t e = 0; e < g.edges.size(); ++e)
      for (int c = 0; c < 2; ++c) edges[2 * e + c] = g.edges[e][c];
    for (std::size_t t = 0; t < g.triangles.size(); ++t)
      for (int c = 0; c < 3; ++c) tris[3 * t + c] = g.triangles[t][c];
    std::vector<float> ew(g.edges.size());
    for (std::size_t e = 0; e < g.edges.size(); ++e) ew[e] = g.edge_w(e);
    py::dict d;
    d["positions"] = to_numpy(std::move(pos), {N, 3});
    d["radii"] = to_numpy(std::vector<float>(g.radius), {N});
    d["edges"] = to_numpy(std::move(edges), {E, 2});
    d["edge_weights"] = to_numpy(std::move(ew), {E});
    d["triangles"] = to_numpy(std::move(tris), {T, 3});
    d["triangle_areas"] = to_numpy(std::vector<float>(g.triangle_area), {T});
    if (!g.labels.empty()) d["labels"] = to_numpy(std::vector<std::uint8_t>(g.labels), {N});
    d["step_px"] = g.step_px;
    return d;
  }

  py::array_t<std::int64_t> bind(const py::object& points_obj,
                                 std::optional<float> max_distance_m) const {
    const InUse busy(*this, "Tracker.bind");
    const auto a = to_array(points_obj, "points_xy");
    if (a.ndim() != 2 || a.shape(1) != 2 ||
        (a.dtype().kind() != 'f' && a.dtype().kind() != 'i' && a.dtype().kind() != 'u'))
      throw ArgumentError("points_xy: expected an (N, 2) array of pixel positions (x, y), got " +
                          describe(a));
    const auto xy = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
    // Binding needs a model and the frame it binds in: before the first frame there is neither
    // (and the scene scale that sets the default reach is not known yet).
    if (tracker_->frame_count() == 0)
      throw std::runtime_error(
          "Tracker.bind: no frame tracked yet; bind() takes pixels of the last frame tracked "
          "(call track() first)");
    const float reach = max_distance_m.value_or(0.01f * tracker_->params().scene_scale);
    if (!(reach > 0)) throw ArgumentError("max_distance_m: must be positive");
    std::vector<glm::vec2> px(static_cast<std::size_t>(xy.shape(0)));
    for (std::size_t k = 0; k < px.size(); ++k) px[k] = {xy.data()[2 * k], xy.data()[2 * k + 1]};
    std::vector<std::int64_t> ids;
    {
      py::gil_scoped_release release;
      ids = tracker_->bind(px, reach);
    }
    return to_numpy(std::move(ids), {static_cast<ssize_t>(px.size())});
  }

  py::array_t<float> project(const py::object& ids_obj) const {
    const InUse busy(*this, "Tracker.project");
    const auto a = to_array(ids_obj, "ids");
    if (a.ndim() != 1 || (a.dtype().kind() != 'i' && a.dtype().kind() != 'u'))
      throw ArgumentError("ids: expected a 1-D integer array of surfel ids, got " + describe(a));
    const auto ids =
        py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<std::optional<glm::vec2>> at;
    {
      py::gil_scoped_release release;
      at = tracker_->project({ids.data(), static_cast<std::size_t>(ids.shape(0))});
    }
    std::vector<float> xy(2 * at.size(), std::numeric_limits<float>::quiet_NaN());
    for (std::size_t k = 0; k < at.size(); ++k)
      if (at[k]) {
        xy[2 * k] = at[k]->x;
        xy[2 * k + 1] = at[k]->y;
      }
    return to_numpy(std::move(xy), {static_cast<ssize_t>(at.size()), 2});
  }

  const tracker::Tracker& get() const { return *tracker_; }
  const io::CameraInfo& camera() const { return camera_; }
  const io::ClassTable& classes() const { return classes_; }
  const std::string& method() const { return method_; }
  std::uint32_t class_count() const { return class_count_; }
  const std::shared_ptr<Device>& device() const { return device_; }
  /// The last frame tracked, as TrackFollower binds in it.
  pipeline::BindFrame bind_frame() const { return frames_->bind_frame(); }

 private:
  io::CameraInfo camera_;
  io::ClassTable classes_;
  std::string method_;
  std::shared_ptr<Device> device_;
  std::unique_ptr<pipeline::FrameTracker> frames_;
  tracker::Tracker* tracker_ = nullptr;  // frames_'s
  std::uint32_t class_count_ = 0;
  mutable std::atomic<const char*> in_use_{nullptr};  ///< the method running (InUse)
};

// --- datasets ------------------------------------------------------------------------------------

struct Dataset {
  std::unique_ptr<io::Dataset> dataset;

  std::size_t size() const { return dataset->frame_count(); }
  py::dict frame(ssize_t i) const {
    const auto n = static_cast<ssize_t>(size());
    if (i < 0) i += n;
    if (i < 0 || i >= n) throw py::index_error("frame index out of range");
    io::Frame f;
    {
      py::gil_scoped_release release;
      f = dataset->load(static_cast<std::size_t>(i));
    }
    return frame_to_py(std::move(f), dataset->camera());
  }
};

// --- rendering -----------------------------------------------------------------------------------

tracker::SurfelArrays surfels_from_py(const py::dict& d) {
  for (const char* key : {"positions", "normals", "radii"})
    if (!d.contains(key))
      throw ArgumentError(std::string("surfels: needs '") + key +
                          "' (and optionally colours, "
                          "confidence, scores or labels)");
  using F = py::array_t<float, py::array::c_style | py::array::forcecast>;
  const auto pos = F::ensure(d["positions"]), nor = F::ensure(d["normals"]),
             rad = F::ensure(d["radii"]);
  if (!pos || pos.ndim() != 2 || pos.shape(1) != 3)
    throw ArgumentError("surfels: positions must be (N, 3)");
  const auto N = static_cast<std::size_t>(pos.shape(0));
  const auto n = static_cast<ssize_t>(N);
  if (!nor || nor.ndim() != 2 || nor.shape(0) != n || nor.shape(1) != 3)
    throw ArgumentError("surfels: normals must be (N, 3)");
  if (!rad || rad.ndim() != 1 || rad.shape(0) != n)
    throw ArgumentError("surfels: radii must be (N,)");
  std::optional<F> col, conf, scores;
  if (d.contains("colours")) {
    col = F::ensure(d["colours"]);
    if (!*col || col->ndim() != 2 || col->shape(0) != n || col->shape(1) != 3)
      throw ArgumentError("surfels: colours must be (N, 3)");
  }
  if (d.contains("confidence")) {
    conf = F::ensure(d["confidence"]);
    if (!*conf || conf->ndim() != 1 || conf->shape(0) != n)
      throw ArgumentError("surfels: confidence must be (N,)");
  }
  std::uint32_t C = 0;
  if (d.contains("scores")) {
    scores = F::ensure(d["scores"]);
    if (!*scores || scores->ndim() != 2 || scores->shape(0) != n ||
        scores->shape(1) > static_cast<ssize_t>(tracker::kMaxClasses))
      throw ArgumentError("surfels: scores must be (N, C), C <= 8");
    C = static_cast<std::uint32_t>(scores->shape(1));
  }
  tracker::SurfelArrays s;
  s.class_groups = tracker::class_groups_for(C);
  for (std::size_t i = 0; i < N; ++i) {
    const float* p = pos.data() + 3 * i;
    const float* q = nor.data() + 3 * i;
    s.positions.emplace_back(p[0], p[1], p[2], rad.data()[i]);
    s.normals.emplace_back(q[0], q[1], q[2], conf ? conf->data()[i] : 1.0f);
    if (col)
      s.colours.emplace_back(col->data()[3 * i], col->data()[3 * i + 1], col->data()[3 * i + 2], 0);
    else
      s.colours.emplace_back(0.7f, 0.7f, 0.7f, 0.0f);
    s.node_ids.emplace_back(0u);
    s.weights.emplace_back(1, 0, 0, 0);
    for (std::uint32_t g = 0; g < s.class_groups; ++g) {
      glm::vec4 v(0.0f);
      for (std::uint32_t k = 0; k < 4 && 4 * g + k < C; ++k)
        v[static_cast<int>(k)] = scores->data()[i * C + 4 * g + k];
      s.scores.push_back(v);
    }
  }
  return s;
}

tracker::RenderView view_of(const io::CameraInfo& camera, const py::object& pose) {
  tracker::RenderView v;
  v.camera = pipeline::intrinsics_of(camera);
  if (pose.is_none()) return v;
  const auto m = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(pose);
  if (!m || m.ndim() != 2 || !((m.shape(0) == 4 || m.shape(0) == 3) && m.shape(1) == 4))
    throw ArgumentError(
        "pose: expected a 4x4 (or 3x4) matrix T_camera_model: x_camera = R x_model + t");
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) v.rotation[c][r] = static_cast<float>(m.at(r, c));  // column-major
    v.translation[r] = static_cast<float>(m.at(r, 3));
  }
  return v;
}

py::dict render(const py::object& what, const io::CameraInfo& camera, const py::object& pose,
                const std::optional<py::list>& classes_obj, std::shared_ptr<Device> device) {
  tracker::SurfelArrays surfels;
  io::ClassTable classes = io::default_classes();
  if (py::isinstance<Tracker>(what)) {
    const auto& t = what.cast<const Tracker&>();
    if (!device) device = t.device();
    classes = t.classes();
    const auto busy = t.use("semsuper.render");
    py::gil_scoped_release release;
    surfels = t.get().snapshot();
  } else if (py::isinstance<py::dict>(what)) {
    surfels = surfels_from_py(what.cast<py::dict>());
  } else {
    throw ArgumentError("surfels: expected a Tracker or a dict of surfel arrays, got " +
                        py::str(py::type::of(what)).cast<std::string>());
  }
  if (classes_obj) classes = classes_from_py(*classes_obj);
  const auto view = view_of(camera, pose);
  if (const auto problem = view.camera.validate(); !problem.empty())
    throw ArgumentError("camera: " + problem);
  device = device_or_default(device);
  tracker::SplatImages im;
  {
    py::gil_scoped_release release;
    tracker::SplatRenderer renderer(*device->context, camera.width, camera.height);
    im = renderer.render(surfels, view, pipeline::palette_of(classes));
  }
  const std::size_t n = std::size_t{im.width} * im.height;
  std::vector<float> colour(3 * n), semantic(3 * n), normal(3 * n), confidence(n), radius(n);
  std::vector<std::uint8_t> label(n);
  std::vector<std::int64_t> index(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) {
      colour[3 * k + c] = im.colour[k][c];
      semantic[3 * k + c] = im.semantic[k][c];
      normal[3 * k + c] = im.normal_depth[k][c];
    }
    label[k] = static_cast<std::uint8_t>(std::lround(im.attributes[k].x));
    confidence[k] = im.attributes[k].y;
    radius[k] = im.attributes[k].z;
    index[k] = im.index[k] == tracker::kNoSurfel ? -1 : static_cast<std::int64_t>(im.index[k]);
  }
  const auto H = static_cast<ssize_t>(im.height), W = static_cast<ssize_t>(im.width);
  py::dict d;
  d["colour"] = to_numpy(std::move(colour), {H, W, 3});
  d["semantic"] = to_numpy(std::move(semantic), {H, W, 3});
  d["normal"] = to_numpy(std::move(normal), {H, W, 3});
  d["depth"] = to_numpy(std::move(im.depth), {H, W});
  d["label"] = to_numpy(std::move(label), {H, W});
  d["confidence"] = to_numpy(std::move(confidence), {H, W});
  d["radius"] = to_numpy(std::move(radius), {H, W});
  d["index"] = to_numpy(std::move(index), {H, W});
  return d;
}

// --- evaluation ----------------------------------------------------------------------------------

py::dict stats_to_py(const eval::ErrorStats& s) {
  py::dict d;
  d["mean"] = s.count ? py::object(py::float_(s.mean)) : py::object(py::none());
  d["std"] = s.count ? py::object(py::float_(s.stddev)) : py::object(py::none());
  d["count"] = s.count;
  return d;
}

// The field's figures as summary.json writes them (eval::write_accuracy_json): None for no value.
py::dict accuracy_to_py(const eval::TrackAccuracy& a) {
  const auto value = [](double v) {
    return std::isnan(v) ? py::object(py::none()) : py::object(py::float_(v));
  };
  const auto values = [&](const std::vector<double>& v) {
    py::list l;
    for (double x : v) l.append(value(x));
    return l;
  };
  const auto threshold = [&](const eval::ThresholdAccuracy& t, const char* unit_key) {
    py::dict d;
    d[unit_key] = t.thresholds;
    d["within"] = values(t.within);
    d["average"] = value(t.average);
    d["count"] = t.count;
    d["missing"] = t.missing;
    return d;
  };
  py::dict d;
  d["accuracy_2d"] = threshold(a.accuracy_2d, "thresholds_px");
  d["accuracy_3d"] = a.accuracy_3d ? py::object(threshold(*a.accuracy_3d, "thresholds_mm"))
                                   : py::object(py::none());
  const auto& j = a.jaccard;
  py::dict jd;
  jd["thresholds_px"] = j.thresholds_px;
  jd["jaccard"] = values(j.jaccard);
  jd["average_jaccard"] = value(j.average_jaccard);
  jd["pts_within"] = values(j.pts_within);
  jd["average_pts_within"] = value(j.average_pts_within);
  jd["occlusion_accuracy"] = value(j.occlusion_accuracy);
  jd["count"] = j.count;
  jd["gt_visible"] = j.gt_visible;
  jd["gt_occluded"] = j.gt_occluded;
  jd["missing"] = j.missing;
  d["jaccard"] = jd;
  return d;
}

py::dict evaluate(const py::object& gt_obj, const py::object& pred_obj, double near_boundary_px,
                  const std::optional<std::vector<std::int64_t>>& points, bool include_first_frame,
                  const std::string& gt_key, const std::string& pred_key,
                  const std::optional<fs::path>& gt_frame_ids,
                  const std::optional<fs::path>& pred_frame_ids) {
  io::TrackReadOptions go, po;
  go.key = gt_key;
  po.key = pred_key;
  if (gt_frame_ids) go.frame_ids_file = *gt_frame_ids;
  po.frame_ids_file = pred_frame_ids ? *pred_frame_ids : go.frame_ids_file;
  const auto gt = tracks_from_py(gt_obj, "gt", go);
  const auto pred = tracks_from_py(pred_obj, "pred", po);
  std::vector<bool> near;
  std::string near_rule;
  if (points) {  // as `semsuper eval --points`
    near.assign(gt.point_count, false);
    for (const auto id : *points) {
      const auto p = gt.point_index(id);
      if (p < 0)
        throw ArgumentError("points: " + std::to_string(id) +
                            " is not a point id of the ground truth");
      near[static_cast<std::size_t>(p)] = true;
    }
    near_rule = "points";
  } else {
    if (!(near_boundary_px >= 0)) throw ArgumentError("near_boundary_px: must be >= 0");
    near = eval::near_boundary_points(gt, near_boundary_px);
    char buf[64];
    std::snprintf(buf, sizeof buf, "boundary distance < %.1f px", near_boundary_px);
    if (!near.empty()) near_rule = buf;
  }
  eval::ScoreRule rule;
  rule.include_first_frame = include_first_frame;
  py::dict d;
  d["rule"] = rule.describe();
  d["include_first_frame"] = include_first_frame;
  d["frames"] = gt.frame_ids.size();
  d["all"] = stats_to_py(eval::reprojection_error(gt, pred, nullptr, rule));
  if (!near.empty()) {
    d["near_boundary"] = stats_to_py(eval::reprojection_error(gt, pred, &near, rule));
    d["near_boundary_rule"] = near_rule;
  }
  d["missing"] = eval::missing_predictions(gt, pred, rule);
  d["points_without_prediction"] = eval::unmatched_point_ids(gt, pred);
  d["accuracy_rule"] = eval::describe_accuracy(rule);
  for (const auto& [k, v] : accuracy_to_py(eval::track_accuracy(gt, pred, rule))) d[k] = v;
  std::vector<std::size_t> counts;
  auto per_frame = eval::per_frame_reprojection_error(gt, pred, &counts, nullptr, rule);
  for (std::size_t f = 0; f < per_frame.size(); ++f)
    if (!counts[f]) per_frame[f] = std::numeric_limits<double>::quiet_NaN();
  const auto F = static_cast<ssize_t>(gt.frame_ids.size());
  std::vector<std::int64_t> count64(counts.begin(), counts.end());
  py::dict pf;
  pf["frame"] = to_numpy(std::vector<std::int64_t>(gt.frame_ids), {F});
  pf["points"] = to_numpy(std::move(count64), {F});
  pf["error"] = to_numpy(std::move(per_frame), {F});
  d["per_frame"] = pf;
  const auto pp = eval::per_point_reprojection_error(gt, pred, rule);
  const auto P = static_cast<ssize_t>(gt.point_count);
  std::vector<std::int64_t> ids(gt.point_count), pcount(gt.point_count);
  std::vector<double> mean(gt.point_count), sd(gt.point_count);
  for (std::size_t p = 0; p < gt.point_count; ++p) {
    ids[p] = gt.point_id(p);
    pcount[p] = static_cast<std::int64_t>(pp[p].count);
    mean[p] = pp[p].count ? pp[p].mean : std::numeric_limits<double>::quiet_NaN();
    sd[p] = pp[p].count ? pp[p].stddev : std::numeric_limits<double>::quiet_NaN();
  }
  py::dict ppd;
  ppd["point"] = to_numpy(std::move(ids), {P});
  ppd["mean"] = to_numpy(std::move(mean), {P});
  ppd["std"] = to_numpy(std::move(sd), {P});
  ppd["count"] = to_numpy(std::move(pcount), {P});
  if (!near.empty()) {
    std::vector<std::uint8_t> nb(near.begin(), near.end());
    ppd["near_boundary"] = to_numpy(std::move(nb), {P}).attr("astype")("bool");
  }
  d["per_point"] = ppd;
  return d;
}

// --- synthetic scenes ----------------------------------------------------------------------------

synth::SynthParams synth_params(const std::string& preset, const std::string& segmentation,
                                std::optional<std::uint32_t> seed,
                                std::optional<std::uint32_t> frames,
                                std::optional<std::uint32_t> width,
                                std::optional<std::uint32_t> height) {
  if (segmentation != "clean" && segmentation != "noisy")
    throw ArgumentError("segmentation: must be clean or noisy, not '" + segmentation + "'");
  synth::SynthParams p;
  try {
    p = synth::preset(preset, segmentation == "noisy");
  } catch (const std::invalid_argument& e) {
    throw ArgumentError(std::string("preset: ") + e.what());
  }
  if (seed) p.seed = *seed;
  if (frames) p.frames = *frames;
  if (width) p.width = *width;
  if (height) p.height = *height;
  if (const auto problem = p.validate(); !problem.empty()) throw ArgumentError(problem);
  return p;
}

py::object synth_scene(const std::string& preset, const std::optional<fs::path>& out,
                       const std::string& segmentation, std::optional<std::uint32_t> seed,
                       std::optional<std::uint32_t> frames, std::optional<std::uint32_t> width,
                       std::optional<std::uint32_t> height, bool force) {
  const auto p = synth_params(preset, segmentation, seed, frames, width, height);
  if (out) {
    std::error_code ec;
    if (fs::exists(*out, ec) && !fs::is_empty(*out, ec) && !force)
      throw ArgumentError("out: folder " + out->string() + " is not empty (use force=True)");
    {
      py::gil_scoped_release release;
      synth::write_dataset(p, *out);
    }
    return py::cast(*out);
  }
  // In memory: the frames as Dataset gives them (labels: the argmax of the probabilities, as
  // `semsuper bench` tracks them), with the ground truth.
  std::vector<synth::SynthFrame> rendered;
  io::CameraInfo camera;
  std::vector<float> boundary;
  {
    py::gil_scoped_release release;
    const synth::SceneGenerator gen(p);
    camera = gen.camera();
    boundary = gen.boundary_distances_px();
    for (std::uint32_t i = 0; i < p.frames; ++i) rendered.push_back(gen.render(i));
  }
  io::Tracks gt;
  gt.point_count = boundary.size();
  gt.boundary_distance_px = boundary;
  py::list frame_list;
  for (std::uint32_t i = 0; i < p.frames; ++i) {
    auto& f = rendered[i];
    gt.frame_ids.push_back(i);
    gt.entries.insert(gt.entries.end(), f.track_points.begin(), f.track_points.end());
    io::Frame out_frame;
    out_frame.id = i;
    out_frame.index = i;
    out_frame.rgb = std::move(f.rgb);
    out_frame.depth_m = std::move(f.depth_m);
    out_frame.class_count = 4;
    out_frame.labels = io::argmax_labels(f.probabilities, 4, f.labels.size());
    out_frame.probabilities = std::move(f.probabilities);
    if (!f.right.pixels.empty()) out_frame.right = std::move(f.right);
    auto d = frame_to_py(std::move(out_frame), camera);
    const auto H = static_cast<ssize_t>(camera.height), W = static_cast<ssize_t>(camera.width);
    d["true_depth"] = to_numpy(std::move(f.clean_depth_m), {H, W});
    d["true_labels"] = to_numpy(std::move(f.labels), {H, W});
    frame_list.append(d);
  }
  py::dict scene;
  scene["camera"] = camera;
  scene["classes"] = classes_to_py(synth::scene_classes());
  scene["frames"] = frame_list;
  scene["ground_truth"] = tracks_to_py(gt);
  return scene;
}

// --- stereo --------------------------------------------------------------------------------------

io::ImageF image_of(const py::object& obj, const std::string& name) {
  const auto a = to_array(obj, name);
  if (!(has_dtype(a, 'f', 4) || has_dtype(a, 'u', 1)) ||
      !(a.ndim() == 2 || (a.ndim() == 3 && (a.shape(2) == 3 || a.shape(2) == 1))))
    throw ArgumentError(name + ": expected a uint8 or float32 image (H, W) or (H, W, 3), got " +
                        describe(a));
  io::ImageF img{static_cast<std::uint32_t>(a.shape(1)),
                 static_cast<std::uint32_t>(a.shape(0)),
                 a.ndim() == 3 ? static_cast<std::uint32_t>(a.shape(2)) : 1u,
                 {}};
  const std::size_t n = std::size_t{img.width} * img.height * img.channels;
  if (has_dtype(a, 'f', 4)) {
    const auto f = contiguous<float>(a);
    img.pixels.assign(f.data(), f.data() + n);  // SGBM takes its own 8-bit copy anyway
  } else {
    const auto u = contiguous<std::uint8_t>(a);
    img.pixels.resize(n);
    for (std::size_t k = 0; k < n; ++k) img.pixels[k] = u.data()[k] / 255.0f;
  }
  return img;
}

py::dict depth_from_stereo(const py::object& left_obj, const py::object& right_obj,
                           const py::object& calibration, int num_disparities, int block_size,
                           bool lr_check, int fill_holes_px) {
  const auto left = image_of(left_obj, "left"), right = image_of(right_obj, "right");
  if (left.width != right.width || left.height != right.height || left.channels != right.channels)
    throw ArgumentError("right: is " + std::to_string(right.width) + "x" +
                        std::to_string(right.height) + ", the left image is " +
                        std::to_string(left.width) + "x" + std::to_string(left.height));
  stereo::StereoCalibration cal;
  if (py::isinstance<io::CameraInfo>(calibration)) {
    cal = stereo::calibration_from_camera(calibration.cast<io::CameraInfo>(), "calibration");
  } else {
    std::vector<fs::path> files;
    if (py::isinstance<py::str>(calibration) || py::hasattr(calibration, "__fspath__"))
      files.push_back(calibration.cast<fs::path>());
    else
      files = calibration.cast<std::vector<fs::path>>();
    cal = stereo::read_stereo_calibration(files, stereo::ImageState::automatic,
                                          std::pair{left.width, left.height});
  }
  if (cal.rectify)
    throw ArgumentError(
        "calibration: a bare pair must be rectified; for raw images make a dataset folder "
        "(rgb/, right/, stereo.yml) and open it with Dataset");
  stereo::SgbmParams sp;
  sp.num_disparities = num_disparities;
  sp.block_size = block_size;
  sp.lr_check = lr_check;
  sp.fill_holes_px = fill_holes_px;
  if (const auto problem = sp.validate(); !problem.empty()) throw ArgumentError(problem);
  std::vector<float> disparity, depth;
  {
    py::gil_scoped_release release;
    const stereo::StereoDepth matcher(cal, sp);
    disparity = matcher.disparity(left, right);
    depth = matcher.depth_from_disparity(disparity);
  }
  const auto H = static_cast<ssize_t>(left.height), W = static_cast<ssize_t>(left.width);
  py::dict d;
  d["depth"] = to_numpy(std::move(depth), {H, W});
  d["disparity"] = to_numpy(std::move(disparity), {H, W});
  d["camera"] = cal.left;
  return d;
}

// --- a whole run, as `semsuper track` runs it ----------------------------------------------------

/// `semsuper track DATA` from Python: the pipeline's run over the dataset (the same code): the
/// tool stage when it has kinematics/, the segmentation network, unreadable frames reported and
/// skipped (strict: stopped at), --points, --cycle, and summary.json when `summary` is given.
py::dict run_dataset(const py::object& data, const std::string& method,
                     const std::optional<fs::path>& config, const std::optional<py::dict>& params,
                     std::shared_ptr<Device> device, const std::optional<std::string>& frames,
                     const std::optional<fs::path>& segmentation_model, const py::object& points,
                     bool cycle, bool strict, const std::optional<fs::path>& summary) {
  device = device_or_default(device);
  const auto sources = param_sources(method, config, params);
  const auto p = pipeline::tracker_params(sources);
  // A Dataset as it was opened, or a folder as `track` opens it (stereo depth when it has right
  // images and no depth maps).
  pipeline::RunInput input;
  if (py::isinstance<Dataset>(data)) {
    const io::Dataset& dataset = *data.cast<const Dataset&>().dataset;
    input.source = io::dataset_source(dataset);
    input.tool_run = tool::tool_run_for(dataset, tool::ToolFilterParams{});
  } else {
    input = pipeline::open_folder(data.cast<fs::path>(), pipeline::FolderOptions{});
  }
  auto& source = input.source;
  auto& tool_run = input.tool_run;
  if (frames) io::select_frames(source, *frames);
  std::shared_ptr<pipeline::SegmentationStage> segmenter;
  if (segmentation_model) {
    segmenter = std::make_shared<pipeline::SegmentationStage>(
        *segmentation_model, segmentation::Backend::cpu, source.classes);
    pipeline::add_segmentation(source, segmenter);
  }
  if (!points.is_none()) source.points = tracks_from_py(points, "points");
  pipeline::TrackingControl control;
  control.strict = strict;
  control.cycle = cycle;
  control.tool = tool_run ? &*tool_run : nullptr;
  pipeline::TrackingRun run;
  {
    py::gil_scoped_release release;
    run = pipeline::run_tracking(*device->context, source, p, {}, {}, control);
    if (summary)
      pipeline::write_run_summary(*summary, run, pipeline::method_of(sources), *device->context,
                                  run.params_used);
  }
  py::dict d;
  py::list results;
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    auto r = result_dict(run.frames[i], i, run.frame_ids[i]);
    r["status"] = pipeline::frame_status(run, i);
    if (!run.unreadable[i].empty()) r["unreadable"] = run.unreadable[i];
    results.append(FrameResult{std::move(r)});
  }
  d["results"] = results;
  d["status"] = pipeline::run_end_name(run.end);
  if (!run.end_reason.empty()) d["reason"] = run.end_reason;
  d["predicted"] = run.predicted ? py::object(tracks_to_py(*run.predicted)) : py::none();
  d["no_motion"] = run.no_motion ? py::object(tracks_to_py(*run.no_motion)) : py::none();
  if (run.predicted && !run.user_points) {
    d["error"] = stats_to_py(run.error);
    d["no_motion_error"] = stats_to_py(run.no_motion_error);
  }
  if (run.user_points) {
    py::list unbound;
    for (const auto& u : run.unbound) {
      py::dict e;
      e["point"] = u.point, e["frame"] = u.frame, e["x"] = u.x, e["y"] = u.y;
      e["reason"] = u.reason;
      unbound.append(e);
    }
    d["unbound"] = unbound;
  }
  if (run.cycle) {
    io::JsonWriter j;
    j.begin_object();
    pipeline::write_cycle_json(j, *run.cycle);
    j.end_object();
    d["cycle"] = py::module_::import("json").attr("loads")(j.str())["cycle"];
  }
  if (tool_run) {
    py::list tips;
    for (const auto& f : tool_run->track().frames) {
      const auto it = f.estimates.find("filtered");
      if (it == f.estimates.end()) continue;
      const auto& t = it->second.tip_camera_m;
      tips.append(py::make_tuple(f.frame, t.x(), t.y(), t.z()));
    }
    d["tool_tips"] = tips;  // (frame, x, y, z) of the filtered tool tip, m
  }
  return d;
}

// --- errors --------------------------------------------------------------------------------------

PyObject* g_no_device_error = nullptr;

void translate_errors() {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::builtin_exception&) {
      throw;
    } catch (const py::error_already_set&) {
      throw;
    } catch (const engine::NoDeviceError& e) {
      PyErr_SetString(g_no_device_error, e.what());
    } catch (const pipeline::ParamFileError& e) {  // a bad key or value in a configuration file
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const io::IoError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const UsageError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::exception& e) {  // engine::VulkanError and the rest
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
}

}  // namespace
}  // namespace semsuper::python

PYBIND11_MODULE(_semsuper, m) {
  using namespace semsuper;
  using namespace semsuper::python;
  namespace fs = std::filesystem;
  m.doc() = "semsuper: Semantic-SuPer tracking of deforming surgical scenes on Vulkan compute";
  m.attr("__version__") = SEMSUPER_VERSION;
  m.attr("_default_device") = py::none();
  g_no_device_error =
      py::exception<engine::NoDeviceError>(m, "NoDeviceError", PyExc_RuntimeError).inc_ref().ptr();
  translate_errors();

  py::class_<Device, std::shared_ptr<Device>>(m, "Device")
      .def(py::init(&open_device), py::arg("name") = py::none(), py::arg("validation") = false)
      .def_property_readonly("name", [](const Device& d) { return d.context->info().name; })
      .def_property_readonly("info", [](const Device& d) { return device_info(d.context->info()); })
      .def_property_readonly("validation_messages",
                             [](const Device& d) { return d.context->validation_messages(); })
      .def("__repr__",
           [](const Device& d) { return "<semsuper.Device '" + d.context->info().name + "'>"; });
  m.def(
      "devices",
      [](bool validation) {
        const auto d = open_device({}, validation);
        return d->context->available_devices();
      },
      py::arg("validation") = false);
  m.def(
      "default_device", [] { return device_or_default(nullptr); },
      "The device used when none is given (opened on first use).");

  py::class_<io::CameraInfo>(m, "Camera")
      .def(py::init(&make_camera), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
           py::arg("width"), py::arg("height"), py::arg("depth_scale_m") = 0.001,
           py::arg("baseline_m") = py::none())
      .def_readwrite("fx", &io::CameraInfo::fx)
      .def_readwrite("fy", &io::CameraInfo::fy)
      .def_readwrite("cx", &io::CameraInfo::cx)
      .def_readwrite("cy", &io::CameraInfo::cy)
      .def_readwrite("width", &io::CameraInfo::width)
      .def_readwrite("height", &io::CameraInfo::height)
      .def_readwrite("depth_scale_m", &io::CameraInfo::depth_scale_m)
      .def_readwrite("baseline_m", &io::CameraInfo::baseline_m)
      .def_property_readonly("K",
                             [](const io::CameraInfo& c) {
                               std::vector<double> k = {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1};
                               return to_numpy(std::move(k), {3, 3});
                             })
      .def("__eq__",
           [](const io::CameraInfo& a, const io::CameraInfo& b) {
             return a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy &&
                    a.width == b.width && a.height == b.height &&
                    a.depth_scale_m == b.depth_scale_m && a.baseline_m == b.baseline_m;
           })
      .def("__repr__", [](const io::CameraInfo& c) {
        return "Camera(fx=" + py::repr(py::float_(c.fx)).cast<std::string>() +
               ", fy=" + py::repr(py::float_(c.fy)).cast<std::string>() +
               ", cx=" + py::repr(py::float_(c.cx)).cast<std::string>() +
               ", cy=" + py::repr(py::float_(c.cy)).cast<std::string>() +
               ", width=" + std::to_string(c.width) + ", height=" + std::to_string(c.height) + ")";
      });
  m.def(
      "read_camera",
      [](const fs::path& file) {
        py::gil_scoped_release release;
        return io::read_camera_file(file);
      },
      py::arg("path"));
  m.def(
      "write_camera",
      [](const fs::path& file, const io::CameraInfo& c) { io::write_camera_json(file, c); },
      py::arg("path"), py::arg("camera"));
  m.def(
      "camera_preset", [](const std::string& name) { return io::camera_preset(name); },
      py::arg("name"));

  py::class_<FrameResult>(m, "FrameResult")
      .def("as_dict", [](const FrameResult& r) { return py::dict(r.fields); })
      .def("__getattr__",
           [](const FrameResult& r, const std::string& name) -> py::object {
             if (!r.fields.contains(name))
               throw py::attribute_error("FrameResult has no field '" + name + "'");
             return r.fields[py::str(name)];
           })
      .def("__dir__",
           [](const FrameResult& r) {
             py::list keys;
             for (const auto& [k, v] : r.fields) keys.append(k);
             keys.append("as_dict");
             return keys;
           })
      .def("__repr__", [](const FrameResult& r) {
        return "<FrameResult frame " + py::str(r.fields["frame"]).cast<std::string>() + ": " +
               r.fields["status"].cast<std::string>() + ">";
      });

  py::class_<Tracker>(m, "Tracker")
      .def(py::init<const io::CameraInfo&, const std::string&, const std::optional<fs::path>&,
                    const std::optional<py::dict>&, std::shared_ptr<Device>,
                    const std::optional<py::list>&>(),
           py::arg("camera"), py::arg("method") = "semantic-super", py::arg("config") = py::none(),
           py::arg("params") = py::none(), py::arg("device") = py::none(),
           py::arg("classes") = py::none())
      .def("track", &Tracker::track, py::arg("depth"), py::arg("rgb"),
           py::arg("labels") = py::none(), py::arg("probabilities") = py::none(),
           py::arg("mask") = py::none(), py::arg("frame_id") = py::none())
      .def("surfels", &Tracker::surfels)
      .def("graph", &Tracker::graph)
      .def("bind", &Tracker::bind, py::arg("points_xy"), py::arg("max_distance_m") = py::none())
      .def("project", &Tracker::project, py::arg("ids"))
      .def_property_readonly("params",
                             [](const Tracker& t) {
                               const auto busy = t.use("Tracker.params");
                               return params_to_py(t.get().params());
                             })
      .def_property_readonly("config_json",
                             [](const Tracker& t) {
                               const auto busy = t.use("Tracker.config_json");
                               auto p = t.get().params();
                               p.scene_scale = 1.0f;  // repeats the run: the lengths as used
                               return tracker::params_json(p, t.method());
                             })
      .def_property_readonly("method", &Tracker::method)
      .def_property_readonly("camera", &Tracker::camera)
      .def_property_readonly("classes", [](const Tracker& t) { return classes_to_py(t.classes()); })
      .def_property_readonly("frame_count",
                             [](const Tracker& t) {
                               const auto busy = t.use("Tracker.frame_count");
                               return t.get().frame_count();
                             })
      .def_property_readonly("device", &Tracker::device);

  m.def("param_names", [] {
    py::list out;
    for (const auto& e : tracker::param_entries()) out.append(e.key);
    return out;
  });
  m.def(
      "param_help",
      [] {
        py::dict out;
        for (const auto& e : tracker::param_entries())
          out[py::str(e.key)] = py::make_tuple(e.type, e.help);
        return out;
      },
      "Every parameter's type and help text, by dotted name.");
  m.def(
      "method_params",
      [](const std::string& method, const std::optional<fs::path>& config,
         const std::optional<py::dict>& params) {
        return params_to_py(pipeline::tracker_params(param_sources(method, config, params)));
      },
      py::arg("method") = "semantic-super", py::arg("config") = py::none(),
      py::arg("params") = py::none());
  m.def("method_names", [] { return tracker::method_names(); });

  py::class_<pipeline::TrackFollower>(m, "TrackFollower")
      .def(py::init([](const py::object& gt, bool every_frame) {
             return pipeline::TrackFollower(tracks_from_py(gt, "ground_truth"), every_frame);
           }),
           py::arg("ground_truth"), py::arg("every_frame") = false)
      .def(
          "update",
          [](pipeline::TrackFollower& f, const Tracker& t, const py::object& gt, std::int64_t id) {
            const auto truth = tracks_from_py(gt, "ground_truth");
            const auto busy = t.use("TrackFollower.update");
            const auto frame = t.bind_frame();
            py::gil_scoped_release release;
            try {
              f.update(t.get(), truth, id, &frame);
            } catch (...) {
              f.drop_partial_frame();
              throw;
            }
          },
          py::arg("tracker"), py::arg("ground_truth"), py::arg("frame_id"))
      .def_property_readonly("unbound",
                             [](const pipeline::TrackFollower& f) {
                               py::list out;
                               for (const auto& u : f.unbound()) {
                                 py::dict d;
                                 d["point"] = u.point;
                                 d["frame"] = u.frame;
                                 d["x"] = u.x;
                                 d["y"] = u.y;
                                 d["reason"] = u.reason;
                                 out.append(d);
                               }
                               return out;
                             })
      .def_property_readonly(
          "predicted", [](const pipeline::TrackFollower& f) { return tracks_to_py(f.predicted()); })
      .def_property_readonly("no_motion", [](const pipeline::TrackFollower& f) {
        return tracks_to_py(f.no_motion());
      });

  m.def(
      "read_points",
      [](const std::string& points, const std::optional<std::int64_t>& frame,
         std::int64_t first_frame) {
        io::Tracks t;
        try {
          py::gil_scoped_release release;
          t = pipeline::user_points(points, frame, first_frame);
        } catch (const std::invalid_argument& e) {
          throw ArgumentError(std::string("points: ") + e.what());
        }
        return tracks_to_py(t);
      },
      py::arg("points"), py::arg("frame") = py::none(), py::arg("first_frame") = 0,
      "Points to follow, as `semsuper track --points` reads them (a file, or 'x,y;x,y'), as a "
      "tracks dict with each point at its query frame.");
  m.def(
      "read_tracks",
      [](const fs::path& file, const std::string& key, const std::optional<fs::path>& frame_ids) {
        io::TrackReadOptions o;
        o.key = key;
        if (frame_ids) o.frame_ids_file = *frame_ids;
        io::Tracks t;
        {
          py::gil_scoped_release release;
          t = io::read_tracks(file, o);
        }
        return tracks_to_py(t);
      },
      py::arg("path"), py::arg("key") = "gt", py::arg("frame_ids") = py::none());
  m.def(
      "write_tracks",
      [](const fs::path& file, const py::dict& tracks) {
        io::write_tracks(file, tracks_from_dict(tracks, "tracks"));
      },
      py::arg("path"), py::arg("tracks"));

  py::class_<Dataset>(m, "Dataset")
      .def(py::init([](const fs::path& root, const std::string& layout,
                       const std::optional<py::object>& camera, const std::string& seg_model,
                       const std::string& intrinsics_preset) {
             if (layout != "auto" && layout != "native" && layout != "python-super")
               throw ArgumentError("layout: unknown layout '" + layout +
                                   "' (auto, native, python-super)");
             io::DatasetOptions o;
             o.layout = layout;
             o.seg_model = seg_model;
             o.intrinsics_preset = intrinsics_preset;
             if (camera && py::isinstance<io::CameraInfo>(*camera))
               o.camera = camera->cast<io::CameraInfo>();
             else if (camera && !camera->is_none())
               o.camera_file = camera->cast<fs::path>();
             Dataset d;
             py::gil_scoped_release release;
             d.dataset = std::make_unique<io::Dataset>(io::Dataset::open(root, o));
             return d;
           }),
           py::arg("path"), py::arg("layout") = "auto", py::arg("camera") = py::none(),
           py::arg("seg_model") = "", py::arg("intrinsics_preset") = "")
      .def("__len__", &Dataset::size)
      .def("__getitem__", &Dataset::frame, py::arg("index"))
      .def("frame", &Dataset::frame, py::arg("index"))
      .def_property_readonly("camera", [](const Dataset& d) { return d.dataset->camera(); })
      .def_property_readonly("classes",
                             [](const Dataset& d) { return classes_to_py(d.dataset->classes()); })
      .def_property_readonly(
          "layout",
          [](const Dataset& d) {
            return d.dataset->layout() == io::DatasetLayout::native ? "native" : "python-super";
          })
      .def_property_readonly("root", [](const Dataset& d) { return d.dataset->root(); })
      .def_property_readonly("has_depth", [](const Dataset& d) { return d.dataset->has_depth(); })
      .def_property_readonly("frame_ids",
                             [](const Dataset& d) {
                               std::vector<std::int64_t> ids;
                               for (std::size_t i = 0; i < d.size(); ++i)
                                 ids.push_back(d.dataset->frame_id(i));
                               return ids;
                             })
      .def_property_readonly("tracks_file",
                             [](const Dataset& d) -> py::object {
                               if (!d.dataset->tracks_file()) return py::none();
                               return py::cast(*d.dataset->tracks_file());
                             })
      .def_property_readonly("ground_truth", [](const Dataset& d) -> py::object {
        if (!d.dataset->tracks_file()) return py::none();
        io::Tracks t;
        {
          py::gil_scoped_release release;
          t = d.dataset->read_ground_truth();
        }
        return tracks_to_py(t);
      });

  m.def("run_dataset", &run_dataset, py::arg("dataset"), py::arg("method") = "semantic-super",
        py::arg("config") = py::none(), py::arg("params") = py::none(),
        py::arg("device") = py::none(), py::arg("frames") = py::none(),
        py::arg("segmentation_model") = py::none(), py::arg("points") = py::none(),
        py::arg("cycle") = false, py::arg("strict") = false, py::arg("summary") = py::none());

  py::class_<segmentation::SegmentationModel>(m, "SegmentationModel")
      .def(py::init([](const fs::path& file, const std::string& backend) {
             const auto b = segmentation::backend_from_name(backend);
             py::gil_scoped_release release;
             return segmentation::SegmentationModel(file, b);
           }),
           py::arg("path"), py::arg("backend") = "cpu")
      .def(
          "predict",
          [](segmentation::SegmentationModel& model, const py::object& rgb_obj,
             const py::object& classes_obj) {
            const auto rgb_in = checked(rgb_obj, "rgb", {{'u', 1}, {'f', 4}}, {-1, -1, 3},
                                        "a uint8 or float32 array (H, W, 3)");
            const auto H = rgb_in.shape(0), W = rgb_in.shape(1);
            std::vector<float> rgb(static_cast<std::size_t>(H * W * 3));
            if (has_dtype(rgb_in, 'f', 4)) {
              const auto f = contiguous<float>(rgb_in);
              std::copy_n(f.data(), rgb.size(), rgb.begin());
            } else {  // 8-bit: 0-255 -> 0-1, as the tracker reads it
              const auto u8 = contiguous<std::uint8_t>(rgb_in);
              for (std::size_t k = 0; k < rgb.size(); ++k) rgb[k] = u8.data()[k] / 255.0f;
            }
            // Onto a class table by name, as `track --segmentation-model` maps them.
            std::vector<std::string> table;
            if (!classes_obj.is_none())
              for (const auto& c : classes_obj)
                table.push_back(py::isinstance<py::dict>(c)
                                    ? c.cast<py::dict>()["name"].cast<std::string>()
                                    : c.cast<std::string>());
            const auto to = table.empty() ? std::vector<std::uint32_t>{}
                                          : segmentation::map_classes(model.file(),
                                                                      model.info().classes, table);
            segmentation::Segmentation s;
            {
              py::gil_scoped_release release;
              s = model.predict(rgb, static_cast<std::uint32_t>(W), static_cast<std::uint32_t>(H));
              if (!table.empty())
                s = segmentation::remap(s, to, static_cast<std::uint32_t>(table.size()));
            }
            py::dict d;
            d["probabilities"] =
                to_numpy(std::move(s.probabilities), {static_cast<ssize_t>(s.class_count), H, W});
            d["labels"] = to_numpy(std::move(s.labels), {H, W});
            return d;
          },
          py::arg("rgb"), py::arg("classes") = py::none(),
          "rgb (H, W, 3) uint8 or float32 0-1 -> {probabilities (C, H, W) float32, labels (H, W) "
          "uint8}, channels in `classes` order; with `classes` (a class table, e.g. "
          "Dataset.classes, or names) mapped onto it by name")
      .def_property_readonly(
          "classes", [](const segmentation::SegmentationModel& m) { return m.info().classes; })
      .def_property_readonly(
          "architecture",
          [](const segmentation::SegmentationModel& m) { return m.info().architecture; })
      .def_property_readonly("input_size",
                             [](const segmentation::SegmentationModel& m) {
                               return std::make_pair(m.info().input_width, m.info().input_height);
                             })
      .def_property_readonly("mean",
                             [](const segmentation::SegmentationModel& m) { return m.info().mean; })
      .def_property_readonly("std",
                             [](const segmentation::SegmentationModel& m) { return m.info().std; })
      .def_property_readonly("backend", [](const segmentation::SegmentationModel& m) {
        return std::string(segmentation::backend_name(m.backend()));
      });

  m.def("synth", &synth_scene, py::arg("preset") = "tiny", py::arg("out") = py::none(),
        py::arg("segmentation") = "clean", py::arg("seed") = py::none(),
        py::arg("frames") = py::none(), py::arg("width") = py::none(),
        py::arg("height") = py::none(), py::arg("force") = false);
  m.def("synth_presets", [] { return synth::preset_names(); });
  m.def("evaluate", &evaluate, py::arg("gt"), py::arg("pred"), py::arg("near_boundary_px") = 10.0,
        py::arg("points") = py::none(), py::arg("include_first_frame") = false,
        py::arg("gt_key") = "gt", py::arg("pred_key") = "super",
        py::arg("gt_frame_ids") = py::none(), py::arg("pred_frame_ids") = py::none());
  m.def("render", &render, py::arg("surfels"), py::arg("camera"), py::arg("pose") = py::none(),
        py::arg("classes") = py::none(), py::arg("device") = py::none());
  m.def(
      "orbit_pose",
      [](const io::CameraInfo& camera, std::array<float, 3> target, float distance_m, float yaw_deg,
         float pitch_deg) {
        const auto v = tracker::RenderView::orbit(pipeline::intrinsics_of(camera),
                                                  {target[0], target[1], target[2]}, distance_m,
                                                  yaw_deg, pitch_deg);
        std::vector<double> m4(16, 0.0);
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) m4[4 * r + c] = v.rotation[c][r];
          m4[4 * r + 3] = v.translation[r];
        }
        m4[15] = 1;
        return to_numpy(std::move(m4), {4, 4});
      },
      py::arg("camera"), py::arg("target"), py::arg("distance_m"), py::arg("yaw_deg"),
      py::arg("pitch_deg") = 0.0f);
  m.def("depth_from_stereo", &depth_from_stereo, py::arg("left"), py::arg("right"),
        py::arg("calibration"), py::arg("num_disparities") = 128, py::arg("block_size") = 5,
        py::arg("lr_check") = true, py::arg("fill_holes_px") = 0);
}
