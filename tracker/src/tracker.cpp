#include "semsuper/tracker/tracker.h"

#include "semsuper/tracker/render_loss.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "semsuper/engine/buffer.h"
#include "semsuper/engine/image.h"
#include "semsuper/engine/recorder.h"
#include "semsuper/tracker/preprocess.h"
#include "semsuper/tracker/quaternion.h"
#include "semsuper/tracker/semantics.h"
#include "semsuper/tracker/solver.h"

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

template <class T>
void ensure(engine::Context& c, engine::TypedBuffer<T>& b, std::size_t count) {
  if (b.count() < count)
    b = engine::TypedBuffer<T>(c, std::max<std::size_t>(count, b.count() * 3 / 2));
}
}  // namespace

struct Tracker::Impl {
  engine::Context& ctx;
  CameraIntrinsics cam;
  TrackerParams params;
  std::size_t pixels;
  // Kernels, created once.
  BilateralDepthKernel bilateral;
  DepthToPointsKernel to_points;
  EstimateNormalsKernel to_normals;
  FrameAttributesKernel attributes_kernel;
  IcpTermsKernel icp;
  WarpSurfelsKernel warp;
  FusionIndexMapKernel index_map_kernel;
  FusionMergeKernel merge;
  MorphTermsKernel morph;
  RenderRowsKernel render_rows;
  std::unique_ptr<NearestBoundaryKernel> nearest;  // created with the first labelled frame
  engine::Recorder rec;
  // Frame buffers.
  engine::TypedBuffer<float> depth, filtered_depth;
  engine::TypedBuffer<glm::vec4> colours;
  engine::TypedBuffer<std::uint32_t> excluded, depth_map, index_map, flags;
  engine::Image points, normals, attrs;
  // Semantics: fixed by the first frame that has them (class_count 0: none).
  std::uint32_t class_count = 0, groups = 0;
  bool frame_semantic = false;         // this frame has labels / probabilities
  std::vector<glm::vec4> host_scores;  // this frame's scores, groups vec4s per pixel
  std::vector<std::uint32_t> host_labels;
  engine::TypedBuffer<glm::vec4> frame_scores;
  engine::TypedBuffer<std::uint32_t> frame_labels;
  engine::TypedBuffer<glm::vec4> s_scores;
  engine::TypedBuffer<float> morph_rows, morph_partials;
  engine::TypedBuffer<std::uint32_t> morph_row_pairs;
  // Model on the device.
  std::size_t surfel_count = 0;
  engine::TypedBuffer<glm::vec4> s_pos, s_nrm, s_col, s_w;
  engine::TypedBuffer<glm::uvec4> s_ids;
  engine::TypedBuffer<GpuNode> nodes;
  engine::TypedBuffer<GpuNodeAffine> affines;
  engine::TypedBuffer<float> rows, partials;
  // Render loss (render_loss.h): its kernels are created on first use.
  std::unique_ptr<RenderLossKernels> render_loss;
  engine::TypedBuffer<glm::vec4> r_pos, r_nrm;  // the warped model of an evaluation
  engine::TypedBuffer<float> frame_grey, r_rows;
  std::vector<std::int64_t> surfel_id;  // stable id per surfel index
  std::int64_t next_id = 0;
  EdGraph graph;
  std::size_t frame = 0;

  Impl(engine::Context& c, const CameraIntrinsics& k, const TrackerParams& p)
      : ctx(c),
        cam(k),
        params(p),
        pixels(std::size_t{k.width} * k.height),
        bilateral(c),
        to_points(c),
        to_normals(c),
        attributes_kernel(c),
        icp(c),
        warp(c),
        index_map_kernel(c),
        merge(c),
        morph(c),
        render_rows(c),
        rec(c),
        depth(c, pixels),
        filtered_depth(c, pixels),
        colours(c, pixels),
        excluded(c, pixels),
        depth_map(c, pixels),
        index_map(c, pixels),
        flags(c, pixels),
        points(c, k.width, k.height, engine::ImageFormat::rgba32f),
        normals(c, k.width, k.height, engine::ImageFormat::rgba32f),
        attrs(c, k.width, k.height, engine::ImageFormat::rgba32f),
        frame_scores(c, 1),
        frame_labels(c, pixels),
        s_scores(c, 1),
        morph_row_pairs(c, 1) {}

