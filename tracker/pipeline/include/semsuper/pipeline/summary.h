// summary.json of a run: the run's status, per-frame figures, scores, cycle, timings and the
// effective parameters, the same for every front end.
#pragma once
#include <filesystem>
#include <map>
#include <string>

#include "semsuper/engine/context.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/pipeline/run.h"

namespace semsuper::pipeline {

/// A frame's result as summary.json's "per_frame" entries have it, after "frame", "id" and
/// "status" (lm_iterations, costs, counts, wall_ms, gpu_ms; the object is left open).
void write_frame_fields(io::JsonWriter& j, const tracker::FrameResult& result);
/// Which job a `track` run is (summary.json "job"): the next `track` into the same folder skips
/// it when it finished, tracks it again when not, and refuses another job's folder.
struct RunJob {
  std::string dataset;                         ///< the dataset folder, canonical
  std::map<std::string, std::string> options;  ///< the options that shape the outputs
  int exit_code = 0;                           ///< what the run exited with
};

/// The "cycle" section of summary.json (`track --cycle`): rule, where the points came from,
/// status, error_px {mean, std, median, worst, worst_point, count}, per_point, per_frame.
void write_cycle_json(io::JsonWriter& j, const CycleReport& cycle);

/// summary.json while a `track` run is under way, its run manifest: method, job (exit_code
/// null while running), run {status, frames_done, frames_total, reason}. Written with status
/// "running" before the first frame and as frames are done; write_run_summary replaces it when
/// the run ends, so a folder whose summary.json still says "running" holds a run that was killed
/// (or lost its disk). Another `status` (with the job's exit code and the reason) is what can be
/// written of a summary that did not fit: a failed run's end.
void write_run_manifest(const std::filesystem::path& file, const std::string& method,
                        const RunJob& job, std::size_t frames_done, std::size_t frames_total,
                        const std::string& status = "running", const std::string& reason = "");

/// Writes summary.json of a run, with the effective parameters (and the job, for `track`).
void write_run_summary(const std::filesystem::path& file, const TrackingRun& run,
                       const std::string& method, const engine::Context& context,
                       const tracker::TrackerParams& params, const RunJob* job = nullptr);
}  // namespace semsuper::pipeline
