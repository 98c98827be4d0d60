#include "semsuper/tracker/tracker.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "frame_ingest.h"
#include "fusion.h"
#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/frame_attributes.h"
#include "semsuper/tracker/optical_flow.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/solver.h"
#include "semsuper/tracker/warp_surfels.h"
#include "surfel_model.h"
#include "terms/energy_term.h"

namespace semsuper::tracker {

const char* status_name(FrameStatus s) {
  switch (s) {
    case FrameStatus::initialised:
      return "initialised";
    case FrameStatus::tracked:
      return "tracked";
    case FrameStatus::too_few_correspondences:
      return "too_few_correspondences";
    case FrameStatus::non_finite:
      return "non_finite";
    case FrameStatus::no_valid_pixels:
      return "no_valid_pixels";
  }
  return "?";
}

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
// The median of a frame's positive depths (0 when there are none).
float median_depth(std::span<const float> depth) {
  std::vector<float> v;
  v.reserve(depth.size());
  for (float z : depth)
    if (z > 0 && std::isfinite(z)) v.push_back(z);
  if (v.empty()) return 0.0f;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}
// A term's report name: its component's without the kernel suffix (icp, morph, render, flow).
std::string report_name(const EnergyTerm& term) {
  std::string name = term.name();
  for (const std::string suffix : {"_terms", "_loss"})
    if (name.size() > suffix.size() && name.ends_with(suffix))
      name.resize(name.size() - suffix.size());
  return name;
}
}  // namespace

// A frame reads one way: ingest -> preprocess -> solve -> commit -> fuse, each stage taking the
// previous one's output; the model (SurfelModel) is the only state carried between frames.
struct Tracker::Impl {
  engine::Context& ctx;
  CameraIntrinsics cam;
  TrackerParams params;
  std::size_t pixels;
  bool cpu_device;  // lavapipe, SwiftShader: the device's work runs on the host's cores
  // Preprocessing and commit kernels, created once.
  BilateralDepthKernel bilateral;
  DepthToPointsKernel to_points;
  EstimateNormalsKernel to_normals;
  FrameAttributesKernel attributes_kernel;
  WarpSurfelsKernel warp;
  engine::Recorder rec;
  // The frame on the device (reused every frame).
  engine::TypedBuffer<float> depth, filtered_depth;
  engine::TypedBuffer<glm::vec4> colours;
  engine::TypedBuffer<std::uint32_t> excluded;
  std::vector<bool> excluded_classes;       // Tracker::exclude_classes
  std::vector<std::uint8_t> last_excluded;  // the last frame's, as applied
  engine::Image points, normals, attrs;
  engine::TypedBuffer<glm::vec4> frame_scores;
  engine::TypedBuffer<std::uint32_t> frame_labels;
  FrameSemantics semantics;            // the frame's, as ingest left it
  std::vector<glm::vec4> host_scores;  // its host copy where the device's memory is not read
  std::vector<std::uint32_t> host_labels;
  // Semantics: fixed by the first frame that has them (class_count 0: none).
  std::uint32_t class_count = 0;
  SurfelModel model;
  Fusion fusion;
  std::vector<std::unique_ptr<EnergyTerm>> terms;  // the order their rows and costs are summed
  // Where the regularisers' cost enters the sum of the terms' (Evaluation::regularisers_after):
  // before the render term, the order of the costs before the terms were components, so that
  // runs stay bit-identical.
  std::size_t regularisers_after = 0;
  std::size_t frame = 0;
  DeformationParams last_step;  // the last tracked frame's deformation (solver.warm_start)

  Impl(engine::Context& c, const CameraIntrinsics& k, const TrackerParams& p)
      : ctx(c),
        cam(k),
        params(p),
        pixels(std::size_t{k.width} * k.height),
        cpu_device(c.info().type == "cpu"),
        bilateral(c),
        to_points(c),
        to_normals(c),
        attributes_kernel(c),
        warp(c),
        rec(c),
        depth(c, pixels),
        filtered_depth(c, pixels),
        colours(c, pixels),
        excluded(c, pixels),
        points(c, k.width, k.height, engine::ImageFormat::rgba32f),
        normals(c, k.width, k.height, engine::ImageFormat::rgba32f),
        attrs(c, k.width, k.height, engine::ImageFormat::rgba32f),
        frame_scores(c, 1),
        frame_labels(c, pixels),
        model(c),
        fusion(c, k, p) {
    make_terms();
  }

