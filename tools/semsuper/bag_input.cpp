// ROS 1 bags as `semsuper track` / `check` / `convert` input (SEMSUPER_ROS): the options, and
// the bag's frame source (semsuper::rosio, bag_source.h) with stereo depth from the camera
// infos' projection matrices and the tool stage from the joint state topics.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "progress.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/npy.h"
#include "semsuper/io/tracks.h"
#include "semsuper/rosio/bag.h"
#include "semsuper/rosio/bag_source.h"
#include "semsuper/tool/kinematics.h"
#include "semsuper/tool/tool_model.h"
#include "track_input.h"

namespace semsuper::tools {

namespace fs = std::filesystem;

bool ros_support() {
  return true;
}

std::vector<cli::Option> bag_options() {
  const rosio::Topics t;
  std::string joints;
  for (const auto& j : t.joints) joints += (joints.empty() ? "" : ",") + j;
  const rosio::RecordingOptions o;
  return {
      {"left-topic", "TOPIC",
       "ROS bag: left image (sensor_msgs/Image or CompressedImage; TOPIC/compressed is used when "
       "TOPIC is absent); every left image is a frame",
       t.left},
      {"right-topic", "TOPIC", "ROS bag: right image (stereo depth when there is no depth topic)",
       t.right},
      {"camera-info-topic", "TOPIC", "ROS bag: the left camera info (K, D, R, P)", t.left_info},
      {"right-camera-info-topic", "TOPIC",
       "ROS bag: the right camera info (its P gives the baseline)", t.right_info},
      {"depth-topic", "TOPIC",
       "ROS bag: depth image (32FC1 metres or 16UC1 mm; TOPIC/compressedDepth, "
       "image_transport's depth codec, is used when TOPIC is absent), used when present",
       t.depth},
      {"segmentation-topic", "TOPIC",
       "ROS bag: segmentation (class ids mono8 / mono16, or scores 32FC<classes>), used when "
       "present",
       t.segmentation},
      {"joints-topic", "LIST",
       "ROS bag: sensor_msgs/JointState topics (comma-separated, merged by joint name), used when "
       "present",
       joints},
      {"sync-tolerance", "S",
       "ROS bag: a message matches a left image when their header stamps differ by at most S "
       "seconds; a frame lacking a used image topic is dropped and reported",
       "0.015"},
      {"rectify", "auto|on|off",
       "ROS bag: undistort and rectify the images by the camera infos (auto: when D or R say so)",
       "auto"},
      {"classes", "FILE", "ROS bag: the class table (classes.json) of the segmentation",
       "background, tissue, tool"},
      {"kinematics", "DIR",
       "ROS bag: tool.yaml and hand_eye.json (docs/formats.md) for tool tracking from the joint "
       "states",
       ""},
      {"tracks", "FILE",
       "ROS bag: ground-truth tracks (any track form) whose frame ids are the bag's (left images "
       "in stamp order, from 0)",
       ""}};
}

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

rosio::RecordingOptions recording_options(const cli::Args& args) {
  rosio::RecordingOptions o;
  auto& t = o.topics;
  const auto topic = [&](const char* option, std::string& name) {
    if (const auto v = args.get(option)) {
      name = *v;
      if (!v->empty()) t.given.push_back(*v);
    }
  };
  topic("left-topic", t.left);
  topic("right-topic", t.right);
  topic("camera-info-topic", t.left_info);
  topic("right-camera-info-topic", t.right_info);
  topic("depth-topic", t.depth);
  topic("segmentation-topic", t.segmentation);
  if (const auto v = args.get("joints-topic")) {
    t.joints = split(*v);
    for (const auto& j : t.joints) t.given.push_back(j);
  }
  o.tolerance_s = args.get_double("sync-tolerance", o.tolerance_s);
  if (!(o.tolerance_s > 0)) throw cli::UsageError("--sync-tolerance must be positive");
  o.rectify = args.get_or("rectify", "auto");
  if (o.rectify != "auto" && o.rectify != "on" && o.rectify != "off")
    throw cli::UsageError("--rectify takes auto, on or off");
  if (const auto c = args.get("camera")) o.camera = io::read_camera_file(*c);
  if (const auto c = args.get("classes")) o.classes = io::read_class_table(*c);
  return o;
}

void print_reports(const rosio::BagRecording& r, std::FILE* out) {
  for (const auto& line : rosio::match_report_lines(r)) std::fprintf(out, "%s\n", line.c_str());
}

// The stereo calibration of a recording's camera infos (its images are rectified on reading, so
// the matcher rectifies nothing).
stereo::StereoCalibration bag_calibration(const rosio::BagRecording& r, const fs::path& bag) {
  if (!r.has_right())
    throw io::IoError(bag, r.has_depth() ? "--depth stereo needs a right image topic"
                                         : "has no depth topic and no right image topic for "
                                           "stereo depth");
  if (!r.camera().baseline_m)
    throw io::IoError(bag,
                      "has right images but no baseline (no right camera info; or give "
                      "--camera FILE with baseline_m)");
  auto calib = stereo::calibration_from_camera(r.camera(), bag);
  calib.disparity_offset_px = r.disparity_offset_px();
  calib.description = "the camera infos' projection matrices, baseline " +
                      std::to_string(*r.camera().baseline_m * 1000.0) + " mm";
  return calib;
}

void print_match(const rosio::BagRecording& r, const fs::path& bag, const cli::Args& args) {
  std::printf("semsuper: %s: %zu left images, %zu frames matched within %.3f s, %zu dropped%s\n",
              bag.c_str(), r.left_messages(), r.frame_count(),
              args.get_double("sync-tolerance", 0.015), r.dropped_frames(),
              r.rectified() ? "; images rectified by the camera infos" : "");
  print_reports(r, stdout);
}

}  // namespace

