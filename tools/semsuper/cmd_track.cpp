// semsuper track: track a dataset (a folder, a stereo folder or a ROS bag). `bench`: cmd_bench.cpp.
#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "commands.h"
#include "progress.h"
#include "render_output.h"
#include "run_folder.h"
#include "run_report.h"
#include "segmentation_options.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/ply.h"
#include "semsuper/synth/synth.h"
#include "stereo_options.h"
#include "tool_tracking.h"
#include "track_input.h"
#include "tracking.h"

namespace semsuper::tools {

std::vector<cli::Option> dataset_options();
io::DatasetOptions dataset_options_from(const cli::Args& args);

namespace {

namespace fs = std::filesystem;

// What `track` writes into its folder; a folder holding any of them holds another run.
constexpr const char* kRunOutputs[] = {"summary.json", "tracks.json",  "surfels.ply", "config.json",
                                       "camera.json",  "classes.json", "render",      "tools.json"};

// Options that do not change what a run writes: a run given them is the same job.
constexpr const char* kNotPartOfJob[] = {"out",    "force",      "overwrite",
                                         "device", "validation", "trace"};

RunJob job_of(const cli::Args& args, const fs::path& dataset) {
  RunJob job;
  std::error_code ec;
  const auto canonical = fs::weakly_canonical(dataset, ec);
  job.dataset = (ec ? dataset : canonical).string();
  for (const auto& [name, value] : args.values())
    if (std::none_of(std::begin(kNotPartOfJob), std::end(kNotPartOfJob),
                     [&](const char* n) { return name == n; }))
      job.options[name] = value;
  return job;
}

// Options that only draw the run (--render and its settings): a finished run differs from the
// same run with them only in its render/ folder.
constexpr const char* kRenderOptions[] = {"render",       "render-every",    "render-video",
                                          "render-views", "render-channels", "orbit-yaw",
                                          "orbit-pitch"};

bool is_render_option(const std::string& name) {
  return std::any_of(std::begin(kRenderOptions), std::end(kRenderOptions),
                     [&](const char* n) { return name == n; });
}

std::map<std::string, std::string> without_render(std::map<std::string, std::string> options) {
  std::erase_if(options, [](const auto& kv) { return is_render_option(kv.first); });
  return options;
}

std::string listed_options(const std::map<std::string, std::string>& options) {
  std::string listed;
  for (const auto& [k, v] : options) listed += " --" + k + (v == "1" ? "" : " " + v);
  return listed.empty() ? std::string(" none") : listed;
}

// What --out holds: nothing of a run, this job finished (skip it), this job unfinished (track it
// again), this job finished but without the renders asked for now (refused: the renders need the
// model at every frame, which a finished run does not keep), or another job's outputs (refused
// without --force). `why` says which and how.
enum class FolderHolds { nothing, finished, unfinished, finished_unrendered, other_run };

FolderHolds folder_holds(const fs::path& dir, const RunJob& job, std::string& why) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return FolderHolds::nothing;
  const char* found = nullptr;
  for (const char* name : kRunOutputs)
    if (!found && fs::exists(dir / name, ec)) found = name;
  if (!found) return FolderHolds::nothing;
  why = found;
  if (!fs::exists(dir / "summary.json", ec)) return FolderHolds::other_run;
  try {
    const auto j = io::read_json(dir / "summary.json");
    const auto* recorded = j.find("job");
    if (!recorded) {
      why = "summary.json of a run without a job record";
      return FolderHolds::other_run;
    }
    if (recorded->at("dataset").as_string() != job.dataset) {
      why = "summary.json: dataset " + recorded->at("dataset").as_string();
      return FolderHolds::other_run;
    }
    std::map<std::string, std::string> options;
    for (const auto& [k, v] : recorded->at("options").as_object()) options[k] = v.as_string();
    // Another job, unless only the renders differ (the tracking outputs are the same job's).
    if (without_render(options) != without_render(job.options)) {
      why = "summary.json: other options:" + listed_options(options);
      return FolderHolds::other_run;
    }
    const auto& run = j.at("run");
    const std::string status = run.at("status").as_string();
    const auto* exit_code = recorded->find("exit_code");
    const bool exited = exit_code && !exit_code->is_null();
    if (status == "running") {  // the manifest of a run that never ended (the lock is ours now)
      const auto* done = run.find("frames_done");
      const auto* total = run.find("frames_total");
      why = "summary.json: run status running, stopped after " +
            (done ? std::to_string(done->as_int()) : std::string("?")) + " of " +
            (total ? std::to_string(total->as_int()) : std::string("?")) +
            " frames without ending (killed, out of memory, or its disk failed)";
      return FolderHolds::unfinished;
    }
    const auto code = exited ? exit_code->as_int() : -1;
    why = "summary.json: run status " + status + ", exit " +
          (exited ? std::to_string(code) : std::string("none"));
    if (status != "complete" || code != 0) return FolderHolds::unfinished;
    if (options == job.options) return FolderHolds::finished;
    // Only the render options differ. Asked for none: the run is done (its renders stay).
    if (without_render(job.options) == job.options) {
      why += ", rendered with" + listed_options(options);
      return FolderHolds::finished;
    }
    why += (without_render(options) == options ? ", not rendered"
                                               : ", rendered with" + listed_options(options)) +
           std::string(
               "; the renders draw the model as it was at every frame, and a finished run "
               "keeps only its final model (surfels.ply), so they cannot be made from it: "
               "--force tracks it again with the renders, `semsuper render ") +
           dir.string() + " --out " + (dir / "views").string() + "` draws its final model";
    return FolderHolds::finished_unrendered;
  } catch (const std::exception& e) {
    why = std::string("summary.json unreadable: ") + e.what();
    return FolderHolds::other_run;
  }
}

void create_output_folder(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw io::IoError(dir, "--out exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw io::IoError(dir, "cannot create the output folder: " + ec.message());
}

// Before the first frame: an hour of tracking must not end in "cannot write". Creates the folder
// and writes a probe file into it, so the OS's reason comes out now. The outputs of a run the
// folder held (tracked again, or replaced by --force) go, render/ included, so none of them
// outlives it (a panel of another --render-every, the videos of a run that rendered).
void prepare_output_folder(const fs::path& dir) {
  std::error_code ec;
  create_output_folder(dir);
  for (const char* name : kRunOutputs) {
    fs::remove_all(dir / name, ec);
    if (ec)
      throw io::IoError(dir / name, "cannot remove the earlier run's output: " + ec.message());
  }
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
// done are written, exit 130. The handler stays for the whole run: GNU parallel's --timeout sends
// TERM again 200 ms later and Slurm may too, and a second signal must not kill the run while it
// finishes its frame and writes (SIGKILL still stops it at once). SA_RESTART: a signal does not
// fail a write with EINTR.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void on_stop_signal(int signal) {
  if (!g_stop_signal) g_stop_signal = signal;  // the first one names the stop
}

class StopSignals {
 public:
  StopSignals() {
    struct sigaction a {};
    a.sa_handler = on_stop_signal;
    sigemptyset(&a.sa_mask);
    a.sa_flags = SA_RESTART;
    sigaction(SIGINT, &a, &old_int_);
    sigaction(SIGTERM, &a, &old_term_);
  }
  ~StopSignals() {
    // After a stop the process is on its way out with exit 130: a later signal (GNU parallel's
    // next TERM, late under load) must not turn that into a death by signal while the device
    // and the libraries shut down, so the handler stays. A run that ended on its own restores
    // the caller's handlers.
    if (g_stop_signal) return;
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

void print_trace(const FrameHookData& h) {
  const auto& r = *h.result;
  std::printf("trace frame %lld: %s, %u evaluations\n", static_cast<long long>(h.id),
              tracker::status_name(r.status), r.evaluations);
  // The tracker's term order (FrameResult::terms names them), then the regularisers together
  // (Evaluation::term_costs).
  for (const auto& t : r.trace) {
    std::printf("  it %u  mu %.3g  cost %.6g -> %.6g  predicted decrease %.3g  pairs %u  cg %u  %s",
                t.iteration, t.mu, t.cost, t.trial_cost, t.predicted_decrease, t.correspondences,
                t.cg_iterations, t.accepted ? "accepted" : "rejected");
    const std::size_t n = std::min(t.term_costs.size(), t.trial_term_costs.size());
    for (std::size_t k = 0; k < n; ++k) {
      if (t.term_costs[k] == 0.0 && t.trial_term_costs[k] == 0.0) continue;
      const std::string name = k + 1 == n           ? "reg"
                               : k < r.terms.size() ? r.terms[k].name
                                                    : "term " + std::to_string(k);
      std::printf("  %s %+.2g", name.c_str(), t.trial_term_costs[k] - t.term_costs[k]);
    }
    std::printf("\n");
  }
}

}  // namespace

// A dataset folder as the pipeline opens it (pipeline::open_folder), its options from the
// command line. Shared with `semsuper check`, so that check refuses what track refuses.
TrackInput open_folder_input(const std::filesystem::path& root, const cli::Args& args,
                             const stereo::SgbmParams& sgbm, const std::string& depth_mode) {
  pipeline::FolderOptions o;
  o.dataset = dataset_options_from(args);
  o.depth_mode = depth_mode;
  o.sgbm = sgbm;
  o.calibration_files = calibration_files_from(args);
  o.images = image_state_from(args);
  o.tool = tool_params_from(args);
  return pipeline::open_folder(root, o);
}

namespace {

// Options that do nothing for this input are refused, not ignored: the bag options on a folder,
// the folder layout options on a bag.
void refuse_unused_options(const cli::Args& args, bool bag) {
  if (bag) {
    for (const char* name : {"layout", "intrinsics", "seg-model", "monodepth-min", "monodepth-max",
                             "monodepth-unit-m"})
      if (args.get(name))
        throw cli::UsageError(std::string("--") + name +
                              " is for dataset folders, and the input is a ROS bag");
    return;
  }
  if (args.get("tracks"))
    throw cli::UsageError(
        "--tracks is for ROS bags (ground truth numbered by the bag's frames); a dataset "
        "folder's ground truth is its own tracks.json or tracks.csv. To follow points of your "
        "choosing, use --points FILE or --points \"x,y;x,y\"");
  for (const auto& o : bag_options())
    if (args.get(o.name))
      throw cli::UsageError("--" + o.name + " is for ROS bags, and the input is a folder");
}

// --points: the user's points as query tracks, each at a frame of the source (checked).
std::optional<io::Tracks> points_from(const cli::Args& args, const FrameSource& source) {
  const auto spec = args.get("points");
  std::optional<std::int64_t> frame;
  if (args.get("points-frame")) frame = args.get_int("points-frame", 0);
  if (!spec) {
    if (frame) throw cli::UsageError("--points-frame needs --points");
    return std::nullopt;
  }
  if (source.count == 0) throw cli::UsageError("--points: the input has no frames");
  io::Tracks t;
  try {
    t = user_points(*spec, frame, source.frame_id(0));
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--points: ") + e.what());
  }
  std::set<std::int64_t> ids;
  for (std::size_t i = 0; i < source.count; ++i) ids.insert(source.frame_id(i));
  for (const auto f : t.frame_ids)
    if (!ids.count(f))
      throw cli::UsageError("--points: frame " + std::to_string(f) +
                            " is not a frame of the input (frames " + std::to_string(*ids.begin()) +
                            " to " + std::to_string(*ids.rbegin()) + ")");
  return t;
}

int run_track(const cli::Args& args) {
  if (args.flag("help-params")) {
    std::printf("%s", params_help(args).c_str());
    return cli::kOk;
  }
  if (args.positionals().size() != 1)
    throw cli::UsageError("expected one dataset folder or ROS bag");
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const auto params = tracker_params_from(args);
  const std::filesystem::path root = args.positionals()[0];
  const std::filesystem::path dir = *out;
  // The folder is the run's alone: never the dataset, and locked (with the pid) while a run
  // writes into it; a folder that does not exist yet is locked once it is made, below.
  check_out_outside_dataset(dir, root);
  StopSignals signals;  // from here to the last output written
  std::optional<OutputLock> lock = OutputLock::try_lock(dir);
  // Many recordings (docs/many-recordings.md): a finished job is skipped, an unfinished one is
  // tracked again, another job's folder is refused; --force (or --overwrite) tracks regardless.
  auto job = job_of(args, root);
  const bool force = args.flag("force") || args.flag("overwrite");
  const auto skip_finished = [&] {  // true: skipped
    std::string why;
    switch (folder_holds(dir, job, why)) {
      case FolderHolds::finished:
        std::printf(
            "semsuper track: %s holds this run, finished (%s); skipped (--force tracks "
            "it again)\n",
            dir.c_str(), why.c_str());
        return true;
      case FolderHolds::unfinished:
        std::printf("semsuper track: %s holds this run, unfinished (%s); tracking it again\n",
                    dir.c_str(), why.c_str());
        break;
      case FolderHolds::finished_unrendered:
        throw cli::UsageError("output folder " + dir.string() +
                              " holds this run, finished, without these renders (" + why + ")");
      case FolderHolds::other_run:
        throw cli::UsageError("output folder " + dir.string() + " holds another run's outputs (" +
                              why + "; use --force to replace them)");
      case FolderHolds::nothing:
        break;
    }
    return false;
  };
  if (!force && skip_finished()) return cli::kOk;
  const auto depth_mode = args.get_or("depth", "auto");
  if (depth_mode != "auto" && depth_mode != "dataset" && depth_mode != "stereo")
    throw cli::UsageError("--depth takes auto, dataset or stereo");
  const auto sgbm = sgbm_params_from(args);
  refuse_unused_options(args, is_bag_path(root));
  // The frames: a ROS bag, or a dataset folder (with depth maps, or stereo matching when it has
  // right images and no depth (auto), or always stereo).
  TrackInput input = is_bag_path(root) ? open_bag_input(root, args, sgbm, depth_mode)
                                       : open_folder_input(root, args, sgbm, depth_mode);
  auto& tool_run = input.tool_run;
  auto& source = input.source;
  const auto tool_mask = tool_mask_from(args);
  if (!tool_run && tool_mask.mode != ToolMask::segmentation &&
      tool_mask.mode != ToolMask::automatic)
    throw io::IoError(is_bag_path(root) ? root : root / "kinematics",
                      std::string(is_bag_path(root) ? "no joint states" : "no joints.csv") +
                          ": --tool-mask " + args.get_or("tool-mask", "") +
                          " needs the tool's kinematics (docs/formats.md)");
  if (const auto frames = args.get("frames")) select_frames(source, *frames);
  // Identification: a network segments every frame as it is read (docs/segmentation.md).
  const auto segmenter = segmentation_from(args, source.classes);
  if (segmenter) add_segmentation(source, segmenter);
  // Points of the user's choosing replace the ground truth (which is then not scored).
  source.points = points_from(args, source);
  if (!lock) {  // made now: another run may have made it and written into it meanwhile
    create_output_folder(dir);
    lock.emplace(dir);
    if (!force && skip_finished()) return cli::kOk;
  }
  prepare_output_folder(dir);
  // The run manifest (summary.json, status running) before anything else is written, kept up to
  // date as frames are done and replaced by the summary at the end: whatever stops the run
  // (SIGKILL, out of memory, a full disk), the folder says it holds this run, unfinished.
  const std::string method = method_from(args);
  write_run_manifest(dir / "summary.json", method, job, 0, source.count);
  engine::Context context(context_options(args));
  if (segmenter)
    std::printf("semsuper track: segmentation by %s\n", segmenter->description().c_str());
  if (!input.stereo.empty())
    std::printf("semsuper track: depth from stereo: %s\n", input.stereo.c_str());
  std::printf("semsuper track: %s, %zu frames, %ux%u, method %s, device %s\n", input.name.c_str(),
              source.count, source.camera.width, source.camera.height,
              args.get_or("method", "semantic-super").c_str(), context.info().name.c_str());
  if (source.points)
    std::printf("semsuper track: following %zu points of --points on every frame%s\n",
                source.points->point_count,
                source.ground_truth ? "; the dataset's ground truth is not followed, and no "
                                      "reprojection error is reported"
                                    : "");
  std::unique_ptr<RunRenderer> renderer;
  if (args.flag("render"))
    renderer = std::make_unique<RunRenderer>(context, source.camera, source.classes,
                                             render_options_from(args, dir / "render"));
  const bool cycle = args.flag("cycle");  // the frames backward after them: one fewer
  Progress progress("track", static_cast<std::uint32_t>(cycle && source.count ? 2 * source.count - 1
                                                                              : source.count));
  const bool trace = args.flag("trace");
  // The tool's class groups in the renders: those of the frames' scores (as the model's).
  const auto class_groups =
      tracker::class_groups_for(static_cast<std::uint32_t>(source.classes.size()));
  // A write that fails in the hook (a render, the manifest) ends the run as failed, naming the
  // file and the reason (run_tracking keeps the frames done).
  auto manifest_written = std::chrono::steady_clock::now();
  const FrameHook hook = [&](const FrameHookData& h) {
    if (trace) print_trace(h);
    if (renderer) {
      if (!tool_run) {
        renderer->frame(h);
      } else {
        const auto tool = tool_run->surfels(h.id, class_groups);
        renderer->frame(h, &tool);
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - manifest_written > std::chrono::seconds(1)) {
      write_run_manifest(dir / "summary.json", method, job, h.index + 1, source.count);
      manifest_written = now;
    }
  };
  TrackingControl control;
  control.strict = args.flag("strict");
  control.stop = [] { return g_stop_signal != 0; };
  control.cycle = cycle;
  // The tool is filtered before the tissue is tracked, so that its silhouette can be the tissue's
  // exclusion mask (--tool-mask); the filter reads only the frame.
  control.tool = tool_run ? &*tool_run : nullptr;
  control.tool_mask = tool_mask;
  auto run = run_tracking(
      context, source, params,
      [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); }, hook,
      control);
  // The outputs: each write that fails (a full disk, an I/O error) is left out and the others
  // are written; the first failure fails the run. The summary comes last, so that "complete"
  // covers the outputs, except after a failure, when it goes first (while there may be room),
  // and as the manifest with the status and reason where the whole summary does not fit.
  std::vector<std::string> written;  // listed as written, so the report never names a missing file
  std::string write_error;           // the first failed write: file and reason
  const auto attempt = [&](const char* name, const std::function<void()>& write) {
    try {
      write();
      if (name) written.push_back(name);
    } catch (const std::exception& e) {
      if (write_error.empty()) write_error = e.what();
    }
  };
  std::string summary_error;
  bool summary_whole = false;
  const auto write_summary = [&] {
    if (!write_error.empty() && run.end != RunEnd::failed) {
      run.end = RunEnd::failed;
      run.end_reason = write_error;
    }
    switch (run.end) {
      case RunEnd::complete:
        job.exit_code = tracked_anything(run) ? cli::kOk : cli::kFailure;
        // The backward pass of --cycle stopped: the forward outputs are whole, the cycle is not.
        if (run.cycle && run.cycle->end == RunEnd::interrupted) job.exit_code = cli::kInterrupted;
        if (run.cycle && run.cycle->end == RunEnd::failed) job.exit_code = cli::kFailure;
        break;
      case RunEnd::interrupted:
        job.exit_code = cli::kInterrupted;
        break;
      case RunEnd::partial:
      case RunEnd::failed:
        job.exit_code = cli::kFailure;
        break;
    }
    try {
      write_run_summary(dir / "summary.json", run, method, context, run.params_used, &job);
      summary_error.clear();
      summary_whole = true;
      return;
    } catch (const std::exception& e) {
      summary_error = e.what();
    }
    if (run.end != RunEnd::failed) {
      run.end = RunEnd::failed;
      run.end_reason = summary_error;
      job.exit_code = cli::kFailure;
    }
    try {  // what fits of it: the status, the frames done and the reason
      write_run_manifest(dir / "summary.json", method, job, run.frames.size(), run.frames_total,
                         run_end_name(run.end), run.end_reason);
      summary_error.clear();
    } catch (const std::exception&) {
    }
  };
  const bool failed_already = run.end == RunEnd::failed;
  if (failed_already) write_summary();
  // The camera and classes next to the model, so `semsuper render DIR` can draw it.
  attempt("camera.json", [&] { io::write_camera_json(dir / "camera.json", source.camera); });
  attempt("classes.json", [&] { io::write_class_table(dir / "classes.json", source.classes); });
  // The effective configuration: `--config DIR/config.json` repeats the run.
  attempt("config.json", [&] {
    io::write_text_file(dir / "config.json", tracker::params_json(run.repeatable(), method));
  });
  if (run.predicted)
    attempt("tracks.json", [&] { io::write_tracks_json(dir / "tracks.json", *run.predicted); });
  if (tool_run)
    attempt("tools.json", [&] { tool::write_tool_track(dir / "tools.json", tool_run->track()); });
  attempt("surfels.ply", [&] {
    io::write_ply(dir / "surfels.ply",
                  to_cloud(run.final_surfels, static_cast<std::uint32_t>(source.classes.size())));
  });
  // The videos are closed (and checked) before the summary, which then covers them.
  std::string renders;
  if (renderer) attempt(nullptr, [&] { renders = renderer->finish(run.end == RunEnd::complete); });
  if (!failed_already) write_summary();
  if (summary_error.empty()) written.push_back("summary.json");
  print_run(run);
  if (tool_run) std::printf("  tools                %s\n", tool_run->summary().c_str());
  std::string list;
  for (const auto& w : written) list += (list.empty() ? "" : ",") + w;
  const bool complete = run.end == RunEnd::complete;
  const std::string marked = complete ? "" : std::string(" (") + run_end_name(run.end) + ")";
  std::printf("  outputs              %s/{%s}%s%s\n", dir.c_str(), list.c_str(),
              run.predicted ? ""
                            : " (no tracks.json: the dataset has no ground-truth points; --points "
                              "follows points of your choosing)",
              marked.c_str());
  if (!renders.empty()) std::printf("  renders              %s\n", renders.c_str());
  std::fflush(stdout);
  const std::string done =
      "the outputs of the " + std::to_string(run.frames.size()) + " of " +
      std::to_string(run.frames_total) + " frames done are in " + dir.string() +
      (!summary_error.empty()
           ? " but summary.json could not be written (" + summary_error +
                 "; it still says running, so the next run tracks it again)"
           : " (summary.json: run status " + std::string(run_end_name(run.end)) +
                 (summary_whole ? ")" : "; only the status and the reason fitted)"));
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
  if (run.cycle && run.cycle->end == RunEnd::interrupted) {
    std::fprintf(stderr,
                 "semsuper track: interrupted by %s in the backward pass of --cycle; the "
                 "forward outputs are whole, the cycle figures cover the frames done (%s)\n",
                 g_stop_signal == SIGTERM ? "SIGTERM" : "SIGINT", dir.c_str());
    return cli::kInterrupted;
  }
  if (run.cycle && run.cycle->end == RunEnd::failed) {
    std::fprintf(stderr, "semsuper track: error in the backward pass of --cycle: %s\n",
                 run.cycle->end_reason.c_str());
    return cli::kFailure;
  }
  // A run that tracked nothing has no result, whatever it wrote.
  if (!tracked_anything(run)) {
    std::fprintf(stderr, "semsuper track: error: no frame was tracked (see %s/summary.json)\n",
                 dir.c_str());
    return cli::kFailure;
  }
  return cli::kOk;
}

}  // namespace

Command track_command() {
  // --help lists them by role: input, method, output, rendering, tools, ROS bags, device.
  std::vector<cli::Option> options;
  const auto add = [&](std::vector<cli::Option> part, const char* group) {
    for (auto& o : cli::in_group(std::move(part), group)) options.push_back(std::move(o));
  };
  auto input = dataset_options();
  input.push_back({"depth", "auto|dataset|stereo",
                   "depth maps from the dataset, or by stereo matching (auto: stereo when the "
                   "dataset has right images and no depth)",
                   "auto"});
  for (auto& o : stereo_options()) input.push_back(o);
  input.push_back({"frames", "N|A:B",
                   "track only the first N frames, or the frames with ids A to B (either end may "
                   "be left out: 100: is from frame 100 on)",
                   "all"});
  input.push_back({"strict", "",
                   "stop at the first unreadable frame (the outputs of the frames done are "
                   "written, marked partial; exit 1)",
                   "off: report the frame and go on"});
  input.push_back(
      {"points", "FILE|\"x,y;x,y\"",
       "follow these pixels instead of the ground truth (which is then not scored), on every "
       "frame: a CSV of x,y rows (at the first frame, or --points-frame) or frame,point,x,y "
       "rows, any tracks file semsuper reads (each point's first visible entry), or x,y;x,y "
       "inline; tracks.json holds them with X, Y, Z and their surfels, and points that cannot be "
       "bound are reported (stderr, summary.json)",
       ""});
  input.push_back({"points-frame", "ID",
                   "--points: the frame the x,y points are at; for files with frames, take "
                   "the points visible at this frame",
                   "the first frame"});
  add(std::move(input), "input");
  auto method = tracker_options();
  for (auto& o : segmentation_options()) method.push_back(o);
  add(std::move(method), "method");
  add({{"out", "DIR",
        "output folder (created; checked before the first frame; never the dataset "
        "or inside it; locked while the run writes). Holding this run finished "
        "(summary.json): skipped; unfinished: tracked again; another run's outputs: "
        "refused",
        ""},
       {"force", "", "track even when --out holds a finished run, or another run's", ""},
       {"overwrite", "", "the same as --force (its earlier name)", ""},
       {"cycle", "",
        "after the frames, track them again backward to the first (the same model) and report "
        "each point's return error in px (summary.json \"cycle\"): the --points, else the ground "
        "truth's first visible positions, else a 10-column grid at the first frame; a measure of "
        "drift needing no ground truth (standing still scores 0)",
        ""},
       {"trace", "",
        "print every solver trial per frame: iteration, damping mu, cost before and "
        "after, the linear model's predicted decrease, ICP pairs, CG iterations, "
        "accepted, and each term's change of cost: icp, morph, render, flow, reg",
        ""}},
      "output");
  add(render_options(), "rendering");
  auto tools = tool_options();
  for (auto& o : tool_mask_options()) tools.push_back(o);
  add(std::move(tools), "tools (datasets with kinematics/)");
  add(bag_options(), "ROS bags (built with SEMSUPER_ROS)");
  add(cli::device_options(), "device");
  return {{"track", "track a dataset (native or Python-SuPer layout) or a ROS bag",
           "semsuper track DATA|RECORDING.bag --out DIR [options]",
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
           "(--strict: an unreadable frame stops the run). SIGINT / SIGTERM (however many): the "
           "frame in progress is finished, the outputs of the frames done are written, exit "
           "130.\n\n"
           "Datasets with right images and no depth are tracked on stereo depth computed on the "
           "fly (see semsuper depth --help for the calibration files and matcher options).\n\n"
           "A ROS 1 bag (built with SEMSUPER_ROS; docs/ros.md) is read by topic: every left image "
           "is a frame, the other topics' messages nearest in header stamp within "
           "--sync-tolerance join it; frames lacking one are dropped and reported; depth from the "
           "depth topic, else stereo from the camera infos; --tracks FILE follows ground-truth "
           "points, --kinematics DIR tracks the tool from the joint states (options for the "
           "other kind of input are refused).\n\n"
           "--points FILE|\"x,y;x,y\" follows pixels of your choosing on every frame instead "
           "(no ground truth needed); --cycle tracks the frames back to the first and reports "
           "how far each point returns from where it started (docs/usage.md).",
           options, 1},
          run_track};
}

}  // namespace semsuper::tools
