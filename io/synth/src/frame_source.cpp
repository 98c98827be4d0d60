#include "semsuper/synth/frame_source.h"

#include <memory>

#include "semsuper/synth/synth.h"

namespace semsuper::synth {

io::FrameSource synth_source(const std::string& preset, bool noisy, std::uint32_t frames,
                             std::uint32_t width, std::uint32_t height, std::uint32_t seed) {
  auto p = synth::preset(preset, noisy);
  if (seed) p.seed = seed;
  if (frames) p.frames = frames;
  if (width) p.width = width;
  if (height) p.height = height;
  const auto gen = std::make_shared<SceneGenerator>(p);
  io::FrameSource s;
  s.camera = gen->camera();
  s.classes = scene_classes();
  s.count = p.frames;
  s.frame_id = [](std::size_t i) { return static_cast<std::int64_t>(i); };
  // The ground truth of a frame arrives with its rendering: run_tracking copies it in.
  s.synth_tracks = std::make_shared<std::vector<std::vector<io::TrackPoint>>>(p.frames);
  s.load = [gen, tracks = s.synth_tracks](std::size_t i) {
    const auto f = gen->render(static_cast<std::uint32_t>(i));
    (*tracks)[i] = f.track_points;
    io::Frame out;
    out.id = static_cast<std::int64_t>(i);
    out.index = i;
    out.rgb = f.rgb;
    out.depth_m = f.depth_m;
    out.class_count = 4;
    out.probabilities = f.probabilities;
    out.labels = io::argmax_labels(f.probabilities, 4, f.labels.size());
    return out;
  };
  io::Tracks gt;
  gt.point_count = gen->boundary_distances_px().size();
  gt.boundary_distance_px = gen->boundary_distances_px();
  for (std::uint32_t k = 0; k < p.frames; ++k) gt.frame_ids.push_back(k);
  gt.entries.assign(gt.frame_ids.size() * gt.point_count, io::TrackPoint{});
  s.ground_truth = gt;
  return s;
}

}  // namespace semsuper::synth
