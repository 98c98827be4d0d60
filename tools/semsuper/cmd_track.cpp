// semsuper track: track a dataset; semsuper bench: time a synthetic preset.
#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "commands.h"
#include "progress.h"
#include "render_output.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/ply.h"
#include "stereo_options.h"
#include "tracking.h"

namespace semsuper::tools {

std::vector<cli::Option> dataset_options();
io::DatasetOptions dataset_options_from(const cli::Args& args);

namespace {

namespace fs = std::filesystem;

// What `track` writes into its folder; a folder holding any of them holds another run.
constexpr const char* kRunOutputs[] = {"summary.json", "tracks.json",  "surfels.ply", "config.json",
                                       "camera.json",  "classes.json", "render"};

// Before the first frame: an hour of tracking must not end in "cannot write". Creates the folder
// and writes a probe file into it, so the OS's reason comes out now.
void prepare_output_folder(const fs::path& dir, bool overwrite) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw io::IoError(dir, "--out exists and is not a folder");
  if (!overwrite && fs::is_directory(dir, ec))
    for (const char* name : kRunOutputs)
      if (fs::exists(dir / name, ec))
        throw cli::UsageError("output folder " + dir.string() + " holds another run's outputs (" +
                              name + "; use --overwrite)");
  fs::create_directories(dir, ec);
  if (ec) throw io::IoError(dir, "cannot create the output folder: " + ec.message());
  // Temporary files of an earlier run that was stopped (".<name>.partial.<ext>") go now.
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.front() == '.' && name.find(".partial.") != std::string::npos &&
        it->is_regular_file(ec))
      fs::remove(it->path(), ec);
  }
  const auto probe = dir / ".semsuper-write-test";
  errno = 0;
  if (!std::ofstream(probe))
    throw io::IoError(dir, std::string("cannot write into the output folder: ") +
                               (errno ? std::strerror(errno) : "unknown reason"));
  fs::remove(probe, ec);
}

// SIGINT / SIGTERM during `track`: the frame in progress is finished, the outputs of the frames
// done are written, exit 130. The handler resets itself, so a second signal stops at once.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signal) {
  g_stop_signal = signal;
}

