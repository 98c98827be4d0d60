#include "semsuper/pipeline/follower.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "semsuper/io/error.h"

namespace semsuper::pipeline {

io::Tracks user_points(const std::string& spec, std::optional<std::int64_t> frame,
                       std::int64_t first_frame) {
  std::error_code ec;
  std::vector<io::QueryPoint> q;
  if (std::filesystem::is_regular_file(spec, ec)) {
    q = io::read_query_points(spec, frame);
    try {
      return io::query_tracks(q, frame.value_or(first_frame));
    } catch (const std::invalid_argument& e) {
      throw io::IoError(spec, e.what());
    }
  }
  if (spec.find(',') == std::string::npos)
    throw io::IoError(spec, "no such file (and not x,y;x,y pixels)");
  try {
    q = io::parse_query_points(spec);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(e.what()) + " (nor is '" + spec + "' a file)");
  }
  return io::query_tracks(q, frame.value_or(first_frame));
}

io::Tracks grid_points(std::uint32_t width, std::uint32_t height, std::uint32_t columns,
                       std::int64_t frame) {
  columns = std::max(1u, columns);
  const auto rows = std::max<std::uint32_t>(
      1, static_cast<std::uint32_t>(
             std::lround(static_cast<double>(columns) * height / std::max(1u, width))));
  std::vector<io::QueryPoint> q;
  for (std::uint32_t r = 0; r < rows; ++r)
    for (std::uint32_t k = 0; k < columns; ++k)
      q.push_back({static_cast<std::int64_t>(q.size()), frame,
                   static_cast<float>((k + 0.5) * width / columns),
                   static_cast<float>((r + 0.5) * height / rows)});
  return io::query_tracks(q, frame);
}

TrackFollower::TrackFollower(const io::Tracks& gt, bool every_frame) : every_frame_(every_frame) {
  offset_.assign(gt.point_count, glm::vec2(0));
  pred_.point_count = still_.point_count = gt.point_count;
  pred_.point_ids = still_.point_ids = gt.point_ids;
  bound_.assign(gt.point_count, -1);
  first_seen_.assign(gt.point_count, glm::vec2(0));
  seen_.assign(gt.point_count, false);
  last_position_.assign(gt.point_count, std::nullopt);
  last_.assign(gt.point_count, io::TrackPoint{});
  if (every_frame_) {
    pred_.bound_surfel.assign(gt.point_count, -1);
    pred_.last_surfel.assign(gt.point_count, -1);
  }
}

namespace {

// Why Tracker::bind found no surfel for a pixel inside the image and not excluded.
std::string bind_failure(const glm::vec2& px, const BindFrame* frame, float bind_distance_m) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "no surfel within %.1f mm (the bind distance) of its 3-D point",
                1000.0 * bind_distance_m);
  if (!frame || frame->depth_m.empty()) return std::string(buf) + " (or no depth there)";
  const auto k = static_cast<std::size_t>(std::lround(px.y)) * frame->width +
                 static_cast<std::size_t>(std::lround(px.x));
  const float z = k < frame->depth_m.size() ? frame->depth_m[k] : 0.0f;
  const bool in_range =
      frame->max_depth_m <= 0 || (z >= frame->min_depth_m && z <= frame->max_depth_m);
  if (!(std::isfinite(z) && z > 0 && in_range))
    return "no depth at the pixel, and no surfel projects within 8 px of it";
  return buf;
}

}  // namespace