  // Per-pixel scores and labels of a frame, interleaved for the kernels (groups vec4s per
  // pixel); fixes the class count on the first frame with semantics.
  void set_frame_semantics(const FrameData& in) {
    frame_semantic = !in.labels.empty() || !in.probabilities.empty();
    if (!frame_semantic) return;
    if (in.class_count == 0 || in.class_count > kMaxClasses)
      throw std::invalid_argument("Tracker::track: " + std::to_string(in.class_count) +
                                  " classes; labelled frames need 1.." +
                                  std::to_string(kMaxClasses));
    if (!in.probabilities.empty() && in.probabilities.size() != pixels * in.class_count)
      throw std::invalid_argument("Tracker::track: probabilities are not class_count planes");
    if (class_count == 0) {
      class_count = in.class_count;
      groups = class_groups_for(class_count);
      frame_scores = engine::TypedBuffer<glm::vec4>(ctx, pixels * groups);
    } else if (in.class_count != class_count) {
      throw std::invalid_argument("Tracker::track: frame has " + std::to_string(in.class_count) +
                                  " classes, the model " + std::to_string(class_count));
    }
    host_scores.assign(pixels * groups, glm::vec4(0.0f));
    host_labels.assign(pixels, 0);
    for (std::size_t i = 0; i < pixels; ++i) {
      ClassScores sc{};
      if (!in.probabilities.empty()) {
        for (std::uint32_t c = 0; c < class_count; ++c)
          sc[c / 4][static_cast<int>(c % 4)] = in.probabilities[c * pixels + i];
      } else {
        const std::uint32_t l = in.labels[i];
        if (l >= class_count)
          throw std::invalid_argument("Tracker::track: label " + std::to_string(l) +
                                      " >= class_count " + std::to_string(class_count));
        sc[l / 4][static_cast<int>(l % 4)] = 1.0f;
      }
      for (std::uint32_t g = 0; g < groups; ++g) host_scores[i * groups + g] = sc[g];
      host_labels[i] = in.labels.empty() ? argmax_class(sc, groups) : in.labels[i];
    }
    frame_scores.upload(host_scores);
    frame_labels.upload(host_labels);
  }

  ClassScores pixel_scores(std::size_t i) const {
    ClassScores sc{};
    if (frame_semantic) {
      for (std::uint32_t g = 0; g < groups; ++g) sc[g] = host_scores[i * groups + g];
    } else {  // a frame without semantics: uniform over the model's classes
      for (std::uint32_t c = 0; c < class_count; ++c)
        sc[c / 4][static_cast<int>(c % 4)] = 1.0f / static_cast<float>(class_count);
    }
    return sc;
  }

  // Skinning of a new surfel at pixel i: class-restricted (hard) and / or JSD-weighted (soft).
  Skinning skin_surfel(const NodeIndex& index, const glm::vec3& p, std::size_t i,
                       std::span<const std::uint8_t> labels) const {
    const int label = label_at(labels, i);
    if (!params.semantic.soft_skinning || groups == 0 || graph.scores.empty())
      return index.skin(p, label);
    const ClassScores si = pixel_scores(i);
    return index.skin(p, label, [&](std::uint32_t j) {
      ClassScores sj{};
      for (std::uint32_t g = 0; g < groups; ++g) sj[g] = graph.scores[j * groups + g];
      return std::exp(-params.semantic.skinning_jsd_scale * jsd(si, sj, groups));
    });
  }

  void push_surfel_scores(SurfelArrays& s, std::size_t i) const {
    if (groups == 0) return;
    const ClassScores sc = pixel_scores(i);
    for (std::uint32_t g = 0; g < groups; ++g) s.scores.push_back(sc[g]);
  }

  bool morph_active() const {
    return params.semantic.morph_weight > 0 && frame_semantic && groups > 0;
  }
  bool render_active() const { return params.render.weight > 0; }
  bool icp_semantic_active() const {
    return params.semantic.icp != SemanticIcp::none && frame_semantic && groups > 0;
  }

  void collect_gpu(FrameResult& r) {
    for (const auto& st : rec.stage_times()) r.gpu_ms[st.name] += st.gpu_ms;
    r.dispatches += rec.dispatch_count();
  }

  void upload_model(const SurfelArrays& s) {
    surfel_count = s.size();
    ensure(ctx, s_pos, surfel_count);
    ensure(ctx, s_nrm, surfel_count);
    ensure(ctx, s_col, surfel_count);
    ensure(ctx, s_w, surfel_count);
    ensure(ctx, s_ids, surfel_count);
    s_pos.upload(s.positions);
    s_nrm.upload(s.normals);
    s_col.upload(s.colours);
    s_w.upload(s.weights);
    s_ids.upload(s.node_ids);
    if (groups > 0) {
      ensure(ctx, s_scores, surfel_count * groups);
      s_scores.upload(s.scores);
    }
  }

  SurfelArrays download_model() const {
    SurfelArrays s;
    auto take = [&](const auto& b, auto& v) {
      auto all = b.download();
      all.resize(surfel_count);
      v = std::move(all);
    };
    take(s_pos, s.positions);
    take(s_nrm, s.normals);
    take(s_col, s.colours);
    take(s_w, s.weights);
    take(s_ids, s.node_ids);
    s.class_groups = groups;
    if (groups > 0) {
      auto all = s_scores.download();
      all.resize(surfel_count * groups);
      s.scores = std::move(all);
    }
    return s;
  }

  std::uint32_t stride_for(std::uint32_t max_samples) const {
    return static_cast<std::uint32_t>(
        std::max<std::size_t>(1, (surfel_count + max_samples - 1) / max_samples));
  }
  std::uint32_t stride() const { return stride_for(params.solver.max_correspondences); }
  std::uint32_t render_stride() const { return stride_for(params.render.max_rows); }