class StopSignals {
 public:
  StopSignals() {
    struct sigaction a {};
    a.sa_handler = on_stop_signal;
    sigemptyset(&a.sa_mask);
    a.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &a, &old_int_);
    sigaction(SIGTERM, &a, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

void print_run(const TrackingRun& run) {
  std::size_t tracked = 0, reported = 0, unreadable = 0;
  const tracker::FrameResult* last = nullptr;  // the last frame read
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    const auto status = frame_status(run, i);
    tracked += status == "tracked";
    reported += status != "tracked" && status != "initialised";
    unreadable += status == "unreadable";
    if (status != "unreadable") last = &run.frames[i];
  }
  const std::string unread =
      unreadable ? " (" + std::to_string(unreadable) + " unreadable)" : std::string();
  std::printf("  frames               %zu tracked, %zu reported%s (see summary.json)", tracked,
              reported, unread.c_str());
  if (run.frames.size() < run.frames_total)
    std::printf("; %s after %zu of %zu", run_end_name(run.end), run.frames.size(),
                run.frames_total);
  std::printf("\n");
  if (last) std::printf("  surfels / nodes      %zu / %zu\n", last->surfels, last->nodes);
  if (std::isnan(run.median_frame_ms))
    std::printf("  time per frame       none (no frame was tracked)\n");
  else
    std::printf("  time per frame       %.1f ms (median wall clock)\n", run.median_frame_ms);
  if (run.predicted && run.error.count == 0)  // no entry scored is no score, not 0 px
    std::printf(
        "  reprojection error   nothing scored (no ground-truth entry after a point's first "
        "visible frame has a prediction)\n");
  else if (run.predicted)
    std::printf(
        "  reprojection error   %.2f (%.2f) px over %zu visible points; no-motion baseline %.2f "
        "(%.2f) px\n",
        run.error.mean, run.error.stddev, run.error.count, run.no_motion_error.mean,
        run.no_motion_error.stddev);
}

// --trace: the solver's trials of one frame, one line each.
void print_trace(const FrameHookData& h) {
  const auto& r = *h.result;
  std::printf("trace frame %lld: %s, %u evaluations\n", static_cast<long long>(h.id),
              tracker::status_name(r.status), r.evaluations);
  for (const auto& t : r.trace)
    std::printf(
        "  it %u  mu %.3g  cost %.6g -> %.6g  predicted decrease %.3g  pairs %u  cg %u  %s\n",
        t.iteration, t.mu, t.cost, t.trial_cost, t.predicted_decrease, t.correspondences,
        t.cg_iterations, t.accepted ? "accepted" : "rejected");
}

int run_track(const cli::Args& args) {
  if (args.flag("help-params")) {
    std::printf("%s", params_help(args).c_str());
    return cli::kOk;
  }
  if (args.positionals().size() != 1) throw cli::UsageError("expected one dataset folder");
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const auto params = tracker_params_from(args);
  const std::filesystem::path root = args.positionals()[0];
  const auto depth_mode = args.get_or("depth", "auto");
  if (depth_mode != "auto" && depth_mode != "dataset" && depth_mode != "stereo")
    throw cli::UsageError("--depth takes auto, dataset or stereo");
  const auto sgbm = sgbm_params_from(args);
  // Depth: the dataset's maps, or stereo matching when it has right images and no depth (auto),
  // or always stereo. A raw stereo dataset may have no camera file: its calibration gives one.
  std::optional<io::Dataset> plain;
  bool use_stereo = depth_mode == "stereo";
  if (!use_stereo) {
    try {
      plain = io::Dataset::open(root, dataset_options_from(args));
    } catch (const io::IoError&) {
      if (depth_mode == "dataset" || stereo::find_calibration_files(root).empty()) throw;
    }
    if (!plain || (!plain->has_depth() && plain->has_right_images() && depth_mode == "auto"))
      use_stereo = true;
    else if (!plain->has_depth())
      throw io::IoError(root, "has no depth maps and no right images for stereo depth");
  }
  std::optional<stereo::StereoDataset> stereo_data;
  std::optional<stereo::StereoDepth> matcher;
  if (use_stereo) {
    plain.reset();
    stereo_data = stereo::open_stereo_dataset(root, dataset_options_from(args),
                                              calibration_files_from(args), image_state_from(args));
    matcher.emplace(stereo_data->calibration, sgbm);
  }
  const io::Dataset& dataset = use_stereo ? stereo_data->dataset : *plain;
  const std::filesystem::path dir = *out;
  prepare_output_folder(dir, args.flag("overwrite"));
  engine::Context context(context_options(args));
  auto source = dataset_source(dataset);
  if (use_stereo) {
    std::printf("semsuper track: depth from stereo: %s\n",
                stereo_data->calibration.description.c_str());
    source.load = [&dataset, &matcher, base = source.load](std::size_t i) {
      io::Frame f = base(i);
      matcher->process(f, dataset.classes(), dataset.rgb_file(i));
      return f;
    };
  }
  std::printf("semsuper track: %s, %zu frames, %ux%u, method %s, device %s\n",
              dataset.root().c_str(), source.count, source.camera.width, source.camera.height,
              args.get_or("method", "semantic-super").c_str(), context.info().name.c_str());
  std::unique_ptr<RunRenderer> renderer;
  if (args.flag("render"))
    renderer = std::make_unique<RunRenderer>(context, source.camera, source.classes,
                                             render_options_from(args, dir / "render"));
  Progress progress("track", static_cast<std::uint32_t>(source.count));
  const bool trace = args.flag("trace");
  FrameHook hook;
  if (renderer || trace)
    hook = [&](const FrameHookData& h) {
      if (trace) print_trace(h);
      if (renderer) renderer->frame(h);
    };
  TrackingControl control;
  control.strict = args.flag("strict");
  control.stop = [] { return g_stop_signal != 0; };
  StopSignals signals;
  const auto run = run_tracking(
      context, source, params,
      [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); }, hook,
      control);
  // The camera and classes next to the model, so `semsuper render DIR` can draw it.
  std::vector<std::string> written;  // listed as written, so the report never names a missing file
  io::write_camera_json(dir / "camera.json", source.camera);
  io::write_class_table(dir / "classes.json", source.classes);
  // The effective configuration: `--config DIR/config.json` repeats the run.
  io::write_text_file(dir / "config.json",
                      tracker::params_json(run.repeatable(), method_from(args)));
  if (run.predicted) {
    io::write_tracks_json(dir / "tracks.json", *run.predicted);
    written.push_back("tracks.json");
  }
  io::write_ply(dir / "surfels.ply",
                to_cloud(run.final_surfels, static_cast<std::uint32_t>(source.classes.size())));
  write_run_summary(dir / "summary.json", run, method_from(args), context, run.params_used);
  written.insert(written.end(),
                 {"surfels.ply", "summary.json", "config.json", "camera.json", "classes.json"});
  print_run(run);
  std::string list;
  for (const auto& w : written) list += (list.empty() ? "" : ",") + w;
  const bool complete = run.end == RunEnd::complete;
  const std::string marked = complete ? "" : std::string(" (") + run_end_name(run.end) + ")";
  std::printf("  outputs              %s/{%s}%s%s\n", dir.c_str(), list.c_str(),
              run.predicted ? "" : " (no tracks.json: the dataset has no ground-truth points)",
              marked.c_str());
  if (renderer) std::printf("  renders              %s\n", renderer->finish(complete).c_str());
  std::fflush(stdout);
  const std::string done = "the outputs of the " + std::to_string(run.frames.size()) + " of " +
                           std::to_string(run.frames_total) + " frames done are in " +
                           dir.string() + " (summary.json: run status " + run_end_name(run.end) +
                           ")";
  switch (run.end) {
    case RunEnd::interrupted:
      std::fprintf(stderr, "semsuper track: interrupted by %s; %s\n",
                   g_stop_signal == SIGTERM ? "SIGTERM" : "SIGINT", done.c_str());
      return cli::kInterrupted;
    case RunEnd::partial:
      std::fprintf(stderr,
                   "semsuper track: error: %s; --strict: stopped at frame %lld, the outputs of "
                   "the %zu frames before it are in %s (summary.json: run status partial)\n",
                   run.end_reason.c_str(), static_cast<long long>(run.frame_ids.back()),
                   run.frames.size() - 1, dir.c_str());
      return cli::kFailure;
    case RunEnd::failed:
      std::fprintf(stderr, "semsuper track: error: %s; %s\n", run.end_reason.c_str(), done.c_str());
      return cli::kFailure;
    case RunEnd::complete:
      break;
  }
  // A run that tracked nothing has no result, whatever it wrote.
  if (!tracked_anything(run)) {
    std::fprintf(stderr, "semsuper track: error: no frame was tracked (see %s/summary.json)\n",
                 dir.c_str());
    return cli::kFailure;
  }
  return cli::kOk;
}

