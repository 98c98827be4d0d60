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

/// Writes summary.json of a run, with the effective parameters (and the job, for `track`).
void write_run_summary(const std::filesystem::path& file, const TrackingRun& run,
                       const std::string& method, const engine::Context& context,
                       const tracker::TrackerParams& params, const RunJob* job = nullptr);
}  // namespace semsuper::pipeline