  // One GPU evaluation of the ICP term at `x`: rows for the linearisation, cost, count.
  struct Evaluation {
    double icp_cost = 0, morph_cost = 0, reg_cost = 0, render_cost = 0;
    std::uint32_t count = 0, morph_count = 0;
    std::vector<float> rows, morph_rows, render_rows;
    std::uint32_t row_count = 0, morph_row_count = 0, render_row_count = 0;
    double total() const { return icp_cost + morph_cost + reg_cost + render_cost; }
  };
  Evaluation evaluate(const DeformationParams& x, FrameResult& result) {
    ++result.evaluations;
    Evaluation e;
    const auto gpu_nodes = x.gpu_nodes(graph);
    nodes.upload(gpu_nodes);
    affines.upload(node_affines(gpu_nodes));
    const std::uint32_t st = stride();
    e.row_count = IcpTermsKernel::row_count(static_cast<std::uint32_t>(surfel_count), st);
    ensure(ctx, rows, std::size_t{e.row_count} * kIcpRowFloats);
    ensure(ctx, partials, std::size_t{icp.group_count(e.row_count)} * 2);
    IcpSettings s;
    s.max_distance_m = static_cast<float>(params.solver.icp_max_distance_m);
    s.min_normal_cos = static_cast<float>(std::cos(params.solver.icp_max_normal_angle_rad));
    s.sqrt_weight = static_cast<float>(std::sqrt(params.solver.icp_weight));
    ScoreBuffers sem;
    if (icp_semantic_active()) {
      s.semantic = params.semantic.icp;
      s.jsd_scale = static_cast<float>(params.semantic.jsd_scale);
      sem = {groups, &s_scores.buffer(), &frame_scores.buffer()};
    }
    const bool with_morph = morph_active();
    const std::uint32_t morph_stride = stride_for(params.semantic.max_morph_samples);
    const std::uint32_t samples =
        MorphTermsKernel::sample_count(static_cast<std::uint32_t>(surfel_count), morph_stride);
    if (with_morph) {
      ensure(ctx, morph_rows, std::size_t{2} * samples * kIcpRowFloats);
      ensure(ctx, morph_partials, std::size_t{morph.group_count(samples)} * 2);
    }
    rec.begin();
    rec.begin_stage("icp_terms");
    icp.record(rec, cam, x.global(), static_cast<std::uint32_t>(surfel_count), st, s,
               s_pos.buffer(), s_nrm.buffer(), s_ids.buffer(), s_w.buffer(), nodes.buffer(),
               affines.buffer(), points, normals, rows.buffer(), partials.buffer(), sem);
    rec.end_stage();
    if (with_morph) {
      rec.begin_stage("morph_terms");
      const MorphSettings ms{static_cast<float>(std::sqrt(params.semantic.morph_weight)),
                             static_cast<float>(params.semantic.morph_dead_zone_px2),
                             static_cast<float>(params.semantic.morph_max_behind_m),
                             static_cast<float>(params.semantic.morph_edge_offset_px),
                             params.semantic.morph_soft_labels,
                             static_cast<float>(params.semantic.morph_max_offset_px)};
      morph.record(rec, cam, x.global(), static_cast<std::uint32_t>(surfel_count), morph_stride,
                   groups, ms, s_pos.buffer(), s_ids.buffer(), s_w.buffer(), nodes.buffer(),
                   affines.buffer(), s_scores.buffer(), frame_labels.buffer(), excluded.buffer(),
                   frame_scores.buffer(), points, nearest->result(0),
                   nearest->result(groups > 1 ? 1 : 0), morph_rows.buffer(),
                   morph_partials.buffer(), morph_row_pairs.buffer());
      rec.end_stage();
    }
    const bool with_render = render_active();
    if (with_render) {
      // The whole model warped by x (a copy: the model itself changes only on commit), then
      // the loss and its gradient per surfel.
      if (!render_loss)
        render_loss = std::make_unique<RenderLossKernels>(ctx, cam.width, cam.height);
      ensure(ctx, r_pos, surfel_count);
      ensure(ctx, r_nrm, surfel_count);
      rec.begin_stage("render_loss");
      rec.copy(s_pos.buffer(), r_pos.buffer(), surfel_count * sizeof(glm::vec4));
      rec.copy(s_nrm.buffer(), r_nrm.buffer(), surfel_count * sizeof(glm::vec4));
      rec.barrier();
      warp.record(rec, x.global(), static_cast<std::uint32_t>(surfel_count), r_pos.buffer(),
                  r_nrm.buffer(), s_ids.buffer(), s_w.buffer(), affines.buffer());
      const RenderLossSettings rs{params.render.sigma_px, params.render.depth_window_m};
      render_loss->record(rec, cam, rs, static_cast<std::uint32_t>(surfel_count), r_pos.buffer(),
                          s_col.buffer(), frame_grey.buffer());
      rec.end_stage();
      // The rows at alpha = 1, in the same submission: a row scales with sqrt(alpha) as a whole
      // (render_rows.comp), so the host applies alpha = weight * stride / N once N is read.
      e.render_row_count =
          RenderRowsKernel::row_count(static_cast<std::uint32_t>(surfel_count), render_stride());
      ensure(ctx, r_rows, std::size_t{e.render_row_count} * kIcpRowFloats);
      rec.begin_stage("render_rows");
      render_rows.record(rec, cam, x.global(), static_cast<std::uint32_t>(surfel_count),
                         render_stride(), 1.0f,
                         static_cast<float>(std::sqrt(params.render.curvature)), s_pos.buffer(),
                         s_ids.buffer(), s_w.buffer(), nodes.buffer(), affines.buffer(),
                         render_loss->gradients(), r_rows.buffer());
      rec.end_stage();
    }
    rec.submit_and_wait();
    collect_gpu(result);
    if (with_render) {
      const auto [loss, scored] = render_loss->loss();
      e.render_cost = params.render.weight * loss;
      if (scored > 0) {
        e.render_rows = r_rows.download();
        e.render_rows.resize(std::size_t{e.render_row_count} * kIcpRowFloats);
        scale_rows(e.render_rows,
                   static_cast<float>(std::sqrt(params.render.weight * render_stride() /
                                                static_cast<double>(scored))));
      } else {
        e.render_row_count = 0;
      }
    }
    const auto t0 = Clock::now();
    auto part = partials.download();
    for (std::size_t g = 0; g < icp.group_count(e.row_count); ++g) {  // in double, in index order
      e.icp_cost += part[2 * g];
      e.count += static_cast<std::uint32_t>(part[2 * g + 1]);
    }
    e.rows = rows.download();
    if (with_morph) {
      const auto mp = morph_partials.download();
      for (std::size_t g = 0; g < morph.group_count(samples); ++g) {
        e.morph_cost += mp[2 * g];
        e.morph_count += static_cast<std::uint32_t>(mp[2 * g + 1]);
      }
      // Only the pairs written, sorted by sample: deterministic whatever the atomic order.
      const std::uint32_t pairs = morph_row_pairs.download()[0];
      std::vector<float> written(std::size_t{2} * pairs * kIcpRowFloats);
      morph_rows.buffer().download_bytes(std::as_writable_bytes(std::span<float>(written)));
      e.morph_rows = MorphTermsKernel::sorted_rows(std::move(written), pairs);
      e.morph_row_count = 2 * pairs;
    }
    e.reg_cost = regulariser_cost(graph, x, params.solver);
    result.wall_ms["readback"] += ms_since(t0);
    return e;
  }