  // The parts that take their settings (lengths among them) once from the parameters: the terms
  // and fusion. The frame's resources and the kernels read the parameters per dispatch.
  void make_terms() {
    terms.clear();
    terms.push_back(make_icp_term(ctx, params));
    terms.push_back(make_morph_term(ctx, params));
    terms.push_back(make_render_term(ctx, params, warp));
    terms.push_back(make_flow_term(ctx, params));
    regularisers_after = 0;
    while (regularisers_after < terms.size() && report_name(*terms[regularisers_after]) != "render")
      ++regularisers_after;
  }

  // --- scene scale: scene_scale auto is fixed by the first frame with depth (its median), an
  // explicit step before anything is built on the lengths: the terms and fusion are made for it.
  void resolve_scene_scale(std::span<const float> depth_m) {
    const float z = median_depth(depth_m);
    if (!(z > 0)) return;  // no depth yet: nothing is built on the lengths either
    const float s = auto_scene_scale(z);
    if (s == 1.0f) {
      params.scene_scale = 1.0f;
      return;  // the lengths as they are: what was made for them stands
    }
    params = scaled_to_scene(params, s);
    fusion.set_params(params);
    make_terms();
  }

  // --- exclusion: the caller's pixels and, while exclude_tool, those of excluded classes -----
  // Returns the map every stage reads (FrameInput::excluded of the frame as tracked); empty
  // when nothing is excluded.
  std::span<const std::uint8_t> exclusion(const FrameInput& in) {
    const bool by_class =
        params.exclude_tool && in.class_exclusion && !in.labels.empty() &&
        std::find(excluded_classes.begin(), excluded_classes.end(), true) != excluded_classes.end();
    if (!by_class) {
      last_excluded.assign(in.excluded.begin(), in.excluded.end());
      return in.excluded;
    }
    exclude_by_class(in.excluded, in.labels, excluded_classes, last_excluded);
    return last_excluded;
  }

  // --- ingest: the input checked and on the device; its semantics as the kernels read them ----
  // (frame_ingest.h: each written once, in the device's memory where the host can write it).
  const FrameSemantics& ingest(const FrameInput& in, FrameResult& r) {
    const auto t0 = Clock::now();
    depth.upload(in.depth_m);
    write_buffer(colours, [&](std::span<glm::vec4> out) { write_colours(in.rgb, out); });
    write_buffer(excluded, [&](std::span<std::uint32_t> out) { write_excluded(in.excluded, out); });
    semantics_of(in);
    r.wall_ms["upload"] = ms_since(t0);
    return semantics;
  }

  // Per-pixel scores and labels of a frame, interleaved for the kernels (groups vec4s per
  // pixel); fixes the class count on the first frame with semantics.
  void semantics_of(const FrameInput& in) {
    semantics.present = !in.labels.empty() || !in.probabilities.empty();
    semantics.scores = {};
    semantics.labels = {};
    if (!semantics.present) return;
    if (in.class_count == 0 || in.class_count > kMaxClasses)
      throw std::invalid_argument("Tracker::track: " + std::to_string(in.class_count) +
                                  " classes; labelled frames need 1.." +
                                  std::to_string(kMaxClasses));
    if (!in.probabilities.empty() && in.probabilities.size() != pixels * in.class_count)
      throw std::invalid_argument("Tracker::track: probabilities are not class_count planes");
    if (class_count == 0) {
      class_count = in.class_count;
      model.class_groups = class_groups_for(class_count);
      frame_scores = engine::TypedBuffer<glm::vec4>(ctx, pixels * model.class_groups);
    } else if (in.class_count != class_count) {
      throw std::invalid_argument("Tracker::track: frame has " + std::to_string(in.class_count) +
                                  " classes, the model " + std::to_string(class_count));
    }
    const std::span<glm::vec4> scores = written_in_place_or(frame_scores, host_scores);
    const std::span<std::uint32_t> labels = written_in_place_or(frame_labels, host_labels);
    write_semantics(in, class_count, model.class_groups, scores, labels);
    upload_written<glm::vec4>(frame_scores, scores);
    upload_written<std::uint32_t>(frame_labels, labels);
    semantics.scores = scores;
    semantics.labels = labels;
  }