TrackInput open_bag_input(const fs::path& bag, const cli::Args& args,
                          const stereo::SgbmParams& sgbm, const std::string& depth_mode) {
  auto recording = std::make_shared<const rosio::BagRecording>(
      rosio::BagRecording::open(bag, recording_options(args)));
  const auto& r = *recording;
  TrackInput in;
  in.name = bag.string();
  in.source = rosio::bag_frame_source(recording);
  const bool stereo = depth_mode == "stereo" || (depth_mode == "auto" && !r.has_depth());
  if (stereo) {  // depth from the pairs as each frame is read
    auto calib = bag_calibration(r, bag);
    in.stereo = calib.description;
    auto matcher = std::make_shared<stereo::StereoDepth>(std::move(calib), sgbm);
    in.source.load = [load = in.source.load, matcher, recording](std::size_t i) {
      io::Frame f = load(i);
      matcher->process(f, recording->classes(), recording->file());
      return f;
    };
  } else if (!r.has_depth()) {
    throw io::IoError(bag, "--depth dataset: the bag has no depth topic");
  }
  if (const auto t = args.get("tracks")) in.source.ground_truth = rosio::bag_ground_truth(r, *t);
  if (const auto k = args.get("kinematics"))
    in.tool_run.emplace(rosio::bag_kinematics(r, *k), r.camera(), r.classes(),
                        tool_params_from(args));
  print_match(r, bag, args);
  return in;
}

StereoBagInput open_stereo_bag(const fs::path& bag, const cli::Args& args) {
  auto owner = std::make_shared<const rosio::BagRecording>(
      rosio::BagRecording::open(bag, recording_options(args)));
  const auto& r = *owner;
  if (!r.has_right())
    throw io::IoError(bag, "has no right image topic " +
                               args.get_or("right-topic", rosio::Topics{}.right) +
                               " (stereo depth needs pairs; name it with --right-topic)");
  StereoBagInput in;
  in.calibration = bag_calibration(r, bag);
  in.rectified = r.rectified();
  in.source = rosio::bag_frame_source(owner);
  print_match(r, bag, args);
  return in;
}