// One row of the ablation: a method preset with some terms switched.
struct AblationRow {
  std::string name;
  bool morph = false, render = false;
  tracker::TrackerParams params;
};

std::vector<AblationRow> ablation_rows() {
  using tracker::method_preset;
  // The paper's rows: its methods as published, without the flow term semantic-super adds.
  auto paper = [](const char* name) {
    auto p = method_preset(name);
    p.flow.weight = 0;
    return p;
  };
  std::vector<AblationRow> rows;
  rows.push_back({"SuPer", false, false, method_preset("super")});
  auto super_morph = method_preset("super");
  super_morph.semantic.morph_weight = tracker::kPresetMorphWeight;
  rows.push_back({"SuPer + morph", true, false, super_morph});
  rows.push_back({"NoSoftLabel-Semantic-SuPer", true, false, method_preset("nosoftlabel")});
  auto no_morph = paper("semantic-super");
  no_morph.semantic.morph_weight = 0;
  rows.push_back({"Semantic-SuPer", false, false, no_morph});
  auto no_jsd = paper("semantic-super");
  no_jsd.semantic.icp = tracker::SemanticIcp::none;
  rows.push_back({"Semantic-SuPer without JSD-ICP", true, false, no_jsd});
  rows.push_back({"Semantic-SuPer", true, false, paper("semantic-super")});
  // Beyond the paper: the optical-flow correspondence term (FlowParams), the preset's default.
  rows.push_back({"Semantic-SuPer + flow", true, false, method_preset("semantic-super")});
  // Paper Table II: the render loss on top.
  auto super_render = method_preset("super");
  super_render.render.weight = tracker::kPresetRenderWeight;
  rows.push_back({"SuPer + render", false, true, super_render});
  auto full = paper("semantic-super");
  full.render.weight = tracker::kPresetRenderWeight;
  rows.push_back({"Semantic-SuPer", true, true, full});
  return rows;
}