  // The views the kernels bind: this frame's maps and the model.
  TermFrame term_frame(const FrameInput& in, const FrameSemantics& sem) const {
    TermFrame f;
    f.camera = cam;
    f.surfels = model.view();
    f.maps = {&points,
              &normals,
              &attrs,
              &colours.buffer(),
              &excluded.buffer(),
              &frame_labels.buffer(),
              sem.present ? model.class_groups : 0u,
              &frame_scores.buffer()};
    f.class_count = class_count;
    f.input = &in;
    if (sem.present) f.labels = sem.labels;
    f.index = frame;
    return f;
  }

  // --- preprocess: depth -> points, normals, attributes; the terms' per-frame preparation ------
  void preprocess(const TermFrame& f, FrameResult& r) {
    const auto t0 = Clock::now();
    const DepthRange range{params.min_depth_m, params.max_depth_m};
    rec.begin();
    rec.begin_stage("preprocess");
    const engine::Buffer* d = &depth.buffer();
    if (params.bilateral_radius_px > 0) {
      bilateral.record(rec, cam.width, cam.height,
                       {params.bilateral_radius_px, params.bilateral_sigma_space_px,
                        params.bilateral_sigma_range_m},
                       depth.buffer(), filtered_depth.buffer());
      d = &filtered_depth.buffer();
    }
    to_points.record(rec, cam, range, *d, points);
    to_normals.record(rec, points, normals, params.max_depth_jump_m, params.normal_radius_px);
    attributes_kernel.record(rec, points, normals, excluded.buffer(), attrs, params.border_px,
                             0.5f * (cam.fx + cam.fy));
    rec.end_stage();
    for (auto& t : terms) t->prepare(rec, f, r);
    // The terms' host work (DIS, ~15-30 ms a 640x480 frame) while the device preprocesses: a
    // GPU hides the shorter of the two (on lavapipe both share the CPU cores: a wash there,
    // docs/performance.md).
    rec.submit();
    try {
      for (auto& t : terms) t->prepare_host(f, r);
    } catch (...) {
      rec.wait();  // the next frame's begin() needs the recorder free
      throw;
    }
    rec.wait();
    collect_gpu(rec, r);
    r.wall_ms["preprocess"] = ms_since(t0);
  }

