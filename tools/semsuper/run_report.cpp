#include "run_report.h"

#include <cmath>
#include <cstdio>

namespace semsuper::tools {

// --cycle: the return error, and per point when there are few.
void print_cycle(const CycleReport& c) {
  std::size_t returned = 0, invisible = 0, other = 0;
  for (const auto& p : c.points) {
    returned += p.status == "returned";
    invisible += p.status == "invisible";
    other += p.status != "returned" && p.status != "invisible";
  }
  const std::string& from = c.points_from;
  if (c.error.count == 0) {
    std::printf("  cycle error          nothing returned (%zu points of %s; %s)\n", c.points.size(),
                from.c_str(), c.end == RunEnd::complete ? "none bound" : run_end_name(c.end));
    return;
  }
  std::printf(
      "  cycle error          mean %.2f, median %.2f, worst %.2f px (point %lld) over %zu points "
      "of %s, forward then back to their frames%s\n",
      c.error.mean, c.median_px, c.worst_px, static_cast<long long>(c.worst_point), c.error.count,
      from.c_str(), c.end == RunEnd::complete ? "" : " (backward pass stopped early)");
  if (invisible || other)
    std::printf(
        "                       %zu returned visible, %zu invisible (scored), %zu not "
        "scored (not bound, no cycle or not reached; summary.json \"cycle\")\n",
        returned, invisible, other);
  if (c.points.size() <= 12)
    for (const auto& p : c.points) {
      if (std::isnan(p.error_px))
        std::printf("    point %-4lld frame %-6lld (%.1f, %.1f)  %s\n",
                    static_cast<long long>(p.point), static_cast<long long>(p.frame), p.x, p.y,
                    p.status.c_str());
      else
        std::printf("    point %-4lld frame %-6lld (%.1f, %.1f) -> (%.1f, %.1f)  %.2f px%s\n",
                    static_cast<long long>(p.point), static_cast<long long>(p.frame), p.x, p.y,
                    p.return_x, p.return_y, p.error_px,
                    p.status == "returned" ? "" : "  (invisible)");
    }
  std::printf(
      "                       (it bounds drift, not accuracy: standing still scores 0; "
      "docs/usage.md)\n");
}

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
  if (run.predicted && !run.user_points && run.error.count == 0)  // no score is not 0 px
    std::printf(
        "  reprojection error   nothing scored (no ground-truth entry after a point's first "
        "visible frame has a prediction)\n");
  else if (run.predicted && !run.user_points)
    std::printf(
        "  reprojection error   %.2f (%.2f) px over %zu visible points; no-motion baseline %.2f "
        "(%.2f) px\n",
        run.error.mean, run.error.stddev, run.error.count, run.no_motion_error.mean,
        run.no_motion_error.stddev);
  if (run.user_points) {
    const std::size_t n = run.predicted->point_count;
    std::printf("  points               %zu of %zu bound and followed on every frame%s\n",
                n - run.unbound.size(), n,
                run.unbound.empty() ? "" : " (the others: stderr, summary.json \"points\")");
  }
  if (run.cycle) print_cycle(*run.cycle);
}

// --trace: the solver's trials of one frame, one line each.
}  // namespace semsuper::tools