std::string mean_std(const ErrorStats& e) {
  if (e.count == 0) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f(%.2f)", e.mean, e.stddev);
  return buf;
}

// The paper's Tables I-II on the synthetic presets: every row on every scene, all points and
// points near boundaries, as JSON and a Markdown table.
int run_ablation(const cli::Args& args) {
  std::vector<std::string> scenes;
  {
    std::string list = args.get_or("presets", "lab,large-deformation");
    for (std::size_t a = 0; a <= list.size();) {
      const std::size_t b = std::min(list.find(',', a), list.size());
      if (b > a) scenes.push_back(list.substr(a, b - a));
      a = b + 1;
    }
  }
  const auto frames = static_cast<std::uint32_t>(args.get_int("frames", 0));
  const bool noisy = args.get_or("segmentation", "noisy") == "noisy";
  engine::Context context(context_options(args));
  auto rows = ablation_rows();
  // The render-loss rows cost ~6x the others on lavapipe (README "Render loss").
  const std::string render_rows = args.get_or("render-rows", "on");
  if (render_rows != "on" && render_rows != "off")
    throw cli::UsageError("--render-rows: '" + render_rows + "' is not on or off");
  if (render_rows == "off") std::erase_if(rows, [](const AblationRow& r) { return r.render; });
  std::vector<std::vector<ErrorStats>> all(rows.size()), near(rows.size());
  std::vector<std::vector<double>> ms(rows.size());
  std::vector<ErrorStats> still_all, still_near;
  io::JsonWriter j;
  j.begin_object().key("device").value(context.info().name);
  j.key("segmentation").value(noisy ? "noisy" : "clean");
  j.key("near_boundary_px").value(kNearBoundaryPx);
  j.key("results").begin_array();
  for (const auto& scene : scenes) {
    FrameSource source;
    try {
      source = synth_source(scene, noisy, frames);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    for (std::size_t r = 0; r < rows.size(); ++r) {
      Progress progress(scene + ": " + rows[r].name + (rows[r].morph ? ", morph" : ", no morph") +
                            (rows[r].render ? ", render" : ""),
                        static_cast<std::uint32_t>(source.count));
      const auto run = run_tracking(
          context, source, rows[r].params,
          [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); });
      throw_if_failed(run);
      all[r].push_back(run.error);
      near[r].push_back(run.near_boundary_error);
      ms[r].push_back(run.median_frame_ms);
      if (r == 0) {
        still_all.push_back(run.no_motion_error);
        still_near.push_back(run.near_boundary_no_motion_error);
      }
      std::printf("  %-20s %-32s morph %-3s  all %s  near %s  %.0f ms/frame\n", scene.c_str(),
                  rows[r].name.c_str(), rows[r].morph ? "yes" : "no", mean_std(run.error).c_str(),
                  mean_std(run.near_boundary_error).c_str(), run.median_frame_ms);
      std::fflush(stdout);  // a row's result is not lost if a long ablation is stopped
      j.begin_object().key("scene").value(scene).key("frames").value(
          static_cast<std::uint64_t>(source.count));
      j.key("method").value(rows[r].name).key("morph").value(rows[r].morph);
      j.key("render").value(rows[r].render);
      j.key("all_mean").value(run.error.mean).key("all_std").value(run.error.stddev);
      j.key("near_mean").value(run.near_boundary_error.mean);
      j.key("near_std").value(run.near_boundary_error.stddev);
      j.key("no_motion_all_mean").value(run.no_motion_error.mean);
      j.key("no_motion_near_mean").value(run.near_boundary_no_motion_error.mean);
      j.key("median_frame_ms").value(run.median_frame_ms);
      j.end_object();
    }
  }
  j.end_array().end_object();
  const std::filesystem::path out = args.get_or("out", "ablation.json");
  io::write_text_file(out, j.str() + "\n");
  std::string md = "| method | L_morph | L_render |";
  std::string rule = "|---|---|---|";
  for (const auto& s : scenes) {
    md += " " + s + " (all, near) |";
    rule += "---|";
  }
  md += "\n" + rule + "\n| no motion | | |";
  for (std::size_t s = 0; s < scenes.size(); ++s)
    md += " " + mean_std(still_all[s]) + ", " + mean_std(still_near[s]) + " |";
  md += "\n";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    md += "| " + rows[r].name + " | " + (rows[r].morph ? "yes" : "no") + " | " +
          (rows[r].render ? "yes" : "no") + " |";
    for (std::size_t s = 0; s < scenes.size(); ++s)
      md += " " + mean_std(all[r][s]) + ", " + mean_std(near[r][s]) + " |";
    md += "\n";
  }
  auto md_path = out;
  md_path.replace_extension(".md");
  io::write_text_file(md_path, md);
  std::printf("%s\nablation -> %s, %s\n", md.c_str(), out.c_str(), md_path.c_str());
  return cli::kOk;
}