int check_bag(const fs::path& bag, const cli::Args& args) {
  const auto r = rosio::BagRecording::open(bag, recording_options(args));
  const auto& c = r.camera();
  std::printf("bag          %s\n", bag.c_str());
  for (const auto& u : r.topics())
    std::printf("topic        %-14s %s (%s%s)\n", u.role.c_str(), u.topic.c_str(), u.type.c_str(),
                u.messages ? (", " + std::to_string(u.messages) + " messages").c_str() : "");
  std::printf("camera       %ux%u, fx %.3f fy %.3f cx %.3f cy %.3f%s%s\n", c.width, c.height, c.fx,
              c.fy, c.cx, c.cy,
              c.baseline_m ? (", baseline " + std::to_string(*c.baseline_m) + " m").c_str() : "",
              r.rectified() ? ", rectified on reading" : "");
  std::printf("frames       %zu matched of %zu left images (ids %lld..%lld), %zu dropped\n",
              r.frame_count(), r.left_messages(), static_cast<long long>(r.frame_id(0)),
              static_cast<long long>(r.frame_id(r.frame_count() - 1)), r.dropped_frames());
  print_reports(r, stdout);
  const std::size_t limit =
      static_cast<std::size_t>(args.get_int("frames", static_cast<long long>(r.frame_count())));
  const std::size_t n = std::min(limit, r.frame_count());
  Progress progress("check", static_cast<std::uint32_t>(n));
  std::size_t with_joints = 0;
  for (std::size_t i = 0; i < n; ++i) {
    (void)r.load(i);
    with_joints += !r.joints(i).empty();
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  std::printf("depth        %s\nsemantics    %s\nright images %s\njoints       %s\n",
              r.has_depth() ? "yes (topic)" : "none", r.has_segmentation() ? "yes" : "none",
              r.has_right() ? "yes" : "none",
              r.has_joints()
                  ? (std::to_string(with_joints) + " of " + std::to_string(n) + " frames").c_str()
                  : "none");
  std::printf("ok\n");
  return cli::kOk;
}

int convert_bag(const fs::path& bag, const cli::Args& args) {
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const fs::path dir = *out;
  const auto r = rosio::BagRecording::open(bag, recording_options(args));
  std::error_code ec;
  if (fs::exists(dir / "rgb", ec) && !args.flag("force"))
    throw cli::UsageError("output folder " + dir.string() +
                          " holds a dataset (rgb/); use --force to replace it");
  for (const char* sub : {"rgb", "right", "depth", "semantics", "kinematics"})
    fs::remove_all(dir / sub, ec);
  fs::create_directories(dir / "rgb", ec);
  if (ec) throw io::IoError(dir, "cannot create the output folder: " + ec.message());
  if (r.has_right()) fs::create_directories(dir / "right");
  if (r.has_depth()) fs::create_directories(dir / "depth");
  if (r.has_segmentation()) fs::create_directories(dir / "semantics");
  io::write_camera_json(dir / "camera.json", r.camera());
  io::write_class_table(dir / "classes.json", r.classes());
  const auto C = static_cast<std::uint32_t>(r.classes().size());
  const auto& cam = r.camera();
  Progress progress("convert", static_cast<std::uint32_t>(r.frame_count()));
  std::string joints_csv;
  // With a tool model, its joints alone (joints.csv holds no other column).
  auto names = r.joint_names();
  if (const auto k = args.get("kinematics"))
    names = rosio::bag_kinematics(r, *k).readings.joint_names;
  if (!names.empty()) {
    joints_csv = "frame";
    for (const auto& n : names) joints_csv += "," + n;
    joints_csv += "\n";
  }
  std::size_t joint_rows = 0;
  for (std::size_t i = 0; i < r.frame_count(); ++i) {
    const auto f = r.load(i);
    const std::string id = std::to_string(f.id);
    io::write_image(dir / "rgb" / (id + ".png"), f.rgb, io::PixelType::u8);
    if (f.right) io::write_image(dir / "right" / (id + ".png"), *f.right, io::PixelType::u8);
    if (r.has_depth()) {
      io::ImageF d{cam.width, cam.height, 1, f.depth_m};
      io::write_image(dir / "depth" / (id + ".exr"), d, io::PixelType::f32);
    }
    if (r.has_segmentation())
      io::write_npy(dir / "semantics" / (id + ".npy"),
                    io::make_float_array({C, cam.height, cam.width}, f.probabilities));
    if (!names.empty()) {
      const auto j = r.joints(i);
      const bool finite = std::all_of(names.begin(), names.end(), [&](const std::string& n) {
        const auto it = j.find(n);
        return it == j.end() || std::isfinite(it->second);
      });
      if (j.size() >= names.size() && finite) {
        std::string row = id;
        char buf[40];
        for (const auto& n : names) {
          std::snprintf(buf, sizeof buf, ",%.17g", j.at(n));
          row += buf;
        }
        joints_csv += row + "\n";
        ++joint_rows;
      }
    }
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  std::string extras;
  if (!names.empty() && joint_rows) {
    fs::create_directories(dir / "kinematics");
    io::write_text_file(dir / "kinematics" / "joints.csv", joints_csv);
    extras += ", kinematics/joints.csv (" + std::to_string(joint_rows) + " frames)";
    if (const auto k = args.get("kinematics")) {
      for (const char* name : {"tool.yaml", "tool.yml", "tool.json", "hand_eye.json"})
        if (fs::exists(fs::path(*k) / name))
          fs::copy_file(fs::path(*k) / name, dir / "kinematics" / name,
                        fs::copy_options::overwrite_existing);
    }
  }
  if (const auto t = args.get("tracks")) {
    io::write_tracks_json(dir / "tracks.json", rosio::bag_ground_truth(r, *t));
    extras += ", tracks.json";
  }
  std::printf("semsuper convert: %s -> %s: %zu frames (%zu dropped)%s%s%s%s\n", bag.c_str(),
              dir.c_str(), r.frame_count(), r.dropped_frames(), r.has_right() ? ", right/" : "",
              r.has_depth() ? ", depth/" : "", r.has_segmentation() ? ", semantics/" : "",
              extras.c_str());
  print_reports(r, stdout);
  return cli::kOk;
}

}  // namespace semsuper::tools