  // --- solve: LM (or Adam) over the active terms; false when the frame cannot be tracked -------
  bool solve(const TermFrame& f, FrameResult& r, DeformationParams& x) {
    std::vector<bool> active;
    for (const auto& t : terms) active.push_back(t->active(f));
    auto evaluate = [&](const DeformationParams& trial) {
      ++r.evaluations;
      const auto gpu_nodes = trial.gpu_nodes(model.graph);
      model.nodes.upload(gpu_nodes);
      model.affines.upload(node_affines(gpu_nodes));
      const NodeTables nodes{trial.global(), &model.nodes.buffer(), &model.affines.buffer()};
      rec.begin();
      for (std::size_t k = 0; k < terms.size(); ++k)
        if (active[k]) terms[k]->record(rec, f, nodes);
      // A GPU evaluates the terms while the host sums the regularisers' costs; a CPU device's
      // threads would share the cores with them (slower: docs/performance.md), it is waited for.
      rec.submit();
      if (cpu_device) rec.wait();
      auto t0 = Clock::now();
      RegulariserCosts reg;
      try {
        reg = regulariser_costs(model.graph, trial, params.solver);
      } catch (...) {
        if (rec.in_flight()) rec.wait();
        throw;
      }
      r.wall_ms["readback"] += cpu_device ? ms_since(t0) : 0.0;  // else within the device's time
      if (rec.in_flight()) rec.wait();
      collect_gpu(rec, r);
      t0 = Clock::now();
      Evaluation e;
      e.terms.resize(terms.size());
      e.regularisers_after = regularisers_after;
      for (std::size_t k = 0; k < terms.size(); ++k)
        if (active[k]) e.terms[k] = terms[k]->collect();
      e.regulariser_cost = reg.total;
      e.regulariser_parts = reg.parts;
      r.wall_ms["readback"] += ms_since(t0);
      return e;
    };
    // With the flow term a frame starts from a share of the last tracked frame's deformation;
    // one that had too few correspondences there starts again from identity. A frame not
    // tracked leaves the next one without a warm start. Without flow nothing sees the motion
    // along the surface that the warm start repeats, and it stays (docs/performance.md).
    const double share = params.flow.weight > 0 ? params.solver.warm_start : 0.0;
    DeformationParams start = warm_start(last_step, model.graph.size(), share);
    // Large motion: the flow found the image's dominant shift (it escalated), so the solve
    // starts from the model moved by it, a translation at the frame's median depth; from where
    // it was, the robust flow residuals pull a 100 px jump a few pixels a step (docs/flow.md).
    const bool shifted = r.flow_used == "escalated:global-shift";
    if (shifted) {
      std::vector<float> z;
      for (const float d : f.input->depth_m)
        if (d > 0) z.push_back(d);
      if (!z.empty()) {
        std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
        const double median = z[z.size() / 2];
        start.x[4] += r.flow_global_shift_x * median / f.camera.fx;
        start.x[5] += r.flow_global_shift_y * median / f.camera.fy;
      }
    }
    const bool warm = (!last_step.x.empty() && share > 0) || shifted;
    last_step = {};
    // A shift leaves the non-rigid rest of a large motion to the solve: it gets more steps there.
    SolverParams sp = params.solver;
    if (shifted) sp.gn_iterations = std::max(sp.gn_iterations, sp.large_motion_iterations);
    SolveOutcome out = solve_deformation(model.graph, sp, evaluate, &start);
    if (warm && !out.enough_correspondences) out = solve_deformation(model.graph, sp, evaluate);
    const Evaluation& e = out.at_solution;
    r.cost_before = out.cost_before;
    r.correspondences = e.correspondences();
    r.lm_iterations = out.iterations;
    r.trace = std::move(out.trials);
    if (!out.enough_correspondences) {
      r.status = FrameStatus::too_few_correspondences;
      r.cost_after = r.cost_before;
      return false;
    }
    if (out.iterations > 0) {
      r.wall_ms["normal_equations"] += out.normal_equations_ms;
      if (params.solver.optimiser != SolverParams::Optimiser::adam)
        r.wall_ms["solve"] += out.solve_ms;
    }
    r.cost_after = e.total();
    for (std::size_t k = 0; k < terms.size(); ++k)
      r.terms.push_back({report_name(*terms[k]), e.terms[k].cost, e.terms[k].count, active[k]});
    for (const auto& part : e.regulariser_parts)  // at the solution, one by one
      r.terms.push_back({part.name, part.cost, part.count, part.active});
    // The named fields, by the terms' names.
    const auto term = [&](const char* name) {
      for (const auto& t : r.terms)
        if (t.name == name) return t;
      return TermReport{};
    };
    r.icp_cost = term("icp").cost;
    r.morph_cost = term("morph").cost;
    r.render_cost = term("render").cost;
    r.morph_residuals = term("morph").count;
    r.flow_cost = term("flow").cost;
    r.flow_residuals = term("flow").count;
    r.regulariser_cost = e.regulariser_cost;
    x = std::move(out.x);
    // A cost that is not finite (NaN scores given through the library reach the model's) rejects
    // every step and leaves the model standing still: not a tracked frame.
    if (!x.finite() || !std::isfinite(r.cost_before) || !std::isfinite(r.cost_after)) {
      r.status = FrameStatus::non_finite;
      return false;
    }
    last_step = x;
    return true;
  }