int run_bench(const cli::Args& args) {
  if (args.flag("ablation")) return run_ablation(args);
  if (args.flag("help-params")) {
    std::printf("%s", params_help(args).c_str());
    return cli::kOk;
  }
  const auto params = tracker_params_from(args);
  const std::string preset = args.get_or("preset", "lab");
  const auto frames = static_cast<std::uint32_t>(args.get_int("frames", 30));
  const auto width = static_cast<std::uint32_t>(args.get_int("width", 0));
  const auto height = static_cast<std::uint32_t>(args.get_int("height", 0));
  engine::Context context(context_options(args));
  FrameSource source;
  try {
    source = synth_source(preset, args.get_or("segmentation", "clean") == "noisy", frames, width,
                          height);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  std::printf("semsuper bench: preset %s, %zu frames, %ux%u on %s\n", preset.c_str(), source.count,
              source.camera.width, source.camera.height, context.info().name.c_str());
  Progress progress("bench", static_cast<std::uint32_t>(source.count));
  const auto run = run_tracking(context, source, params, [&](std::size_t d, std::size_t) {
    progress.update(static_cast<std::uint32_t>(d));
  });
  throw_if_failed(run);
  const std::string out = args.get_or("out", "bench.json");
  write_run_summary(out, run, method_from(args), context, run.params_used);
  print_run(run);
  double iterations = 0;
  for (std::size_t i = 1; i < run.frames.size(); ++i) iterations += run.frames[i].lm_iterations;
  iterations /= static_cast<double>(std::max<std::size_t>(1, run.frames.size() - 1));
  const auto gpu = [&](const char* k) {
    return run.median_gpu_ms.count(k) ? run.median_gpu_ms.at(k) : 0.0;
  };
  std::printf(
      "bench: %.1f ms/frame (median), %.1f LM iterations/frame, GPU per frame: preprocess %.1f ms, "
      "icp_terms %.1f ms, "
      "warp %.1f ms, fusion %.1f ms, render loss %.1f ms (+ rows %.1f ms); %zu surfels -> %s\n",
      run.median_frame_ms, iterations, gpu("preprocess"), gpu("icp_terms"), gpu("warp_surfels"),
      gpu("fusion"), gpu("render_loss"), gpu("render_rows"), run.frames.back().surfels,
      out.c_str());
  return cli::kOk;
}

}  // namespace

