// semsuper check: open a dataset and read every frame, reporting what is there (or the first
// problem, naming the file). semsuper convert-tracks: any readable track form -> native JSON/CSV.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

#include "commands.h"
#include "progress.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/error.h"
#include "semsuper/io/tracks.h"
#include "stereo_options.h"
#include "track_input.h"

namespace semsuper::tools {

// The dataset options, generated from io's table: dataset_options.cpp.
std::vector<cli::Option> dataset_options();

bool is_bag_path(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  char head[13] = {};
  in.read(head, sizeof head);
  // A file named .bag that is not one is a bag all the same: the reader says what is wrong.
  return (in.gcount() == sizeof head && std::memcmp(head, "#ROSBAG V2.0\n", sizeof head) == 0) ||
         path.extension() == ".bag";
}

namespace {

int run_check(const cli::Args& args) {
  if (args.positionals().size() != 1) throw cli::UsageError("expected one dataset folder or bag");
  if (is_bag_path(args.positionals()[0])) return check_bag(args.positionals()[0], args);
  const auto depth_mode = args.get_or("depth", "auto");
  if (depth_mode != "auto" && depth_mode != "dataset" && depth_mode != "stereo")
    throw cli::UsageError("--depth takes auto, dataset or stereo");
  // The folder exactly as track opens it: what track refuses, check refuses, with the same line.
  const TrackInput input =
      open_folder_input(args.positionals()[0], args, sgbm_params_from(args), depth_mode);
  const io::Dataset& d = *input.dataset;
  const auto& c = d.camera();
  const bool stereo = !input.stereo.empty();
  std::printf("dataset      %s (%s layout)\n", d.root().c_str(),
              d.layout() == io::DatasetLayout::native ? "native" : "Python-SuPer");
  std::printf("camera       %ux%u, fx %.3f fy %.3f cx %.3f cy %.3f\n", c.width, c.height, c.fx,
              c.fy, c.cx, c.cy);
  std::printf("frames       %zu (ids %lld..%lld)\n", d.frame_count(),
              static_cast<long long>(d.frame_id(0)),
              static_cast<long long>(d.frame_id(d.frame_count() - 1)));
  std::printf("classes     ");
  for (const auto& k : d.classes().classes)
    std::printf(" %u:%s(%s)", k.id, k.name.c_str(), io::role_name(k.role));
  std::printf("\n");
  const std::size_t limit =
      static_cast<std::size_t>(args.get_int("frames", static_cast<long long>(d.frame_count())));
  Progress progress("check", static_cast<std::uint32_t>(std::min(limit, d.frame_count())));
  float zmin = std::numeric_limits<float>::infinity(), zmax = 0;
  std::size_t missing = 0, pixels = 0;
  bool semantics = false, masks = false;
  for (std::size_t i = 0; i < std::min(limit, d.frame_count()); ++i) {
    const auto f = input.source.load(i);  // with stereo depth as track computes it
    for (float z : f.depth_m) {
      ++pixels;
      if (z <= 0) {
        ++missing;
        continue;
      }
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
    }
    semantics = semantics || f.class_count > 0;
    masks = masks || !f.mask.empty();
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  if (stereo) std::printf("depth        from stereo (as track): %s\n", input.stereo.c_str());
  if (missing == pixels) {  // nothing to track
    std::printf("depth        none valid (every pixel 0 = missing)\n");
    std::fflush(stdout);
    throw io::IoError(d.root(),
                      "no valid depth in " +
                          std::string(limit < d.frame_count() ? "the frames read" : "any frame") +
                          (stereo ? " from stereo" : "") + ": every pixel is 0 (missing)");
  }
  std::printf("depth        %.4f..%.4f m, %.1f%% missing\n", zmin, zmax,
              pixels ? 100.0 * static_cast<double>(missing) / static_cast<double>(pixels) : 0.0);
  std::printf("semantics    %s\nmasks        %s\nright images %s\n", semantics ? "yes" : "none",
              masks ? "yes" : "none", d.has_right_images() ? "yes" : "none");
  if (input.tool_run)
    std::printf("tool         kinematics/: %s, tracked by track and tools\n",
                input.tool_run->kinematics().model.name.c_str());
  if (d.tracks_file()) {
    const auto t = d.read_ground_truth();
    std::size_t vis = 0;
    for (const auto& e : t.entries) vis += e.visible;
    std::printf("tracks       %s: %zu points over %zu labelled frames, %zu visible entries\n",
                d.tracks_file()->c_str(), t.point_count, t.frame_ids.size(), vis);
  }
  std::printf("ok\n");
  return cli::kOk;
}

int run_convert_tracks(const cli::Args& args) {
  if (args.positionals().size() != 2) throw cli::UsageError("expected IN and OUT");
  io::TrackReadOptions o;
  o.key = args.get_or("key", "gt");
  if (const auto f = args.get("frame-ids")) o.frame_ids_file = *f;
  const auto t = io::read_tracks(args.positionals()[0], o);
  io::write_tracks(args.positionals()[1], t);
  std::printf("%zu points x %zu frames -> %s\n", t.point_count, t.frame_ids.size(),
              args.positionals()[1].c_str());
  return cli::kOk;
}

}  // namespace

int run_convert(const cli::Args& args) {
  if (args.positionals().size() != 1) throw cli::UsageError("expected one ROS bag");
  const std::filesystem::path in = args.positionals()[0];
  if (!is_bag_path(in))
    throw io::IoError(in, "is not a ROS bag (convert reads bags; folders are tracked as they are)");
  return convert_bag(in, args);
}

Command convert_command() {
  auto options = bag_options();
  options.insert(options.begin(),
                 {{"out", "DIR", "the native dataset folder to write", ""},
                  {"force", "", "replace a dataset --out already holds", ""},
                  {"camera", "FILE", "camera file instead of the camera infos", ""}});
  return {{"convert", "write a ROS bag's frames as a native dataset folder",
           "semsuper convert RECORDING.bag --out DIR [options]",
           "Matches the bag's topics into frames as track does and writes the native layout "
           "(docs/formats.md): rgb/, right/, depth/ (EXR metres), semantics/ (.npy "
           "probabilities), camera.json (with the baseline of the right camera info), "
           "classes.json, kinematics/joints.csv (with --kinematics DIR also its tool model and "
           "hand-eye), tracks.json (--tracks). Frame ids are the bag's.",
           options, 1},
          run_convert};
}

Command check_command() {
  auto options = dataset_options();
  options.push_back({"frames", "N", "read only the first N frames", "all"});
  // What track reads a folder with, so check opens it the same way (open_folder_input).
  options.push_back({"depth", "auto|dataset|stereo",
                     "depth maps from the dataset, or by stereo matching, as track", "auto"});
  for (auto& o : stereo_options()) options.push_back(o);
  for (auto& o : tool_options()) options.push_back(o);
  for (auto& o : bag_options()) options.push_back(o);
  return {{"check", "open a dataset or ROS bag, read every frame and report what it holds",
           "semsuper check DATA|RECORDING.bag [options]",
           "Opens the folder as track does (depth maps, or stereo depth when it has right images "
           "and no depth; the kinematics) and reads the camera, class table, every frame's "
           "modalities and the tracks. What track refuses, check refuses: the first problem is "
           "one line naming the file and what is wrong (exit 1).",
           options, 1},
          run_check};
}

Command convert_tracks_command() {
  return {
      {"convert-tracks",
       "convert tracks between formats (native JSON/CSV, pickled .npy, (F,P,2) .npy, VIA)",
       "semsuper convert-tracks IN OUT.json|OUT.csv [--key gt] [--frame-ids FILE.npy]",
       "Reads any supported track form and writes the native JSON or CSV (by OUT's extension).",
       {{"key", "KEY", "pickled-dict .npy: which entry ('gt', or another tracker's results)", "gt"},
        {"frame-ids", "FILE", "(F,P,2) .npy: the frame ids of its F rows", "0..F-1"}},
       2},
      run_convert_tracks};
}

}  // namespace semsuper::tools