  // --- commit: the deformation applied to the surfels (device) and the graph (host) -----------
  void commit(const DeformationParams& x, FrameResult& r) {
    model.affines.upload(node_affines(x.gpu_nodes(model.graph)));
    rec.begin();
    rec.begin_stage("warp_surfels");
    warp.record(rec, model.view(),
                NodeTables{x.global(), &model.nodes.buffer(), &model.affines.buffer()});
    rec.end_stage();
    rec.submit_and_wait();
    collect_gpu(rec, r);
    // Nodes move to T_g (g_j + b_j); their rotations start from identity next frame.
    const Rigid g = x.global();
    auto& graph = model.graph;
    for (std::size_t j = 0; j < graph.size(); ++j) {
      const double* v = &x.x[(j + 1) * kBlock];
      const glm::vec3 moved =
          graph.positions[j] +
          glm::vec3(static_cast<float>(v[4]), static_cast<float>(v[5]), static_cast<float>(v[6]));
      graph.positions[j] = rotate(g.q, moved) + g.t;
    }
  }
};

Tracker::Tracker(engine::Context& context, const CameraIntrinsics& camera,
                 const TrackerParams& params) {
  if (const auto p = camera.validate(); !p.empty()) throw std::invalid_argument("camera: " + p);
  if (const auto p = params.validate(); !p.empty())
    throw std::invalid_argument("tracker parameters: " + p);
  // flow.finest_scale and solver.gn_iterations auto: fixed by the image width and the terms,
  // so that params() (config.json) shows them.
  TrackerParams p = params;
  p.flow.finest_scale = finest_scale_for(params.flow, camera.width);
  p.solver.gn_iterations = gauss_newton_steps(params);
  const bool scaled = p.scene_scale > 0 && p.scene_scale != 1.0f;
  impl_ = std::make_unique<Impl>(context, camera, scaled ? scaled_to_scene(p, p.scene_scale) : p);
}

const TrackerParams& Tracker::params() const {
  return impl_->params;
}

Tracker::~Tracker() = default;

const EdGraph& Tracker::graph() const {
  return impl_->model.graph;
}
void Tracker::exclude_classes(std::vector<bool> per_class) {
  impl_->excluded_classes = std::move(per_class);
}

std::span<const std::uint8_t> Tracker::excluded() const {
  return impl_->last_excluded;
}

std::size_t Tracker::frame_count() const {
  return impl_->frame;
}
SurfelArrays Tracker::snapshot() const {
  return impl_->model.download();
}

FrameResult Tracker::track(const FrameInput& frame) {
  Impl& m = *impl_;
  // A frame without depth before it leaves the model empty, so the scale may come later.
  if (m.params.scene_scale == 0.0f && m.model.count == 0 && frame.depth_m.size() == m.pixels)
    m.resolve_scene_scale(frame.depth_m);
  FrameResult r;
  const auto t_total = Clock::now();
  if (frame.depth_m.size() != m.pixels || frame.rgb.size() != 3 * m.pixels ||
      (!frame.excluded.empty() && frame.excluded.size() != m.pixels) ||
      (!frame.labels.empty() && frame.labels.size() != m.pixels))
    throw std::invalid_argument("Tracker::track: frame size does not match the camera");
  FrameInput in = frame;
  in.excluded = m.exclusion(frame);
  const FrameSemantics& sem = m.ingest(in, r);
  const TermFrame f = m.term_frame(in, sem);
  m.preprocess(f, r);
  // Any pixel with depth in range that is not excluded (checked on the host input, so the point
  // map is only downloaded when it is needed: initialisation, fusion, binding).
  bool any_valid = false;
  for (std::size_t i = 0; i < m.pixels && !any_valid; ++i)
    any_valid = in.depth_m[i] >= m.params.min_depth_m && in.depth_m[i] <= m.params.max_depth_m &&
                in.depth_m[i] > 0.0f && (in.excluded.empty() || in.excluded[i] == 0);

  if (m.frame == 0 || m.model.count == 0) {
    if (!any_valid) {
      r.status = FrameStatus::no_valid_pixels;
    } else {
      m.fusion.initialise(m.model, f.maps, sem, m.class_count, in.rgb, in.labels);
      m.last_step = {};
      r.status = FrameStatus::initialised;
    }
  } else if (!any_valid) {
    r.status = FrameStatus::no_valid_pixels;
    m.last_step = {};
  } else {
    auto t0 = Clock::now();
    DeformationParams x;
    const bool ok = m.solve(f, r, x);
    r.wall_ms["solver_total"] = ms_since(t0);
    if (ok) {
      r.status = FrameStatus::tracked;
      t0 = Clock::now();
      m.commit(x, r);
      r.wall_ms["commit"] = ms_since(t0);
      if (m.params.fuse) {
        t0 = Clock::now();
        m.fusion.fuse(m.rec, m.model, f.maps, sem, m.class_count, in.rgb, in.labels, m.frame, r);
        r.wall_ms["fusion"] = ms_since(t0);
      }
    }
  }
  ++m.frame;
  r.surfels = m.model.count;
  r.nodes = m.model.graph.size();
  r.wall_ms["total"] = ms_since(t_total);
  return r;
}