Command track_command() {
  auto options = dataset_options();
  options.insert(options.begin(),
                 {{"out", "DIR", "output folder (created; checked before the first frame)", ""},
                  {"overwrite", "", "write into a folder that holds another run's outputs", ""}});
  for (auto& o : tracker_options()) options.push_back(o);
  options.push_back({"depth", "auto|dataset|stereo",
                     "depth maps from the dataset, or by stereo matching (auto: stereo when the "
                     "dataset has right images and no depth)",
                     "auto"});
  for (auto& o : stereo_options()) options.push_back(o);
  options.push_back({"strict", "",
                     "stop at the first unreadable frame (the outputs of the frames done are "
                     "written, marked partial; exit 1)",
                     "off: report the frame and go on"});
  for (auto& o : render_options()) options.push_back(o);
  options.push_back({"trace", "",
                     "print every solver trial per frame: iteration, damping mu, cost before and "
                     "after, the linear model's predicted decrease, ICP pairs, CG iterations, "
                     "accepted",
                     ""});
  for (auto& o : cli::device_options()) options.push_back(o);
  return {{"track", "track a dataset (native or Python-SuPer layout)",
           "semsuper track DATA --out DIR [options]",
           "Tracks every frame and writes tracks.json (the dataset's ground-truth points, bound at "
           "their first "
           "visible frame to the nearest surfel, projected in every labelled frame), surfels.ply "
           "(the final "
           "model) and summary.json (per-frame status, LM iterations, cost before/after, "
           "correspondences, "
           "surfel and node counts, per-stage wall and GPU times, and the reprojection error when "
           "the dataset "
           "has ground truth). A frame that cannot be tracked, or read, is reported and tracking "
           "goes on "
           "(--strict: an unreadable frame stops the run). SIGINT / SIGTERM: the frame in "
           "progress is finished, the outputs of the frames done are written, exit 130.\n\n"
           "Datasets with right images and no depth are tracked on stereo depth computed on the "
           "fly (see semsuper depth --help for the calibration files and matcher options).",
           options, 1},
          run_track};
}

Command bench_command() {
  std::vector<cli::Option> options = {
      {"preset", "NAME", "synthetic preset: tiny, lab, large-deformation", "lab"},
      {"frames", "N", "frames to track (--ablation: 0 = the whole preset, the default there)",
       "30"},
      {"width", "W", "render width (scales the surfel count)", "from the preset"},
      {"height", "H", "render height", "from the preset"},
      {"segmentation", "clean|noisy",
       "segmentation of the synthetic frames (--ablation: noisy unless set)", "clean"},
      {"out", "FILE", "JSON report (--ablation: ablation.json, plus the table as .md)",
       "bench.json"},
      {"ablation", "",
       "run the paper's ablation rows (SuPer, + morph, NoSoftLabel, Semantic-SuPer without and "
       "with morph, without JSD-ICP) on every preset of --presets; --frames 0 = whole presets",
       ""},
      {"presets", "LIST", "--ablation: comma-separated synthetic presets", "lab,large-deformation"},
      {"render-rows", "on|off",
       "--ablation: the two render-loss rows (Table II; about 6x slower each on lavapipe)", "on"}};
  for (auto& o : tracker_options()) options.push_back(o);
  for (auto& o : cli::device_options()) options.push_back(o);
  return {{"bench", "time the tracker on a synthetic preset (per-stage GPU and wall times as JSON)",
           "semsuper bench [--preset lab] [--frames N] [options]\n       semsuper bench --ablation "
           "[--presets lab,large-deformation] [--frames N] [--out ablation.json]",
           "Renders the preset in memory, tracks it and writes medians over frames of every "
           "stage's wall-clock "
           "and GPU-timestamp time, dispatch and surfel counts, and the accuracy against the "
           "ground truth. With --ablation it runs the paper's ablation rows (Tables I-II: SuPer, "
           "SuPer + morph, NoSoftLabel, Semantic-SuPer without and with morph, without JSD-ICP) on "
           "each preset with noisy segmentation and writes the reprojection errors over all points "
           "and over points near class boundaries as JSON and as a Markdown table.",
           options, 0},
          run_bench};
}

}  // namespace semsuper::tools
