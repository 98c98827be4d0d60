// semsuper depth: depth maps (and disparity) from rectified or raw stereo pairs with OpenCV's
// semi-global matching; for a dataset or a bare pair of images.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <sstream>

#include "commands.h"
#include "progress.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json_writer.h"
#include "stereo_options.h"
#include "track_input.h"
#include "tracking.h"

namespace semsuper::tools {

std::vector<cli::Option> dataset_options();
io::DatasetOptions dataset_options_from(const cli::Args& args);

namespace {

namespace fs = std::filesystem;

std::string frame_name(std::int64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06lld", static_cast<long long>(id));
  return buf;
}

io::ImageF plane(std::uint32_t w, std::uint32_t h, std::vector<float> v) {
  return io::ImageF{w, h, 1, std::move(v)};
}

// Ground-truth disparity: float files (EXR, PFM, TIFF) in pixels; integer PNGs as their
// integer value times `scale` (Middlebury: 1 at full size; KITTI: 1/256).
std::vector<float> read_ground_truth(const fs::path& file, double scale, std::uint32_t w,
                                     std::uint32_t h) {
  io::ImageF img = io::read_image(file);
  if (img.width != w || img.height != h || img.channels != 1)
    throw io::IoError(file, "is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                                "x" + std::to_string(img.channels) + ", expected " +
                                std::to_string(w) + "x" + std::to_string(h) + " with 1 channel");
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".png") {
    bool eight_bit = true;
    for (float v : img.pixels)
      if (std::abs(v * 255.0f - std::round(v * 255.0f)) > 1e-3f) eight_bit = false;
    for (auto& v : img.pixels)
      v = static_cast<float>(std::round(v * (eight_bit ? 255.0f : 65535.0f)) * scale);
  } else {
    for (auto& v : img.pixels) v = static_cast<float>(v * scale);
  }
  return img.pixels;
}

void write_stats(io::JsonWriter& j, const stereo::DisparityStats& s) {
  const double n = static_cast<double>(std::max<std::size_t>(s.pixels, 1));
  j.key("valid_fraction").value(static_cast<double>(s.valid) / n);
  j.key("sgbm_invalid_fraction").value(static_cast<double>(s.sgbm_invalid) / n);
  j.key("lr_rejected_fraction").value(static_cast<double>(s.lr_rejected) / n);
  j.key("filled_fraction").value(static_cast<double>(s.filled) / n);
  j.key("match_ms").value(s.match_ms);
}

void write_params(io::JsonWriter& j, const stereo::SgbmParams& p) {
  j.key("sgbm").begin_object();
  j.key("num_disparities").value(p.num_disparities).key("min_disparity").value(p.min_disparity);
  j.key("block_size").value(p.block_size).key("p1").value(p.p1).key("p2").value(p.p2);
  j.key("uniqueness_ratio").value(p.uniqueness_ratio);
  j.key("speckle_window").value(p.speckle_window).key("speckle_range").value(p.speckle_range);
  j.key("mode").value(p.mode).key("lr_check").value(p.lr_check);
  j.key("lr_max_diff_px").value(static_cast<double>(p.lr_max_diff_px));
  j.key("fill_holes_px").value(p.fill_holes_px);
  j.key("min_depth_m").value(p.min_depth_m).key("max_depth_m").value(p.max_depth_m);
  j.end_object();
}

std::string disparity_ext(const cli::Args& args) {
  const auto f = args.get_or("disparity-format", "exr");
  if (f != "exr" && f != "pfm") throw cli::UsageError("--disparity-format takes exr or pfm");
  return "." + f;
}

int run_pair(const cli::Args& args, const fs::path& out) {
  const auto left_file = args.get("left"), right_file = args.get("right");
  if (!left_file || !right_file) throw cli::UsageError("a bare pair needs both --left and --right");
  const io::ImageF left = io::read_image(*left_file), right = io::read_image(*right_file);
  if (left.width != right.width || left.height != right.height)
    throw io::IoError(*right_file, "is " + std::to_string(right.width) + "x" +
                                       std::to_string(right.height) + ", the left image is " +
                                       std::to_string(left.width) + "x" +
                                       std::to_string(left.height));
  auto to_rgb = [](io::ImageF img) {  // drop alpha; grey stays grey
    if (img.channels == 1 || img.channels == 3) return img;
    io::ImageF o{img.width, img.height, 3, {}};
    for (std::size_t i = 0; i < std::size_t{img.width} * img.height; ++i)
      for (std::uint32_t c = 0; c < 3; ++c)
        o.pixels.push_back(img.pixels[i * img.channels + std::min(c, img.channels - 1)]);
    return o;
  };
  const auto files = calibration_files_from(args);
  stereo::StereoCalibration calibration;
  if (!files.empty())
    calibration = stereo::read_stereo_calibration(files, image_state_from(args),
                                                  std::pair{left.width, left.height});
  if (calibration.rectify)
    throw cli::UsageError(
        "a bare pair must be rectified; for raw images make a dataset folder (rgb/, right/, "
        "stereo.yml)");
  const stereo::StereoDepth matcher(calibration, sgbm_params_from(args));
  stereo::DisparityStats stats;
  const auto d = matcher.disparity(to_rgb(left), to_rgb(right), &stats);
  fs::create_directories(out);
  const auto ext = disparity_ext(args);
  io::write_image(out / ("disparity" + ext), plane(left.width, left.height, d), io::PixelType::f32);
  io::JsonWriter j;
  j.begin_object().key("left").value(*left_file).key("right").value(*right_file);
  write_params(j, matcher.params());
  write_stats(j, stats);
  std::printf(
      "semsuper depth: %ux%u pair, %.1f%% of pixels with a disparity (%.1f%% rejected by "
      "the left-right check), %.0f ms\n",
      left.width, left.height,
      100.0 * static_cast<double>(stats.valid) / static_cast<double>(stats.pixels),
      100.0 * static_cast<double>(stats.lr_rejected) / static_cast<double>(stats.pixels),
      stats.match_ms);
  if (!files.empty()) {
    io::write_image(out / "depth.exr",
                    plane(left.width, left.height, matcher.depth_from_disparity(d)));
    j.key("calibration").value(calibration.description);
    j.key("baseline_m").value(calibration.baseline_m).key("fx").value(calibration.left.fx);
  }
  if (const auto gt = args.get("ground-truth")) {
    const auto g =
        read_ground_truth(*gt, args.get_double("ground-truth-scale", 1.0), left.width, left.height);
    const auto s = stereo::score_disparity(d, g);
    j.key("ground_truth").begin_object().key("file").value(*gt);
    j.key("pixels").value(static_cast<std::uint64_t>(s.ground_truth));
    j.key("density").value(s.density).key("end_point_error_px").value(s.end_point_error);
    j.key("bad_1px").value(s.bad_1px).key("bad_3px").value(s.bad_3px).end_object();
    std::printf(
        "  against %s: end-point error %.2f px, %.1f%% off by > 3 px, %.1f%% off by > 1 "
        "px, over %.1f%% of its %zu known pixels\n",
        gt->c_str(), s.end_point_error, 100 * s.bad_3px, 100 * s.bad_1px, 100 * s.density,
        s.ground_truth);
  }
  j.end_object();
  io::write_text_file(out / "depth.json", j.str() + "\n");
  std::printf("  outputs in %s\n", out.c_str());
  return cli::kOk;
}

// The stereo frames `depth` reads: a dataset folder (rectified here when its pairs are raw) or a
// ROS bag (rectified on reading by its camera infos).
struct StereoFrames {
  std::string name, kind;  ///< the folder or bag; "dataset" or "bag" (depth.json's key)
  FrameSource source;
  stereo::StereoCalibration calibration;
  bool rectified_here = false;                ///< the images are rectified: DIR gets them too
  std::function<fs::path(std::size_t)> file;  ///< frame i's file, for messages
  std::shared_ptr<void> owner;
};

StereoFrames stereo_frames(const fs::path& input, const cli::Args& args) {
  StereoFrames in;
  in.name = input.string();
  if (is_bag_path(input)) {
    if (args.get("calibration"))
      throw cli::UsageError(
          "a bag's calibration is its camera infos (--camera FILE replaces them), not "
          "--calibration");
    auto b = open_stereo_bag(input, args);
    in.kind = "bag";
    in.source = std::move(b.source);
    in.calibration = std::move(b.calibration);
    in.rectified_here = b.rectified;
    in.file = [input](std::size_t) { return input; };
    return in;
  }
  auto sd = std::make_shared<stereo::StereoDataset>(stereo::open_stereo_dataset(
      input, dataset_options_from(args), calibration_files_from(args), image_state_from(args)));
  const io::Dataset* d = &sd->dataset;
  in.kind = "dataset";
  in.name = d->root().string();
  in.source.camera = d->camera();
  in.source.classes = d->classes();
  in.source.count = d->frame_count();
  in.source.load = [d](std::size_t i) { return d->load(i); };
  in.source.frame_id = [d](std::size_t i) { return d->frame_id(i); };
  in.calibration = sd->calibration;
  in.rectified_here = sd->calibration.rectify;
  in.file = [d](std::size_t i) { return d->rgb_file(i); };
  in.owner = sd;
  return in;
}

int run_depth(const cli::Args& args) {
  const auto out_opt = args.get("out");
  if (!out_opt) throw cli::UsageError("--out DIR is required");
  const fs::path out = *out_opt;
  if (args.positionals().empty()) return run_pair(args, out);
  if (args.positionals().size() != 1 || args.get("left") || args.get("right"))
    throw cli::UsageError("give a dataset folder or bag, or --left and --right, not both");
  const auto in = stereo_frames(args.positionals()[0], args);
  const auto& src = in.source;
  const stereo::StereoDepth matcher(in.calibration, sgbm_params_from(args));
  const bool write_disparity = args.flag("disparity");
  const auto ext = disparity_ext(args);
  const std::size_t limit = std::min<std::size_t>(
      src.count,
      static_cast<std::size_t>(args.get_int("frames", static_cast<long long>(src.count))));
  const auto& cam = src.camera;
  std::printf("semsuper depth: %s, %zu frames, %ux%u, %s\n", in.name.c_str(), limit, cam.width,
              cam.height, in.calibration.description.c_str());
  io::write_camera_json(out / "camera.json", cam);
  io::JsonWriter j;
  j.begin_object().key(in.kind).value(in.name);
  j.key("calibration").value(in.calibration.description);
  j.key("baseline_m").value(in.calibration.baseline_m).key("fx").value(in.calibration.left.fx);
  j.key("rectified_here").value(in.rectified_here);
  write_params(j, matcher.params());
  j.key("frames").begin_array();
  Progress progress("depth", static_cast<std::uint32_t>(limit));
  std::vector<double> valid, ms;
  for (std::size_t i = 0; i < limit; ++i) {
    io::Frame f = src.load(i);
    stereo::DisparityStats stats;
    const auto d = matcher.process(f, src.classes, in.file(i), &stats);
    const std::string id = frame_name(f.id);
    io::write_image(out / "depth" / (id + ".exr"), plane(cam.width, cam.height, f.depth_m));
    if (write_disparity)
      io::write_image(out / "disparity" / (id + ext), plane(cam.width, cam.height, d),
                      io::PixelType::f32);
    if (in.rectified_here) {  // the rectified images, so DIR is a dataset of its own
      io::write_image(out / "rgb" / (id + ".png"), f.rgb);
      io::write_image(out / "right" / (id + ".png"), *f.right);
      if (!f.labels.empty()) {
        io::ImageF labels{cam.width, cam.height, 1, {}};
        for (auto l : f.labels) labels.pixels.push_back(static_cast<float>(l) / 255.0f);
        io::write_image(out / "semantics" / (id + ".png"), labels, io::PixelType::u8);
      }
      if (!f.mask.empty()) {
        io::ImageF mask{cam.width, cam.height, 1, {}};
        for (auto m : f.mask) mask.pixels.push_back(m ? 1.0f : 0.0f);
        io::write_image(out / "mask" / (id + ".png"), mask, io::PixelType::u8);
      }
    }
    j.begin_object().key("id").value(static_cast<std::int64_t>(f.id));
    write_stats(j, stats);
    j.end_object();
    valid.push_back(static_cast<double>(stats.valid) / static_cast<double>(stats.pixels));
    ms.push_back(stats.match_ms);
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  j.end_array().end_object();
  if (in.rectified_here) io::write_class_table(out / "classes.json", src.classes);
  io::write_text_file(out / "depth.json", j.str() + "\n");
  std::sort(valid.begin(), valid.end());
  std::sort(ms.begin(), ms.end());
  if (!valid.empty())
    std::printf("  median %.1f%% of pixels with depth, %.0f ms per frame; outputs in %s\n",
                100 * valid[valid.size() / 2], ms[ms.size() / 2], out.c_str());
  return cli::kOk;
}

}  // namespace

Command depth_command() {
  auto options = dataset_options();
  for (auto& o : stereo_options()) options.push_back(o);
  // A bag's stereo topics (its depth, joint and track options do not apply).
  for (auto& o : bag_options())
    if (o.name != "depth-topic" && o.name != "joints-topic" && o.name != "kinematics" &&
        o.name != "tracks")
      options.push_back(o);
  options.push_back({"out", "DIR", "output folder (required)", ""});
  options.push_back({"left", "FILE", "bare pair: the left rectified image", ""});
  options.push_back({"right", "FILE", "bare pair: the right rectified image", ""});
  options.push_back({"disparity", "", "also write the left-referenced disparity per frame", ""});
  options.push_back(
      {"disparity-format", "exr|pfm", "disparity files: float px, 0 = invalid", "exr"});
  options.push_back({"frames", "N", "only the first N frames", "all"});
  options.push_back({"ground-truth", "FILE",
                     "bare pair: score against a ground-truth disparity "
                     "(PNG integer x scale, or float EXR/PFM; 0 = unknown)",
                     ""});
  options.push_back({"ground-truth-scale", "S",
                     "px per integer unit of a PNG ground truth "
                     "(Middlebury full size 1, KITTI 1/256)",
                     "1"});
  return {{"depth", "depth maps from stereo pairs (OpenCV SGBM, left-right check)",
           "semsuper depth DATA|RECORDING.bag --out DIR [options]\n       semsuper depth --left "
           "L.png --right "
           "R.png --out DIR [--calibration FILE] [--ground-truth GT.png]",
           "DATA: a dataset with right images (right/<frame>.png, or Python-SuPer's *-right.png) "
           "and a calibration: stereo.yml (or .yaml/.xml/.json, or intrinsics.yml + "
           "extrinsics.yml from OpenCV's stereo_calib) in the dataset, --calibration, or "
           "baseline_m in camera.json for rectified images. Writes DIR/depth/<frame>.exr (metres, "
           "0 = invalid), DIR/camera.json (the rectified left camera) and DIR/depth.json (per "
           "frame: valid fraction, left-right rejections, time). Raw pairs are rectified first "
           "and DIR then also holds the rectified rgb/, right/, semantics/ and mask/, so it is a "
           "dataset of its own (ground-truth tracks are not transformed). Pixels of tool-role "
           "classes and masked pixels get no depth. RECORDING.bag: a ROS 1 bag with a right "
           "image topic and camera infos, its frames matched (and rectified by the camera "
           "infos) as `track` reads them, the baseline from the right camera info's P "
           "(docs/ros.md); DIR holds the rectified rgb/ and right/ too when they were "
           "rectified.\n\nA bare pair (--left/--right, rectified) "
           "writes DIR/disparity.exr and, with a calibration, DIR/depth.exr; --ground-truth "
           "scores it (end-point error, fraction off by more than 3 px). Calibration units: "
           "pixels for intrinsics; T, P2, Q and baseline in metres unless the file says "
           "translation_unit: mm (or cm); baseline_m always metres.",
           options, 1},
          run_depth};
}

}  // namespace semsuper::tools