std::vector<std::int64_t> Tracker::bind(std::span<const glm::vec2> pixels,
                                        float max_distance_m) const {
  const Impl& m = *impl_;
  const SurfelArrays s = m.model.download();
  const auto last_points = m.points.download<glm::vec4>();  // still the last frame's
  std::vector<std::int64_t> ids;
  for (const auto& px : pixels) {
    const long u = std::lround(px.x), v = std::lround(px.y);
    std::int64_t best = -1;
    if (u >= 0 && v >= 0 && u < static_cast<long>(m.cam.width) &&
        v < static_cast<long>(m.cam.height)) {
      const glm::vec4 p =
          last_points[static_cast<std::size_t>(v) * m.cam.width + static_cast<std::size_t>(u)];
      float best_d = std::numeric_limits<float>::infinity();
      for (std::size_t i = 0; i < s.size(); ++i) {
        float d;
        if (p.w > 0.5f) {
          d = glm::length(glm::vec3(s.positions[i]) - glm::vec3(p));
          if (d > max_distance_m) continue;
        } else {  // no depth at the pixel (a hole): the surfel projecting nearest, within 8 px
          const glm::vec3 q(s.positions[i]);
          if (q.z <= 0) continue;
          d = glm::length(
              glm::vec2(m.cam.fx * q.x / q.z + m.cam.cx, m.cam.fy * q.y / q.z + m.cam.cy) - px);
          if (d > 8.0f) continue;
        }
        if (d < best_d) {
          best_d = d;
          best = m.model.ids[i];
        }
      }
    }
    ids.push_back(best);
  }
  return ids;
}

std::vector<std::optional<glm::vec3>> Tracker::positions(std::span<const std::int64_t> ids) const {
  const Impl& m = *impl_;
  const auto pos = m.model.positions.download();
  std::vector<std::optional<glm::vec3>> out;
  for (auto id : ids) {
    const auto it = std::lower_bound(m.model.ids.begin(), m.model.ids.end(), id);
    if (id < 0 || it == m.model.ids.end() || *it != id)
      out.emplace_back(std::nullopt);
    else
      out.emplace_back(glm::vec3(pos[static_cast<std::size_t>(it - m.model.ids.begin())]));
  }
  return out;
}

std::vector<std::int64_t> Tracker::nearest_surfels(std::span<const glm::vec3> points,
                                                   float max_distance_m) const {
  const Impl& m = *impl_;
  const auto pos = m.model.positions.download();
  std::vector<std::int64_t> ids;
  for (const auto& p : points) {
    std::int64_t best = -1;
    float best_d = max_distance_m;
    for (std::size_t i = 0; i < m.model.ids.size() && i < pos.size(); ++i) {
      const float d = glm::length(glm::vec3(pos[i]) - p);
      if (d <= best_d) {
        best_d = d;
        best = m.model.ids[i];
      }
    }
    ids.push_back(best);
  }
  return ids;
}

std::vector<std::int64_t> Tracker::surfel_ids() const {
  return impl_->model.ids;
}

std::vector<std::optional<glm::vec2>> Tracker::project(std::span<const std::int64_t> ids) const {
  return project(positions(ids));
}

std::vector<std::optional<glm::vec2>> Tracker::project(
    std::span<const std::optional<glm::vec3>> points) const {
  const auto& c = impl_->cam;
  std::vector<std::optional<glm::vec2>> out;
  for (const auto& q : points)
    if (q)
      out.emplace_back(glm::vec2(c.fx * q->x / q->z + c.cx, c.fy * q->y / q->z + c.cy));
    else
      out.emplace_back(std::nullopt);
  return out;
}

}  // namespace semsuper::tracker
