#include "fusion.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "semsuper/tracker/semantics.h"
#include "terms/energy_term.h"

namespace semsuper::tracker {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
}  // namespace

struct Fusion::PixelContext {
  const FrameSemantics& semantics;
  std::uint32_t groups, class_count;
  std::span<const std::uint8_t> labels;
  ClassScores scores(std::size_t i) const { return semantics.at(i, groups, class_count); }
  void push_scores(SurfelArrays& s, std::size_t i) const {
    if (groups == 0) return;
    const ClassScores sc = scores(i);
    for (std::uint32_t g = 0; g < groups; ++g) s.scores.push_back(sc[g]);
  }
};

Fusion::Fusion(engine::Context& context, const CameraIntrinsics& camera,
               const TrackerParams& params)
    : cam_(camera),
      params_(params),
      pixels_(std::size_t{camera.width} * camera.height),
      index_map_kernel_(context),
      merge_(context),
      compact_(context),
      ctx_(context),
      depth_map_(context, pixels_),
      index_map_(context, pixels_),
      flags_(context, pixels_),
      surfel_offsets_(context, 1),
      pixel_offsets_(
          context,
          2 * (std::size_t{FusionCompactKernel::run_count(static_cast<std::uint32_t>(pixels_))} +
               1)),
      deleted_(context, 1),
      candidates_(context, 4 * pixels_) {}

int Fusion::label_at(std::span<const std::uint8_t> labels, std::size_t i) const {
  return params_.graph.semantic_graph && !labels.empty() ? labels[i] : -1;
}

// Skinning of a new surfel at pixel i: class-restricted (hard) and / or JSD-weighted (soft).
Skinning Fusion::skin_surfel(const NodeIndex& index, const SurfelModel& model,
                             const PixelContext& px, const glm::vec3& p, std::size_t i) const {
  const int label = label_at(px.labels, i);
  const std::uint32_t groups = px.groups;
  if (!params_.semantic.soft_skinning || groups == 0 || model.graph.scores.empty())
    return index.skin(p, label);
  const ClassScores si = px.scores(i);
  return index.skin(p, label, [&](std::uint32_t j) {
    ClassScores sj{};
    for (std::uint32_t g = 0; g < groups; ++g) sj[g] = model.graph.scores[j * groups + g];
    return std::exp(-params_.semantic.skinning_jsd_scale * jsd(si, sj, groups));
  });
}

void Fusion::initialise(SurfelModel& model, const FrameMaps& maps, const FrameSemantics& semantics,
                        std::uint32_t class_count, std::span<const float> rgb,
                        std::span<const std::uint8_t> labels) {
  const auto pts = maps.points->download<glm::vec4>();
  const auto nrm = maps.normals->download<glm::vec4>();
  const auto att = maps.attributes->download<glm::vec4>();
  const std::uint32_t groups = model.class_groups;
  const PixelContext px{semantics, groups, class_count, labels};
  auto& graph = model.graph;
  graph = build_ed_graph(pts, cam_.width, cam_.height, params_.graph, labels);
  if (groups > 0) {  // node scores: those of the node's pixel (nodes sit on pixels at frame 0)
    graph.class_groups = groups;
    graph.scores.clear();
    for (const auto& g : graph.positions) {
      const long u = std::clamp(std::lround(cam_.fx * g.x / g.z + cam_.cx), 0L,
                                static_cast<long>(cam_.width) - 1);
      const long v = std::clamp(std::lround(cam_.fy * g.y / g.z + cam_.cy), 0L,
                                static_cast<long>(cam_.height) - 1);
      const ClassScores sc =
          px.scores(static_cast<std::size_t>(v) * cam_.width + static_cast<std::size_t>(u));
      for (std::uint32_t k = 0; k < groups; ++k) graph.scores.push_back(sc[k]);
    }
  }
  weigh_graph_by_semantics(graph, params_.semantic.graph_jsd_scale);
  NodeIndex index(graph, params_.fusion.node_reach_factor);
  SurfelArrays s;
  s.class_groups = groups;
  for (std::size_t i = 0; i < pixels_; ++i) {
    if (pts[i].w < 0.5f) continue;
    const auto sk = skin_surfel(index, model, px, glm::vec3(pts[i]), i);
    if (!sk.valid) continue;
    px.push_scores(s, i);
    s.positions.push_back(glm::vec4(glm::vec3(pts[i]), att[i].x));
    s.normals.push_back(glm::vec4(glm::vec3(nrm[i]), att[i].y));
    s.colours.push_back(glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], 0.0f));
    s.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
    s.weights.push_back(glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
    model.ids.push_back(model.next_id++);
  }
  model.resize_node_tables();
  model.upload(s);
}

