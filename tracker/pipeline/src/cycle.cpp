// `track --cycle`'s backward pass: the frames tracked again in reverse order to the first, and
// each followed point's return error.
#include <cmath>
#include <map>

#include "run_state.h"

namespace semsuper::pipeline {

void Run::cycle(TrackingRun& run, const std::function<void(std::size_t, std::size_t)>& progress) {
  const auto& s = *state_;
  const tracker::Tracker& tr = tracker_.tracker();
  // After the forward pass's model was kept (surfels.ply): the frames backward to the first.
  CycleReport cy;
  cy.points_from = s.cycle_from;
  std::map<std::int64_t, std::vector<io::TrackPoint>> back;  // per frame id
  const io::Tracks& fwd = s.cycler->predicted();
  for (std::size_t i = 0; i < run.frames.size(); ++i)
    if (run.unreadable[i].empty())
      cy.frames.push_back({run.frame_ids[i], false, frame_status(run, i),
                           correspondence_share(run.frames[i], tr.params()), std::nan(""), 0});
  if (run.end != RunEnd::complete) {
    cy.end = run.end;
    cy.end_reason = "the forward pass did not complete";
  }
  for (std::size_t k = 0; cy.end == RunEnd::complete && k + 1 < src_.count; ++k) {
    const std::size_t i = src_.count - 2 - k;
    const std::int64_t id = src_.frame_id(i);
    std::optional<io::Frame> f;
    try {
      f = src_.load(i);
    } catch (const std::exception&) {  // reported on the way forward; skipped again
    }
    if (f) {
      try {
        const tracker::FrameResult back_result = track_one(*f, false);
        auto now = s.cycler->follow(tr);
        CycleReport::Frame row{id,
                               true,
                               frame_status(back_result),
                               correspondence_share(back_result, tr.params()),
                               std::nan(""),
                               0};
        // How far the two passes' predictions of this frame lie apart.
        if (const auto ff = fwd.frame_index(id); ff >= 0) {
          double sum = 0;
          for (std::size_t p = 0; p < now.size(); ++p) {
            const auto& a = fwd.at(static_cast<std::size_t>(ff), p);
            if (!a.visible || !now[p].visible) continue;
            sum += std::hypot(double{a.x} - now[p].x, double{a.y} - now[p].y);
            ++row.points;
          }
          if (row.points) row.forward_backward_px = sum / static_cast<double>(row.points);
        }
        cy.frames.push_back(row);
        back[id] = std::move(now);
      } catch (const std::exception& e) {
        cy.end = RunEnd::failed;
        cy.end_reason = e.what();
      }
    }
    if (progress) progress(src_.count + k + 1, 2 * src_.count - 1);
    if (control_.stop && control_.stop()) cy.end = RunEnd::interrupted;
  }
  // Each point's return: the backward prediction at its query frame against where it was given.
  std::vector<double> errors;
  const std::int64_t last_id = src_.count ? src_.frame_id(src_.count - 1) : 0;
  for (const auto& q : io::first_visible(*s.cycle_tracks)) {
    const auto p = static_cast<std::size_t>(s.cycle_tracks->point_index(q.point));
    CycleReport::Point pt{q.point, *q.frame, q.x, q.y, "returned", 0, 0, std::nan("")};
    const auto it = back.find(*q.frame);
    if (p >= fwd.bound_surfel.size() || fwd.bound_surfel[p] < 0) {
      pt.status = "not bound";
    } else if (*q.frame == last_id) {
      pt.status = "no cycle";
    } else if (it == back.end()) {
      pt.status = "not reached";
    } else {
      const auto& e = it->second[p];
      if (!e.visible) pt.status = "invisible";  // lost or out of view: its position is scored
      pt.return_x = e.x;
      pt.return_y = e.y;
      pt.error_px = std::hypot(double{e.x} - q.x, double{e.y} - q.y);
      errors.push_back(pt.error_px);
      if (cy.worst_point < 0 || pt.error_px > cy.worst_px) {
        cy.worst_px = pt.error_px;
        cy.worst_point = q.point;
      }
    }
    cy.points.push_back(pt);
  }
  cy.error.count = errors.size();
  if (!errors.empty()) {
    cy.error.mean = cy.error.stddev = 0;
    for (double e : errors) cy.error.mean += e / static_cast<double>(errors.size());
    for (double e : errors)
      cy.error.stddev +=
          (e - cy.error.mean) * (e - cy.error.mean) / static_cast<double>(errors.size());
    cy.error.stddev = std::sqrt(cy.error.stddev);
    cy.median_px = median(errors);
  }
  run.cycle = std::move(cy);
}

}  // namespace semsuper::pipeline
