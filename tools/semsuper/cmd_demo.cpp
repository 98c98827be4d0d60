// semsuper demo, end to end: (1) a generated depth frame of a tissue-like surface through the GPU
// preprocessing, checked against the CPU references; (2) a synthetic deforming scene written as
// a dataset, tracked, rendered and evaluated.
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <sstream>

#include "commands.h"
#include "evaluation_output.h"
#include "progress.h"
#include "render_output.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/context.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/ply.h"
#include "semsuper/synth/synth.h"
#include "semsuper/tracker/preprocess.h"
#include "tracking.h"

namespace semsuper::tools {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// A tissue-like depth map (metres): a tilted, gently folded surface 8-12 cm from the camera with
// a bulge, depth noise growing with depth, a tool-shaped hole, speckle holes (NaN) and a
// background band beyond the depth range.
std::vector<float> make_depth(const tracker::CameraIntrinsics& cam, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<float> depth(std::size_t{cam.width} * cam.height);
  const float w = static_cast<float>(cam.width), h = static_cast<float>(cam.height);
  for (std::uint32_t v = 0; v < cam.height; ++v)
    for (std::uint32_t u = 0; u < cam.width; ++u) {
      const float x = static_cast<float>(u) / w, y = static_cast<float>(v) / h;
      float z = 0.09f + 0.02f * y + 0.004f * std::sin(9.0f * x) * std::cos(7.0f * y);
      const float bx = x - 0.6f, by = y - 0.45f;
      z -= 0.012f * std::exp(-(bx * bx + by * by) / 0.02f);
      z += 0.00005f * (z / 0.1f) * (z / 0.1f) * noise(rng);
      // The tool: a diagonal shaft from the top-right corner; no depth there.
      const float shaft = std::abs((x - 1.0f) * 0.6f + (y - 0.0f) * 0.8f);
      if (shaft < 0.05f && x > 0.55f) z = 0.0f;
      if (y > 0.93f) z = 0.5f;  // far background, outside the default range
      depth[std::size_t{v} * cam.width + u] = z;
    }
  for (int k = 0; k < 40; ++k) {  // specular highlights: holes without depth
    const float cu = uniform(rng) * w, cv = uniform(rng) * h, r = 2.0f + 6.0f * uniform(rng);
    for (std::uint32_t v = 0; v < cam.height; ++v)
      for (std::uint32_t u = 0; u < cam.width; ++u)
        if (std::hypot(static_cast<float>(u) - cu, static_cast<float>(v) - cv) < r)
          depth[std::size_t{v} * cam.width + u] = std::nanf("");
  }
  return depth;
}

io::ImageF to_image(const std::vector<glm::vec4>& texels, std::uint32_t w, std::uint32_t h) {
  io::ImageF img{w, h, 4, {}};
  img.pixels.reserve(texels.size() * 4);
  for (const auto& t : texels) img.pixels.insert(img.pixels.end(), {t.x, t.y, t.z, t.w});
  return img;
}

float max_difference(const std::vector<glm::vec4>& a, const std::vector<glm::vec4>& b,
                     std::size_t* validity_mismatch) {
  float worst = 0.0f;
  *validity_mismatch = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if ((a[i].w > 0.5f) != (b[i].w > 0.5f)) {
      ++*validity_mismatch;
      continue;
    }
    if (a[i].w > 0.5f) worst = std::max(worst, glm::length(glm::vec3(a[i]) - glm::vec3(b[i])));
  }
  return worst;
}