  int label_at(std::span<const std::uint8_t> labels, std::size_t i) const {
    return params.graph.semantic_graph && !labels.empty() ? labels[i] : -1;
  }

  void initialise(const std::vector<glm::vec4>& pts, const std::vector<glm::vec4>& nrm,
                  const std::vector<glm::vec4>& att, std::span<const float> rgb,
                  std::span<const std::uint8_t> labels) {
    graph = build_ed_graph(pts, cam.width, cam.height, params.graph, labels);
    if (groups > 0) {  // node scores: those of the node's pixel (nodes sit on pixels at frame 0)
      graph.class_groups = groups;
      graph.scores.clear();
      for (const auto& g : graph.positions) {
        const long u = std::clamp(std::lround(cam.fx * g.x / g.z + cam.cx), 0L,
                                  static_cast<long>(cam.width) - 1);
        const long v = std::clamp(std::lround(cam.fy * g.y / g.z + cam.cy), 0L,
                                  static_cast<long>(cam.height) - 1);
        const ClassScores sc =
            pixel_scores(static_cast<std::size_t>(v) * cam.width + static_cast<std::size_t>(u));
        for (std::uint32_t k = 0; k < groups; ++k) graph.scores.push_back(sc[k]);
      }
    }
    weigh_graph_by_semantics(graph, params.semantic.graph_jsd_scale);
    NodeIndex index(graph, params.fusion.node_reach_factor);
    SurfelArrays s;
    s.class_groups = groups;
    for (std::size_t i = 0; i < pixels; ++i) {
      if (pts[i].w < 0.5f) continue;
      const auto sk = skin_surfel(index, glm::vec3(pts[i]), i, labels);
      if (!sk.valid) continue;
      push_surfel_scores(s, i);
      s.positions.push_back(glm::vec4(glm::vec3(pts[i]), att[i].x));
      s.normals.push_back(glm::vec4(glm::vec3(nrm[i]), att[i].y));
      s.colours.push_back(glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], 0.0f));
      s.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
      s.weights.push_back(glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
      surfel_id.push_back(next_id++);
    }
    nodes = engine::TypedBuffer<GpuNode>(ctx, std::max<std::size_t>(1, graph.size()));
    affines = engine::TypedBuffer<GpuNodeAffine>(ctx, std::max<std::size_t>(1, graph.size()));
    upload_model(s);
  }

  // Levenberg-Marquardt over the 7 (n + 1) parameters; the model is untouched on failure.
  bool solve(FrameResult& r, DeformationParams& x) {
    const auto& sp = params.solver;
    x = DeformationParams::identity(graph.size());
    Evaluation cur = evaluate(x, r);
    if (std::getenv("SEMSUPER_DEBUG_MORPH") && morph_active()) {
      std::fprintf(stderr, "frame %zu, start:\n", frame);
      debug_morph(x);
    }
    r.cost_before = cur.total();
    r.correspondences = cur.count;
    if (cur.count < sp.min_correspondences) {
      r.status = FrameStatus::too_few_correspondences;
      r.cost_after = r.cost_before;
      return false;
    }
    NormalEquations ne(graph.size() + 1);
    double mu = sp.initial_damping, nu = 2.0;
    const bool gain = sp.damping == SolverParams::Damping::gain;
    auto reject = [&] {
      mu *= gain ? nu : sp.damping_factor;
      if (gain) nu *= 2.0;
    };
    std::vector<double> delta;
    Adam adam(x.x.size());
    for (std::uint32_t it = 0; it < sp.max_iterations; ++it) {
      const auto t0 = Clock::now();
      ne.clear();
      ne.add_icp_rows(cur.rows, cur.row_count);
      if (cur.morph_row_count > 0) ne.add_icp_rows(cur.morph_rows, cur.morph_row_count);
      if (cur.render_row_count > 0) ne.add_icp_rows(cur.render_rows, cur.render_row_count);
      ne.add_regularisers(graph, x, sp);
      r.wall_ms["normal_equations"] += ms_since(t0);
      ++r.lm_iterations;
      if (sp.optimiser == SolverParams::Optimiser::adam) {
        DeformationParams trial = x;
        adam.step(trial.x, ne.gradient(), sp.adam_learning_rate);
        Evaluation next = evaluate(trial, r);
        if (!trial.finite() || !std::isfinite(next.total())) break;
        x = trial;
        cur = std::move(next);
        continue;
      }
      bool accepted = false;
      // Rejected trials in a row: past max_rejections the cost changes are the noise of the
      // re-associated pairs, not progress (README "Solver"), and the frame has converged.
      std::uint32_t rejections = 0;
      while (!accepted && mu < 1e10 && rejections < sp.max_rejections) {
        const auto t1 = Clock::now();
        const bool ok = ne.solve(mu, delta);
        r.wall_ms["solve"] += ms_since(t1);
        if (!ok) {
          reject();
          continue;
        }
        DeformationParams trial = x;
        for (std::size_t i = 0; i < delta.size(); ++i) trial.x[i] += delta[i];
        if (!trial.finite()) {
          reject();
          continue;
        }
        Evaluation next = evaluate(trial, r);
        if (std::getenv("SEMSUPER_DEBUG_SOLVER"))
          std::fprintf(
              stderr, "  it %u mu %.3g cur %.6g next %.6g predicted %.3g actual %.3g count %u\n",
              it, mu, cur.total(), next.total(), ne.predicted_decrease(mu, delta) / cur.total(),
              (cur.total() - next.total()) / cur.total(), next.count);
        if (std::isfinite(next.total()) && next.total() < cur.total() &&
            next.count >= sp.min_correspondences) {
          const double decrease = (cur.total() - next.total()) / std::max(cur.total(), 1e-30);
          if (gain) {  // Nielsen (1999): shrink mu by up to 3 when the model predicted well
            const double predicted = ne.predicted_decrease(mu, delta);
            const double rho = predicted > 0 ? (cur.total() - next.total()) / predicted : 0.0;
            mu *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
            nu = 2.0;
          } else {
            mu /= sp.damping_factor;
          }
          mu = std::max(mu, 1e-9);
          x = trial;
          cur = std::move(next);
          accepted = true;
          if (decrease < sp.min_relative_decrease) it = sp.max_iterations;  // converged
        } else {
          reject();
          ++rejections;
        }
      }
      if (!accepted) break;  // no step decreases the cost: converged (or stuck)
    }
    r.cost_after = cur.total();
    r.correspondences = cur.count;
    r.icp_cost = cur.icp_cost;
    r.morph_cost = cur.morph_cost;
    r.regulariser_cost = cur.reg_cost;
    r.render_cost = cur.render_cost;
    r.morph_residuals = cur.morph_count;
    if (std::getenv("SEMSUPER_DEBUG_SOLVER")) {
      double bmax = 0;
      for (std::size_t j = 1; j <= graph.size(); ++j)
        bmax = std::max(bmax,
                        std::hypot(x.x[j * kBlock + 4], x.x[j * kBlock + 5], x.x[j * kBlock + 6]));
      std::fprintf(stderr,
                   "frame %zu: icp %.4g morph %.4g (%u) reg %.4g count %u, T_g q (%.2g %.2g %.2g "
                   "%.6f) t (%.3g %.3g %.3g), max |b| %.3g\n",
                   frame, cur.icp_cost, cur.morph_cost, cur.morph_count, cur.reg_cost, cur.count,
                   x.x[0], x.x[1], x.x[2], x.x[3], x.x[4], x.x[5], x.x[6], bmax);
    }
    if (std::getenv("SEMSUPER_DEBUG_MORPH") && morph_active()) {
      std::fprintf(stderr, "frame %zu, solution:\n", frame);
      debug_morph(x);
    }
    if (!x.finite()) {
      r.status = FrameStatus::non_finite;
      return false;
    }
    return true;
  }

  // Per class of surfel: how many morph residuals, their mean offset (px) at the solution.
  void debug_morph(const DeformationParams& x) const {
    const SurfelArrays s = download_model();
    const auto gn = x.gpu_nodes(graph);
    std::vector<std::vector<glm::uvec4>> maps;
    for (std::uint32_t g = 0; g < groups; ++g)
      maps.push_back(nearest->result(g).download<glm::uvec4>());
    const auto pts = points.download<glm::vec4>();
    const auto ex = excluded.download();
    const MorphSettings ms{1.0f,
                           static_cast<float>(params.semantic.morph_dead_zone_px2),
                           static_cast<float>(params.semantic.morph_max_behind_m),
                           static_cast<float>(params.semantic.morph_edge_offset_px),
                           false,
                           static_cast<float>(params.semantic.morph_max_offset_px)};
    const auto ref =
        morph_terms_reference(cam, x.global(), gn, s, host_labels, ex, pts, host_scores, maps,
                              stride_for(params.semantic.max_morph_samples), ms);
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::pair<int, glm::dvec2>> by;
    const std::uint32_t st = stride_for(params.semantic.max_morph_samples);
    for (std::size_t k = 0; 2 * k * kIcpRowFloats < ref.rows.size(); ++k) {
      const float* row = &ref.rows[2 * k * kIcpRowFloats];  // compact: float [2] = sample
      const std::size_t i = std::size_t{std::bit_cast<std::uint32_t>(row[2])} * st;
      ClassScores sc{};
      for (std::uint32_t g = 0; g < groups; ++g) sc[g] = s.scores[i * groups + g];
      glm::vec3 pw, nw;
      warp_surfel(x.global(), gn, s.positions[i], s.normals[i], s.node_ids[i], s.weights[i], pw,
                  nw);
      const long u = std::lround(cam.fx * pw.x / pw.z + cam.cx),
                 v = std::lround(cam.fy * pw.y / pw.z + cam.cy);
      const std::uint32_t seen = host_labels[static_cast<std::size_t>(v) * cam.width + u];
      auto& e = by[{argmax_class(sc, groups), seen}];
      ++e.first;
      e.second += glm::dvec2(row[0] * cam.fx / pw.z, row[kIcpRowFloats] * cam.fy / pw.z);
    }
    for (const auto& [k, e] : by)
      std::fprintf(stderr,
                   "  morph: surfel class %u on class %u: %d, mean offset (%.2f, %.2f) px\n",
                   k.first, k.second, e.first, e.second.x / e.first, e.second.y / e.first);
  }

  struct Adam {
    std::vector<double> m, v;
    int t = 0;
    explicit Adam(std::size_t n) : m(n, 0.0), v(n, 0.0) {}
    void step(std::vector<double>& x, const std::vector<double>& g, double lr) {
      ++t;
      for (std::size_t i = 0; i < x.size(); ++i) {
        const double gi = 2.0 * g[i];  // d/dx of sum r^2 = 2 J^T r
        m[i] = 0.9 * m[i] + 0.1 * gi;
        v[i] = 0.999 * v[i] + 0.001 * gi * gi;
        const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
        x[i] -= lr * mh / (std::sqrt(vh) + 1e-12);
      }
    }
  };

  void commit(const DeformationParams& x, FrameResult& r) {
    affines.upload(node_affines(x.gpu_nodes(graph)));
    rec.begin();
    rec.begin_stage("warp_surfels");
    warp.record(rec, x.global(), static_cast<std::uint32_t>(surfel_count), s_pos.buffer(),
                s_nrm.buffer(), s_ids.buffer(), s_w.buffer(), affines.buffer());
    rec.end_stage();
    rec.submit_and_wait();
    collect_gpu(r);
    // Nodes move to T_g (g_j + b_j); their rotations start from identity next frame.
    const Rigid g = x.global();
    for (std::size_t j = 0; j < graph.size(); ++j) {
      const double* v = &x.x[(j + 1) * kBlock];
      const glm::vec3 moved =
          graph.positions[j] +
          glm::vec3(static_cast<float>(v[4]), static_cast<float>(v[5]), static_cast<float>(v[6]));
      graph.positions[j] = rotate(g.q, moved) + g.t;
    }
  }

  // New nodes for the candidates no node reaches (tissue first seen now: under a moved tool,
  // in depth holes of frame 0, past the first view's edge); resizes the node tables. Returns
  // whether the graph grew.
  bool grow_graph(std::span<const std::size_t> candidates, std::span<const Skinning> skins,
                  std::span<const glm::vec4> pts, std::span<const std::uint8_t> labels) {
    std::vector<std::size_t> unreached;
    for (std::size_t k = 0; k < candidates.size(); ++k)
      if (!skins[k].valid) unreached.push_back(candidates[k]);
    const auto added =
        grow_ed_graph(graph, pts, cam.width, unreached,
                      params.graph.semantic_graph ? labels : std::span<const std::uint8_t>{},
                      params.graph.max_nodes);
    if (added.empty()) return false;
    for (const std::size_t i : added) {
      const ClassScores sc = pixel_scores(i);
      for (std::uint32_t g = 0; g < graph.class_groups; ++g) graph.scores.push_back(sc[g]);
    }
    weigh_graph_by_semantics(graph, params.semantic.graph_jsd_scale);
    nodes = engine::TypedBuffer<GpuNode>(ctx, graph.size());
    affines = engine::TypedBuffer<GpuNodeAffine>(ctx, graph.size());
    return true;
  }

  void fuse(std::span<const float> rgb, std::span<const std::uint8_t> labels, FrameResult& r) {
    const auto& fp = params.fusion;
    rec.begin();
    rec.begin_stage("fusion");
    index_map_kernel.record(rec, cam, static_cast<std::uint32_t>(surfel_count), s_pos.buffer(),
                            depth_map.buffer(), index_map.buffer());
    MergeSettings ms;
    ms.merge_distance_m = static_cast<float>(fp.merge_distance_m);
    ms.merge_normal_cos = static_cast<float>(std::cos(fp.merge_normal_angle_rad));
    ms.confidence_cap = static_cast<float>(fp.confidence_cap);
    ms.same_label_only = params.semantic.same_label_fusion;
    const ScoreBuffers sem = frame_semantic && groups > 0
                                 ? ScoreBuffers{groups, &s_scores.buffer(), &frame_scores.buffer()}
                                 : ScoreBuffers{};
    merge.record(rec, cam.width, cam.height, static_cast<std::uint32_t>(frame), ms, points, normals,
                 attrs, colours.buffer(), index_map.buffer(), s_pos.buffer(), s_nrm.buffer(),
                 s_col.buffer(), flags.buffer(), sem);
    rec.end_stage();
    rec.submit_and_wait();
    collect_gpu(r);

    // Device marked; the host deletes stale surfels, appends new ones in pixel order (so runs
    // are deterministic) and compacts. See the closing note of issue 4 for the cost.
    const auto t0 = Clock::now();
    const auto f = flags.download();
    SurfelArrays s = download_model();
    SurfelArrays kept;
    kept.class_groups = groups;
    std::vector<std::int64_t> kept_ids;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const bool stale =
          static_cast<double>(frame) - s.colours[i].w > fp.unseen_frames_before_delete;
      if (stale && s.normals[i].w < fp.stable_confidence) {
        ++r.surfels_deleted;
        continue;
      }
      kept.positions.push_back(s.positions[i]);
      kept.normals.push_back(s.normals[i]);
      kept.colours.push_back(s.colours[i]);
      kept.node_ids.push_back(s.node_ids[i]);
      kept.weights.push_back(s.weights[i]);
      for (std::uint32_t g = 0; g < groups; ++g) kept.scores.push_back(s.scores[i * groups + g]);
      kept_ids.push_back(surfel_id[i]);
    }
    const auto pts = points.download<glm::vec4>();
    const auto nrm = normals.download<glm::vec4>();
    const auto att = attrs.download<glm::vec4>();
    // New surfels in pixel order (deterministic), each skinned once; again only if new nodes
    // (which may be among anyone's nearest) were added for the unreached ones.
    std::vector<std::size_t> candidates;
    for (std::size_t i = 0; i < pixels; ++i) {
      if (f[i] == kMerged) ++r.surfels_merged;
      if (f[i] == kNewCandidate) candidates.push_back(i);
    }
    auto skin_all = [&] {
      const NodeIndex index(graph, fp.node_reach_factor);
      std::vector<Skinning> skins;
      skins.reserve(candidates.size());
      for (const std::size_t i : candidates)
        skins.push_back(skin_surfel(index, glm::vec3(pts[i]), i, labels));
      return skins;
    };
    auto skins = skin_all();
    if (params.graph.grow && grow_graph(candidates, skins, pts, labels)) skins = skin_all();
    for (std::size_t k = 0; k < candidates.size(); ++k) {
      const std::size_t i = candidates[k];
      const Skinning& sk = skins[k];
      if (kept.size() >= fp.max_surfels) break;
      if (!sk.valid) continue;  // no ED node within reach (growth off or capped): not added
      push_surfel_scores(kept, i);
      kept.positions.push_back(glm::vec4(glm::vec3(pts[i]), att[i].x));
      kept.normals.push_back(glm::vec4(glm::vec3(nrm[i]), att[i].y));
      kept.colours.push_back(
          glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], static_cast<float>(frame)));
      kept.node_ids.push_back(glm::uvec4(sk.nodes[0], sk.nodes[1], sk.nodes[2], sk.nodes[3]));
      kept.weights.push_back(glm::vec4(sk.weights[0], sk.weights[1], sk.weights[2], sk.weights[3]));
      kept_ids.push_back(next_id++);
      ++r.surfels_added;
    }
    surfel_id = std::move(kept_ids);
    upload_model(kept);
    r.wall_ms["fusion_host"] += ms_since(t0);
  }
};