void TrackFollower::update(const tracker::Tracker& tr, const io::Tracks& gt, std::int64_t id,
                           const BindFrame* frame) {
  if (frame && frame->width && frame->height) {
    width_ = frame->width;
    height_ = frame->height;
  }
  const auto gf = gt.frame_index(id);
  if (gf < 0 && !every_frame_) return;
  // Bind tracks first visible in this frame, then predict every bound one.
  std::vector<glm::vec2> px;
  std::vector<std::size_t> which;
  const auto refuse = [&](std::size_t p, const glm::vec2& at, std::string reason) {
    unbound_.push_back({p, gt.point_id(p), id, at.x, at.y, std::move(reason)});
  };
  for (std::size_t p = 0; gf >= 0 && p < gt.point_count; ++p) {
    const auto& g = gt.at(static_cast<std::size_t>(gf), p);
    if (g.visible && !seen_[p]) {
      seen_[p] = true;
      first_seen_[p] = glm::vec2(g.x, g.y);
    }
    if (bound_[p] < 0 && g.visible) {
      const glm::vec2 at(g.x, g.y);
      if (every_frame_ && width_ && height_) {
        // A point the user placed off the tissue is said so, not bound to a neighbour.
        const long u = std::lround(g.x), v = std::lround(g.y);
        if (!(std::isfinite(g.x) && std::isfinite(g.y)) || u < 0 || v < 0 ||
            u >= static_cast<long>(width_) || v >= static_cast<long>(height_)) {
          refuse(
              p, at,
              "outside the " + std::to_string(width_) + "x" + std::to_string(height_) + " image");
          continue;
        }
        const auto k = static_cast<std::size_t>(v) * width_ + static_cast<std::size_t>(u);
        if (frame && k < frame->excluded.size() && frame->excluded[k]) {
          refuse(p, at, "on a tool or masked pixel (excluded from the tissue model)");
          continue;
        }
      }
      px.push_back(at);
      which.push_back(p);
    }
  }
  if (!px.empty()) {
    const float reach = 0.01f * tr.params().scene_scale;  // 1 cm at 5-20 cm
    const auto ids = tr.bind(px, reach);
    // A track is the bound surfel's projection plus the sub-pixel offset it had when bound:
    // surfels sit on pixel centres, ground-truth points do not.
    const auto at_bind = tr.project(ids);
    for (std::size_t k = 0; k < ids.size(); ++k) {
      bound_[which[k]] = ids[k];
      if (at_bind[k]) offset_[which[k]] = px[k] - *at_bind[k];
      if (!every_frame_) continue;
      if (ids[k] < 0) {
        refuse(which[k], px[k], bind_failure(px[k], frame, reach));
      } else {
        pred_.bound_surfel[which[k]] = ids[k];
        // A point that failed at an earlier frame and binds now is no longer unbound.
        std::erase_if(unbound_, [&](const UnboundPoint& u) { return u.index == which[k]; });
      }
    }
  }
  pred_.frame_ids.push_back(id);
  still_.frame_ids.push_back(id);
  const auto now = predict(tr);
  for (std::size_t p = 0; p < gt.point_count; ++p) {
    io::TrackPoint s;
    s.x = first_seen_[p].x;
    s.y = first_seen_[p].y;
    s.visible = seen_[p];
    pred_.entries.push_back(now[p]);
    still_.entries.push_back(s);
    if (every_frame_) pred_.last_surfel[p] = bound_[p];
  }
}

std::vector<io::TrackPoint> TrackFollower::follow(const tracker::Tracker& tr) {
  return predict(tr);
}

std::vector<io::TrackPoint> TrackFollower::predict(const tracker::Tracker& tr) {
  const std::size_t n = bound_.size();
  auto where = tr.positions(bound_);  // one download for the projections and last positions
  auto now = tr.project(where);
  // A point whose surfel was deleted (fusion drops unstable surfels unseen for a while, e.g. a
  // duplicate that lost its pixels to a neighbour) moves on with the surfel nearest where the
  // lost one last was, in 3-D, the prediction continuing from its last pixel.
  std::vector<glm::vec3> lost_at;
  std::vector<std::size_t> lost;
  for (std::size_t p = 0; p < n; ++p)
    if (bound_[p] >= 0 && !now[p] && last_position_[p]) {
      lost_at.push_back(*last_position_[p]);
      lost.push_back(p);
    }
  if (!lost.empty()) {
    const auto ids = tr.nearest_surfels(lost_at, 0.003f * tr.params().scene_scale);
    const auto found = tr.positions(ids);
    const auto at = tr.project(found);
    for (std::size_t k = 0; k < lost.size(); ++k)
      if (at[k] && has_last_) {
        const auto& last = last_[lost[k]];
        bound_[lost[k]] = ids[k];
        offset_[lost[k]] = glm::vec2(last.x, last.y) - *at[k];
        now[lost[k]] = at[k];
        where[lost[k]] = found[k];
      }
  }
  for (std::size_t p = 0; p < n; ++p)
    if (where[p]) last_position_[p] = where[p];
  std::vector<io::TrackPoint> out(n);
  for (std::size_t p = 0; p < n; ++p) {
    io::TrackPoint& e = out[p];
    if (now[p]) {
      e.x = now[p]->x + offset_[p].x;
      e.y = now[p]->y + offset_[p].y;
      e.visible = true;
      if (every_frame_) {
        e.has_xyz = true;
        e.xyz = {where[p]->x, where[p]->y, where[p]->z};
        // Out of view is not visible (the surfel lives on, and may come back into view).
        if (width_ && height_)
          e.visible = e.x >= -0.5f && e.y >= -0.5f && e.x < static_cast<float>(width_) - 0.5f &&
                      e.y < static_cast<float>(height_) - 0.5f;
      }
    } else if (bound_[p] >= 0 && has_last_) {  // lost, none near: keep the last
      e = last_[p];
      e.visible = false;
    }  // never bound: missing (invisible at (0, 0)), no prediction to score
  }
  last_ = out;
  has_last_ = true;
  return out;
}

void TrackFollower::drop_partial_frame() {
  for (auto* t : {&pred_, &still_}) {
    const std::size_t n = t->point_count ? t->entries.size() / t->point_count : 0;
    t->frame_ids.resize(std::min(t->frame_ids.size(), n));
    t->entries.resize(t->frame_ids.size() * t->point_count);
  }
}

}  // namespace semsuper::pipeline