int run_demo(const cli::Args& args) {
  const std::filesystem::path out = args.get_or("out", "semsuper-demo");
  tracker::CameraIntrinsics cam;
  cam.width = static_cast<std::uint32_t>(args.get_int("width", 640));
  cam.height = static_cast<std::uint32_t>(args.get_int("height", 480));
  // The SuPer V2 trials' intrinsics (REFERENCE.md section 7), scaled to the requested size.
  const float s = static_cast<float>(cam.width) / 640.0f;
  cam.fx = cam.fy = 768.98551924f * s;
  cam.cx = 292.8861567f * s;
  cam.cy = 291.61479526f * static_cast<float>(cam.height) / 480.0f;
  if (const auto problem = cam.validate();
      !problem.empty() || cam.width > 8192 || cam.height > 8192)
    throw cli::UsageError("--width/--height: " + (problem.empty() ? "at most 8192" : problem));
  tracker::DepthRange range;
  range.min_depth_m = 0.02f;
  range.max_depth_m = 0.3f;

  const auto t_total = Clock::now();
  auto t0 = Clock::now();
  engine::Context context(context_options(args));  // first: no device is one line, nothing else
  const double context_ms = ms_since(t0);
  std::printf("semsuper demo, part 1: preprocessing a generated %ux%u depth frame on the GPU\n",
              cam.width, cam.height);
  const auto depth = make_depth(cam, static_cast<std::uint32_t>(args.get_int("seed", 1)));
  t0 = Clock::now();
  const tracker::DepthToPointsKernel to_points(context);
  const tracker::EstimateNormalsKernel to_normals(context);
  const double pipelines_ms = ms_since(t0);

  engine::TypedBuffer<float> depth_buffer(context, std::span<const float>(depth));
  engine::Image points(context, cam.width, cam.height, engine::ImageFormat::rgba32f);
  engine::Image normals(context, cam.width, cam.height, engine::ImageFormat::rgba32f);
  engine::Recorder recorder(context);
  // Twice: lavapipe compiles a pipeline at its first dispatch; the second run is the steady state.
  double first_run_ms = 0, gpu_wall_ms = 0;
  for (int run = 0; run < 2; ++run) {
    t0 = Clock::now();
    recorder.begin();
    recorder.begin_stage("depth_to_points");
    to_points.record(recorder, cam, range, depth_buffer.buffer(), points);
    recorder.end_stage();
    recorder.begin_stage("estimate_normals");
    to_normals.record(recorder, points, normals);
    recorder.end_stage();
    recorder.submit_and_wait();
    (run == 0 ? first_run_ms : gpu_wall_ms) = ms_since(t0);
  }
  const auto gpu_points = points.download<glm::vec4>();
  const auto gpu_normals = normals.download<glm::vec4>();

  t0 = Clock::now();
  const auto ref_points = tracker::depth_to_points_reference(cam, depth, range);
  const auto ref_normals = tracker::estimate_normals_reference(ref_points, cam.width, cam.height);
  const double cpu_ms = ms_since(t0);
  std::size_t point_mismatch = 0, normal_mismatch = 0;
  const float point_diff = max_difference(gpu_points, ref_points, &point_mismatch);
  const float normal_diff = max_difference(gpu_normals, ref_normals, &normal_mismatch);
  const auto valid_points = std::count_if(gpu_points.begin(), gpu_points.end(),
                                          [](const glm::vec4& p) { return p.w > 0.5f; });
  const auto valid_normals = std::count_if(gpu_normals.begin(), gpu_normals.end(),
                                           [](const glm::vec4& n) { return n.w > 0.5f; });

  // Outputs: EXR in metres for other tools, PNG for eyes.
  io::write_image(out / "depth.exr", io::ImageF{cam.width, cam.height, 1, depth});
  io::write_image(out / "points.exr", to_image(gpu_points, cam.width, cam.height));
  io::write_image(out / "normals.exr", to_image(gpu_normals, cam.width, cam.height));
  io::ImageF normal_png{cam.width, cam.height, 3, {}};
  io::ImageF depth_png{cam.width, cam.height, 1, {}};
  for (std::size_t i = 0; i < gpu_normals.size(); ++i) {
    const auto& n = gpu_normals[i];
    const bool ok = n.w > 0.5f;
    // Colour = 0.5 * (n + 1), with y and z flipped so a surface facing the camera is blue-ish.
    normal_png.pixels.insert(
        normal_png.pixels.end(),
        {ok ? 0.5f * (n.x + 1) : 0.f, ok ? 0.5f * (1 - n.y) : 0.f, ok ? 0.5f * (1 - n.z) : 0.f});
    const auto& p = gpu_points[i];
    depth_png.pixels.push_back(
        p.w > 0.5f ? 1.0f - (p.z - range.min_depth_m) / (0.15f - range.min_depth_m) : 0.0f);
  }
  io::write_image(out / "normals.png", normal_png);
  io::write_image(out / "depth.png", depth_png);

  double points_gpu_ms = 0, normals_gpu_ms = 0;
  for (const auto& st : recorder.stage_times())
    (st.name == "depth_to_points" ? points_gpu_ms : normals_gpu_ms) = st.gpu_ms;

  const auto validation_messages = context.validation_messages();
  for (const auto& m : validation_messages) std::fprintf(stderr, "%s\n", m.c_str());
  io::JsonWriter j;
  j.begin_object();
  j.key("command").value("demo");
  j.key("what").value(
      "generated depth frame -> GPU points and normals, checked against CPU "
      "references (part 1 of the demo; the tracking results are in track-*/summary.json)");
  j.key("device").value(context.info().name);
  j.key("width").value(cam.width).key("height").value(cam.height);
  j.key("valid_points").value(static_cast<std::int64_t>(valid_points));
  j.key("valid_normals").value(static_cast<std::int64_t>(valid_normals));
  j.key("max_point_difference_m").value(static_cast<double>(point_diff));
  j.key("max_normal_difference").value(static_cast<double>(normal_diff));
  j.key("validity_mismatches").value(static_cast<std::int64_t>(point_mismatch + normal_mismatch));
  j.key("validation").value(context.validation_enabled());
  j.key("validation_messages").value(static_cast<std::int64_t>(validation_messages.size()));
  j.key("timings_ms").begin_object();
  j.key("context_creation").value(context_ms);
  j.key("pipeline_creation").value(pipelines_ms);
  j.key("gpu_depth_to_points").value(points_gpu_ms);
  j.key("gpu_estimate_normals").value(normals_gpu_ms);
  j.key("first_submit_wall").value(first_run_ms);
  j.key("gpu_submit_wall").value(gpu_wall_ms);
  j.key("cpu_reference_wall").value(cpu_ms);
  j.end_object();
  j.end_object();
  io::write_text_file(out / "summary.json", j.str() + "\n");

  const bool agree = validation_messages.empty() && point_mismatch == 0 && normal_mismatch <= 8 &&
                     point_diff < 1e-6f && normal_diff < 1e-3f;
  std::printf("\n  device               %s\n", context.info().name.c_str());
  std::printf("  valid points         %lld of %zu\n", static_cast<long long>(valid_points),
              depth.size());
  std::printf("  valid normals        %lld\n", static_cast<long long>(valid_normals));
  std::printf(
      "  GPU time             points %.2f ms, normals %.2f ms (submit %.2f ms wall; "
      "first run with pipeline compilation %.0f ms)\n",
      points_gpu_ms, normals_gpu_ms, gpu_wall_ms, first_run_ms);
  if (context.validation_enabled())
    std::printf("  validation           %zu message(s)\n", validation_messages.size());
  std::printf(
      "  CPU reference        %.2f ms; GPU vs CPU: max |dp| %.2g m, max |dn| %.2g, %zu "
      "validity mismatches -> %s\n",
      cpu_ms, static_cast<double>(point_diff), static_cast<double>(normal_diff),
      point_mismatch + normal_mismatch, agree ? "agree" : "DISAGREE");
  std::printf(
      "  outputs              %s/{depth,points,normals}.exr, {depth,normals}.png, "
      "summary.json\n",
      out.string().c_str());
  if (!agree) return cli::kFailure;

  // Part 2: a synthetic deforming scene written as a dataset, tracked end to end, rendered and
  // evaluated.
  const std::string preset = args.get_or("preset", "lab");
  synth::SynthParams sp;
  try {
    sp = synth::preset(preset, true);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  if (const auto frames = args.get_int("frames", 0); frames > 0)
    sp.frames = static_cast<std::uint32_t>(frames);
  std::vector<std::string> methods;
  {
    std::stringstream list(args.get_or("methods", "semantic-super,super"));
    for (std::string m; std::getline(list, m, ',');)
      if (!m.empty()) methods.push_back(m);
  }
  if (methods.empty()) throw cli::UsageError("--methods needs at least one method");
  for (const auto& m : methods) {
    try {
      tracker::method_preset(m);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
  }
  const bool render = args.get_or("render", "on") == "on";
  std::printf(
      "\nsemsuper demo, part 2: synthetic '%s' scene (%ux%u, %u frames, noisy segmentation) -> "
      "%s\n",
      preset.c_str(), sp.width, sp.height, sp.frames, (out / "data").c_str());
  std::filesystem::remove_all(out / "data");
  Progress synth_progress("synth", sp.frames);
  synth::write_dataset(sp, out / "data",
                       [&](std::uint32_t d, std::uint32_t) { synth_progress.update(d); });
  const auto dataset = io::Dataset::open(out / "data");
  const auto source = dataset_source(dataset);
  std::vector<io::Tracks> predictions;
  std::vector<std::string> names, files;
  std::vector<double> ms_per_frame;
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const auto& method = methods[k];
    const auto dir = out / ("track-" + method);
    std::unique_ptr<RunRenderer> renderer;
    if (render && k == 0) {  // the main method is rendered: panels, views, overlays, videos
      RunRenderOptions ro;
      ro.dir = dir / "render";
      renderer = std::make_unique<RunRenderer>(context, source.camera, source.classes, ro);
    }
    Progress progress("track " + method, static_cast<std::uint32_t>(source.count));
    const auto run = run_tracking(
        context, source, tracker::method_preset(method),
        [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); },
        renderer ? FrameHook([&](const FrameHookData& h) { renderer->frame(h); }) : FrameHook());
    throw_if_failed(run);
    io::write_tracks_json(dir / "tracks.json", *run.predicted);
    write_run_summary(dir / "summary.json", run, method, context, run.params_used);
    io::write_text_file(dir / "config.json", tracker::params_json(run.repeatable(), method));
    io::write_camera_json(dir / "camera.json", source.camera);
    io::write_class_table(dir / "classes.json", source.classes);
    io::write_ply(dir / "surfels.ply",
                  to_cloud(run.final_surfels, static_cast<std::uint32_t>(source.classes.size())));
    if (renderer) std::printf("  %s\n", renderer->finish().c_str());
    predictions.push_back(*run.predicted);
    names.push_back(method);
    files.push_back((dir / "tracks.json").string());
    ms_per_frame.push_back(run.median_frame_ms);
    if (k + 1 == methods.size()) {  // the baseline is the same for every method
      predictions.push_back(*run.no_motion);
      names.push_back("no motion");
      files.push_back((out / "no-motion-tracks.json").string());
      io::write_tracks_json(out / "no-motion-tracks.json", *run.no_motion);
    }
  }
  std::printf("\n");
  const auto& gt = *source.ground_truth;
  evaluate_tracks(gt, (out / "data" / "tracks.json").string(), predictions, files, names,
                  eval::near_boundary_points(gt, kNearBoundaryPx), "boundary distance < 10 px",
                  out / "eval");
  std::printf("\n  time per frame     ");
  for (std::size_t k = 0; k < methods.size(); ++k)
    std::printf(" %s %.0f ms%s", methods[k].c_str(), ms_per_frame[k],
                k + 1 < methods.size() ? "," : " (median wall clock, this machine)\n");
  std::printf("  dataset             %s/data\n", out.c_str());
  std::printf("  tracks and models   %s/track-<method>/{tracks.json,summary.json,surfels.ply}\n",
              out.c_str());
  if (render)
    std::printf(
        "  renders             %s/track-%s/render/ (panel.mp4: input, depth, "
        "segmentation, model, semantic and virtual views)\n",
        out.c_str(), methods[0].c_str());
  std::printf(
      "  evaluation          %s/eval/{summary.json,per_frame.csv,per_frame.png,"
      "per_point.csv}\n",
      out.c_str());
  std::printf("  total               %.1f s\n", ms_since(t_total) / 1000.0);
  return cli::kOk;
}

}  // namespace

