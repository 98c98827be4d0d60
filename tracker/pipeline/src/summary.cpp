#include "semsuper/pipeline/summary.h"

#include <cmath>
#include <cstdio>

#include "semsuper/io/error.h"

namespace semsuper::pipeline {

void write_frame_fields(io::JsonWriter& j, const tracker::FrameResult& f) {
  j.key("lm_iterations")
      .value(f.lm_iterations)
      .key("evaluations")
      .value(f.evaluations)
      .key("cost_before")
      .value(f.cost_before)
      .key("cost_after")
      .value(f.cost_after);
  j.key("icp_cost").value(f.icp_cost).key("morph_cost").value(f.morph_cost);
  j.key("render_cost").value(f.render_cost).key("regulariser_cost").value(f.regulariser_cost);
  j.key("flow_cost").value(f.flow_cost).key("flow_residuals").value(f.flow_residuals);
  j.key("flow_pixels").value(f.flow_pixels);
  j.key("flow_class_shift_px").value(static_cast<double>(f.flow_class_shift_px));
  std::uint64_t cg = 0;
  for (const auto& t : f.trace) cg += t.cg_iterations;
  j.key("solves").value(static_cast<std::uint64_t>(f.trace.size())).key("cg_iterations").value(cg);
  if (!f.flow_problem.empty()) j.key("flow_problem").value(f.flow_problem);
  // Which flow ran (large motion escalates it; docs/flow.md) and the check that decided.
  if (!f.flow_used.empty()) {
    j.key("flow_used").value(f.flow_used);
    j.key("flow_fb_fail_share").value(static_cast<double>(f.flow_fb_fail_share));
    j.key("flow_escalated_fail_share").value(static_cast<double>(f.flow_escalated_fail_share));
    j.key("flow_global_shift_px").value(static_cast<double>(f.flow_global_shift_px));
  }
  // Every energy term by its name, at the solution.
  j.key("terms").begin_array();
  for (const auto& t : f.terms)
    j.begin_object()
        .key("name")
        .value(t.name)
        .key("cost")
        .value(t.cost)
        .key("count")
        .value(t.count)
        .key("active")
        .value(t.active)
        .end_object();
  j.end_array();
  j.key("correspondences")
      .value(f.correspondences)
      .key("surfels")
      .value(static_cast<std::uint64_t>(f.surfels));
  j.key("nodes")
      .value(static_cast<std::uint64_t>(f.nodes))
      .key("added")
      .value(static_cast<std::uint64_t>(f.surfels_added));
  j.key("deleted")
      .value(static_cast<std::uint64_t>(f.surfels_deleted))
      .key("merged")
      .value(static_cast<std::uint64_t>(f.surfels_merged));
  j.key("dispatches").value(f.dispatches);
  j.key("wall_ms").begin_object();
  for (const auto& [k, v] : f.wall_ms) j.key(k).value(v);
  j.end_object().key("gpu_ms").begin_object();
  for (const auto& [k, v] : f.gpu_ms) j.key(k).value(v);
  j.end_object();
}

void write_cycle_json(io::JsonWriter& j, const CycleReport& c) {
  j.key("cycle").begin_object();
  j.key("rule").value(
      "tracked forward, then backward to the first frame with the same model; a point's return "
      "error is the distance (px) between the backward pass's prediction at its query frame and "
      "where it was given there. It bounds drift, not accuracy: a tracker that stands still "
      "scores 0");
  j.key("points_from").value(c.points_from);
  j.key("status").value(run_end_name(c.end));
  if (!c.end_reason.empty()) j.key("reason").value(c.end_reason);
  j.key("error_px").begin_object();
  const bool any = c.error.count > 0;
  j.key("mean").value(any ? c.error.mean : std::nan(""));
  j.key("std").value(any ? c.error.stddev : std::nan(""));
  j.key("median").value(any ? c.median_px : std::nan(""));
  j.key("worst").value(any ? c.worst_px : std::nan(""));
  j.key("worst_point");
  if (any)
    j.value(c.worst_point);
  else
    j.null();
  j.key("count").value(static_cast<std::uint64_t>(c.error.count));
  j.end_object();
  j.key("per_point").begin_array();
  for (const auto& p : c.points) {
    j.begin_object().key("point").value(p.point).key("frame").value(p.frame);
    j.key("x").value(static_cast<double>(p.x)).key("y").value(static_cast<double>(p.y));
    j.key("status").value(p.status);
    if (!std::isnan(p.error_px)) {
      j.key("return_x").value(static_cast<double>(p.return_x));
      j.key("return_y").value(static_cast<double>(p.return_y));
      j.key("error_px").value(p.error_px);
    }
    j.end_object();
  }
  j.end_array();
  j.key("per_frame").begin_array();
  for (const auto& f : c.frames) {
    j.begin_object().key("id").value(f.id).key("pass").value(f.backward ? "backward" : "forward");
    j.key("status").value(f.status).key("correspondence_share").value(f.correspondence_share);
    if (f.backward) {
      j.key("forward_backward_px").value(f.forward_backward_px);
      j.key("points").value(static_cast<std::uint64_t>(f.points));
    }
    j.end_object();
  }
  j.end_array().end_object();
}

void write_run_manifest(const std::filesystem::path& file, const std::string& method,
                        const RunJob& job, std::size_t frames_done, std::size_t frames_total,
                        const std::string& status, const std::string& reason) {
  io::JsonWriter j;
  j.begin_object();
  j.key("method").value(method);
  j.key("job").begin_object().key("dataset").value(job.dataset);
  j.key("options").begin_object();
  for (const auto& [k, v] : job.options) j.key(k).value(v);
  j.end_object().key("exit_code");
  if (status == "running")
    j.null();
  else
    j.value(job.exit_code);
  j.end_object();
  j.key("run").begin_object().key("status").value(status);
  j.key("frames_done").value(static_cast<std::uint64_t>(frames_done));
  j.key("frames_total").value(static_cast<std::uint64_t>(frames_total));
  if (!reason.empty()) j.key("reason").value(reason);
  j.end_object();
  j.end_object();
  io::write_text_file(file, j.str() + "\n");
}

void write_run_summary(const std::filesystem::path& file, const TrackingRun& run,
                       const std::string& method, const engine::Context& context,
                       const tracker::TrackerParams& params, const RunJob* job) {
  io::JsonWriter j;
  j.begin_object();
  j.key("method").value(method);
  if (job) {
    j.key("job").begin_object().key("dataset").value(job->dataset);
    j.key("options").begin_object();
    for (const auto& [k, v] : job->options) j.key(k).value(v);
    j.end_object().key("exit_code").value(job->exit_code).end_object();
  }
  j.key("parameters").begin_object();
  for (const auto& e : tracker::param_entries()) {
    const std::string v = tracker::get_param(params, e.key);
    j.key(e.key);
    if (e.type == "boolean")
      j.value(v == "true");
    else if (e.type == "number" || e.type == "integer")
      j.value(std::stod(v));
    else
      j.value(v);
  }
  j.end_object();
  j.key("device").value(context.info().name);
  // How the run ended: the outputs of a partial, interrupted or failed run cover frames_done.
  j.key("run").begin_object().key("status").value(run_end_name(run.end));
  j.key("frames_done").value(static_cast<std::uint64_t>(run.frames.size()));
  j.key("frames_total").value(static_cast<std::uint64_t>(run.frames_total));
  std::uint64_t unreadable = 0;
  for (const auto& u : run.unreadable) unreadable += !u.empty();
  j.key("unreadable_frames").value(unreadable);
  if (!run.end_reason.empty()) j.key("reason").value(run.end_reason);
  j.end_object();
  if (!run.warnings.empty()) {  // plausibility (FrameTracker::warnings)
    j.key("warnings").begin_array();
    for (const auto& w : run.warnings) j.value(w);
    j.end_array();
  }
  j.key("frames").value(static_cast<std::uint64_t>(run.frames.size()));
  j.key("median_frame_ms").value(run.median_frame_ms);
  j.key("median_host_ms").value(run.median_host_ms);
  j.key("median_device_ms").value(run.median_device_ms);
  j.key("median_dispatches").value(run.median_dispatches);
  j.key("median_wall_ms").begin_object();
  for (const auto& [k, v] : run.median_wall_ms) j.key(k).value(v);
  j.end_object();
  j.key("median_gpu_ms").begin_object();
  for (const auto& [k, v] : run.median_gpu_ms) j.key(k).value(v);
  j.end_object();
  if (!run.median_kernel_ms.empty()) {  // SEMSUPER_PROFILE_KERNELS=1
    j.key("median_kernel_ms").begin_object();
    for (const auto& [k, v] : run.median_kernel_ms) j.key(k).value(v);
    j.end_object();
  }
  if (run.user_points) {  // the user's points: where they were bound, none scored
    const auto& t = *run.predicted;
    std::size_t bound = 0;
    for (const auto s : t.bound_surfel) bound += s >= 0;
    j.key("points").begin_object();
    j.key("count").value(static_cast<std::uint64_t>(t.point_count));
    j.key("bound").value(static_cast<std::uint64_t>(bound));
    j.key("unbound").begin_array();
    for (const auto& u : run.unbound) {
      j.begin_object().key("point").value(u.point).key("frame").value(u.frame);
      j.key("x").value(static_cast<double>(u.x)).key("y").value(static_cast<double>(u.y));
      j.key("reason").value(u.reason).end_object();
    }
    j.end_array();
    j.key("scored").value(
        "no: the user's points have no ground truth (a dataset's own ground truth is not "
        "followed when --points is given)");
    j.end_object();
  }
  if (run.cycle) write_cycle_json(j, *run.cycle);
  if (run.predicted && !run.user_points) {
    j.key("reprojection_error_px").begin_object();
    j.key("mean")
        .value(run.error.mean)
        .key("std")
        .value(run.error.stddev)
        .key("count")
        .value(static_cast<std::uint64_t>(run.error.count));
    j.end_object();
    j.key("no_motion_error_px").begin_object();
    j.key("mean").value(run.no_motion_error.mean).key("std").value(run.no_motion_error.stddev);
    j.end_object();
    if (run.near_boundary_error.count > 0) {
      j.key("near_boundary_error_px").begin_object();
      j.key("threshold_px").value(kNearBoundaryPx);
      j.key("mean").value(run.near_boundary_error.mean);
      j.key("std").value(run.near_boundary_error.stddev);
      j.key("count").value(static_cast<std::uint64_t>(run.near_boundary_error.count));
      j.key("no_motion_mean").value(run.near_boundary_no_motion_error.mean);
      j.end_object();
    }
    j.key("per_frame_error_px").begin_array();
    for (const auto& e : run.per_frame_error) {
      j.begin_object().key("frame").value(e.frame).key("tracker").value(e.tracker);
      j.key("no_motion")
          .value(e.no_motion)
          .key("points")
          .value(static_cast<std::uint64_t>(e.count))
          .end_object();
    }
    j.end_array();
    if (run.accuracy) {
      j.key("accuracy_rule").value(eval::describe_accuracy({}));
      eval::write_accuracy_json(j, *run.accuracy);
    }
  }
  j.key("per_frame").begin_array();
  for (std::size_t i = 0; i < run.frames.size(); ++i) {
    const auto& f = run.frames[i];
    j.begin_object();
    j.key("frame").value(static_cast<std::uint64_t>(i)).key("id").value(run.frame_ids[i]);
    j.key("status").value(frame_status(run, i));
    if (!run.unreadable[i].empty()) {  // nothing else is known about the frame
      j.key("reason").value(run.unreadable[i]).end_object();
      continue;
    }
    write_frame_fields(j, f);
    j.end_object();
  }
  j.end_array();
  j.end_object();
  io::write_text_file(file, j.str() + "\n");
}

}  // namespace semsuper::pipeline