// New nodes for the candidates no node reaches (tissue first seen now: under a moved tool,
// in depth holes of frame 0, past the first view's edge); resizes the node tables. Returns
// whether the graph grew.
bool Fusion::grow_graph(SurfelModel& model, const PixelContext& px,
                        std::span<const std::size_t> candidates, std::span<const Skinning> skins,
                        std::span<const glm::vec4> pts) const {
  std::vector<std::size_t> unreached;
  for (std::size_t k = 0; k < candidates.size(); ++k)
    if (!skins[k].valid) unreached.push_back(candidates[k]);
  auto& graph = model.graph;
  const auto added =
      grow_ed_graph(graph, pts, cam_.width, unreached,
                    params_.graph.semantic_graph ? px.labels : std::span<const std::uint8_t>{},
                    params_.graph.max_nodes);
  if (added.empty()) return false;
  for (const std::size_t i : added) {
    const ClassScores sc = px.scores(i);
    for (std::uint32_t g = 0; g < graph.class_groups; ++g) graph.scores.push_back(sc[g]);
  }
  weigh_graph_by_semantics(graph, params_.semantic.graph_jsd_scale);
  model.resize_node_tables();
  return true;
}

void Fusion::fuse(engine::Recorder& rec, SurfelModel& model, const FrameMaps& maps,
                  const FrameSemantics& semantics, std::uint32_t class_count,
                  std::span<const float> rgb, std::span<const std::uint8_t> labels,
                  std::size_t frame, FrameResult& r) {
  const auto& fp = params_.fusion;
  const std::uint32_t groups = model.class_groups;
  rec.begin();
  rec.begin_stage("fusion");
  const SurfelBuffers surfels = model.view();
  index_map_kernel_.record(rec, cam_, surfels, depth_map_.buffer(), index_map_.buffer());
  MergeSettings ms;
  ms.merge_distance_m = static_cast<float>(fp.merge_distance_m);
  ms.merge_normal_cos = static_cast<float>(std::cos(fp.merge_normal_angle_rad));
  ms.confidence_cap = static_cast<float>(fp.confidence_cap);
  ms.same_label_only = params_.semantic.same_label_fusion;
  ms.keep_colour = fp.keep_colour;
  merge_.record(rec, cam_.width, cam_.height, static_cast<std::uint32_t>(frame), ms, maps, surfels,
                index_map_.buffer(), flags_.buffer());
  // Deletion and the new-surfel candidates by prefix sums on the device (fusion_compact): the
  // host reads counts and the candidates, never the model.
  CompactSettings cs;
  cs.frame = static_cast<std::uint32_t>(frame);
  cs.unseen_frames_before_delete = static_cast<float>(fp.unseen_frames_before_delete);
  cs.stable_confidence = static_cast<float>(fp.stable_confidence);
  const std::uint32_t count = surfels.count;
  ensure(ctx_, surfel_offsets_, FusionCompactKernel::run_count(count) + 1);
  rec.end_stage();
  rec.begin_stage("fusion_compact_surfels");
  compact_.record_surfel_count(rec, surfels, cs, surfel_offsets_.buffer());
  rec.end_stage();
  rec.begin_stage("fusion_compact_pixels");
  compact_.record_pixels(rec, cam_.width, cam_.height, flags_.buffer(), maps,
                         pixel_offsets_.buffer(), candidates_.buffer());
  rec.end_stage();
  rec.submit_and_wait();
  collect_gpu(rec, r);

  const auto t0 = Clock::now();
  std::uint32_t kept = 0;
  surfel_offsets_.buffer().download_bytes(
      std::as_writable_bytes(std::span(&kept, 1)),
      std::size_t{FusionCompactKernel::run_count(count)} * sizeof(std::uint32_t));
  const CompactedPixels pixels = FusionCompactKernel::read_pixels(
      static_cast<std::uint32_t>(pixels_), pixel_offsets_, candidates_);
  r.surfels_merged = pixels.merged;
  double device_ms = 0;
  if (kept < count) {  // stale surfels: the kept ones into the spare buffers, which then swap
    model.ensure_spare(kept + pixels.candidates.size());
    ensure(ctx_, deleted_, count - kept);
    rec.begin();
    rec.begin_stage("fusion");
    compact_.record_surfel_scatter(rec, surfels, model.spare_view(kept), cs,
                                   surfel_offsets_.buffer(), deleted_.buffer());
    rec.end_stage();
    const auto t1 = Clock::now();
    rec.submit_and_wait();
    device_ms = ms_since(t1);  // the device's time, not the host's
    collect_gpu(rec, r);
    std::vector<std::uint32_t> deleted(count - kept);
    deleted_.buffer().download_bytes(std::as_writable_bytes(std::span(deleted)));
    std::vector<std::int64_t> kept_ids;
    kept_ids.reserve(kept);
    for (std::size_t i = 0, d = 0; i < count; ++i) {
      if (d < deleted.size() && deleted[d] == i) {
        ++d;
        continue;
      }
      kept_ids.push_back(model.ids[i]);
    }
    model.ids = std::move(kept_ids);
    model.swap_spare(kept);
    r.surfels_deleted = count - kept;
  }

  const PixelContext px{semantics, groups, class_count, labels};
  // New surfels in pixel order (deterministic), each skinned once; again only if new nodes
  // (which may be among anyone's nearest) were added for the unreached ones.
  const auto& cands = pixels.candidates;
  auto skin_all = [&] {
    const NodeIndex index(model.graph, fp.node_reach_factor);
    std::vector<Skinning> skins;
    skins.reserve(cands.size());
    for (const auto& c : cands) skins.push_back(skin_surfel(index, model, px, c.point, c.pixel));
    return skins;
  };
  auto skins = skin_all();
  if (params_.graph.grow &&
      std::any_of(skins.begin(), skins.end(), [](const Skinning& sk) { return !sk.valid; })) {
    std::vector<glm::vec4> pts(pixels_, glm::vec4(0.0f));  // the candidates' points, by pixel
    std::vector<std::size_t> pixels_of;
    for (const auto& c : cands) {
      pts[c.pixel] = c.point;
      pixels_of.push_back(c.pixel);
    }
    if (grow_graph(model, px, pixels_of, skins, pts)) skins = skin_all();
  }
  SurfelArrays added;
  added.class_groups = groups;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const FusionCandidate& c = cands[k];
    const std::size_t i = c.pixel;
    const Skinning& sk = skins[k];
    if (model.count + added.size() >= fp.max_surfels) break;
    if (!sk.valid) continue;  // no ED node within reach (growth off or capped): not added
    px.push_scores(added, i);
    added.positions.push_back(glm::vec4(glm::vec3(c.point), c.attributes.x));
    added.normals.push_back(glm::vec4(glm::vec3(c.normal), c.attributes.y));
    added.colours.push_back(
        glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], static_cast<float>(frame)));
    added.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
    added.weights.push_back(glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
    model.ids.push_back(model.next_id++);
  }
  r.surfels_added = added.size();
  const auto t2 = Clock::now();
  model.reserve(rec, model.count + added.size());  // a device copy when the buffers grow
  device_ms += ms_since(t2);
  model.append(added);
  r.wall_ms["fusion_host"] += ms_since(t0) - device_ms;
}

}  // namespace semsuper::tracker