Command demo_command() {
  auto options = cli::device_options();
  options.insert(
      options.begin(),
      {{"out", "DIR", "output folder", "semsuper-demo"},
       {"width", "W", "frame width in pixels", "640"},
       {"height", "H", "frame height in pixels", "480"},
       {"seed", "N", "random seed of the generated frame", "1"},
       {"preset", "NAME", "synthetic scene to track: tiny, lab, large-deformation", "lab"},
       {"frames", "N", "track only the first N frames", "the preset's"},
       {"methods", "A,B", "methods to track with; the first is rendered", "semantic-super,super"},
       {"render", "on|off", "render the first method (panels, views, overlays, MP4)", "on"}});
  cli::CommandSpec spec{
      "demo",
      "run the end-to-end demo: GPU preprocessing check, then a synthetic scene tracked",
      "semsuper demo [--out DIR] [options]",
      "Part 1 generates a tissue-like depth frame (holes, noise, a tool-shaped gap), "
      "computes points and normals on the GPU, checks them against the CPU "
      "references and writes depth/points/normals as EXR and PNG plus "
      "summary.json (exit 1 if GPU and CPU disagree). Part 2 writes the synthetic "
      "'lab' scene (or --preset) as a dataset (DIR/data), tracks it with Semantic-SuPer and "
      "SuPer (DIR/track-*/), renders the first method every frame (the paper's Fig. 1 panel, "
      "model, semantic and virtual views, track overlays, MP4), and evaluates every method "
      "against the ground truth next to a no-motion baseline (DIR/eval/: table, per-frame "
      "CSV and plot, per-point CSV, JSON). About 3 minutes for 'lab' on 2 cores; --preset tiny "
      "takes seconds.",
      options,
      0};
  return {spec, run_demo};
}

}  // namespace semsuper::tools
