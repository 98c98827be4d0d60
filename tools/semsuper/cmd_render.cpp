// semsuper render: draw a saved surfel model (a `track` output folder or a PLY) from the tracking
// camera and along an orbit of virtual cameras, as image sequences and a video.
#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>

#include "commands.h"
#include "progress.h"
#include "render_output.h"
#include "semsuper/io/error.h"
#include "semsuper/io/ply.h"

namespace semsuper::tools {

namespace {

namespace fs = std::filesystem;

int run_render(const cli::Args& args) {
  if (args.positionals().size() != 1)
    throw cli::UsageError("expected a track output folder or a model .ply");
  const auto out_opt = args.get("out");
  if (!out_opt) throw cli::UsageError("--out DIR is required");
  const fs::path out = *out_opt;
  fs::path model = args.positionals()[0], run_dir = model.parent_path();
  if (fs::is_directory(model)) {
    run_dir = model;
    model = model / "surfels.ply";
  }
  const fs::path camera_file =
      args.get("camera") ? fs::path(*args.get("camera")) : run_dir / "camera.json";
  if (!fs::exists(camera_file))
    throw io::IoError(camera_file, "no camera file for the model (give --camera FILE)");
  const auto camera = io::read_camera_file(camera_file);
  io::ClassTable classes;
  const fs::path classes_file =
      args.get("classes") ? fs::path(*args.get("classes")) : run_dir / "classes.json";
  if (fs::exists(classes_file)) classes = io::read_class_table(classes_file);
  tracker::SurfelArrays surfels;
  try {
    surfels = from_cloud(io::read_ply(model));
  } catch (const io::IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw io::IoError(model, e.what());
  }
  if (surfels.size() == 0) throw io::IoError(model, "holds no surfels");

  const auto frames = args.get_int("orbit-frames", 36);
  if (frames < 0 || frames > 3600) throw cli::UsageError("--orbit-frames must be in 0..3600");
  const float yaw_range = static_cast<float>(args.get_double("orbit-yaw", 40.0));
  const float pitch = static_cast<float>(args.get_double("orbit-pitch", 20.0));
  if (std::abs(pitch) >= 89.0f) throw cli::UsageError("--orbit-pitch must be within +-89");
  const bool video = args.get_or("video", "on") == "on";

  engine::Context context(context_options(args));
  const auto cam = intrinsics_of(camera);
  const auto palette = palette_of(classes);
  tracker::SplatRenderer renderer(context, camera.width, camera.height);
  std::printf("semsuper render: %s, %zu surfels, %ux%u, device %s\n", model.c_str(), surfels.size(),
              camera.width, camera.height, context.info().name.c_str());
  write_render_channels(out / "view", "tracking", renderer.render(surfels, {cam}, palette));

  glm::dvec3 c(0);
  for (const auto& p : surfels.positions) c += glm::dvec3(p);
  const glm::vec3 target(c / static_cast<double>(surfels.size()));
  VideoSink semantic_video(out / "orbit-semantic.mp4", 24.0),
      colour_video(out / "orbit-colour.mp4", 24.0);
  Progress progress("render", static_cast<std::uint32_t>(frames));
  for (long long k = 0; k < frames; ++k) {
    // Out to +yaw, back through 0 to -yaw and home: a loop that starts at the tracking view.
    const double t = static_cast<double>(k) / static_cast<double>(frames);
    const float yaw = yaw_range * static_cast<float>(std::sin(2 * M_PI * t));
    const float tilt = pitch * static_cast<float>(0.5 - 0.5 * std::cos(2 * M_PI * t));
    const auto view = tracker::RenderView::orbit(cam, target, glm::length(target), yaw, tilt);
    const auto img = renderer.render(surfels, view, palette);
    char name[32];
    std::snprintf(name, sizeof name, "%04lld.png", k);
    const auto semantic = semantic_of(img), colour = colour_of(img);
    io::write_image(out / "orbit" / "semantic" / name, semantic);
    io::write_image(out / "orbit" / "colour" / name, colour);
    if (video) {
      semantic_video.add(semantic);
      colour_video.add(colour);
    }
    progress.update(static_cast<std::uint32_t>(k + 1));
  }
  const bool videos = semantic_video.close() && colour_video.close();
  std::printf(
      "  outputs in %s: view/tracking-{colour,semantic,normal,label}.png, "
      "-{depth,confidence,index}.exr; orbit/{semantic,colour}/ (%lld frames)%s\n",
      out.c_str(), frames, videos ? ", orbit-semantic.mp4, orbit-colour.mp4" : "");
  return cli::kOk;
}

}  // namespace

Command render_command() {
  std::vector<cli::Option> options = {
      {"out", "DIR", "output folder (required)", ""},
      {"camera", "FILE", "camera file", "camera.json next to the model"},
      {"classes", "FILE", "class table (palette)", "classes.json next to the model"},
      {"orbit-frames", "N", "frames of the orbit around the model (0: none)", "36"},
      {"orbit-yaw", "DEG", "how far the orbit turns each way", "40"},
      {"orbit-pitch", "DEG", "how far it tilts at its widest", "20"},
      {"video", "on|off", "also write the orbit as MP4", "on"}};
  for (auto& o : cli::device_options()) options.push_back(o);
  return {{"render", "render a saved surfel model (track output or PLY) as images and video",
           "semsuper render RUN_DIR|MODEL.ply --out DIR [options]",
           "Draws every surfel as an oriented disc with its radius (GPU splatting, depth-tested, "
           "deterministic) from the tracking camera - every channel: colour, semantic colour "
           "(the class table's palette), normals, labels as PNG; depth, confidence and surfel "
           "index as EXR - and from an orbit of virtual cameras around the model (PNG "
           "sequences and MP4). RUN_DIR is a `semsuper track` output folder (surfels.ply, "
           "camera.json, classes.json). To render every frame of a run, use `semsuper track "
           "--render`.",
           options, 1},
          run_render};
}

}  // namespace semsuper::tools