Tracker::Tracker(engine::Context& context, const CameraIntrinsics& camera,
                 const TrackerParams& params) {
  if (const auto p = camera.validate(); !p.empty()) throw std::invalid_argument("camera: " + p);
  if (const auto p = params.validate(); !p.empty())
    throw std::invalid_argument("tracker parameters: " + p);
  impl_ = std::make_unique<Impl>(context, camera, params);
}

Tracker::~Tracker() = default;

const EdGraph& Tracker::graph() const {
  return impl_->graph;
}
std::size_t Tracker::frame_count() const {
  return impl_->frame;
}
SurfelArrays Tracker::snapshot() const {
  return impl_->download_model();
}

FrameResult Tracker::track(const FrameData& in) {
  Impl& m = *impl_;
  FrameResult r;
  const auto t_total = Clock::now();
  if (in.depth_m.size() != m.pixels || in.rgb.size() != 3 * m.pixels ||
      (!in.excluded.empty() && in.excluded.size() != m.pixels) ||
      (!in.labels.empty() && in.labels.size() != m.pixels))
    throw std::invalid_argument("Tracker::track: frame size does not match the camera");
  auto t0 = Clock::now();
  m.depth.upload(in.depth_m);
  std::vector<glm::vec4> rgba(m.pixels);
  std::vector<std::uint32_t> ex(m.pixels, 0);
  for (std::size_t i = 0; i < m.pixels; ++i) {
    rgba[i] = glm::vec4(in.rgb[3 * i], in.rgb[3 * i + 1], in.rgb[3 * i + 2], 1.0f);
    if (!in.excluded.empty()) ex[i] = in.excluded[i];
  }
  m.colours.upload(rgba);
  if (m.render_active()) {  // the render loss compares grey values
    std::vector<float> grey(m.pixels);
    for (std::size_t i = 0; i < m.pixels; ++i)
      grey[i] = (in.rgb[3 * i] + in.rgb[3 * i + 1] + in.rgb[3 * i + 2]) / 3.0f;
    ensure(m.ctx, m.frame_grey, m.pixels);
    m.frame_grey.upload(grey);
  }
  m.excluded.upload(ex);
  m.set_frame_semantics(in);
  r.wall_ms["upload"] = ms_since(t0);

  t0 = Clock::now();
  const DepthRange range{m.params.min_depth_m, m.params.max_depth_m};
  m.rec.begin();
  m.rec.begin_stage("preprocess");
  const engine::Buffer* depth = &m.depth.buffer();
  if (m.params.bilateral_radius_px > 0) {
    m.bilateral.record(m.rec, m.cam.width, m.cam.height,
                       {m.params.bilateral_radius_px, m.params.bilateral_sigma_space_px,
                        m.params.bilateral_sigma_range_m},
                       m.depth.buffer(), m.filtered_depth.buffer());
    depth = &m.filtered_depth.buffer();
  }
  m.to_points.record(m.rec, m.cam, range, *depth, m.points);
  m.to_normals.record(m.rec, m.points, m.normals, m.params.max_depth_jump_m,
                      m.params.normal_radius_px);
  m.attributes_kernel.record(m.rec, m.points, m.normals, m.excluded.buffer(), m.attrs,
                             m.params.border_px, 0.5f * (m.cam.fx + m.cam.fy));
  m.rec.end_stage();
  if (m.morph_active() && m.frame > 0) {  // once per frame: nearest boundary pixels per class
    if (!m.nearest)
      m.nearest = std::make_unique<NearestBoundaryKernel>(
          m.ctx, m.cam.width, m.cam.height,
          static_cast<std::uint32_t>(std::ceil(m.params.semantic.morph_max_offset_px)) + 1);
    m.rec.begin_stage("nearest_boundary");
    m.nearest->record(m.rec, m.frame_labels.buffer(), m.class_count);
    m.rec.end_stage();
  }
  m.rec.submit_and_wait();
  m.collect_gpu(r);
  r.wall_ms["preprocess"] = ms_since(t0);
  // Any pixel with depth in range that is not excluded (checked on the host input, so the point
  // map is only downloaded when it is needed: initialisation, fusion, binding).
  bool any_valid = false;
  for (std::size_t i = 0; i < m.pixels && !any_valid; ++i)
    any_valid = in.depth_m[i] >= range.min_depth_m && in.depth_m[i] <= range.max_depth_m &&
                in.depth_m[i] > 0.0f && ex[i] == 0;

  if (m.frame == 0 || m.surfel_count == 0) {
    if (!any_valid) {
      r.status = FrameStatus::no_valid_pixels;
    } else {
      m.initialise(m.points.download<glm::vec4>(), m.normals.download<glm::vec4>(),
                   m.attrs.download<glm::vec4>(), in.rgb, in.labels);
      r.status = FrameStatus::initialised;
    }
  } else if (!any_valid) {
    r.status = FrameStatus::no_valid_pixels;
  } else {
    t0 = Clock::now();
    DeformationParams x;
    const bool ok = m.solve(r, x);
    r.wall_ms["solver_total"] = ms_since(t0);
    if (ok) {
      r.status = FrameStatus::tracked;
      t0 = Clock::now();
      m.commit(x, r);
      r.wall_ms["commit"] = ms_since(t0);
      if (m.params.fuse) {
        t0 = Clock::now();
        m.fuse(in.rgb, in.labels, r);
        r.wall_ms["fusion"] = ms_since(t0);
      }
    }
  }
  ++m.frame;
  r.surfels = m.surfel_count;
  r.nodes = m.graph.size();
  r.wall_ms["total"] = ms_since(t_total);
  return r;
}

std::vector<std::int64_t> Tracker::bind(std::span<const glm::vec2> pixels,
                                        float max_distance_m) const {
  const Impl& m = *impl_;
  const SurfelArrays s = m.download_model();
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
          best = m.surfel_id[i];
        }
      }
    }
    ids.push_back(best);
  }
  return ids;
}

std::vector<std::optional<glm::vec2>> Tracker::project(std::span<const std::int64_t> ids) const {
  const Impl& m = *impl_;
  const auto pos = m.s_pos.download();
  std::vector<std::optional<glm::vec2>> out;
  for (auto id : ids) {
    const auto it =
        std::lower_bound(m.surfel_id.begin(), m.surfel_id.end(), id);  // ids stay sorted
    if (id < 0 || it == m.surfel_id.end() || *it != id) {
      out.emplace_back(std::nullopt);
      continue;
    }
    const glm::vec3 q(pos[static_cast<std::size_t>(it - m.surfel_id.begin())]);
    out.emplace_back(glm::vec2(m.cam.fx * q.x / q.z + m.cam.cx, m.cam.fy * q.y / q.z + m.cam.cy));
  }
  return out;
}

}  // namespace semsuper::tracker
